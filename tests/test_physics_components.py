"""Component laws against closed forms (docs/model.md section 2)."""
import math

import pytest

from pneumaroll import Airspring, PneumaticParams, orifice_flow, flow_function, hose_flow
from pneumaroll.constants import GAMMA, MU_AIR, R_AIR
from pneumaroll.parameters import ParameterError, TruckParams
from pneumaroll.valve import LevelingValveModel

P = PneumaticParams()
SPRING = Airspring.from_params(P)


def test_static_force_is_F0():
    assert SPRING.force(SPRING.m0, 0.0) == pytest.approx(482633.0 * 0.048387, rel=1e-14)


def test_small_signal_rate_matches_formula():
    # Closed spring: central difference of the force about design height.
    h = 1e-5
    rate = (SPRING.force(SPRING.m0, h) - SPRING.force(SPRING.m0, -h)) / (2 * h)
    p0 = P.p0_gauge + P.p_atm
    expected = P.n * p0 * P.A0**2 / P.V0 + P.p0_gauge * P.k_area * P.A0
    assert rate == pytest.approx(expected, rel=0.01)
    assert expected == pytest.approx(174.1e3, rel=1e-3)  # docs/model.md 2.1: 174.1 kN/m


def test_volume_law_is_integral_of_area():
    # dV/dx = -A(x): the spring is conservative.
    for x in (-0.08, -0.01, 0.0, 0.03, 0.09):
        h = 1e-6
        dVdx = (SPRING.volume(x + h) - SPRING.volume(x - h)) / (2 * h)
        assert dVdx == pytest.approx(-SPRING.area(x), rel=1e-8)


def test_stored_energy_gradient_is_force_deviation():
    m = SPRING.m0
    for x in (-0.05, 0.02, 0.07):
        h = 1e-6
        dE = (SPRING.stored_energy(m, x + h) - SPRING.stored_energy(m, x - h)) / (2 * h)
        assert dE == pytest.approx(SPRING.force(m, x) - SPRING.force(m, 0.0), rel=1e-6)


def test_polytropic_temperature_and_ideal_gas():
    m, x = SPRING.m0 * 1.1, 0.02
    p = SPRING.pressure(m, x)
    T = SPRING.temperature(p)
    assert p * SPRING.volume(x) == pytest.approx(m * R_AIR * T, rel=1e-12)


# ------------------------------------------------------------------------------- orifice
C_CHOKED = math.sqrt(GAMMA / R_AIR) * (2 / (GAMMA + 1)) ** ((GAMMA + 1) / (2 * (GAMMA - 1)))


def test_choked_flow_equals_closed_form():
    S, pu, T = 3e-6, 900e3, 293.15
    expected = S * pu * math.sqrt(GAMMA / (R_AIR * T)) * (2 / 2.4) ** (2.4 / 0.8)
    assert orifice_flow(S, pu, T, 0.3 * pu, T) == pytest.approx(expected, rel=1e-12)
    assert expected == pytest.approx(C_CHOKED * S * pu / math.sqrt(T), rel=1e-12)


def test_subsonic_law_and_continuity_at_critical_ratio():
    b = 0.528
    r = 0.8
    assert flow_function(r, b) == pytest.approx(math.sqrt(1 - ((r - b) / (1 - b)) ** 2), rel=1e-14)
    below, above = flow_function(b - 1e-9, b), flow_function(b + 1e-9, b)
    assert abs(below - above) < 1e-6


def test_continuity_near_ratio_one_and_zero_at_one():
    b, rl = 0.528, 0.999
    assert abs(flow_function(rl - 1e-12, b, rl) - flow_function(rl + 1e-12, b, rl)) < 1e-9
    assert flow_function(1.0, b, rl) == 0.0
    # Flow through ratio 1 from both sides tends to zero and changes sign.
    S, T, p = 2e-6, 293.15, 600e3
    q_plus = orifice_flow(S, p + 1.0, T, p, T)
    q_minus = orifice_flow(S, p - 1.0, T, p, T)
    assert q_plus > 0 > q_minus
    assert abs(q_plus) < 1e-5 and abs(q_minus) < 1e-5


def test_orifice_reverses_with_pressure_difference():
    S, T = 2e-6, 293.15
    for p1, p2 in ((700e3, 500e3), (700e3, 200e3)):
        assert orifice_flow(S, p1, T, p2, T) == pytest.approx(-orifice_flow(S, p2, T, p1, T), rel=1e-14)


def test_valve_dead_band_and_ramp():
    v = LevelingValveModel(dead_band=0.004, x_ramp=0.0127, area_supply=5e-6, area_exhaust=4e-6)
    for x in (-0.004, -0.001, 0.0, 0.002, 0.004):
        assert v.flow_areas(x) == (0.0, 0.0)
        assert v.port_flows(x, 500e3, 293.15, 900e3, 293.15, 101325.0, 293.15) == (0.0, 0.0)
    assert v.flow_areas(0.004 + 0.0127 / 2) == pytest.approx((2.5e-6, 0.0))
    assert v.flow_areas(-0.1) == pytest.approx((0.0, 4e-6))
    q_in, q_out = v.port_flows(0.03, 500e3, 293.15, 900e3, 293.15, 101325.0, 293.15)
    assert q_in > 0 and q_out == 0


def test_check_valve_blocks_backflow():
    v = LevelingValveModel(dead_band=0.004, x_ramp=0.0127, area_supply=5e-6, area_exhaust=4e-6)
    q_in, _ = v.port_flows(0.05, 950e3, 293.15, 900e3, 293.15, 101325.0, 293.15)
    assert q_in == 0.0


# --------------------------------------------------------------------------------- hoses
def _darcy_dp(mdot, p_mean, L, D, T=293.15):
    """Darcy-Weisbach written out independently of the package."""
    rho = p_mean / (R_AIR * T)
    u = mdot / (rho * math.pi * D**2 / 4)
    Re = rho * u * D / MU_AIR
    f = 64 / Re if Re < 2300 else 0.316 * Re**-0.25
    return f * (L / D) * rho * u**2 / 2, Re


@pytest.mark.parametrize("dp, regime", [(2.0, "laminar"), (10.0, "laminar"),
                                        (3000.0, "turbulent"), (40000.0, "turbulent")])
def test_hose_steady_drop_matches_darcy_weisbach(dp, regime):
    p2, L, D = 550e3, 1.4, 0.006
    q = hose_flow(p2 + dp, p2, L, D)
    dp_back, Re = _darcy_dp(q, p2 + dp / 2, L, D)
    assert (Re < 2300) == (regime == "laminar")
    assert dp_back == pytest.approx(dp, rel=0.01)
    assert hose_flow(p2, p2 + dp, L, D) == pytest.approx(-q, rel=1e-14)


def test_hose_flow_is_continuous_and_monotone_through_transition():
    p2, L, D = 550e3, 2.0, 0.006
    dps = [0.5 * 1.01**k for k in range(700)]
    qs = [hose_flow(p2 + d, p2, L, D) for d in dps]
    assert all(b >= a for a, b in zip(qs, qs[1:]))
    jumps = [abs(b - a) / a for a, b in zip(qs, qs[1:])]
    assert max(jumps) < 0.011  # no step larger than the 1 % grid spacing


# ---------------------------------------------------------------------------- parameters
@pytest.mark.parametrize("name, value", [("V0", -0.01), ("dead_band", -1e-3), ("hose_diameter", 0.0),
                                         ("critical_ratio", 1.2), ("n", float("nan"))])
def test_invalid_pneumatic_parameter_names_itself(name, value):
    with pytest.raises(ValueError, match=name):
        PneumaticParams(**{name: value})


def test_invalid_truck_parameter_and_unknown_name():
    with pytest.raises(ValueError, match="m_ur"):
        TruckParams(m_ur=-1.0)
    with pytest.raises(ParameterError, match="did you mean 'r_phi'"):
        TruckParams().replace(r_ph=1.0)


def test_layout_defaults_follow_table():
    oe, bal = PneumaticParams.for_layout("oe"), PneumaticParams.for_layout("balanced")
    assert (oe.dead_band, oe.hose_diameter) == (0.008, 0.006)
    assert (bal.dead_band, bal.hose_diameter) == (0.004, 0.01016)
    assert oe.F0 == pytest.approx(23353, abs=1)
