"""Error-controlled sub-steps inside the pneumatic FMU (``substep_tolerance > 0``): accuracy
against an independent integration, cost in quiet phases, state, bad input, and the coupled
cornering run against the monolithic reference."""
import json
import math
import re

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pneumaroll import OE, PhysicsError, PneumaticNetwork, PneumaticParams, PneumaticStepper, get_layout
from pneumaroll.orchestrator.cli import main
from pneumaroll.orchestrator import run
from pneumaroll.parameters import ParameterError

H = 0.01          # communication step [s]
T = 2.0           # driven time [s]
AMPLITUDE = (0.03, -0.03, 0.015, -0.015)  # beyond both dead bands: the valves open and close


def _compression(t):
    return [a * math.sin(2.0 * math.pi * t) for a in AMPLITUDE]


def _inputs(k):
    """Compressions at the start of step ``k`` and the rates that reach the next step's
    compressions: the input is exactly piecewise linear, as the stepper integrates it."""
    x0, x1 = _compression(k * H), _compression((k + 1) * H)
    return x0, [(b - a) / H for a, b in zip(x0, x1)]


def _stepper(layout, **params):
    net = PneumaticNetwork(get_layout(layout), PneumaticParams.for_layout(layout, **params))
    return PneumaticStepper(net)


def _drive(stepper):
    masses = []
    for k in range(int(round(T / H))):
        stepper.step(H, *_inputs(k))
        masses.append(stepper.y[:4])
    return np.array(masses)


def _reference(layout):
    """The same piecewise-linear input integrated by scipy's DOP853 (rtol 1e-12) on the
    network's right-hand side, restarted at each step's kink of the input."""
    net = PneumaticNetwork(get_layout(layout), PneumaticParams.for_layout(layout))
    y, dy, masses = np.array(net.initial_state()), [0.0] * net.n_state, []
    for k in range(int(round(T / H))):
        t0 = k * H
        x0, v = _inputs(k)

        def rhs(t, state):
            net.rates(list(state), [a + r * (t - t0) for a, r in zip(x0, v)], dy)
            return list(dy)
        y = solve_ivp(rhs, (t0, t0 + H), y, method="DOP853", rtol=1e-12, atol=1e-15).y[:, -1]
        masses.append(y[:4])
    return np.array(masses)


@pytest.fixture(scope="module", params=["oe", "balanced"])
def reference(request):
    return request.param, _reference(request.param)


def _error(masses, ref):
    """Largest airspring air-mass deviation over the static mass."""
    return float(np.max(np.abs(masses - ref) / ref[0]))


def test_controlled_substeps_are_accurate_and_cheaper_than_fixed_ones(reference):
    """Tolerance 1e-9 keeps the airspring masses within 1e-7 of an independent integration
    (docs/performance.md), with no more RK4 sub-steps than fixed 1 ms sub-steps take for an
    error at least three times larger."""
    layout, ref = reference
    fixed = _stepper(layout, max_substep=1e-3)
    controlled = _stepper(layout, max_substep=H, substep_tolerance=1e-9)
    fixed_error, controlled_error = _error(_drive(fixed), ref), _error(_drive(controlled), ref)
    assert controlled_error <= 1e-7
    assert controlled_error <= fixed_error / 3.0
    assert controlled.substeps_taken <= fixed.substeps_taken


def test_a_tighter_tolerance_gives_a_smaller_error(reference):
    layout, ref = reference
    errors = [_error(_drive(_stepper(layout, max_substep=H, substep_tolerance=tol)), ref)
              for tol in (1e-6, 1e-8, 1e-10)]
    assert errors[0] > 5.0 * errors[1] > 25.0 * errors[2]
    assert errors[2] <= 3e-8


@pytest.mark.parametrize("layout", ["oe", "balanced"])
def test_at_rest_every_step_is_one_accepted_trial(layout):
    """Nothing moves: the estimate is zero, the sub-step grows to ``max_substep`` = H, and
    each communication step costs one trial (a sub-step and two half sub-steps)."""
    stepper = _stepper(layout, max_substep=H, substep_tolerance=1e-8)
    for _ in range(50):
        stepper.step(H, [0.0] * 4, [0.0] * 4)
    assert stepper.substeps_taken == 3 * 50
    assert stepper.y == stepper.network.initial_state()


def test_state_round_trip_continues_bit_identically():
    """The controller's next sub-step is part of the state: a stepper restored from a JSON
    round trip of the state continues bit for bit, also when the state was saved while the
    sub-step was cut below the communication step."""
    def run_steps(stepper, k0, k1):
        out = []
        for k in range(k0, k1):
            stepper.step(H, *_inputs(k))
            out.append(list(stepper.y) + [stepper.h_next])
        return out

    a = _stepper("oe", max_substep=H, substep_tolerance=1e-9)
    history = run_steps(a, 0, 120)
    cut = next(k for k, row in enumerate(history) if row[-1] < H)  # a step the controller cut
    a = _stepper("oe", max_substep=H, substep_tolerance=1e-9)
    run_steps(a, 0, cut + 1)
    state = json.loads(json.dumps(a.get_state()))
    assert state["h_next"] < H
    first = run_steps(a, cut + 1, cut + 60)
    b = _stepper("oe", max_substep=H, substep_tolerance=1e-9)
    b.set_state(state)
    assert run_steps(b, cut + 1, cut + 60) == first


@pytest.mark.parametrize("overrides, needle", [
    ({"substep_tolerance": 1e-13}, "substep_tolerance must be 0 (fixed sub-steps) or at least"),
    ({"substep_tolerance": -1e-6}, "substep_tolerance must be >= 0"),
    ({"substep_tolerance": 0.1}, "substep_tolerance must lie in [0, 0.01]"),
    ({"substep_tolerance": 1e-6, "transport_delay": True}, "needs transport_delay off"),
])
def test_bad_tolerance_is_refused_with_its_name(overrides, needle):
    with pytest.raises(ParameterError, match=re.escape(needle)):
        PneumaticParams.for_layout("oe", **overrides)


@pytest.mark.parametrize("values, needle", [
    ("0,-1e-6", "expected non-negative numbers"),
    ("0,0.5", "substep_tolerance must lie in [0, 0.01]"),
])
def test_convergence_refuses_a_bad_substep_tolerance(values, needle, tmp_path, capsys):
    assert main(["convergence", "cornering", "--layout", "oe", "--substep-tolerances",
                 values, "--out", str(tmp_path / "x"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert needle in err and len(err.splitlines()) == 1
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize("layout", ["oe", "balanced"])
def test_coupled_cornering_with_controlled_substeps_matches_the_reference(layout, fmus):
    """Default master (Jacobi, quadratic, 5 ms) with sub-steps at tolerance 1e-8: within 1e-4
    of the monolithic reference's peak roll, and within 1e-5 of the run with one fixed
    sub-step per communication step (whose own RK4 error shows at that level with OE: the
    coupling error dominates, docs/performance.md)."""
    fmu_dir = next(iter(fmus.values())).parent
    ref = run("cornering", layout, algorithm="monolithic")["truck.roll"]
    peak = np.max(np.abs(ref))
    fixed = run("cornering", layout, fmu_dir=fmu_dir)
    controlled = run("cornering", layout, fmu_dir=fmu_dir,
                     overrides={"pneumatics.substep_tolerance": 1e-8})
    assert controlled.success, controlled.message
    assert controlled.metadata["parameters"]["pneumatics"]["substep_tolerance"] == 1e-8
    assert np.max(np.abs(controlled["truck.roll"] - ref)) <= 1e-4 * peak
    assert np.max(np.abs(controlled["truck.roll"] - fixed["truck.roll"])) <= 1e-5 * peak


def test_fmu_refuses_controlled_substeps_with_transport_delay_and_keeps_running(fmus):
    """An FMI error naming the parameter, then a fresh instance of the same FMU steps."""
    from pneumaroll.orchestrator.engine.fmu import FMUError, FMUInstance
    path = fmus["PneumaticSuspensionOE"]
    bad = FMUInstance(path, "bad")
    bad.setup(0.0, 10.0, {"substep_tolerance": 1e-6, "transport_delay": True})
    with pytest.raises(FMUError) as caught:
        bad.exit_initialization()
    assert caught.value.status == "error"
    assert "substep_tolerance" in caught.value.reason and "transport_delay" in caught.value.reason
    bad.free()
    good = FMUInstance(path, "good")
    good.setup(0.0, 10.0, {"substep_tolerance": 1e-6})
    good.exit_initialization()
    good.do_step(0.0, H)
    good.free()


def test_convergence_runs_each_substep_tolerance(tmp_path, fmus, capsys):
    """``--substep-tolerances`` adds one point per value; each point's error is the one a
    plain run with that ``pneumatics.substep_tolerance`` has against the reference."""
    from pneumaroll.orchestrator.inputs.scenarios import load
    fmu_dir = next(iter(fmus.values())).parent
    out = tmp_path / "conv"
    assert main(["convergence", "cornering", "--layout", "balanced", "--masters", "jacobi:2",
                 "--steps", "0.005", "--substep-tolerances", "0,1e-9", "--stop-time", "3",
                 "--fmu-dir", str(fmu_dir), "--out", str(out), "--quiet"]) == 0
    points = json.loads((out / "convergence.json").read_text())["points"]
    assert [p["substep_tolerance"] for p in points] == [0.0, 1e-9]
    sc = load("cornering").replace(stop_time=3.0)
    ref = run(sc, "balanced", algorithm="monolithic")["truck.roll"]
    got = run(sc, "balanced", step=0.005, fmu_dir=fmu_dir,
              overrides={"pneumatics.substep_tolerance": 1e-9})["truck.roll"]
    assert points[1]["error"] == pytest.approx(np.max(np.abs(got - ref)) / np.max(np.abs(ref)),
                                               rel=1e-12)
    assert "1e-09" in capsys.readouterr().out


def _stepper_whose_kernel_raises(exc, monkeypatch):
    # The Python kernel's exceptions (the compiled kernel's domain exits are NaNs, below).
    stepper = PneumaticStepper(PneumaticNetwork(OE, PneumaticParams.for_layout("oe")),
                               kernel="python")
    stepper.step(1e-3, [0.0] * 4, [0.0] * 4)

    def broken(*args, **kwargs):
        raise exc
    monkeypatch.setattr(stepper, "_substep", broken)
    return stepper


def test_a_state_gone_wild_is_a_physics_error_and_the_state_is_kept(monkeypatch):
    stepper = _stepper_whose_kernel_raises(OverflowError("math range error"), monkeypatch)
    before = (stepper.t, list(stepper.y))
    with pytest.raises(PhysicsError, match="overflowed"):
        stepper.step(1e-3, [0.0] * 4, [0.0] * 4)
    assert (stepper.t, stepper.y) == before


def test_a_bug_inside_a_step_is_not_turned_into_a_physics_error(monkeypatch):
    """Only domain exits become PhysicsError (an FMU discards the step for those); a bug keeps
    its own type, so that the FMU reports fmi2Error with its traceback."""
    stepper = _stepper_whose_kernel_raises(KeyError("no such node"), monkeypatch)
    before = list(stepper.y)
    with pytest.raises(KeyError):
        stepper.step(1e-3, [0.0] * 4, [0.0] * 4)
    assert stepper.y == before
    stepper = _stepper_whose_kernel_raises(ValueError("a bug's own message"), monkeypatch)
    with pytest.raises(ValueError) as caught:
        stepper.step(1e-3, [0.0] * 4, [0.0] * 4)
    assert not isinstance(caught.value, PhysicsError)


def test_a_complex_pressure_is_told_apart_by_its_value_not_by_a_message(monkeypatch):
    """A negative base to the polytropic power makes a complex pressure, and the first
    comparison with it a TypeError: a domain exit.  A TypeError of a bug, even one whose
    message says "complex", stays a TypeError."""
    stepper = PneumaticStepper(PneumaticNetwork(OE, PneumaticParams.for_layout("oe")),
                               kernel="python")
    stepper.step(1e-3, [0.0] * 4, [0.0] * 4)

    def negative_air(*args, **kwargs):
        pressure = (-1.0) ** 1.4 * 101325.0  # complex, as the polytropic law gives it
        return pressure < 0.0

    monkeypatch.setattr(stepper, "_substep", negative_air)
    with pytest.raises(PhysicsError, match="polytropic pressure became complex"):
        stepper.step(1e-3, [0.0] * 4, [0.0] * 4)
    stepper = _stepper_whose_kernel_raises(TypeError("a bug about complex numbers"), monkeypatch)
    with pytest.raises(TypeError) as caught:
        stepper.step(1e-3, [0.0] * 4, [0.0] * 4)
    assert not isinstance(caught.value, PhysicsError)


@pytest.mark.parametrize("kernel", ["c", "python"])
def test_negative_air_is_a_physics_error_with_either_kernel(kernel):
    """A state with negative air in a spring: the Python kernel's complex pressure and the
    compiled kernel's NaN both end as a PhysicsError, the state kept as it was."""
    stepper = PneumaticStepper(PneumaticNetwork(OE, PneumaticParams.for_layout("oe")),
                               kernel=kernel)
    stepper.step(1e-3, [0.0] * 4, [0.0] * 4)
    state = stepper.get_state()
    state["y"][0] = -state["y"][0]
    with pytest.raises(PhysicsError, match="air mass m_ml"):
        stepper.set_state(state)  # a restored state is checked for sense first
    stepper.y = list(state["y"])  # set past that check: the step meets it
    with pytest.raises(PhysicsError):
        stepper.step(5e-3, [0.0] * 4, [0.0] * 4)
    assert stepper.y == state["y"]
