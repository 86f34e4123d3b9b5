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
    assert END_STOP_LAW.function(0.15, *stop_coefficients(off)) == 0.0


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
