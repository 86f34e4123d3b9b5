"""Accuracy per cost: the quadratic extrapolation, the error-controlled master with rollback,
and the convergence study."""
import json
import math

import numpy as np
import pytest

from pneumaroll.orchestrator.engine.adaptive import ErrorControlledMaster
from pneumaroll.orchestrator.cli import main
from pneumaroll.orchestrator.engine.coupling import CoupledFMUs
from pneumaroll.orchestrator.engine.extrapolation import (force_step_mean, force_step_mean_nonuniform,
                                                   input_step_mean)
from pneumaroll.orchestrator.inputs.overrides import resolve
from pneumaroll.orchestrator.inputs.fmu_files import fmu_path
from pneumaroll.orchestrator import run
from pneumaroll.orchestrator.engine.registry import ALGORITHMS, SCENARIO_RUNNERS
from pneumaroll.orchestrator.inputs.scenarios import KINDS, from_dict, load


@pytest.fixture(scope="module")
def fmu_dir(fmus):
    return next(iter(fmus.values())).parent


# ---------------------------------------------------------------------------- formulas
def _quadratic(t):
    return 3.0 - 2.0 * t + 5.0 * t * t


def _mean_quadratic(a, b):
    """Exact mean of :func:`_quadratic` over [a, b]."""
    def primitive(t):
        return 3.0 * t - t * t + 5.0 * t ** 3 / 3.0
    return (primitive(b) - primitive(a)) / (b - a)


def test_quadratic_step_mean_is_exact_for_a_parabola():
    H = 0.01
    t = 0.3
    F = [[_quadratic(t - j * H)] for j in range(3)]
    got = force_step_mean(F[0], F[1], F[2], 2)[0]
    assert got == pytest.approx(_mean_quadratic(t, t + H), rel=1e-13)
    # The linear one is exact only for a line: for the parabola it misses by 5/12 of the
    # second difference (10 H^2 here).
    linear = force_step_mean(F[0], F[1], None, 1)[0]
    assert linear - got == pytest.approx(-5.0 / 12.0 * 10.0 * H * H, rel=1e-9)


def test_nonuniform_step_mean_is_exact_for_a_parabola_and_equals_the_uniform_one():
    times = (1.0, 0.996, 0.99)  # spacings 4 ms and 6 ms, next step 2 ms
    F = tuple([_quadratic(t)] for t in times)
    got = force_step_mean_nonuniform(times, F, 0.002, 2)[0]
    assert got == pytest.approx(_mean_quadratic(1.0, 1.002), rel=1e-12)
    H = 0.005
    uniform = tuple([_quadratic(1.0 - j * H), 2.0 * j] for j in range(3))
    assert force_step_mean_nonuniform((1.0, 1.0 - H, 1.0 - 2 * H), uniform, H, 2) == \
        pytest.approx(force_step_mean(*uniform, 2), rel=1e-13)
    # Too short a history lowers the order: hold, then linear.
    assert force_step_mean_nonuniform((1.0,), ([4.0], None, None), H, 2) == [4.0]


def test_simpson_input_mean_is_exact_for_a_cubic():
    def cubic(t):
        return t ** 3 - t
    assert input_step_mean(cubic, 0.5, 0.2, 2) == pytest.approx(
        ((0.7 ** 4 - 0.5 ** 4) / 4 - (0.7 ** 2 - 0.5 ** 2) / 2) / 0.2, rel=1e-13)
    assert input_step_mean(cubic, 0.5, 0.2, 0) == cubic(0.5)


# ---------------------------------------------------------------------------- registry
def test_every_scenario_kind_and_algorithm_has_a_runner():
    assert set(SCENARIO_RUNNERS) == set(KINDS) == {"vehicle", "airspring-bench", "valve-bench"}
    assert {"jacobi", "gauss-seidel", "adaptive", "monolithic"} <= set(ALGORITHMS)
    for kind, runner in SCENARIO_RUNNERS.items():
        for name in ALGORITHMS:
            # Only vehicle scenarios with a co-simulation master load FMUs.
            assert runner.uses_fmus_for(name) == (kind == "vehicle" and name != "monolithic")


# ---------------------------------------------------------------------------- order
SMOOTH = {"name": "smooth", "stop_time": 4.0, "output_interval": 0.04,
          "inputs": {"a_y": {"type": "sine", "amplitude": "-0.15 g", "frequency": 0.5,
                             "t_start": 0.0, "periods": 10}}}


@pytest.fixture(scope="module")
def smooth_errors(fmu_dir):
    """Roll errors of Jacobi with linear and quadratic extrapolation over H = 8, 4, 2 ms on a
    smooth input (a sine from t = 0), against the monolithic reference."""
    sc = from_dict(SMOOTH)
    ref = run(sc, "oe", algorithm="monolithic")["truck.roll"]
    peak = np.max(np.abs(ref))
    out = {}
    for order in (1, 2):
        out[order] = []
        for H in (8e-3, 4e-3, 2e-3):
            # The pneumatic network's own RK4 sub-step held at 1 ms: the order measured is the
            # coupling's, not the network integrator's.
            r = run(sc, "oe", algorithm="jacobi", step=H, extrapolation=order, fmu_dir=fmu_dir,
                    overrides={"pneumatics.max_substep": 1e-3}, input_derivatives=False)
            assert r.success, r.message
            out[order].append(np.max(np.abs(r["truck.roll"] - ref)) / peak)
    return out


@pytest.mark.slow
def test_quadratic_extrapolation_is_second_order_and_more_accurate_than_linear(smooth_errors):
    quad, lin = smooth_errors[2], smooth_errors[1]
    orders = [math.log2(quad[i] / quad[i + 1]) for i in range(len(quad) - 1)]
    # Order 2, not 3, without input derivatives: the truck FMU then holds its inputs over a
    # step (zero-order hold), and the pneumatic FMU moves the springs along a straight line;
    # both bound the coupling at second order whatever the force extrapolation (see
    # docs/performance.md, and the third-order test below).
    for order in orders:
        assert order == pytest.approx(2.0, abs=0.2)
    for q, l in zip(quad, lin):
        assert q < 0.7 * l


@pytest.mark.slow
@pytest.mark.parametrize("scenario", ["smooth", "cornering"])
def test_input_derivatives_make_the_coupling_third_order(scenario, fmu_dir):
    """With input derivatives (the truck integrating the force polynomial exactly, the
    springs on the quadratic path) Jacobi with quadratic extrapolation is third order: the
    error falls eightfold per halving of H (H = 10, 5 ms; the network's RK4 sub-step held at
    0.25 ms, so the order is the coupling's), where without them it falls fourfold."""
    sc = from_dict(SMOOTH) if scenario == "smooth" else load("cornering")
    stop = None if scenario == "smooth" else 15.0
    ref = run(sc, "oe", algorithm="monolithic", stop_time=stop)["truck.roll"]
    peak = np.max(np.abs(ref))
    errors = {}
    for flag in (False, True):
        errors[flag] = []
        for H in (1e-2, 5e-3):
            r = run(sc, "oe", algorithm="jacobi", step=H, extrapolation=2, fmu_dir=fmu_dir,
                    stop_time=stop, overrides={"pneumatics.max_substep": 2.5e-4},
                    input_derivatives=flag)
            assert r.success, r.message
            errors[flag].append(np.max(np.abs(r["truck.roll"] - ref)) / peak)
    assert math.log2(errors[False][0] / errors[False][1]) == pytest.approx(2.0, abs=0.2)
    assert math.log2(errors[True][0] / errors[True][1]) == pytest.approx(3.0, abs=0.25)
    assert errors[True][1] < 0.25 * errors[False][1]


# ---------------------------------------------------------------------------- adaptive
@pytest.mark.parametrize("layout", ["oe", "balanced"])
def test_error_controlled_master_meets_its_tolerance_on_cornering(layout, fmu_dir):
    sc = load("cornering")
    reference = run(sc, layout, algorithm="monolithic")
    ref, run_time = reference["truck.roll"], reference.time
    peak = np.max(np.abs(ref))
    results = {}
    for tol in (1e-3, 1e-4):
        r = run(sc, layout, algorithm="adaptive", step=0.01, extrapolation=2, fmu_dir=fmu_dir,
                master_options={"tolerance": tol})
        assert r.success, r.message
        assert np.array_equal(r.time, run_time)
        error = np.max(np.abs(r["truck.roll"] - ref)) / peak
        assert error <= tol
        results[tol] = r.metadata
    # A tighter tolerance costs more steps; the controller really varied the step.
    assert results[1e-4]["communication_steps"] > results[1e-3]["communication_steps"]
    assert results[1e-4]["communication_steps"] > 15.0 / 0.01


def _master(fmu_dir, layout="oe"):
    sc = load("cornering")
    system = CoupledFMUs(fmu_path("truck", fmu_dir), fmu_path(layout, fmu_dir))
    _, _, truck_start, pneu_start = resolve(layout, dict(sc.parameters))
    master = ErrorControlledMaster(system, sc, 0.01, 2, truck_start, pneu_start, tolerance=1e-4)
    master.recording = True
    master.initialise()
    return master


def _advance(master, t, steps, H):
    for _ in range(steps):
        master.attempt(t, H)
        t += H
    return t


def test_rejected_step_leaves_no_trace(fmu_dir):
    """A step tried, rejected and rolled back, then the accepted one, gives bit for bit what
    taking the accepted step directly gives (FMU states and the master's own signals)."""
    outputs = {}
    for variant in ("direct", "rollback", "fmus only"):
        master = _master(fmu_dir)
        try:
            t = _advance(master, 0.0, 250, 0.01)  # into the ramp of a_y at 2 s
            master._save()
            if variant != "direct":
                signals = master._saved
                master.attempt(t, 0.01)
                master._restore(t)
                if variant == "fmus only":  # undo the master's part of the rollback
                    master._saved = signals
                    master.F_now, master.F_prev = master.F_prev, master.F_now
            _advance(master, t, 8, 0.0025)
            outputs[variant] = (master.y_truck, master.y_pneu, master.F_now, master.F_prev,
                                master.F_prev2, master._times)
        finally:
            master._free_states()
            master.system.free()
    assert outputs["rollback"] == outputs["direct"]
    # The check can fail: a rollback that left the master's signals wrong shows.
    assert outputs["fmus only"] != outputs["direct"]


def test_adaptive_master_refuses_a_largest_step_beyond_the_output_interval(
        fmu_dir, tmp_path, capsys):
    assert main(["run", "cornering", "--layout", "oe", "--algorithm", "adaptive", "--step",
                 "0.02", "--fmu-dir", str(fmu_dir), "--quiet", "--out", str(tmp_path)]) == 2
    assert "must divide the output interval" in capsys.readouterr().err


# ---------------------------------------------------------------------------- the study
def test_convergence_command_writes_table_json_and_figure(tmp_path, fmu_dir, capsys):
    out = tmp_path / "conv"
    code = main(["convergence", "cornering", "--layout", "oe", "--masters", "jacobi:1",
                 "--steps", "0.0025,0.005", "--stop-time", "3", "--fmu-dir", str(fmu_dir),
                 "--out", str(out), "--quiet"])
    assert code == 0
    res = json.loads((out / "convergence.json").read_text())
    assert (out / "work_precision.png").stat().st_size > 10000
    pts = {p["step_s"]: p for p in res["points"]}
    assert set(pts) == {0.0025, 0.005}
    # Second order: halving H quarters the error (to within the order tolerance).
    assert math.log2(pts[0.005]["error"] / pts[0.0025]["error"]) == pytest.approx(2.0, abs=0.3)
    # The error is the one a plain run gives against the reference.
    sc = load("cornering").replace(stop_time=3.0)
    ref = run(sc, "oe", algorithm="monolithic")["truck.roll"]
    r = run(sc, "oe", algorithm="jacobi", step=0.0025, extrapolation=1, fmu_dir=fmu_dir)
    assert pts[0.0025]["error"] == pytest.approx(np.max(np.abs(r["truck.roll"] - ref))
                                                / np.max(np.abs(ref)), rel=1e-12)
    assert pts[0.0025]["wall_s"] > 0 and pts[0.0025]["communication_steps"] == 1200
    assert "jacobi:1" in capsys.readouterr().out


@pytest.mark.parametrize("argv, needle", [
    (["cornering", "--layout", "oe", "--masters", "jacobbi:1"], "unknown master 'jacobbi'"),
    (["cornering", "--layout", "oe", "--masters", "monolithic"], "measured against"),
    (["cornering", "--layout", "oe", "--masters", "jacobi:3"], "extrapolation order"),
    (["cornering", "--layout", "oe", "--steps", "0.003"], "does not divide"),
    (["cornering", "--layout", "oe", "--steps", "0.02"], "longer than the output interval"),
    (["cornering", "--layout", "oe", "--steps", "a,b"], "comma-separated list"),
    (["valve-bench", "--layout", "oe"], "needs a vehicle scenario"),
])
def test_convergence_bad_input_is_one_line_and_exit_2(argv, needle, tmp_path, capsys):
    assert main(["convergence"] + argv + ["--out", str(tmp_path / "x"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert needle in err and len(err.splitlines()) == 1
    assert not (tmp_path / "x").exists()


def _rss_mb():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4096 / 2 ** 20


@pytest.mark.skipif(not __import__("os").path.exists("/proc/self/statm"), reason="Linux only")
def test_saving_the_state_every_step_does_not_leak(fmu_dir):
    """The master saves both FMU states before every step; 5,000 saves must not hold on to
    5,000 states (pythonfmu leaks a state overwritten in place: 40 MB here)."""
    master = _master(fmu_dir)
    try:
        master._save()
        before = _rss_mb()
        for _ in range(5000):
            master._save()
        assert _rss_mb() - before < 8.0
    finally:
        master._free_states()
        master.system.free()


@pytest.mark.parametrize("scenario", ["cornering", "s-turn"])
@pytest.mark.parametrize("layout", ["oe", "balanced"])
def test_default_configuration_is_within_1e4_of_the_reference(scenario, layout, fmu_dir):
    """What a plain ``pneumaroll run`` computes (no algorithm, step or extrapolation given)
    is within 1e-4 of the peak roll of the monolithic reference (docs/performance.md)."""
    ref = run(scenario, layout, algorithm="monolithic")["truck.roll"]
    result = run(scenario, layout, fmu_dir=fmu_dir)
    assert result.success, result.message
    assert np.max(np.abs(result["truck.roll"] - ref)) <= 1e-4 * np.max(np.abs(ref))


def test_scenario_kinds_say_what_is_co_simulated():
    """The built-in vehicle scenarios are co-simulated, the component benches are not, and a
    scenario's property reads its kind's row."""
    for name in ("cornering", "s-turn", "bump", "static"):
        assert load(name).co_simulated
    for name in ("airspring-bench", "valve-bench"):
        scenario = load(name)
        assert not scenario.co_simulated
        assert scenario.kind_traits.bench == name.removesuffix("-bench")


def test_every_scenario_kind_has_its_figures():
    from pneumaroll.orchestrator.report.plots import COMPARISON_FIGURES, RUN_FIGURES
    assert set(RUN_FIGURES) == set(KINDS) == set(COMPARISON_FIGURES)


def test_adaptive_master_refuses_fmus_that_cannot_roll_back(tmp_path, fmus, fmu_dir):
    """The bench's floor FMUs have the real interface but cannot get and set their state:
    the adaptive master says so (failure as data), a fixed-step master runs them."""
    from pneumaroll.orchestrator.studies.bench_floor import build_floor_fmu
    truck = build_floor_fmu("truck", fmus["TruckMultibody"], tmp_path)
    pneu = build_floor_fmu("oe", fmus["PneumaticSuspensionOE"], tmp_path)
    kwargs = dict(stop_time=0.05, truck_fmu=truck, pneumatics_fmu=pneu)
    refused = run("cornering", "oe", algorithm="adaptive", step=0.01, **kwargs)
    assert not refused.success
    assert "cannot get and set its state" in refused.message and truck.name in refused.message
    assert run("cornering", "oe", algorithm="jacobi", **kwargs).success
