"""The compiled sub-step kernels (pneumaroll.kernel_c, pneumaroll.kernel_native) against the
generated Python kernels they are translated from: the same results over random states and
parameter sets, both built-in layouts and a layout file, with and without valve lag and
transport delay; reproducible bytes; one-line errors for what cannot be compiled."""
from __future__ import annotations

import ast
import random
import sys
import zipfile
from pathlib import Path

import pytest

from pneumaroll import kernel_c, kernel_native
from pneumaroll.errors import UserError
from pneumaroll.layout import get_layout
from pneumaroll.network import PneumaticNetwork
from pneumaroll.parameters import PneumaticParams
from pneumaroll.plan import NetworkPlan
from pneumaroll.stepper import PneumaticStepper

from pneumaroll.orchestrator.inputs.layout_files import read_layout

AUX = Path(__file__).resolve().parent.parent / "examples" / "layouts" / "balanced_aux.toml"
LAYOUTS = ["oe", "balanced", "aux"]
PLANS = [(lag, delay) for lag in (False, True) for delay in (False, True)]


def _layout(name):
    return read_layout(AUX) if name == "aux" else get_layout(name)


def _random_params(layout, rng, lag, delay):
    """A parameter set around the layout's defaults: valve, hoses, tank and lag varied."""
    params = PneumaticParams.for_layout(layout)
    return params.replace(dead_band=params.dead_band * rng.uniform(0.3, 2.0),
                          hose_diameter=params.hose_diameter * rng.uniform(0.6, 1.5),
                          tank_pressure_gauge=params.tank_pressure_gauge * rng.uniform(0.8, 1.2),
                          tau_valve=rng.uniform(0.005, 0.05) if lag else 0.0,
                          transport_delay=delay)


def _random_state(net, rng):
    y = net.initial_state()
    for i in range(net.n_cap):
        y[i] *= rng.uniform(0.7, 1.3)
    for i in range(net.plan.i_lag, net.plan.i_tank):
        y[i] = rng.uniform(-0.02, 0.02)
    return y


def _network(name, rng, lag, delay):
    layout = _layout(name)
    params = _random_params(layout, rng, lag, delay)
    return PneumaticNetwork(layout, params)


FAST = {("oe", False, False), ("oe", True, True), ("balanced", False, False),
        ("balanced", True, True), ("aux", False, False)}
"""The combinations of the default suite; the others run with the slow tests."""


@pytest.mark.parametrize("name,lag,delay", [
    pytest.param(name, lag, delay, marks=() if (name, lag, delay) in FAST else pytest.mark.slow)
    for name in LAYOUTS for lag, delay in PLANS])
def test_compiled_substep_agrees_with_the_python_kernel(name, lag, delay):
    """Sub-step by sub-step from random states, inputs and junction guesses (cold and warm),
    with and without arrivals: new state, junction guesses and departures agree to
    round-off (on Linux they are the same bits: the same libm, no fused multiply-add)."""
    rng = random.Random(f"{name}{lag}{delay}")
    for _ in range(2):
        net = _network(name, rng, lag, delay)
        native = kernel_native.native_kernel(net.plan, net.kernel_constants())
        nj = len(net.plan.junctions)
        for trial in range(8):
            y = _random_state(net, rng)
            x0 = [rng.uniform(-0.04, 0.04) for _ in range(4)]
            v = [rng.uniform(-0.3, 0.3) for _ in range(4)]
            acc = [0.0] * 4 if trial % 2 else [rng.uniform(-3.0, 3.0) for _ in range(4)]
            arrivals = ([rng.uniform(-1e-4, 1e-4) for _ in range(net.n_cap)]
                        if delay and trial % 3 else None)
            pj, dpj = [0.0] * nj, [0.0] * nj
            pj_c, dpj_c = list(pj), list(dpj)
            ya = yc = y
            for k in range(4):
                ya, da = net.substep(ya, x0, v, acc, k * 1e-3, 1e-3, arrivals, pj, dpj)
                yc, dc = native.substep(yc, x0, v, acc, k * 1e-3, 1e-3, arrivals, pj_c, dpj_c)
                assert yc == pytest.approx(ya, rel=1e-13, abs=1e-18)
                assert pj_c == pytest.approx(pj, rel=1e-13)
                assert dpj_c == pytest.approx(dpj, rel=1e-9, abs=1e-6)
                assert (dc is None) == (da is None)
                if da is not None:
                    assert [q for pair in dc for q in pair] == pytest.approx(
                        [q for pair in da for q in pair], rel=1e-12, abs=1e-20)


@pytest.mark.parametrize("name", LAYOUTS)
def test_one_native_call_per_step_is_the_python_steps(name):
    """``PneumaticStepper.step`` with the compiled kernel (all sub-steps in one call) and with
    the Python one: state, junction guesses and outputs agree after every step of a run."""
    rng = random.Random(name)
    net = _network(name, rng, lag=False, delay=False)
    steppers = {k: PneumaticStepper(net, kernel=k) for k in ("c", "python")}
    assert steppers["c"]._native is not None
    for n in range(40):
        x = [0.03 * (rng.random() - 0.5) for _ in range(4)]
        v = [0.3 * (rng.random() - 0.5) for _ in range(4)]
        for stepper in steppers.values():
            stepper.step(5e-3, x, v)
        c, py = steppers["c"], steppers["python"]
        assert c.y == pytest.approx(py.y, rel=1e-13, abs=1e-18)
        assert c.p_junction == pytest.approx(py.p_junction, rel=1e-13)
        u = x + v
        assert c.outputs(u) == pytest.approx(py.outputs(u), rel=1e-12, abs=1e-15)
    assert steppers["c"].substeps_taken == steppers["python"].substeps_taken


def test_transport_delay_runs_the_compiled_substep_per_substep():
    """With packets in transit the stepper calls the compiled sub-step once per sub-step
    (the packets stay in Python): the same air in transit as the Python kernel."""
    params = PneumaticParams.for_layout("oe", transport_delay=True)
    steppers = {k: PneumaticStepper(PneumaticNetwork(get_layout("oe"), params), kernel=k)
                for k in ("c", "python")}
    for n in range(60):
        x = [0.02, -0.02, 0.01, -0.01] if n < 30 else [0.0] * 4
        for stepper in steppers.values():
            stepper.step(5e-3, x, [0.1, -0.1, 0.05, -0.05])
    c, py = steppers["c"], steppers["python"]
    assert c.y == pytest.approx(py.y, rel=1e-13)
    assert c.mass_in_transit() == pytest.approx(py.mass_in_transit(), rel=1e-12)
    assert c.mass_in_transit() > 0.0


@pytest.mark.parametrize("name,lag", [("oe", False), ("balanced", True)])
def test_radially_compliant_springs_compile_to_the_python_kernels_bits(name, lag):
    """Their pressure is a law (the airspring's own iteration, inlined) that the C translation
    covers: the stepper runs the compiled kernel, the same state, junction pressures and
    outputs as the Python kernel after every step."""
    rng = random.Random(f"compliant{name}")
    layout = _layout(name)
    params = _random_params(layout, rng, lag, delay=False).replace(radial_compliance=2e-9)
    net = PneumaticNetwork(layout, params)
    assert kernel_c.compilable(net.plan) and net.plan.compliant_springs
    steppers = {k: PneumaticStepper(net, kernel=k) for k in ("c", "python")}
    assert steppers["c"]._native is not None
    for n in range(30):
        x = [0.04 * (rng.random() - 0.5) for _ in range(4)]
        v = [0.3 * (rng.random() - 0.5) for _ in range(4)]
        for stepper in steppers.values():
            stepper.step(5e-3, x, v)
        c, py = steppers["c"], steppers["python"]
        assert c.y == py.y and c.p_junction == py.p_junction
        assert c.outputs(x + v) == py.outputs(x + v)


@pytest.mark.parametrize("snippet,why", [
    ("q = springs[0].pressure(y0, x0)", "a call the translator does not know"),
    ("s0, e0 = cap_valve_flows(0, P)", "a tuple assignment needs a tuple"),
    ("while x0 > 0.0:\n    x0 = 0.0", "a statement the translator does not know"),
    ("q = 'text'", "a constant that is not a number"),
    ("q = 1.0 % 2.0", "an operator the translator does not know"),
    ("for i in items:\n    q = 1.0", "a loop other than"),
])
def test_what_the_translator_does_not_know_is_an_error(snippet, why):
    tree = ast.parse(snippet)
    tr = kernel_c._Translator(kernel_c._SUBSTEP_ARGS, (), {})
    with pytest.raises(kernel_c.KernelTranslationError, match=why):
        tr.infer(tree.body)
        tr.block(tree.body)


def test_the_compiled_library_is_reproducible():
    """The same plan compiles to the same bytes (no paths, times or symbols in them)."""
    plan = NetworkPlan.from_layout(get_layout("oe"), has_lag=True)
    first = kernel_native.compile_library(plan, "linux64")
    assert kernel_native.compile_library(plan, "linux64") == first
    assert b"/tmp" not in first and b"pneumaroll-kernel-" not in first


def test_a_missing_compiler_is_a_one_line_error(monkeypatch, tmp_path):
    """No ziglang and nothing compiled yet: one line naming the package and the way out."""
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.setitem(sys.modules, "ziglang", None)  # import ziglang raises ImportError
    monkeypatch.setattr(kernel_native, "_shipped_library", lambda plan, platform: None)
    kernel_native._library.cache_clear()
    try:
        net = PneumaticNetwork(get_layout("oe"), PneumaticParams.for_layout("oe"))
        with pytest.raises(kernel_native.KernelCompileError) as caught:
            PneumaticStepper(net, kernel="c")
        message = str(caught.value)
        assert "\n" not in message and "ziglang" in message and "PNEUMAROLL_KERNEL=python" in message
        assert PneumaticStepper(net, kernel="python")._native is None  # the explicit choice
    finally:
        kernel_native._library.cache_clear()


def test_a_kernel_compilation_says_what_it_compiles_before_it_starts(monkeypatch, tmp_path, caplog):
    """One line per compilation, logged before the compiler runs (the first win64 one on a
    machine builds zig's MinGW C library for minutes), naming layout, platform and target;
    none when the library is cached."""
    import logging
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    said = []

    def compile_library(plan, platform=None):
        said.append(caplog.text)  # what was logged when the compiler started
        return b"library"
    monkeypatch.setattr(kernel_native, "compile_library", compile_library)
    plan = PneumaticNetwork(get_layout("balanced"), PneumaticParams.for_layout("balanced")).plan
    with caplog.at_level(logging.INFO, logger="pneumaroll.build"):
        assert kernel_native.library_bytes(plan, "win64") == b"library"
        assert kernel_native.library_bytes(plan, "win64") == b"library"  # cached: no line
    assert len(said) == 1 and len(caplog.records) == 1
    line = caplog.records[0].getMessage()
    assert line in said[0]  # logged before the compiler started
    for words in ("layout 'balanced'", "win64", "x86_64-windows-gnu", "takes minutes"):
        assert words in line, line


def test_a_kernel_name_is_checked(monkeypatch):
    net = PneumaticNetwork(get_layout("oe"), PneumaticParams.for_layout("oe"))
    with pytest.raises(UserError, match="'fortran' is not one of c, python"):
        PneumaticStepper(net, kernel="fortran")
    monkeypatch.setenv("PNEUMAROLL_KERNEL", "Python")
    assert PneumaticStepper(net).kernel == "python"
    monkeypatch.setenv("PNEUMAROLL_KERNEL", "rust")
    with pytest.raises(UserError, match="PNEUMAROLL_KERNEL='rust' is not a kernel"):
        PneumaticStepper(net)


def test_fmus_carry_their_compiled_kernels(python_fmus, tmp_path, monkeypatch):
    """Each pneumatic FMU carries its shipped plans' kernels for linux64 and win64, and its
    bundled physics runs them without compiling anything."""
    from pneumaroll.fmus.runtime import bundle
    name = "PneumaticSuspensionOE"
    with zipfile.ZipFile(python_fmus[name]) as archive:
        archive.extractall(tmp_path / "fmu")
        names = archive.namelist()
    resources = tmp_path / "fmu" / "resources"
    phys = bundle.load_bundled(resources, "physics")
    folder = resources / bundle.read_manifest(resources)["physics"] / phys.kernel.GENERATED_PACKAGE
    phys.kernel.add_module_folder(folder)
    layout = phys.get_layout("oe")
    for plan in phys.kernel.shipped_plans(layout):
        for platform in ("linux64", "win64"):
            lib = phys.kernel_native.library_name(plan, platform)
            assert any(n.endswith(f"/generated/{lib}") for n in names), lib
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    net = phys.PneumaticNetwork(layout, phys.PneumaticParams.for_layout("oe"))
    stepper = phys.PneumaticStepper(net, kernel="c")
    stepper.step(5e-3, [0.01] * 4, [0.0] * 4)
    assert stepper._native is not None
    assert not (tmp_path / "cache").exists()  # nothing compiled


@pytest.mark.parametrize("name", LAYOUTS)
def test_compiled_derivatives_agree_with_the_python_rates(name):
    """The compiled derivatives (the monolithic reference's) and the Python ``rates``, cold
    junction solves, over random states and compressions, with and without a valve lag."""
    rng = random.Random(f"rates{name}")
    for lag in (False, True):
        net = _network(name, rng, lag, delay=False)
        native = kernel_native.native_kernel(net.plan, net.kernel_constants())
        for _ in range(20):
            y = _random_state(net, rng)
            x = [rng.uniform(-0.04, 0.04) for _ in range(4)]
            assert native.derivatives(y, x) == pytest.approx(net.derivatives(y, x)[0],
                                                             rel=1e-12, abs=1e-18)


def test_the_monolithic_reference_runs_the_compiled_derivatives():
    """The reference with either kernel: the same roll (to round-off; on Linux the bits)."""
    from pneumaroll.reference import simulate_reference
    from pneumaroll.signals import Trapezoid
    a_y = Trapezoid(amplitude=-1.4, t_on=0.1, t_off=0.6, ramp=0.1)
    runs = {k: simulate_reference("balanced", a_y=a_y, stop_time=1.0, kernel=k)
            for k in ("c", "python")}
    roll = {k: runs[k]["truck.roll"] for k in runs}
    assert max(abs(roll["python"])) > 1e-3
    assert roll["c"] == pytest.approx(roll["python"], rel=1e-10, abs=1e-15)
