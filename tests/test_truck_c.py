"""The truck's numbers generated as C by tracing (pneumaroll.truck_c, pneumaroll.tracing):
compiled, they equal what the Python TruckModel computes for the same parameters, and the
parameter checks refuse what TruckParams refuses."""
import ctypes
import dataclasses
import math
import subprocess

import numpy as np
import pytest

from pneumaroll import truck, truck_c
from pneumaroll.kernel_native import compile_command
from pneumaroll.parameters import ParameterError, TruckParams
from pneumaroll.tracing import Trace, TracingError, tracing

SHIM = """
#if defined(_WIN32)
#define EXPORT __declspec(dllexport)
#else
#define EXPORT __attribute__((visibility("default")))
#endif
EXPORT int numbers(const double *P, double *out) { return truck_numbers(P, out); }
EXPORT const char *guard_text(const double *P, int k) { return truck_guard_text(P, k); }
EXPORT double ltr(double l, double r) { return load_transfer_ratio(l, r); }
"""


@pytest.fixture(scope="module")
def library(tmp_path_factory):
    folder = tmp_path_factory.mktemp("truck_c")
    (folder / "truck.c").write_text(truck_c.c_source() + SHIM)
    subprocess.run(compile_command("truck.c", "truck.so"), cwd=folder, check=True)
    lib = ctypes.CDLL(str(folder / "truck.so"))
    lib.numbers.argtypes = [ctypes.POINTER(ctypes.c_double)] * 2
    lib.guard_text.restype = ctypes.c_char_p
    lib.guard_text.argtypes = [ctypes.POINTER(ctypes.c_double), ctypes.c_int]
    lib.ltr.restype = ctypes.c_double
    lib.ltr.argtypes = [ctypes.c_double, ctypes.c_double]
    return lib


def _parameters(params):
    return (ctypes.c_double * len(dataclasses.fields(TruckParams)))(
        *[float(getattr(params, f.name)) for f in dataclasses.fields(TruckParams)])


def _numbers(lib, params):
    out = (ctypes.c_double * 1188)()
    P = _parameters(params)
    return lib.numbers(P, out), np.array(out), P


def _python_numbers(params):
    """The same numbers from the float model (the tables' layout)."""
    model = truck.TruckModel(params)
    C = truck.augmented_output_matrix(model)
    values = list(model.A.ravel()) + list(model.B.ravel()) + list(C.ravel())
    layout = truck_c.trace_truck(params).assignments
    for wheel, positions in enumerate(layout):
        airborne = tuple(k == wheel for k in range(6))
        A, B, c = truck.mode_matrices(model, airborne)
        Cm = truck.mode_output_matrix(model, airborne)
        mats = {"A": A, "B": B, "c": c[:, None], "C": Cm}
        values += [mats[w][r, col] for w, r, col in positions]
    return np.array(values, dtype=float)


SETS = [TruckParams(), TruckParams(k_aux_roll=2.5e5, h_rc=0.6, h_unsprung=0.5),
        TruckParams(body_fixed=True), TruckParams(roll_inertia_about_cg=True, m=9000.0, r_phi=0.9),
        TruckParams(body_fixed=True, roll_inertia_about_cg=True, c_f=0.0)]


@pytest.mark.parametrize("params", SETS, ids=range(len(SETS)))
def test_generated_numbers_equal_the_python_model(library, params):
    status, got, _ = _numbers(library, params)
    assert status == 0
    want = _python_numbers(params)
    scale = np.abs(want).max()
    # numpy's float products may sum in another order than the traced ones (object arrays
    # sum in index order): the bound is round-off, relative to the largest entry.
    assert np.abs(got - want).max() <= 1e-14 * scale


def test_a_refused_value_names_its_rule(library):
    params = TruckParams()
    P = _parameters(params)
    names = [f.name for f in dataclasses.fields(TruckParams)]
    P[names.index("m_ur")] = -5.0
    with pytest.raises(ParameterError, match="must be > 0"):
        TruckParams(m_ur=-5.0)
    out = (ctypes.c_double * 1188)()
    k = library.numbers(P, out)
    assert k > 0
    assert library.guard_text(P, k).decode() == "truck.m_ur must be > 0"


def test_the_load_transfer_law_is_the_pythons(library):
    for left, right in ((1e4, 3e4), (0.0, 0.0), (5e3, 0.0), (1.0, -1.0)):
        assert library.ltr(left, right) == truck.load_transfer_ratios(
            [left, right, 0.0, 0.0, 0.0, 0.0])[0]


def test_tracing_refuses_to_take_a_traced_value():
    trace = Trace()
    x = trace.parameter("x", 2.0)
    with pytest.raises(TracingError, match="needs a traced number's value"):
        float(x)
    with tracing(math):  # math has no math or np attribute: nothing to replace
        y = math.sqrt(4.0)
    assert y == 2.0


def test_branches_are_guards_with_their_reason():
    trace = Trace()
    x = trace.parameter("x", 2.0)
    with trace.reason("x must be > 1"):
        assert x > 1.0
    if x:  # a structural branch: its source line is the reason
        pass
    assert [g.reason for g in trace.guards][0] == "x must be > 1"
    assert "if x:" in trace.guards[1].reason and trace.guards[1].taken
