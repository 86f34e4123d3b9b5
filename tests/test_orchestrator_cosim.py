"""Co-simulation masters against the monolithic reference."""
import math

import numpy as np
import pytest

from pneumaroll.orchestrator.engine.fmu import FMUError, FMUInstance
from pneumaroll.orchestrator.inputs.fmu_files import RunError
from pneumaroll.orchestrator import run
from pneumaroll.orchestrator.inputs.scenarios import load


@pytest.fixture(scope="module")
def fmu_dir(fmus):
    return next(iter(fmus.values())).parent


@pytest.fixture(scope="module")
def references():
    cornering = load("cornering")
    return {lay: run(cornering, lay, algorithm="monolithic") for lay in ("oe", "balanced")}


@pytest.mark.parametrize("layout", ["oe", "balanced"])
def test_jacobi_hold_at_1ms_matches_reference(layout, references, fmu_dir):
    ref = references[layout]
    co = run("cornering", layout, algorithm="jacobi", step=1e-3, extrapolation=0, fmu_dir=fmu_dir)
    assert co.success, co.message
    assert np.array_equal(co.time, ref.time)
    peak = np.max(np.abs(ref["truck.roll"]))
    assert np.max(np.abs(co["truck.roll"] - ref["truck.roll"])) < 0.01 * peak


@pytest.fixture(scope="module")
def convergence(fmu_dir):
    """Roll errors of Jacobi and Gauss-Seidel, hold and linear, over H = 4, 2, 1 ms
    (balanced layout, first 10 s of the cornering scenario)."""
    sc = load("cornering").replace(stop_time=10.0, output_interval=0.02)
    ref = run(sc, "balanced", algorithm="monolithic")["truck.roll"]
    peak = np.max(np.abs(ref))
    out = {}
    for algorithm in ("jacobi", "gauss-seidel"):
        for order in (0, 1):
            rows = []
            for H in (4e-3, 2e-3, 1e-3):
                r = run(sc, "balanced", algorithm=algorithm, step=H, extrapolation=order, fmu_dir=fmu_dir)
                assert r.success, r.message
                rows.append((H, np.max(np.abs(r["truck.roll"] - ref)) / peak,
                             r.metadata["energy_residual_J"], r["truck.roll"]))
            out[algorithm, order] = rows
    return out


def _orders(rows):
    return [math.log2(rows[i][1] / rows[i + 1][1]) for i in range(len(rows) - 1)]


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_observed_order_is_one_with_hold(convergence, algorithm):
    for order in _orders(convergence[algorithm, 0]):
        assert order == pytest.approx(1.0, abs=0.15)


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_observed_order_is_two_with_linear_extrapolation(convergence, algorithm):
    for order in _orders(convergence[algorithm, 1]):
        assert order == pytest.approx(2.0, abs=0.25)


@pytest.mark.parametrize("order", [0, 1])
def test_gauss_seidel_and_jacobi_agree_within_their_errors(convergence, order):
    for (H, e_j, _, roll_j), (_, e_gs, _, roll_gs) in zip(convergence["jacobi", order],
                                                          convergence["gauss-seidel", order]):
        peak = np.max(np.abs(roll_j))
        assert np.max(np.abs(roll_j - roll_gs)) / peak <= e_j + e_gs + 1e-12


@pytest.mark.parametrize("key", [("jacobi", 0), ("jacobi", 1), ("gauss-seidel", 0)])
def test_energy_residual_shrinks_with_the_step(convergence, key):
    residuals = [row[2] for row in convergence[key]]
    assert residuals[0] > residuals[1] > residuals[2] > 0


def test_static_cosimulation_stays_at_rest(fmu_dir):
    for layout in ("oe", "balanced"):
        r = run("static", layout, fmu_dir=fmu_dir)
        assert r.success
        assert np.max(np.abs(r["truck.roll"])) < 1e-9


def test_inconsistent_static_load_is_an_error_naming_both_numbers(fmu_dir):
    r = run("static", "oe", overrides={"truck.F0": 20000.0}, fmu_dir=fmu_dir, stop_time=0.01)
    assert not r.success
    assert "20000" in r.message and "23353" in r.message


def test_changed_airspring_pressure_keeps_a_consistent_start(fmu_dir):
    r = run("static", "balanced", overrides={"pneumatics.p0_gauge": "80 psi"}, fmu_dir=fmu_dir, stop_time=1.0)
    assert r.success, r.message
    assert np.max(np.abs(r["truck.roll"])) < 1e-9
    assert r.metadata["parameters"]["truck"]["F0"] == pytest.approx(80 * 6894.757293168361 * 0.048387)


def test_fmu_log_message_reaches_the_user(fmus):
    inst = FMUInstance(fmus["PneumaticSuspensionOE"], "pneumatics")
    try:
        inst.setup(0.0, 1.0, {"V0": -0.01})
        with pytest.raises(FMUError, match="V0"):
            inst.exit_initialization()
    finally:
        inst.free()


def test_unknown_algorithm_suggests_the_closest(fmu_dir):
    with pytest.raises(RunError, match="did you mean 'jacobi'"):
        run("static", "oe", algorithm="jacobbi", fmu_dir=fmu_dir)
