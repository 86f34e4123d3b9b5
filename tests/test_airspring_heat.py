"""The airsprings' heat model (docs/model.md 2.1): an energy balance per airspring with heat
exchanged with the wall, against its analytic limits, its energy and air-mass balances, and
the polytropic law it leaves alone when off."""
import dataclasses
import math
import random

import pytest

from pneumaroll.constants import R_AIR
from pneumaroll.layout import CLOSED, LAYOUTS
from pneumaroll.network import PneumaticNetwork
from pneumaroll.parameters import ParameterError, PneumaticParams
from pneumaroll.stepper import PneumaticStepper


def _closed(h, **changes):
    params = PneumaticParams.for_layout("oe", heat_transfer_coefficient=h, **changes)
    return PneumaticNetwork(CLOSED, params)


def test_off_is_the_polytropic_model_with_no_extra_state():
    net = PneumaticNetwork(LAYOUTS["oe"], PneumaticParams.for_layout("oe"))
    assert not net.plan.has_heat and "theta_ml" not in net.state_names
    heated = PneumaticNetwork(LAYOUTS["oe"], PneumaticParams.for_layout(
        "oe", heat_transfer_coefficient=20.0))
    assert heated.n_state == net.n_state + 4
    assert heated.state_names[heated.plan.i_heat:heated.plan.i_heat + 4] == [
        "theta_ml", "theta_mr", "theta_rl", "theta_rr"]


def test_a_closed_spring_goes_from_adiabatic_to_isothermal_with_the_thermal_time_constant():
    """A step compression held: the force jumps to the adiabatic value ``p0 (V0 / V)^n`` (fast
    motion), relaxes to the isothermal ``p0 V0 / V`` at the wall's temperature (slow motion),
    and in between follows ``exp(-t / tau)``, ``tau = m c_v / (h A_wall)`` (the air's
    temperature relaxes at constant volume: a first-order lag)."""
    h = 200.0
    net = _closed(h)
    spring = net.springs[0]
    tau = spring.m0 * R_AIR / (spring.n - 1.0) / (h * spring.wall_area())
    x = 0.02
    V0, V = spring.volume(0.0), spring.volume(x)
    area = spring.area(x)
    adiabatic = (spring.p0 * (V0 / V) ** spring.n - spring.p_atm) * area
    isothermal = (spring.p0 * V0 / V - spring.p_atm) * area
    stepper = PneumaticStepper(net)
    u = [x] * 4 + [0.0] * 4
    assert stepper.outputs(u, 4)[0] == pytest.approx(adiabatic, rel=1e-13)
    H, t = 0.01, 0.0
    while t < 6 * tau:
        stepper.advance(H, u)
        t += H
        F = stepper.outputs(u, 4)[0]
        relaxed = (F - isothermal) / (adiabatic - isothermal)
        assert relaxed == pytest.approx(math.exp(-t / tau), abs=1e-7)
    # the thermal part is a large share of the force change: the test would see it missing
    assert adiabatic - isothermal > 0.2 * (adiabatic - (spring.p0 - spring.p_atm) * spring.A0)


def test_the_closed_spring_rate_tends_to_the_adiabatic_and_the_isothermal_rate():
    """The small-signal rates of the two limits: ``n p A0^2 / V0 + (p0 - p_a) k A0`` with
    n = 1.4 and with n = 1 (174.1 and 129.6 kN/m)."""
    net = _closed(20.0)
    spring = net.springs[0]
    stepper = PneumaticStepper(net)
    dx = 1e-5
    F0 = stepper.outputs([0.0] * 8, 4)[0]
    fast = (stepper.outputs([dx] * 4 + [0.0] * 4, 4)[0] - F0) / dx
    assert fast == pytest.approx(spring.small_signal_rate(), rel=1e-4)
    assert fast == pytest.approx(174.1e3, rel=1e-3)
    isothermal = dataclasses.replace(spring, n=1.0).small_signal_rate()
    assert isothermal == pytest.approx(129.6e3, rel=1e-3)
    u = [dx] * 4 + [0.0] * 4
    for _ in range(40):  # 40 s, four thermal time constants
        stepper.advance(1.0, u)
    slow = (stepper.outputs(u, 4)[0] - F0) / dx
    assert slow == pytest.approx(isothermal, rel=2e-2)


def test_energy_of_a_closed_spring_is_balanced():
    """Moved to and fro with heat exchanged: the air's internal energy ``m c_v T`` changes by
    the heat from the wall minus the work the air does, ``int p dV``."""
    h = 50.0
    net = _closed(h)
    spring, conductance = net.springs[0], net.wall_conductances[0]
    c_v = R_AIR / (spring.n - 1.0)
    stepper = PneumaticStepper(net)
    H, n = 1e-3, 2000

    def path(t):
        return 0.03 * math.sin(2 * math.pi * 0.7 * t)

    def temperature(p, x):
        return p * spring.volume(x) / (spring.m0 * R_AIR)

    x0 = 0.0
    p_prev = stepper.outputs([x0] * 4 + [0.0] * 4)[4]
    T_prev = temperature(p_prev, x0)
    U0, work, heat = spring.m0 * c_v * T_prev, 0.0, 0.0
    for k in range(n):
        x1 = path((k + 1) * H)
        u = [x0] * 4 + [(x1 - x0) / H] * 4
        stepper.advance(H, u)
        p = stepper.outputs([x1] * 4 + u[4:])[4]
        T = temperature(p, x1)
        work += 0.5 * (p + p_prev) * (spring.volume(x1) - spring.volume(x0))
        heat += 0.5 * conductance * ((net.params.T_wall - T) + (net.params.T_wall - T_prev)) * H
        x0, p_prev, T_prev = x1, p, T
    U1 = spring.m0 * c_v * T_prev
    scale = abs(work) + abs(heat) + 1.0
    assert abs(heat) > 1.0  # heat really flowed
    assert abs((U1 - U0) - (heat - work)) < 1e-4 * scale


def test_air_mass_is_balanced_with_the_valves_working():
    """Balanced layout, heat model on, springs pushed into roll: the air in the network plus
    the air vented equals the start plus the air taken from the tank."""
    params = PneumaticParams.for_layout("balanced", heat_transfer_coefficient=20.0)
    stepper = PneumaticStepper(PneumaticNetwork(LAYOUTS["balanced"], params))
    start = stepper.network.total_air_mass(stepper.y)
    u = [0.03, -0.03, 0.03, -0.03, 0.0, 0.0, 0.0, 0.0]
    for _ in range(300):
        stepper.advance(0.01, u)
    y, net = stepper.y, stepper.network
    tank, vent = y[net.i_tank], y[net.i_vent]
    assert tank > 1e-4 and vent > 1e-4  # the valves did work
    assert net.total_air_mass(y) + vent == pytest.approx(start + tank, rel=1e-12)


def test_with_a_vanishing_coefficient_it_is_the_polytropic_law():
    """With (almost) no heat exchanged and no flow the potential temperature stays at T0, and
    the heat model's pressure is the polytropic law of eq (2) with n = 1.4."""
    heated, plain = _closed(1e-12), PneumaticNetwork(CLOSED, PneumaticParams.for_layout("oe"))
    a, b = PneumaticStepper(heated), PneumaticStepper(plain)
    for k in range(100):
        x = 0.05 * math.sin(0.1 * k)
        u = [x, -x, 0.5 * x, -0.5 * x] + [0.0] * 4
        a.advance(0.01, u)
        b.advance(0.01, u)
        assert a.outputs(u, 4) == pytest.approx(b.outputs(u, 4), rel=1e-10)


def test_the_compiled_kernel_is_the_python_kernel():
    """The heat model's rates reach the C translation unchanged: the same sub-steps bit for bit
    from random states."""
    rng = random.Random(3)
    params = PneumaticParams.for_layout("oe", heat_transfer_coefficient=30.0, T_wall=300.0)
    net = PneumaticNetwork(LAYOUTS["oe"], params)
    native, python = PneumaticStepper(net, kernel="c"), PneumaticStepper(net, kernel="python")
    for _ in range(20):
        y = [value * rng.uniform(0.9, 1.1) for value in net.initial_state()]
        u = [rng.uniform(-0.03, 0.03) for _ in range(4)] + [rng.uniform(-0.2, 0.2)
                                                            for _ in range(4)]
        native.y, python.y = list(y), list(y)
        native.advance(0.01, u)
        python.advance(0.01, u)
        assert native.y == python.y


@pytest.mark.parametrize("changes, message", [
    ({"n": 1.0}, "needs n > 1"),
    ({"radial_compliance": 1e-9}, "needs radial_compliance 0"),
])
def test_what_the_heat_model_does_not_cover_is_refused(changes, message):
    with pytest.raises(ParameterError, match=message):
        PneumaticNetwork(LAYOUTS["oe"], PneumaticParams.for_layout(
            "oe", heat_transfer_coefficient=20.0, **changes))


def test_the_monolithic_reference_integrates_the_same_heat_model():
    """The reference's network derivatives (compiled) are the Python kernel's, the potential
    temperatures' included, and a closed spring's roll stiffness relaxes in it too: with a_y
    held the body rolls further as the air tends to isothermal."""
    from pneumaroll.constants import G
    from pneumaroll.parameters import TruckParams
    from pneumaroll.reference import CoupledSystem, simulate_reference
    from pneumaroll.signals import Constant

    params = PneumaticParams.for_layout("oe", heat_transfer_coefficient=200.0)
    system = CoupledSystem(CLOSED, params, TruckParams(F0=params.F0), a_y=Constant(-0.1 * G))
    rng = random.Random(5)
    for _ in range(5):
        y = [value * rng.uniform(0.95, 1.05) for value in system.network.initial_state()]
        x = [rng.uniform(-0.03, 0.03) for _ in range(4)]
        assert system._derivatives(y, x) == pytest.approx(
            system.network.derivatives(y, x)[0], rel=1e-12, abs=1e-15)
    result = simulate_reference(CLOSED, params, TruckParams(F0=params.F0),
                                a_y=Constant(-0.1 * G), stop_time=8.0, output_interval=0.5)
    roll = result["truck.roll"]
    assert abs(roll[-1]) > 1.05 * abs(roll[4])  # 2 s against 8 s, tau = 1 s


def test_the_thermal_time_constant_caps_the_substep_when_it_is_the_fastest():
    """A very large coefficient makes the air's thermal time constant the network's fastest:
    the stepper's stable sub-step follows it (RK4 is explicit)."""
    from pneumaroll.time_constants import fastest_time_constant

    h = 1e4
    net = _closed(h)
    spring = net.springs[0]
    tau = spring.m0 * R_AIR / (spring.n - 1.0) / (h * spring.wall_area())
    assert fastest_time_constant(net) == pytest.approx(tau, rel=1e-5)
    assert fastest_time_constant(_closed(0.0)) == math.inf
