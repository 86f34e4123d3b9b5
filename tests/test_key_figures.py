"""Key figures are properties of the response, not of the stop time; undetermined ones say why."""
from __future__ import annotations

import math

import numpy as np
import pytest

from pneumaroll.orchestrator.report.conclusions import conclusion_4, conclusion_5
from pneumaroll.orchestrator import run
from pneumaroll.orchestrator.inputs.scenarios import load
from pneumaroll.orchestrator.report.settling import settling
from pneumaroll.orchestrator.report.summary import evaluate
from pneumaroll.results import SimulationResult

DT = 0.01


def decay(T, tau=2.0, t0=5.0, offset=0.0, period=None):
    """1 during the manoeuvre, then ``offset + (1 - offset) e^{-(t - t0)/tau}`` (optionally
    oscillating): settles into the 5 % band (0.05 of the response size 1) at an analytic time."""
    t = np.round(np.arange(0.0, T + DT / 2, DT), 10)
    s = np.ones_like(t)
    after = t > t0
    wave = np.cos(2 * np.pi * (t[after] - t0) / period) if period else 1.0
    s[after] = offset + (1 - offset) * np.exp(-(t[after] - t0) / tau) * wave
    s[0] = 0.0  # the initial equilibrium: the response size is max |s - s(0)| = 1
    return t, s


def test_settling_of_an_exponential_is_tau_ln20_whatever_the_stop_time():
    expected = 2.0 * math.log(20.0)  # e^{-t/tau} = 0.05
    for T in (30.0, 40.0, 80.0):
        time, ref, why = settling(*decay(T), 5.0)
        assert why == "" and ref == pytest.approx(0.0, abs=1e-5)
        assert abs(time - expected) <= DT
    # A run that stops before the response has settled reports no number, but the reason.
    time, ref, why = settling(*decay(9.0), 5.0)
    assert time is None and ref is None and "still moving at the end of the run: run at least" in why


def test_settles_to_the_steady_state_after_the_manoeuvre_not_to_the_start():
    # A dead band leaves an offset of 0.3: the band is around 0.3, reached when 0.7 e^{-t/2} = 0.05.
    time, ref, why = settling(*decay(60.0, offset=0.3), 5.0)
    assert ref == pytest.approx(0.3, abs=1e-6)
    assert abs(time - 2.0 * math.log(0.7 / 0.05)) <= DT


def test_a_decaying_swing_settles_at_its_last_band_exit():
    t, s = decay(60.0, tau=3.0, period=2.0)
    time, _, why = settling(t, s, 5.0)
    outside = np.nonzero((np.abs(s) > 0.05) & (t >= 5.0))[0]
    assert why == "" and time == pytest.approx(t[outside[-1] + 1] - 5.0)


def test_undetermined_before_the_manoeuvre_ends_and_for_a_constant_signal():
    t, s = decay(4.0)
    assert "before the manoeuvre ends at 5 s" in settling(t, s, 5.0)[2]
    assert settling(t, np.zeros_like(t), 0.0) == (0.0, 0.0, "")  # never left its band
    # A static run's round-off (a roll of 5e-19 deg) is no response either, not "still moving".
    assert settling(t, 1e-20 * np.sin(7 * t), 0.0)[::2] == (0.0, "")


def test_a_steady_drift_is_never_taken_as_settled():
    t = np.arange(0.0, 40.0 + DT / 2, DT)
    # Inside the band around its last value over the whole tail, but creeping at a steady rate:
    # where it settles is not known, so neither is when.
    s = np.where(t < 5, 1.0, 0.04 - 0.002 * (t - 5))
    s[0] = 0.0
    time, _, why = settling(t, s, 5.0)
    assert time is None and "still moving" in why
    # The same creep slowing down exponentially (tau 3 s) is judged settled.
    s = np.where(t < 5, 1.0, 0.2 * np.exp(-(t - 5) / 3.0))
    s[0] = 0.0
    assert abs(settling(t, s, 5.0)[0] - 3.0 * math.log(0.2 / 0.05)) <= DT


@pytest.fixture(scope="module")
def long_runs(fmus):
    fmu_dir = next(iter(fmus.values())).parent
    out = {}
    for name in ("cornering", "s-turn"):
        for layout in ("oe", "balanced"):
            out[name, layout] = run(name, layout, stop_time=40.0, fmu_dir=fmu_dir)
    return out


def truncated(result, stop_time):
    keep = result.time <= stop_time + 1e-9
    return SimulationResult(result.data[keep], success=True, message="",
                            metadata=dict(result.metadata))


@pytest.mark.parametrize("name", ["cornering", "s-turn"])
@pytest.mark.parametrize("layout", ["oe", "balanced"])
def test_settling_from_15_s_equals_40_s_or_is_null(long_runs, name, layout):
    result = long_runs[name, layout]
    assert result.success
    settle_from = load(name).settle_from
    short, why = evaluate(truncated(result, 15.0), settle_from)
    full, _ = evaluate(result, settle_from)
    for key in ("roll_settling_time_s", "deflection_settling_time_s"):
        if short[key] is None:
            assert "run at least" in why[key]
        else:
            assert full[key] is not None and abs(short[key] - full[key]) <= DT + 1e-9, (key, short, full)
    # The built-in scenarios are long enough for their own settling figures (lengthened so).
    builtin, reasons = evaluate(truncated(result, load(name).stop_time), settle_from)
    if load(name).stop_time <= 40.0:
        assert builtin["roll_settling_time_s"] is not None, reasons


def test_truncating_a_run_is_running_it_shorter(long_runs, fmus):
    fmu_dir = next(iter(fmus.values())).parent
    short = run("cornering", "balanced", stop_time=15.0, fmu_dir=fmu_dir)
    cut = truncated(long_runs["cornering", "balanced"], 15.0)
    assert np.array_equal(short["truck.roll"], cut["truck.roll"])


def test_body_fixed_figures_are_not_applicable(fmus):
    result = run("bump", "oe", fmu_dir=next(iter(fmus.values())).parent)
    figures, why = evaluate(result, load("bump").settle_from)
    for key in ("peak_roll_deg", "roll_settling_time_s", "peak_pitch_deg", "final_roll_deg"):
        assert figures[key] is None and why[key].startswith("not applicable: the body is held fixed")
    assert figures["peak_deflection_in"] > 0


def _summary(**figures):
    base = {"peak_roll_deg": 2.0, "peak_pitch_deg": 0.1, "roll_settling_time_s": 3.0,
            "peak_deflection_in": 1.0, "deflection_settling_time_s": 4.0, "undetermined": {}}
    base.update(figures)
    return base


def test_a_conclusion_on_an_undetermined_figure_is_undetermined_and_says_why():
    oe = _summary(peak_roll_deg=4.0, peak_deflection_in=4.0, roll_settling_time_s=None,
                  undetermined={"roll_settling_time_s": "still moving at the end of the run: run at least 30 s"})
    bal = _summary(deflection_settling_time_s=3.0)
    checks = conclusion_5(oe, bal)
    assert [ok for ok, _ in checks] == [True, False, None]
    assert "run at least 30 s" in checks[2][1]
    # travel judged; without the response lags the response is undetermined; settling shown only
    assert [ok for ok, _ in conclusion_4(oe, bal)] == [True, None, None, "info"]
    lags = {f"deflection_lag_{c}_s": v for c, v in (("ml", 0.5), ("rl", 0.9), ("mr", 0.4), ("rr", 0.8))}
    fast = {f"deflection_lag_{c}_s": -0.1 for c in ("ml", "rl", "mr", "rr")}
    judged = conclusion_4(_summary(peak_deflection_in=4.0, **lags), _summary(**fast))
    assert [ok for ok, _ in judged] == [True, True, True, "info"]
    assert [ok for ok, _ in conclusion_5(oe, bal, "s-turn")][2] == "info"
    from pneumaroll.orchestrator.report import conclusions
    verdict = conclusions._verdict([(None if ok is None else bool(ok), t) for ok, t in checks])
    assert verdict == "undetermined"


def test_stop_time_inside_the_manoeuvre_gives_no_settling(long_runs):
    figures, why = evaluate(truncated(long_runs["cornering", "oe"], 5.0), 7.2)
    assert figures["roll_settling_time_s"] is None
    assert "before the manoeuvre ends at 7.2 s" in why["roll_settling_time_s"]
    assert figures["air_used_kg"] is None and "before the manoeuvre ends at 7.2 s" in why["air_used_kg"]


def test_the_key_figure_table_lists_what_the_summary_computes_in_its_order():
    """KEY_FIGURES (read by the comparison table, the run's printout, the sweep) and the figures
    key_figures makes are the same names in the same order: neither can drift alone."""
    from pneumaroll.layout import CORNERS
    from pneumaroll.orchestrator.report.summary import KEY_FIGURE_NAMES
    from pneumaroll.interface import TRAILER_CORNERS
    from pneumaroll.truck import ALL_CORNERS

    t = np.array([0.0, 1.0])
    made = evaluate(SimulationResult.from_columns(t, {"truck.roll": np.zeros(2)}))[0]
    order = {name: k for k, name in enumerate(KEY_FIGURE_NAMES)}
    assert [order[n] for n in made] == sorted(order[n] for n in made)  # a subsequence, in order
    # A run with every signal, a_y held to the end and looking for a rollover makes them all.
    t = np.linspace(0.0, 30.0, 301)
    columns = {"truck.roll": np.full(301, 0.01), "truck.ltr": np.linspace(0.0, -0.5, 301),
               "input.a_y": np.full(301, -1.0),
               **{f"truck.x_{c}": np.full(301, 0.01) for c in CORNERS},
               **{f"truck.F_tire_{c}": np.full(301, 1e4) for c in ALL_CORNERS},
               **{f"yaw.{n}": np.full(301, 0.1) for n in ("a_y_tractor", "a_y_trailer",
                                                           "articulation", "yaw_rate_tractor")},
               "input.steer": np.full(301, 0.01), "input.speed": np.full(301, 20.0),
               # a semitrailer with its roll plane (docs/model.md 11.6)
               "semitrailer.ltr": np.linspace(0.0, -0.6, 301), "input.a_y_trailer": np.full(301, -1.0),
               **{f"semitrailer.F_tire_{c}": np.full(301, 1e4) for c in TRAILER_CORNERS}}
    full = SimulationResult.from_columns(t, columns, metadata={
        "stop_at_rollover": True, "tilt_table": True,
        "parameters": {"pneumatics": {"stroke_jounce": 0.0889, "stroke_rebound": 0.1143,
                                      "bump_stop_rate": 1e6, "bump_stop_depth": 0.025,
                                      "rebound_stop_rate": 2e6, "rebound_stop_depth": 0.01}}})
    assert list(evaluate(full)[0]) == list(KEY_FIGURE_NAMES)


def test_every_conclusion_has_a_check_and_a_statement():
    from pneumaroll.orchestrator.report.conclusions import CHECKS, STATEMENTS

    assert list(CHECKS) == sorted(STATEMENTS) == [1, 2, 3, 4, 5]


def _tank_run(used, metadata):
    t = np.linspace(0.0, 40.0, 401)
    return SimulationResult.from_columns(t, {"truck.roll": np.zeros(401),
                                             "pneumatics.m_tank_used": used(t)},
                                         metadata=metadata)


def test_air_per_100km_is_the_tank_air_over_the_distance_driven():
    """At 72 km/h (20 m/s) for 40 s (800 m): from t = 0 with the valves at rest at the end it is
    air_used_kg x 100 km / 800 m; from settle_from only the air drawn after it counts."""
    road = {"road": {"class": "C", "speed": "72 km/h", "seed": 1}}
    rest = _tank_run(lambda t: 0.02 * (1 - np.exp(-t / 2.0)), road)
    figures, _ = evaluate(rest)
    assert figures["air_used_kg"] is not None
    assert figures["air_per_100km_kg"] == pytest.approx(figures["air_used_kg"] * 100e3 / 800.0,
                                                        rel=1e-12)
    steady = _tank_run(lambda t: 1e-3 * t, road)  # 1 g/s: 50 g per km at 20 m/s
    figures, why = evaluate(steady, settle_from=10.0)
    assert figures["air_used_kg"] is None and "still draw" in why["air_used_kg"]
    assert figures["air_per_100km_kg"] == pytest.approx(5.0, rel=1e-9)
    figures, why = evaluate(_tank_run(lambda t: 1e-3 * t, {}))
    assert figures["air_per_100km_kg"] is None and "road.speed" in why["air_per_100km_kg"]
