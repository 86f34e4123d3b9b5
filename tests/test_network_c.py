"""A pneumatic network's numbers generated as C by tracing (pneumaroll.network_c): compiled,
they equal the constants and the static state the Python network hands its kernel, bit for
bit, and the guards refuse what the Python refuses."""
import ctypes
import dataclasses
import subprocess

import pytest

from pneumaroll import kernel_c, layout, network, network_c
from pneumaroll.kernel_native import compile_command
from pneumaroll.parameters import ParameterError, PneumaticParams

SHIM = """
#if defined(_WIN32)
#define EXPORT __declspec(dllexport)
#else
#define EXPORT __attribute__((visibility("default")))
#endif
EXPORT int numbers(const double *P, double *out) { return network_numbers(P, out); }
EXPORT const char *guard_text(int k) { return network_numbers_guard_text[k - 1]; }
"""

LAYOUTS = {"oe": layout.OE, "balanced": layout.BALANCED}


@pytest.fixture(scope="module", params=sorted(LAYOUTS))
def compiled(request, tmp_path_factory):
    lay = LAYOUTS[request.param]
    folder = tmp_path_factory.mktemp(f"network_c_{request.param}")
    (folder / "n.c").write_text("#include <math.h>\n" + network_c.c_source(lay) + SHIM)
    subprocess.run(compile_command("n.c", "n.so"), cwd=folder, check=True)
    lib = ctypes.CDLL(str(folder / "n.so"))
    lib.numbers.argtypes = [ctypes.POINTER(ctypes.c_double)] * 2
    lib.guard_text.restype = ctypes.c_char_p
    return lay, lib


def _traced_names(params):
    return [f.name for f in dataclasses.fields(type(params))
            if isinstance(getattr(params, f.name), float) and not isinstance(getattr(params, f.name), bool)]


def _call(lib, params, **raw):
    names = _traced_names(params)
    P = (ctypes.c_double * len(names))(*[float(raw.get(n, getattr(params, n))) for n in names])
    out = (ctypes.c_double * 4096)()
    return lib.numbers(P, out), list(out)


def _python_numbers(lay, params):
    net = network.PneumaticNetwork(lay, params)
    K = net.kernel_constants()
    return (kernel_c.constant_values(net.plan, K) + kernel_c.constant_values(net.plan, K, "derivatives")
            + list(net.initial_state()))


@pytest.mark.parametrize("changes", [{}, {"tank_pressure_gauge": 9.0e5, "hose_diameter": 0.008},
                                     {"V0": 0.02, "n": 1.2, "dead_band": 0.004, "p_atm": 99000.0}])
def test_the_generated_numbers_are_the_pythons_bit_for_bit(compiled, changes):
    lay, lib = compiled
    params = PneumaticParams.for_layout(lay, **changes)
    status, out = _call(lib, params)
    assert status == 0
    want = _python_numbers(lay, params)
    assert out[:len(want)] == want


def test_a_value_refused_by_its_rule(compiled):
    lay, lib = compiled
    params = PneumaticParams.for_layout(lay)
    with pytest.raises(ParameterError, match="must be > 0"):
        PneumaticParams.for_layout(lay, V0=-1.0)
    status, _ = _call(lib, params, V0=-1.0)
    assert status > 0 and lib.guard_text(status).decode() == "pneumatics.V0 must be > 0"


def test_a_cross_check_names_the_pythons_message(compiled):
    lay, lib = compiled
    params = PneumaticParams.for_layout(lay)
    with pytest.raises(ParameterError, match="must exceed critical_ratio"):
        PneumaticParams.for_layout(lay, laminar_ratio=0.4, critical_ratio=0.5)
    status, _ = _call(lib, params, laminar_ratio=0.4, critical_ratio=0.5)
    assert "must exceed critical_ratio" in lib.guard_text(status).decode()


def test_another_plan_is_refused_not_miscomputed(compiled):
    lay, lib = compiled
    params = PneumaticParams.for_layout(lay)
    status, _ = _call(lib, params, tau_valve=0.05)  # a valve lag adds states: another plan
    assert status > 0 and "tau_valve" in lib.guard_text(status).decode()
