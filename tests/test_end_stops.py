"""The airsprings' end stops: the progressive force law and its place in the force output."""
import dataclasses

import pytest

from pneumaroll.end_stops import END_STOP_LAW, end_stop_force, stop_coefficients
from pneumaroll.layout import LAYOUTS
from pneumaroll.network import PneumaticNetwork
from pneumaroll.parameters import PneumaticParams
from pneumaroll.stepper import PneumaticStepper

PARAMS = PneumaticParams.for_layout("oe")


def test_stops_act_only_past_the_stroke_and_reach_their_rate_at_their_depth():
    j, r = PARAMS.stroke_jounce, PARAMS.stroke_rebound
    for x in (-r, -0.5 * r, 0.0, 0.5 * j, j):
        assert end_stop_force(x, PARAMS) == 0.0
    h = 1e-6
    for limit, sign, rate, depth in ((j, 1.0, PARAMS.bump_stop_rate, PARAMS.bump_stop_depth),
                                     (-r, -1.0, PARAMS.rebound_stop_rate, PARAMS.rebound_stop_depth)):
        x = limit + sign * depth
        slope = (end_stop_force(x + h, PARAMS) - end_stop_force(x - h, PARAMS)) / (2 * h)
        assert slope == pytest.approx(rate, rel=1e-6)  # the rate named by the parameters
        # continuous with a continuous slope where the stop is met
        assert abs(end_stop_force(limit + sign * h, PARAMS)) <= rate / depth * h * h
        # progressive: twice the penetration, four times the force; the sign pushes back
        F1, F2 = end_stop_force(limit + sign * 0.01, PARAMS), end_stop_force(limit + sign * 0.02, PARAMS)
        assert F2 == pytest.approx(4 * F1) and sign * F1 > 0


def test_a_rate_of_zero_removes_a_stop():
    off = dataclasses.replace(PARAMS, bump_stop_rate=0.0, rebound_stop_rate=0.0)
    assert end_stop_force(0.15, off) == 0.0 and end_stop_force(-0.2, off) == 0.0
    x_jounce, x_rebound, *coefficients = stop_coefficients(off)
    assert END_STOP_LAW.function(0.15, 1.0, x_jounce, x_rebound, *coefficients) == 0.0


@pytest.mark.parametrize("layout", ["oe", "balanced"])
def test_the_pneumatic_force_output_is_air_plus_stop(layout):
    """Past either stroke limit every force output is the air's ``(p - p_a) A(x)`` plus the
    stop's; each stop parameter changes it there."""
    base = PneumaticParams.for_layout(layout)

    def forces(params, x):
        stepper = PneumaticStepper(PneumaticNetwork(LAYOUTS[layout], params))
        u = [x] * 4 + [0.0] * 4
        closed = PneumaticStepper(PneumaticNetwork(LAYOUTS[layout], dataclasses.replace(
            params, bump_stop_rate=0.0, rebound_stop_rate=0.0)))
        # the forces alone (what a master reads between recordings) and all the outputs
        # (with the valve flows' junction solve) must agree
        assert stepper.outputs(u)[:4] == pytest.approx(stepper.outputs(u, 4), rel=1e-13)
        return stepper.outputs(u, 4), closed.outputs(u, 4)

    for x in (0.12, -0.13):
        F, air = forces(base, x)
        assert F == pytest.approx([a + end_stop_force(x, base) for a in air], rel=1e-13)
        for name in ("bump_stop_rate", "bump_stop_depth", "rebound_stop_rate", "rebound_stop_depth"):
            if (name.startswith("bump")) != (x > 0):
                continue
            changed = dataclasses.replace(base, **{name: 1.5 * getattr(base, name)})
            assert forces(changed, x)[0] != F, name


def test_the_stepper_names_each_airspring_past_its_stroke():
    """PneumaticStepper.beyond_stroke: the corners past stroke_jounce (compression) or
    stroke_rebound (extension), with that end's travel; nothing at or inside either end."""
    params = PneumaticParams.for_layout("oe", stroke_jounce=0.05, stroke_rebound=0.07)
    stepper = PneumaticStepper(PneumaticNetwork(LAYOUTS["oe"], params))
    assert list(stepper.beyond_stroke([0.05, -0.07, 0.0, 0.049])) == []
    assert stepper.beyond_stroke([0.0501, -0.0701, 0.0, -0.06]) == [
        ("ml", "jounce", 0.05), ("mr", "rebound", 0.07)]


DAMPED = dataclasses.replace(PARAMS, bump_stop_damping=2e4, rebound_stop_damping=3e4)


def test_a_damped_stop_adds_damping_times_penetration_over_depth_times_rate():
    """Inside a stop the damping adds ``damping (d / depth) v``: zero at first contact
    (continuous however fast the stop is met), the full damping at the stop's depth; it
    opposes the motion deeper into either stop."""
    j, r = PARAMS.stroke_jounce, PARAMS.stroke_rebound
    for limit, sign, damping, depth in ((j, 1.0, 2e4, PARAMS.bump_stop_depth),
                                        (-r, -1.0, 3e4, PARAMS.rebound_stop_depth)):
        for v in (-0.2, 0.2):  # slow enough that the stop's spring force still dominates
            assert end_stop_force(limit, DAMPED, v) == 0.0  # at contact, whatever the rate
            x = limit + sign * depth
            extra = end_stop_force(x, DAMPED, v) - end_stop_force(x, PARAMS, v)
            assert extra == pytest.approx(damping * v, rel=1e-12)
        inward = sign * 0.3  # deeper into the stop: the damping pushes back harder
        x = limit + sign * 0.5 * depth
        assert sign * end_stop_force(x, DAMPED, inward) > sign * end_stop_force(x, PARAMS, inward)
    # between the stops the rate changes nothing
    assert end_stop_force(0.0, DAMPED, 5.0) == 0.0


def test_a_stop_leaving_fast_never_pulls():
    """A bumper separating faster than its spring relaxes gives no force (it cannot hold the
    axle back), and a strap slackening fast gives no push."""
    j, r = PARAMS.stroke_jounce, PARAMS.stroke_rebound
    assert end_stop_force(j + 0.001, DAMPED, -50.0) == 0.0
    assert end_stop_force(-r - 0.001, DAMPED, 50.0) == 0.0
    assert end_stop_force(j + 0.001, DAMPED, -0.001) > 0.0  # slowly: the spring still pushes


def test_zero_damping_is_the_undamped_law_bit_for_bit():
    for x in (-0.2, -0.12, 0.0, 0.1, 0.13):
        for v in (-1.0, 0.0, 1.0):
            assert end_stop_force(x, PARAMS, v) == end_stop_force(x, PARAMS)


@pytest.mark.parametrize("layout", ["oe", "balanced"])
def test_the_force_output_carries_the_stop_damping_at_the_input_rate(layout):
    """The pneumatic model's force output reads the compression rates it is given: past a
    stroke limit it is the air's force plus the damped stop's at that rate, the forces alone
    and all the outputs alike."""
    air_only = dataclasses.replace(PneumaticParams.for_layout(layout), bump_stop_rate=0.0,
                                   rebound_stop_rate=0.0)
    damped = dataclasses.replace(PneumaticParams.for_layout(layout), bump_stop_damping=2e4,
                                 rebound_stop_damping=3e4)
    x, v = [0.12, -0.13, 0.1, -0.125], [0.4, -0.3, -0.2, 0.1]
    air = PneumaticStepper(PneumaticNetwork(LAYOUTS[layout], air_only)).outputs(x + v, 4)
    stepper = PneumaticStepper(PneumaticNetwork(LAYOUTS[layout], damped))
    expected = [a + end_stop_force(xi, damped, vi) for a, xi, vi in zip(air, x, v)]
    assert stepper.outputs(x + v, 4) == pytest.approx(expected, rel=1e-13)
    assert stepper.outputs(x + v)[:4] == pytest.approx(expected, rel=1e-13)


def _stop_result(x, v, t, **params):
    from pneumaroll.results import SimulationResult
    pneumatics = {name: getattr(PARAMS, name) for name in (
        "stroke_jounce", "stroke_rebound", "bump_stop_rate", "bump_stop_depth",
        "rebound_stop_rate", "rebound_stop_depth")}
    pneumatics.update(params)
    columns = {"truck.roll": 0.0 * t}
    for c in ("ml", "mr", "rl", "rr"):
        columns[f"truck.x_{c}"] = x if c == "rr" else 0.0 * t
        columns[f"truck.v_{c}"] = v if c == "rr" else 0.0 * t
    return SimulationResult.from_columns(t, columns,
                                         metadata={"parameters": {"pneumatics": pneumatics}})


def test_the_end_stop_contact_key_figures():
    """Time in a stop and the peak stop force, from the recorded compression and rate: the
    rear-right spring goes 0.5 in past its rebound stroke and back over 2 s."""
    import numpy as np

    from pneumaroll.orchestrator.report.summary import evaluate
    from pneumaroll.units import INCH, LBF

    t = np.linspace(0.0, 10.0, 1001)
    r, depth = PARAMS.stroke_rebound, 0.5 * INCH
    shape = np.clip(1.0 - np.abs(t - 5.0), 0.0, None)       # a 2 s tent, peak at 5 s
    x = -(r - depth) - 2 * depth * shape                     # past -r while shape > 0.5
    v = np.gradient(x, t)
    figures = evaluate(_stop_result(x, v, t))[0]
    assert figures["time_in_stop_s"] == pytest.approx(1.0, abs=0.011)  # the sample spacing
    peak = 0.5 * PARAMS.rebound_stop_rate / PARAMS.rebound_stop_depth * depth**2
    assert figures["peak_stop_force_lbf"] == pytest.approx(peak / LBF, rel=1e-9)
    # with damping the strap pulls harder while the spring extends into it
    damped = evaluate(_stop_result(x, v, t, rebound_stop_damping=3e4))[0]
    assert damped["peak_stop_force_lbf"] > figures["peak_stop_force_lbf"]
    inside = evaluate(_stop_result(0.0 * t, 0.0 * t, t))[0]
    assert inside["time_in_stop_s"] == 0.0 and inside["peak_stop_force_lbf"] == 0.0
