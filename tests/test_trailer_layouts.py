"""The semitrailer's shipped layouts (pneumaroll/layouts/trailer, docs/model.md 11.4) on its
roll plane: a quasi-static turn with the tandem's pneumatics coupled, the cross-connected
tandem's air giving no roll stiffness (its threshold the roll plane's without the airsprings),
the per-side one's adding it."""
from __future__ import annotations

import pytest

from pneumaroll.constants import G
from pneumaroll.layout import CORNERS, TRAILER_LAYOUTS
from pneumaroll.network import PneumaticNetwork
from pneumaroll.parameters import PneumaticParams
from pneumaroll.semitrailer_parameters import SemitrailerParams
from pneumaroll.semitrailer_stepper import SemitrailerStepper
from pneumaroll.stepper import PneumaticStepper
from test_semitrailer import _roll_plane

H = 0.005


def test_both_plumbings_are_shipped_on_the_networks_four_corners():
    assert set(TRAILER_LAYOUTS) == {"trailer_cross", "trailer_per_side"}
    for layout in TRAILER_LAYOUTS.values():
        assert sorted(n.name for n in layout.nodes if n.kind == "airspring") == sorted(CORNERS)
    cross, per_side = TRAILER_LAYOUTS["trailer_cross"], TRAILER_LAYOUTS["trailer_per_side"]
    assert len(cross.valves) == 1 and len(per_side.valves) == 2
    left = {"ml", "rl", "valve_left.A"}
    assert not any((h.a in left) != (h.b in left) for h in per_side.hoses)  # no side to side


def _lift_off(layout, p, rate=0.01):
    """The a_y [g] of the first wheel's lift-off in a right turn growing at ``rate`` g/s, the
    semitrailer and its pneumatics exchanging every step (no roll moment at the fifth wheel)."""
    p0_gauge = p.airspring_load / PneumaticParams().A0
    pneumatics = PneumaticParams.for_layout(layout, p0_gauge=p0_gauge)
    network = PneumaticStepper(PneumaticNetwork(layout, pneumatics))
    trailer = SemitrailerStepper(p)
    out = trailer.advance(H, [p.airspring_load] * 4 + [0.0] * 8)
    for k in range(1, int(1.0 / (rate * H))):
        xv = out[3:11]
        network.advance(H, xv)
        out = trailer.advance(H, network.outputs(xv, 4)[:4] + [-G * rate * k * H] + [0.0] * 7)
        if any(trailer._airborne[:4]):
            assert not any(trailer._airborne[0:4:2])  # the inside (right) wheels lift
            return rate * k * H
    raise AssertionError("no lift-off")


def test_the_cross_connected_tandem_rolls_on_its_auxiliary_stiffness_alone():
    p = SemitrailerParams(k_roll_fifth_wheel=0.0)
    phi, phi_a, K_t = _roll_plane(p)
    W = p.sprung_mass * G - p.kingpin_load + 4 * p.m_u * G
    no_air = W * p.track / 2 / (K_t * phi_a) / G
    cross = _lift_off(TRAILER_LAYOUTS["trailer_cross"], p)
    per_side = _lift_off(TRAILER_LAYOUTS["trailer_per_side"], p)
    assert cross == pytest.approx(no_air, rel=1e-3)  # the air crosses over: no roll stiffness
    assert per_side > 1.1 * no_air
    assert (cross, per_side) == pytest.approx((0.2848, 0.3294), abs=2e-4)
