"""The roll-stability scenarios and key figures, run through the co-simulation."""
import numpy as np
import pytest

from pneumaroll.constants import G
from pneumaroll.orchestrator.report import summary
from pneumaroll.orchestrator import run
from pneumaroll.orchestrator.inputs.scenarios import ScenarioError, from_dict
from pneumaroll.units import INCH


@pytest.fixture(scope="module", params=["oe", "balanced"])
def rollover(request):
    return request.param, run("rollover-threshold", request.param)


def test_rollover_run_ends_at_rollover_with_both_thresholds(rollover):
    layout, result = rollover
    assert result.success, result.message
    assert "rolled over" in result.message
    figures, reasons = summary.evaluate(result)
    first, threshold = figures["first_lift_off_g"], figures["rollover_threshold_g"]
    assert 0.0 < first <= threshold
    # |LTR| = 1 at the last sample, and the ramp's a_y there is the threshold
    assert abs(result["truck.ltr"][-1]) >= 1.0
    assert threshold == pytest.approx(abs(result["input.a_y"][-1]) / G)
    # a wheel's load is exactly zero once it is off the ground, never negative
    loads = np.vstack([result[f"truck.F_tire_{c}"] for c in ("fl", "fr", "ml", "mr", "rl", "rr")])
    assert loads.min() == 0.0
    # quasi-static: the rigid-vehicle bound with the whole vehicle's CG height is not far off
    # (compliance lowers it, the small-angle model keeps it within tens of percent)
    assert 0.3 < threshold < 0.75


def test_sustained_turn_ends_steady_inside_the_stops():
    for layout in ("oe", "balanced"):
        result = run("sustained-turn", layout)
        assert result.success, result.message
        figures, reasons = summary.evaluate(result, 2.0)
        assert figures["steady_roll_deg"] is not None, reasons
        assert figures["roll_gradient_deg_per_g"] == pytest.approx(
            figures["steady_roll_deg"] / -0.15)
        assert figures["roll_gradient_deg_per_g"] > 0.0  # the body rolls out of the turn
        # the end stops hold the springs: no penetration beyond the depth at which a stop
        # reaches its rate (without stops OE's right springs extended to 8-9 in)
        params = result.metadata["parameters"]["pneumatics"]
        depth = max(params["bump_stop_depth"], params["rebound_stop_depth"])
        assert figures["final_stop_penetration_in"] * INCH < depth
        x = np.vstack([result[f"truck.x_{c}"] for c in ("ml", "mr", "rl", "rr")])
        assert x.min() > -(params["stroke_rebound"] + depth)


def test_stop_at_rollover_must_be_a_boolean():
    with pytest.raises(ScenarioError, match="stop_at_rollover must be true or false"):
        from_dict({"name": "x", "stop_time": 1.0, "stop_at_rollover": "yes"})


def test_co_simulated_rollover_of_a_stiff_vehicle_is_the_rigid_threshold():
    """The whole chain (scenario, master, FMUs, key figure) with stiff roll springs and tires
    and equal tracks: W t / 2 = a_y g (m (r_phi + h_rc) + m_u h_unsprung)."""
    from pneumaroll.parameters import TruckParams
    from pneumaroll.truck import TruckModel

    stiff = {"k_aux_roll": 5e7, "k_f": 5e7, "k_tf": 5e8, "k_tr": 5e8, "c": 1.9304,
             "c_f": 5e4, "c_r": 5e4}
    result = run("rollover-threshold", "oe", overrides={f"truck.{k}": v for k, v in stiff.items()})
    assert result.success, result.message
    figures, _ = summary.evaluate(result)
    p = TruckParams(**stiff, h_rc=0.7, h_unsprung=0.5)
    W = TruckModel(p).static_tire_loads.sum()
    m_u = 2 * p.m_uf + 4 * p.m_ur
    expected = W * p.c / 2 / (G * (p.m * (p.r_phi + p.h_rc) + m_u * p.h_unsprung))
    assert figures["rollover_threshold_g"] == pytest.approx(expected, rel=5e-3)
