"""The EU 96/53 air-suspension equivalence check (orchestrator/report/road_friendliness.py;
docs/model.md 9): the estimator on a linear single-DOF free decay of known frequency and
damping, the figures' applicability, and the drop-test scenario of both layouts."""
from __future__ import annotations

import math

import numpy as np
import pytest

from pneumaroll.orchestrator.inputs import scenarios
from pneumaroll.orchestrator.report import road_friendliness as rf
from pneumaroll.parameters import TruckParams
from pneumaroll.results import SimulationResult

FREQUENCY_TOLERANCE = 0.005
DAMPING_TOLERANCE = 0.03
"""Relative: sampled every 2 ms with the extrema refined by a parabola, the extrema are exact
to 1e-4; what is left is the final course fitted to the record's second half (a constant and a
slow exponential, to take out a creep: an exponential of 6 mm over 2 s, or 0.5 mm/s), which
the oscillation's last swings there bend by up to 3 % of the damping ratio (2.4 % at 0.3 and
1.2 Hz over 6 s)."""


def single_dof(f_n, zeta, t):
    """The free response of a linear single-DOF oscillator released 80 mm from rest."""
    w_n = 2 * math.pi * f_n
    w_d = w_n * math.sqrt(1 - zeta**2)
    return -0.08 * np.exp(-zeta * w_n * t) * (np.cos(w_d * t)
                                             + zeta / math.sqrt(1 - zeta**2) * np.sin(w_d * t))


@pytest.mark.parametrize("f_n, zeta", [(1.2, 0.25), (1.8, 0.5), (1.0, 0.7)])
@pytest.mark.parametrize("creep", ["none", "exponential", "linear"])
def test_the_estimator_returns_a_single_dofs_frequency_and_damping(f_n, zeta, creep):
    """The directive's frequency is the damped one, ``f_n sqrt(1 - zeta^2)``."""
    t = np.arange(0.0, 8.0, 0.002)
    slow = {"none": 0.0 * t, "exponential": -0.006 * (1 - np.exp(-t / 2.0)),
            "linear": 5e-4 * t}[creep]
    frequency, damping, why = rf.free_decay(t, 0.05 + single_dof(f_n, zeta, t) + slow)
    assert why == ""
    assert frequency == pytest.approx(f_n * math.sqrt(1 - zeta**2), rel=FREQUENCY_TOLERANCE)
    assert damping == pytest.approx(zeta, rel=DAMPING_TOLERANCE)


def test_a_record_too_short_for_its_decay_or_without_a_swing_back_is_undetermined():
    t = np.arange(0.0, 8.0, 0.002)
    assert "run at least 16 s" in rf.free_decay(t, single_dof(1.5, 0.1, t))[2]
    assert "does not swing back" in rf.free_decay(t, -0.08 * np.exp(-t))[2]


def test_the_figures_apply_to_a_step_of_the_drive_axles_road_only():
    assert scenarios.load("drop-test").drive_road_step() == pytest.approx(-0.08)
    assert scenarios.load("ride").drive_road_step() == 0.0  # the road moves on
    assert scenarios.load("bump").drive_road_step() == 0.0  # back to level: no step
    t = np.arange(0.0, 6.0, 0.002)
    body = {"truck.heave": single_dof(1.2, 0.3, t), "truck.pitch": 0 * t, "truck.roll": 0 * t}
    truck = {"parameters": {"truck": TruckParams().as_dict()}}
    reasons = {}
    out = rf.figures(SimulationResult.from_columns(t, body, metadata=truck), 0.0, reasons)
    assert out["eu_road_friendly"] is None and "not applicable" in reasons["eu_road_friendly"]
    stepped = SimulationResult.from_columns(t, body, metadata={**truck, "drive_road_step": -0.08})
    reasons = {}
    out = rf.figures(stepped, 0.0, reasons)
    assert not reasons
    assert out["eu_natural_frequency_hz"] == pytest.approx(1.2 * math.sqrt(1 - 0.09),
                                                           rel=FREQUENCY_TOLERANCE)
    assert out["eu_damping_ratio"] == pytest.approx(0.3, rel=DAMPING_TOLERANCE)
    assert out["eu_road_friendly"] is True


@pytest.fixture(scope="module")
def fmu_dir(fmus):
    return str(next(iter(fmus.values())).parent)


@pytest.mark.parametrize("layout", ["oe", "balanced"])
def test_the_drop_test_gives_the_directives_figures(layout, fmu_dir):
    """Both layouts (docs/results.md): about 1.1 Hz and 0.64-0.66 of critical, road-friendly
    by the directive's criteria."""
    from pneumaroll.orchestrator import run
    from pneumaroll.orchestrator.report.summary import evaluate
    scenario = scenarios.load("drop-test")
    result = run(scenario, layout, fmu_dir=fmu_dir)
    figures, why = evaluate(result, scenario.settle_from)
    assert 1.0 < figures["eu_natural_frequency_hz"] < 1.2, why
    assert 0.5 < figures["eu_damping_ratio"] < 0.8
    assert figures["eu_road_friendly"] is True


def test_the_drop_test_figure_marks_the_extrema_the_figures_are_read_from(monkeypatch, tmp_path):
    """On a single-DOF decay released from rest the marked extrema sit half a damped period
    apart from t = 0 (``k pi / w_d``), and the legend gives the figures."""
    from pneumaroll.orchestrator.report import drop_test_plots, figure_style
    t = np.arange(0.0, 6.0, 0.002)
    body = {"truck.heave": single_dof(1.2, 0.3, t), "truck.pitch": 0 * t, "truck.roll": 0 * t}
    meta = {"parameters": {"truck": TruckParams().as_dict()}, "drive_road_step": -0.08,
            "scenario": "drop-test"}
    result = SimulationResult.from_columns(t, body, metadata=meta)
    drawn = {}
    monkeypatch.setattr(figure_style, "save_figure", lambda path, fig, **kw: drawn.update(fig=fig))
    drop_test_plots.drop_test_figure({"oe": result}, tmp_path / "eu.png",
                                     figure_style.FigureOptions(), 0.0)
    ax = drawn["fig"].axes[0]
    markers = [line for line in ax.lines if line.get_marker() == "o"]
    half_period = 1 / (2 * 1.2 * math.sqrt(1 - 0.09))
    assert markers[0].get_xdata() == pytest.approx(half_period * np.arange(1, 4), rel=FREQUENCY_TOLERANCE)
    frequency, damping, _ = rf.free_decay(t, single_dof(1.2, 0.3, t))
    legend = [text.get_text() for text in ax.get_legend().get_texts()]
    assert f"OE: {frequency:.3f} Hz, damping ratio {damping:.3f}" in legend
