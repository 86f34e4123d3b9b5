"""Each layout element its own values: a valve's dead band, ramp and areas, an airspring's and a
volume's size, a hose's transport delay, and a valve sensing the mean of a pair of airsprings
(docs/model.md sections 2.2, 2.3 and 3)."""
import dataclasses
import math

import pytest

from pneumaroll import BALANCED, OE, Hose, Layout, Node, PneumaticNetwork, PneumaticParams, \
    PneumaticStepper, Valve
from pneumaroll.errors import UserError
from pneumaroll.layout import CORNERS, LayoutError
from pneumaroll.parameters import ParameterError
from pneumaroll.reference import CoupledSystem


def _drive(layout, steps=600, equal_middle=False, **overrides):
    """Run a stepper of ``layout`` over a roll-and-heave drive that opens the valves; returns
    the stepper and the list of every step's state and outputs."""
    net = PneumaticNetwork(layout, PneumaticParams.for_layout(layout, **overrides))
    stepper = PneumaticStepper(net)
    trace = []
    for k in range(steps):
        t = k * 5e-3
        x = [0.02 * math.sin(2.0 * t + i) + 0.012 for i in range(4)]
        v = [0.04 * math.cos(2.0 * t + i) for i in range(4)]
        if equal_middle:
            x[1], v[1] = x[0], v[0]
        stepper.advance(5e-3, x + v)
        trace.append((list(stepper.y), stepper.outputs(x + v)))
    return stepper, trace


def _with_valves(layout, **changes):
    return dataclasses.replace(layout, valves=[dataclasses.replace(v, **changes)
                                               for v in layout.valves])


def _with_hoses(layout, **changes):
    return dataclasses.replace(layout, hoses=[dataclasses.replace(h, **changes)
                                              for h in layout.hoses])


def test_a_valve_sensing_a_pair_with_both_equal_is_one_sensing_one_spring():
    """The mean of two equal compressions is that compression, bit for bit: OE's valve sensing
    the mean of ml and mr, driven with x_ml = x_mr, is OE."""
    pair = _with_valves(OE, sensor=("ml", "mr"))
    _, plain = _drive(OE, equal_middle=True)
    _, paired = _drive(pair, equal_middle=True)
    assert paired == plain
    _, unequal = _drive(pair)
    assert unequal != _drive(OE)[1]


def test_a_pair_sensing_valve_senses_the_mean():
    net = PneumaticNetwork(_with_valves(OE, sensor=("ml", "mr")))
    y = net.initial_state()
    for x_ml, x_mr in ((0.03, -0.01), (-0.02, -0.004), (0.011, 0.011)):
        net.evaluate(y, [x_ml, x_mr, 0.0, 0.0])
        assert net.work.sensed[0] == 0.5 * (x_ml + x_mr)
    # the mean inside the dead band (8 mm) with both springs outside it: closed
    ev = net.evaluate(y, [0.03, -0.025, 0.0, 0.0])
    assert ev["supply"] == [0.0] and ev["exhaust"] == [0.0]
    assert net.evaluate(y, [0.03, 0.0, 0.0, 0.0])["supply"][0] > 0.0  # mean 15 mm: open


def test_a_valve_s_own_values_equal_to_the_layout_s_change_nothing():
    """Own dead band, ramp and areas equal to the layout's parameters: bit-identical."""
    p = PneumaticParams.for_layout(BALANCED)
    own = _with_valves(BALANCED, dead_band=p.dead_band, x_ramp=p.x_ramp,
                       area_supply=p.valve_area_supply, area_exhaust=p.valve_area_exhaust)
    assert _drive(own)[1] == _drive(BALANCED)[1]
    assert _drive(own, tau_valve=0.03)[1] == _drive(BALANCED, tau_valve=0.03)[1]


def test_a_valve_s_own_dead_band_is_that_valve_s_alone():
    """valve_left with a 25 mm dead band: closed at 12 mm, where valve_right opens; the
    layout's dead_band no longer reaches it, its own parameter does."""
    layout = dataclasses.replace(BALANCED, valves=[
        dataclasses.replace(BALANCED.valves[0], dead_band=0.025), BALANCED.valves[1]])
    params = PneumaticParams.for_layout(layout)
    assert params.dead_band_valve_left == 0.025 and params.dead_band == 0.004
    assert not hasattr(params, "dead_band_valve_right")
    net = PneumaticNetwork(layout, params)
    ev = net.evaluate(net.initial_state(), [0.012] * 4)
    assert ev["supply"][0] == 0.0 and ev["supply"][1] > 0.0
    # the layout-wide dead band sets the valve without its own value only
    wide = PneumaticNetwork(layout, PneumaticParams.for_layout(layout, dead_band=0.02))
    assert [vm.dead_band for vm in wide.valve_models] == [0.025, 0.02]
    narrow = PneumaticNetwork(layout, PneumaticParams.for_layout(layout, dead_band_valve_left=0.01))
    assert narrow.evaluate(net.initial_state(), [0.012] * 4)["supply"][0] > 0.0
    with pytest.raises(ParameterError, match="did you mean 'dead_band_valve_left'"):
        PneumaticParams.for_layout(layout, dead_band_valve_lef=0.01)


def test_a_valve_s_opening_instant_is_where_its_own_law_opens_it():
    """PneumaticStepper.first_event: the first instant a valve's law opens or closes along the
    inputs' straight path, from each valve's own dead band and sensed pair.  balanced with
    valve_left's own 25 mm band: at 30 mm/s from 0 the first event is valve_right's 4 mm edge;
    valve_left's own edge comes at 25/30 s; a pair-sensing valve crosses where the mean does.
    Before each instant the law's supply is closed, just after it open."""
    def around(net, x, v, s):
        ev = lambda t: net.evaluate(net.initial_state(), [a + b * t for a, b in zip(x, v)])  # noqa: E731
        return ev(s * (1 - 1e-9))["supply"], ev(s * (1 + 1e-9))["supply"]

    layout = dataclasses.replace(BALANCED, valves=[
        dataclasses.replace(BALANCED.valves[0], dead_band=0.025), BALANCED.valves[1]])
    net = PneumaticNetwork(layout)
    stepper = PneumaticStepper(net)
    x, v = [0.0] * 4, [0.03] * 4
    assert stepper.first_event(1.0, x + v) == pytest.approx(0.004 / 0.03, rel=1e-15)
    before, after = around(net, x, v, 0.004 / 0.03)
    assert before[1] == 0.0 and after[1] > 0.0
    later = [0.03 * 0.5] * 4  # half a second on: valve_right is open, valve_left's edge ahead
    s = stepper.first_event(1.0, later + v)
    assert s == pytest.approx(0.025 / 0.03 - 0.5, rel=1e-12)
    before, after = around(net, later, v, s)
    assert before[0] == 0.0 and after[0] > 0.0
    assert stepper.first_event(0.1, later + v) is None  # not within the step
    pair = PneumaticNetwork(_with_valves(OE, sensor=("ml", "mr"), dead_band=0.005))
    rates = [0.04, 0.02, 0.0, 0.0]
    s = PneumaticStepper(pair).first_event(1.0, [0.0] * 4 + rates)
    assert s == pytest.approx(0.005 / 0.03, rel=1e-15)
    before, after = around(pair, [0.0] * 4, rates, s)
    assert before == [0.0] and after[0] > 0.0
    lagging = PneumaticNetwork(OE, PneumaticParams.for_layout(OE, tau_valve=0.03))
    assert PneumaticStepper(lagging).first_event(1.0, x + v) is None


def test_a_valve_s_own_spool_lag():
    """An own lag equal to the layout's is the layout's, bit for bit; every valve lags or none
    does (a lag is a state of every valve)."""
    own = _with_valves(BALANCED, tau_valve=0.03)
    assert _drive(own, steps=300)[1] == _drive(BALANCED, steps=300, tau_valve=0.03)[1]
    assert PneumaticParams.for_layout(own).tau_valve_valve_left == 0.03
    one = dataclasses.replace(BALANCED, valves=[
        dataclasses.replace(BALANCED.valves[0], tau_valve=0.03), BALANCED.valves[1]])
    with pytest.raises(ParameterError, match="valve 'valve_right' has no spool lag .* while "
                                             "valve 'valve_left' has one"):
        PneumaticNetwork(one)
    net = PneumaticNetwork(one, PneumaticParams.for_layout(one, tau_valve=0.01))
    assert net.valve_lags == [0.03, 0.01] and net.has_lag
    with pytest.raises(LayoutError, match="tau_valve must be > 0"):
        _with_valves(BALANCED, tau_valve=0.0)


def test_an_airspring_s_own_volume_and_a_volume_s_size_are_parameters():
    aux = Layout("aux", [*(Node(c, "airspring", 0.014 if c == "rl" else 0.0) for c in CORNERS),
                         Node("j", "junction"), Node("aux", "volume", 0.01)],
                 [Hose("j-ml", "j", "ml", 1.0), Hose("ml-rl", "ml", "rl", 1.0),
                  Hose("ml-mr", "ml", "mr", 1.0), Hose("mr-rr", "mr", "rr", 1.0),
                  Hose("j-aux", "j", "aux", 0.5)], [Valve("v", "j", "ml")])
    params = PneumaticParams.for_layout(aux, lump_hose_volume=False)
    net = PneumaticNetwork(aux, params)
    assert [s.V0 for s in net.springs] == [params.V0, params.V0, 0.014, params.V0]
    assert net.volumes == [0.01] and params.volume_aux == 0.01
    # the static air mass follows the volume: rho0 V at the static pressure
    assert net.initial_state()[2] == net.springs[2].rho0 * 0.014
    bigger = PneumaticNetwork(aux, params.replace(volume_aux=0.02, V0_rl=0.015))
    assert bigger.volumes == [0.02] and bigger.springs[2].V0 == 0.015
    # an own volume equal to V0 is the plain airspring, bit for bit
    same = dataclasses.replace(OE, nodes=[Node("ml", "airspring", PneumaticParams().V0),
                                          *OE.nodes[1:]])
    assert _drive(same, steps=200)[1] == _drive(OE, steps=200)[1]


def _spring_hoses(layout, delay):
    """``layout`` with ``delay`` on each hose between two airsprings."""
    return dataclasses.replace(layout, hoses=[
        dataclasses.replace(h, delay=delay) if h.a in CORNERS and h.b in CORNERS else h
        for h in layout.hoses])


def test_a_delay_on_every_spring_hose_is_the_layout_wide_transport_delay():
    """``delay = true`` on each hose between airsprings is ``transport_delay`` bit for bit; a
    fixed delay equal to each hose's L / c too; ``delay = false`` on each is none."""
    reference = _drive(OE, transport_delay=True)[1]
    assert _drive(_spring_hoses(OE, True))[1] == reference
    net = PneumaticNetwork(OE, PneumaticParams.for_layout(OE, transport_delay=True))
    assert net.delayed_hoses == [1, 2, 3]
    fixed = dataclasses.replace(OE, hoses=[
        h if k not in net.delays else dataclasses.replace(h, delay=net.delays[k])
        for k, h in enumerate(OE.hoses)])
    assert _drive(fixed)[1] == reference
    assert _drive(_spring_hoses(OE, False), transport_delay=True)[1] == _drive(OE)[1]
    with pytest.raises(LayoutError, match="hose 'valve_left-ml': a delay needs"):
        _with_hoses(BALANCED, delay=True)  # a tee has no storage for air in transit


def _delayed_oe():
    """OE with ml-rl delayed by its L / c, ml-mr by a fixed 30 ms, mr-rr not."""
    hoses = list(OE.hoses)
    hoses[1] = dataclasses.replace(hoses[1], delay=True)
    hoses[2] = dataclasses.replace(hoses[2], delay=0.03)
    return dataclasses.replace(OE, name="delayed", hoses=hoses)


def test_air_is_conserved_with_per_hose_delays():
    """Nodes plus air in transit change by what the tank gave minus what was vented, to
    round-off, with a computed and a fixed delay; the fixed one is a parameter."""
    layout = _delayed_oe()
    params = PneumaticParams.for_layout(layout)
    assert params.hose_delay_ml_mr == 0.03
    stepper, _ = _drive(layout, steps=800)
    net = stepper.network
    assert net.delayed_hoses == [1, 2]
    assert net.delays[2] == 0.03 and net.delays[1] == net.hoses[1].delay
    assert stepper.mass_in_transit() > 0.0
    y0 = net.initial_state()
    change = stepper.total_air_mass() - net.total_air_mass(y0)
    assert abs(change - (stepper.y[net.i_tank] - stepper.y[net.i_vent])) <= 1e-12 * sum(y0[:4])
    # a fixed delay is what the packets take: a packet that left at t arrives at t + 30 ms
    longer = PneumaticStepper(PneumaticNetwork(layout, params.replace(hose_delay_ml_mr=0.06)))
    longer.advance(5e-3, [0.02] * 4 + [0.0] * 4)
    arrival, _, _ = longer.transit[2][0]
    assert 0.06 < arrival < 0.065


def test_a_per_hose_delay_refuses_what_transport_delay_refuses():
    layout = _delayed_oe()
    with pytest.raises(ParameterError, match="substep_tolerance > 0 needs fixed sub-steps: "
                                             "the hoses ml-rl, ml-mr have a transport delay"):
        PneumaticNetwork(layout, PneumaticParams.for_layout(layout, substep_tolerance=1e-6))
    with pytest.raises(ValueError, match="has its own transport delay"):
        CoupledSystem(layout)
    with pytest.raises(LayoutError, match="hose 'valve-ml': a delay needs"):
        dataclasses.replace(OE, hoses=[dataclasses.replace(OE.hoses[0], delay=True)])
    with pytest.raises(LayoutError, match="delay must be > 0 s"):
        dataclasses.replace(OE, hoses=[*OE.hoses[:1], dataclasses.replace(OE.hoses[1], delay=-1.0)])


@pytest.mark.parametrize("sensor, message", [(("ml", "ml"), "two different"),
                                             (("ml", "mr", "rl"), "two different"),
                                             (("ml", "j"), "'j' is not an airspring")])
def test_a_valve_senses_one_airspring_or_a_pair(sensor, message):
    with pytest.raises(LayoutError, match=message):
        _with_valves(OE, sensor=sensor)


def test_elements_whose_parameters_would_share_a_name_are_refused():
    layout = dataclasses.replace(BALANCED, valves=[
        dataclasses.replace(BALANCED.valves[0], name="v-1", dead_band=0.01),
        dataclasses.replace(BALANCED.valves[1], name="v_1", dead_band=0.01)])
    with pytest.raises(UserError, match="share the parameter 'dead_band_v_1'"):
        PneumaticParams.for_layout(layout)


def test_a_layout_with_own_values_round_trips_as_a_document():
    layout = dataclasses.replace(_delayed_oe(), valves=[
        Valve("valve", "valve.A", ("ml", "mr"), dead_band=0.003, area_supply=6e-6)])
    again = Layout.from_dict(layout.to_dict())
    assert again == layout
    assert again.valves[0].sensors == ("ml", "mr")


def test_the_cross_member_example_is_static_at_design_height_and_conserves_air():
    """examples/layouts/cross_member.toml: at design height every derivative is exactly 0
    (the sensed mean is 0, inside the dead band; every pressure is p0, whatever the volume);
    driven in roll and heave, nodes plus air in transit change by tank minus vent."""
    from pneumaroll.orchestrator.inputs.layout_files import read_layout
    from conftest import EXAMPLE_LAYOUT
    layout = read_layout(EXAMPLE_LAYOUT.with_name("cross_member.toml"))
    net = PneumaticNetwork(layout)
    y0 = net.initial_state()
    dy, ev = net.derivatives(y0, [0.0] * 4)
    assert max(abs(v) for v in dy) == 0.0
    assert ev["p_cap"] == [net.params.p0] * 4
    assert net.forces(y0, [0.0] * 4) == [pytest.approx(net.params.F0, rel=1e-15)] * 4
    assert net.springs[2].V0 == 0.014 and net.valve_models[0].dead_band == 0.005
    stepper, _ = _drive(layout, steps=800)
    assert stepper.y[net.i_tank] > 0.0 and stepper.y[net.i_vent] > 0.0
    change = stepper.total_air_mass() - net.total_air_mass(y0)
    assert abs(change - (stepper.y[net.i_tank] - stepper.y[net.i_vent])) <= 1e-12 * sum(y0[:4])
