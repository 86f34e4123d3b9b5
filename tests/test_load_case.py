"""The load case: a changed sprung mass re-levels the truck (docs/model.md, load case)."""
import pytest

from pneumaroll.constants import G
from pneumaroll.orchestrator.inputs.overrides import resolve
from pneumaroll.parameters import PneumaticParams, TruckParams

M0 = TruckParams().m


@pytest.mark.parametrize("factor", [0.8, 1.0, 1.35])
def test_a_new_payload_is_carried_at_design_height(factor):
    """Vertical and pitch equilibrium of the sprung mass at its new weight: the four drive
    airsprings and the two front springs carry m g, the airsprings at the pressure that gives
    that load with the design-height area."""
    truck, pneu, truck_start, pneu_start = resolve("oe", {"truck.m": factor * M0})
    carried = 4 * truck.F0 + 2 * truck.front_static_load
    assert carried == pytest.approx(factor * M0 * G, rel=1e-12)
    assert truck.F0 == pytest.approx(pneu.p0_gauge * pneu.A0, rel=1e-12)
    assert pneu_start["p0_gauge"] == pneu.p0_gauge and truck_start["F0"] == truck.F0  # to the FMUs
    # The paper's 70 psig carries its own sprung mass to within 0.1 % (70.04 psig).
    if factor == 1.0:
        assert pneu.p0_gauge == pytest.approx(PneumaticParams().p0_gauge, rel=1e-3)


def test_the_load_case_follows_the_geometry_and_area():
    truck, pneu, _, _ = resolve("balanced", {"truck.m": M0, "truck.a": 5.0,
                                             "pneumatics.A0": "80 in2"})
    assert 4 * truck.F0 + 2 * truck.F0 * (truck.b1 + truck.b2) / 5.0 == pytest.approx(M0 * G)
    assert pneu.p0_gauge * pneu.A0 == pytest.approx(truck.F0)


@pytest.mark.parametrize("explicit", [{"pneumatics.p0_gauge": "60 psi"}, {"truck.F0": 20000.0}])
def test_an_explicit_static_state_is_kept(explicit):
    truck, pneu, _, _ = resolve("oe", {"truck.m": 1.3 * M0, **explicit})
    if "truck.F0" in explicit:
        assert truck.F0 == 20000.0 and pneu.p0_gauge == PneumaticParams().p0_gauge
    else:
        assert pneu.p0_gauge == pytest.approx(60 * 6894.757293168, rel=1e-9)


def test_a_truck_parameter_typo_gets_a_hint():
    from pneumaroll.parameters import ParameterError
    with pytest.raises(ParameterError, match="did you mean 'truck.m'"):
        resolve("oe", {"truck.mm": 1.0})
