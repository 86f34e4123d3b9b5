"""Plumbing networks: static state, mass conservation, user layouts, transport delay."""
import math
import random

import pytest

from pneumaroll import (BALANCED, CORNERS, OE, Hose, Layout, LayoutError, Node, PneumaticNetwork,
                        PneumaticParams, PneumaticStepper, Valve)

LAYOUTS = [OE, BALANCED]
# Transport delay, and fixed or error-controlled sub-steps (which exclude transport delay).
SUBSTEP_MODES = [(False, 0.0), (True, 0.0), (False, 1e-8)]
SUBSTEP_IDS = ["fixed", "fixed-delay", "controlled"]


@pytest.mark.parametrize("layout", LAYOUTS, ids=lambda l: l.name)
def test_design_state_is_at_rest(layout):
    net = PneumaticNetwork(layout)
    dy, _ = net.derivatives(net.initial_state(), [0.0] * 4)
    assert max(abs(v) for v in dy) == 0.0
    assert net.forces(net.initial_state(), [0.0] * 4) == [pytest.approx(net.params.F0, rel=1e-15)] * 4


@pytest.mark.parametrize("layout", LAYOUTS, ids=lambda l: l.name)
def test_derivative_books_every_flow(layout):
    """At random states the node inflows add up to tank inflow minus vented flow."""
    net = PneumaticNetwork(layout)
    rng = random.Random(1)
    for _ in range(200):
        y = net.initial_state()
        y[:4] = [m * rng.uniform(0.8, 1.25) for m in y[:4]]
        x = [rng.uniform(-0.05, 0.05) for _ in range(4)]
        dy, ev = net.derivatives(y, x)
        scale = max(abs(v) for v in dy[:4]) + 1e-12
        assert abs(math.fsum(dy[:net.n_cap]) - (ev["tank"] - ev["vent"])) <= 1e-12 * scale


def _closed(layout):
    """The same plumbing with the valves removed: no air enters or leaves."""
    return Layout(layout.name + "-closed", layout.nodes, layout.hoses, valves=(),
                  defaults=layout.defaults)


def _drive(stepper, seconds, H=1e-3, amplitude=0.04, seed=0):
    rng = random.Random(seed)
    phase = [rng.uniform(0, 6.28) for _ in range(4)]
    freq = [rng.uniform(0.3, 2.0) for _ in range(4)]
    for k in range(int(round(seconds / H))):
        t = k * H
        x = [amplitude * math.sin(2 * math.pi * f * t + ph) for f, ph in zip(freq, phase)]
        v = [amplitude * 2 * math.pi * f * math.cos(2 * math.pi * f * t + ph) for f, ph in zip(freq, phase)]
        stepper.step(H, x, v)


@pytest.mark.parametrize("layout", LAYOUTS, ids=lambda l: l.name)
@pytest.mark.parametrize("delay, substep_tolerance", SUBSTEP_MODES, ids=SUBSTEP_IDS)
def test_closed_network_conserves_air_mass(layout, delay, substep_tolerance):
    params = PneumaticParams.for_layout(layout.name, transport_delay=delay,
                                        substep_tolerance=substep_tolerance)
    stepper = PneumaticStepper(PneumaticNetwork(_closed(layout), params))
    m_start = stepper.total_air_mass()
    _drive(stepper, 3.0)
    assert stepper.y[:4] != stepper.network.initial_state()[:4]  # air did move
    assert abs(stepper.total_air_mass() - m_start) <= 1e-12 * m_start


@pytest.mark.parametrize("layout", LAYOUTS, ids=lambda l: l.name)
@pytest.mark.parametrize("delay, substep_tolerance", SUBSTEP_MODES, ids=SUBSTEP_IDS)
def test_open_network_changes_by_tank_minus_vent(layout, delay, substep_tolerance):
    params = PneumaticParams.for_layout(layout.name, transport_delay=delay,
                                        substep_tolerance=substep_tolerance)
    stepper = PneumaticStepper(PneumaticNetwork(layout, params))
    net = stepper.network
    m_start = stepper.total_air_mass()
    _drive(stepper, 3.0, amplitude=0.03)
    used, vented = stepper.y[net.i_tank], stepper.y[net.i_vent]
    assert used > 1e-4 and vented > 1e-4  # both valve directions were exercised
    change = stepper.total_air_mass() - m_start
    assert abs(change - (used - vented)) <= 1e-12 * m_start


def test_delay_packets_hold_the_air_in_transit():
    params = PneumaticParams.for_layout("oe", transport_delay=True)
    stepper = PneumaticStepper(PneumaticNetwork(_closed(OE), params))
    assert sorted(stepper.network.delayed_hoses) == [1, 2, 3]  # airspring-to-airspring hoses
    stepper.step(1e-3, [0.03, -0.03, 0.0, 0.0], [0.0] * 4)
    assert stepper.mass_in_transit() > 0.0


def test_transport_delay_changes_forces_by_less_than_bound():
    """docs/model.md 2.3: the 4-6 ms hose delay is short against the manoeuvres.  Stated bound:
    with and without the delay the OE airspring forces under a roll-like motion differ by
    less than 2 % of the force swing."""
    results = {}
    for delay in (False, True):
        params = PneumaticParams.for_layout("oe", transport_delay=delay)
        stepper = PneumaticStepper(PneumaticNetwork(OE, params))
        forces = []
        H = 1e-3
        for k in range(3000):
            t = k * H
            a = 0.02 * min(t / 0.2, 1.0)
            da = 0.02 / 0.2 if t < 0.2 else 0.0
            x, v = [a, -a, a, -a], [da, -da, da, -da]
            stepper.step(H, x, v)
            forces.append(stepper.network.forces(stepper.y, [xi + vi * H for xi, vi in zip(x, v)]))
        results[delay] = forces
    swing = max(abs(f[0] - f[1]) for f in results[False])
    diff = max(abs(a - b) for fa, fb in zip(results[False], results[True]) for a, b in zip(fa, fb))
    assert diff < 0.02 * swing


def test_user_layout_from_document():
    doc = {"name": "cross-linked", "nodes": [{"name": c, "kind": "airspring"} for c in CORNERS]
           + [{"name": "reservoir", "kind": "volume", "volume": 0.02}],
           "hoses": [{"name": "ml-res", "a": "ml", "b": "reservoir", "length": 1.0},
                     {"name": "rl-res", "a": "rl", "b": "reservoir", "length": 1.0},
                     {"name": "mr-rr", "a": "mr", "b": "rr", "length": 1.4}],
           "valves": [{"name": "valve", "port": "reservoir", "sensor": "ml"}]}
    layout = Layout.from_dict(doc)
    assert Layout.from_dict(layout.to_dict()) == layout
    net = PneumaticNetwork(layout, PneumaticParams())
    stepper = PneumaticStepper(net)
    m0 = stepper.total_air_mass()
    _drive(stepper, 1.0, amplitude=0.03)
    used, vented = stepper.y[net.i_tank], stepper.y[net.i_vent]
    assert abs(stepper.total_air_mass() - m0 - (used - vented)) <= 1e-12 * m0


@pytest.mark.parametrize("broken, message", [
    (dict(nodes=[Node("ml", "airspring")], hoses=[]), "missing airsprings"),
    (dict(hoses=[Hose("h", "ml", "nowhere", 1.0)]), "unknown node 'nowhere'"),
    (dict(hoses=[Hose("h", "ml", "rl", -1.0)]), "length must be > 0"),
    (dict(valves=[Valve("v", "ml", "fl")]), "sensor 'fl'"),
    (dict(nodes=[Node(c, "airspring") for c in CORNERS] + [Node("j1", "junction"), Node("j2", "junction")],
          hoses=[Hose("h", "j1", "j2", 1.0)]), "junctions may not connect"),
])
def test_layout_errors_name_the_problem(broken, message):
    base = dict(name="x", nodes=[Node(c, "airspring") for c in CORNERS], hoses=[], valves=[])
    base.update(broken)
    with pytest.raises(LayoutError, match=message):
        Layout(**base)


def test_junction_pressure_balances_flows():
    net = PneumaticNetwork(BALANCED)
    y = net.initial_state()
    x = [0.03, -0.03, -0.01, 0.01]
    ev = net.evaluate(y, x)
    # Left valve supplies (ml compressed beyond the dead band) into the left junction.
    supply = ev["supply"][0]
    into_springs = ev["hose"][0] + ev["hose"][1]  # hoses run junction -> ml, junction -> rl
    assert supply > 0
    assert into_springs == pytest.approx(supply, rel=1e-12)
    p_j = ev["p_junction"][0]
    assert min(ev["p_cap"][0], ev["p_cap"][2]) < p_j < net.params.tank_pressure
