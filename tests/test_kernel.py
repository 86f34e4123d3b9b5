"""The generated rates kernel (pneumaroll.kernel) against the interpreted reference path."""
import dataclasses
import math
import random

import pytest

from pneumaroll import (BALANCED, OE, Hose, Layout, LevelingValveModel, Node, PneumaticNetwork,
                        PneumaticParams, PneumaticStepper, Valve)
from pneumaroll.kernel import kernel_source
from pneumaroll.layout import CLOSED, CORNERS

_SPRINGS = [Node(c, "airspring") for c in CORNERS]

# A user layout with everything the built-in ones lack: extra volumes, a valve on a capacitive
# node, hoses from a junction and from a node to the tank and to the atmosphere.
USER = Layout(
    name="user",
    nodes=_SPRINGS + [Node("tankette", "volume", 0.004), Node("bottle", "volume", 0.002),
                      Node("j", "junction"), Node("k", "junction")],
    hoses=[Hose("j-ml", "j", "ml", 1.5), Hose("j-bottle", "j", "bottle", 0.8, 0.008),
           Hose("ml-tankette", "ml", "tankette", 1.0), Hose("tankette-rl", "tankette", "rl", 2.0),
           Hose("mr-rr", "mr", "rr", 1.4), Hose("k-mr", "k", "mr", 0.7),
           Hose("k-atm", "k", "atmosphere", 3.0, 0.002), Hose("tank-rr", "tank", "rr", 5.0, 0.002),
           Hose("bottle-atm", "bottle", "atmosphere", 4.0, 0.002)],
    valves=[Valve("vj", "j", "ml"), Valve("vk", "k", "mr"), Valve("vrl", "rl", "rl")],
    defaults={"dead_band": 0.004, "hose_diameter": 0.01016},
)

CASES = [
    (OE, {}), (BALANCED, {}), (CLOSED, {}),
    (OE, {"transport_delay": True}), (BALANCED, {"tau_valve": 0.05}),
    (USER, {}), (USER, {"transport_delay": True, "tau_valve": 0.02}),
    (USER, {"radial_compliance": 1e-9, "lump_hose_volume": False}),
    (BALANCED, {"dead_band": 0.0, "laminar_ratio": 0.99, "critical_ratio": 0.4}),
]


def _network(layout, overrides, check_valve=True):
    params = PneumaticParams(**{**layout.defaults, **overrides})
    valve_model = None
    if not check_valve:  # reversed flow through the supply side
        valve_model = dataclasses.replace(LevelingValveModel.from_params(params), check_valve=False)
    return PneumaticNetwork(layout, params, valve_model)


def _snapshot(net, dy):
    w = net.work
    return (list(dy), list(w.p), list(w.pj), list(w.hq), list(w.sup), list(w.exh),
            list(w.s_in), list(w.s_out), list(w.sensed), [list(d) for d in w.dep])


def _close(a, b):
    return a == b or abs(a - b) <= 1e-14 * max(abs(a), abs(b))


def _states(net, rng, count):
    """Random states over a wide range: airsprings from near vacuum to above tank pressure
    (choked, subsonic, laminar-ratio and reversed valve flows), compressions over the stroke,
    spools anywhere, and junction guesses that are exact, slightly off, far off or absent."""
    for _ in range(count):
        y = net.initial_state()
        for i in range(net.n_cap):
            y[i] *= math.exp(rng.uniform(math.log(0.12), math.log(1.9)))
        if rng.random() < 0.2:  # several nodes at the same pressure: zero flows
            y[1] = y[0]
            y[3] = y[2]
        if net.has_lag:
            for i in range(net.n_valves):
                y[net.i_lag + i] = rng.uniform(-0.03, 0.03)
        x = [rng.uniform(-0.06, 0.06) for _ in range(4)]
        if rng.random() < 0.2:
            x = [0.0] * 4
        if rng.random() < 0.25:  # every node near the tank or the atmosphere pressure
            source = net.source_pressure[rng.random() < 0.5]
            for i in range(net.n_cap):
                target = source * (1.0 + rng.uniform(-2e-3, 2e-3))
                s = net.springs[min(i, 3)]
                V = s.volume(x[i]) if i < 4 else net.volumes[i - 4]
                y[i] = s.rho0 * V * (target / s.p0) ** (1 / s.n)
        arrivals = None
        if net.delayed_hoses and rng.random() < 0.7:
            arrivals = [rng.uniform(-1e-3, 1e-3) for _ in range(net.n_cap)]
        yield y, x, arrivals


@pytest.mark.parametrize("check_valve", [True, False])
@pytest.mark.parametrize("case", CASES, ids=lambda c: f"{c[0].name}-{'-'.join(c[1]) or 'default'}")
def test_kernel_equals_interpreted_path(case, check_valve):
    layout, overrides = case
    net = _network(layout, overrides, check_valve)
    rng = random.Random(7)
    nj = len(net.junction_names)
    for y, x, arrivals in _states(net, rng, 400):
        assert net.forces(y, x) == net.forces_reference(y, x)  # the generated forces: same bits
        # Cold solve for the true junction pressures, then guesses of every quality.
        dy = [0.0] * net.n_state
        net.rates_reference(y, x, dy, arrivals, None)
        exact = list(net.work.pj)
        for guess in (None, exact, [p * (1.0 + rng.uniform(-1e-6, 1e-6)) for p in exact],
                      [p * rng.uniform(0.5, 1.5) for p in exact], [0.0] * nj,
                      [rng.uniform(0.5e5, 12e5) for _ in range(nj)]):
            ref_dy = [math.nan] * net.n_state
            net.rates_reference(y, x, ref_dy, arrivals, guess)
            ref = _snapshot(net, ref_dy)
            new_dy = [math.nan] * net.n_state
            net.rates(y, x, new_dy, arrivals, guess)
            new = _snapshot(net, new_dy)
            for a_list, b_list in zip(ref, new):
                a_flat = [v for v in a_list] if not a_list or not isinstance(a_list[0], list) \
                    else [v for d in a_list for v in d]
                b_flat = [v for v in b_list] if not b_list or not isinstance(b_list[0], list) \
                    else [v for d in b_list for v in d]
                assert all(map(_close, a_flat, b_flat)), (y, x, guess, a_flat, b_flat)


def test_kernel_covers_every_regime():
    """The random states above reach the orifice regimes and both junction paths."""
    net = _network(BALANCED, {})
    rng = random.Random(7)
    ratios = []
    for y, x, _ in _states(net, rng, 400):
        net.rates_reference(y, x, [0.0] * net.n_state)
        w = net.work
        ratios += [pj / net.source_pressure[0] for pj, s in zip(w.pj, w.s_in) if s]
        ratios += [net.source_pressure[1] / pj for pj, s in zip(w.pj, w.s_out) if s]
    b, lr = net.valve_model.b, net.valve_model.laminar_ratio
    assert any(r <= b for r in ratios)            # choked
    assert any(b < r <= lr for r in ratios)       # subsonic
    assert any(lr < r < 1.0 for r in ratios)      # laminar-ratio segment
    assert any(r > 1.0 for r in ratios)           # reversed


@pytest.mark.parametrize("case", CASES, ids=lambda c: f"{c[0].name}-{'-'.join(c[1]) or 'default'}")
def test_fused_substep_equals_interpreted_stepper(case):
    """The generated RK4 sub-step gives the interpreted stepper's trajectory (state, junction
    guesses, air in transit) over a drive that opens and closes the valves."""
    layout, overrides = case
    results = []
    for interpreted in (False, True):
        net = _network(layout, overrides)
        stepper = PneumaticStepper(net)
        if interpreted:
            net.rates = net.rates_reference
            stepper._substep = stepper._substep_reference
        for k in range(300):
            t = k * 2e-3
            x = [0.05 * math.sin(7.0 * t + i) for i in range(4)]
            v = [0.35 * math.cos(7.0 * t + i) for i in range(4)]
            stepper.step(2e-3, x, v)  # two sub-steps per step
        results.append(stepper.get_state())
    fast, ref = results
    assert fast["transit"] == ref["transit"]
    for key in ("y", "p_junction", "dp_junction"):
        assert all(map(_close, fast[key], ref[key])), key


def test_one_kernel_serves_every_parameter_set_of_a_plan():
    """The source depends on the plan alone: no parameter value is written into it, and
    networks of different parameters share one compiled factory."""
    a = PneumaticNetwork(OE)
    b = PneumaticNetwork(OE, PneumaticParams.for_layout("oe", dead_band=0.003, hose_diameter=0.008))
    assert a.plan == b.plan
    assert kernel_source(a.plan) == kernel_source(b.plan)
    assert a.rates.__code__ is b.rates.__code__
    source = kernel_source(a.plan)
    for value in (a.params.dead_band, a.hose_coefficients[0][0], a.source_pressure[0]):
        assert repr(value) not in source
    assert "self." not in source  # no attribute lookups in the hot path


def _inlined(law, args, results, returned):
    from pneumaroll.inline import GLOBALS

    lines = []
    law.inline(lines.append, args, results, prefix="_x_")
    source = "def f(u, w):\n" + "".join(f"    {ln}\n" for ln in lines) + f"    return {returned}\n"
    namespace = dict(GLOBALS)
    exec(source, namespace)
    return namespace["f"]


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_inlined_hose_law_gives_the_bits_of_its_function(sign):
    """The hose law inlined with literal constants (a negative one must bind as a variable
    would), an expression argument and renamed results computes exactly what its compiled
    function computes: laminar, plateau, Blasius, reversed, zero."""
    from pneumaroll.hose import HOSE_LAW, hose_coefficients

    k_lam, q_crit, k_turb = hose_coefficients(1.5, 0.01016)
    k_turb *= sign
    f = _inlined(HOSE_LAW, {"s": "(u + w) * (u - w)", "k_lam": repr(k_lam), "q_crit": repr(q_crit),
                            "k_turb": repr(k_turb)}, {"q": "out_q", "slope": "out_t"}, "out_q, out_t")
    rng = random.Random(7)
    cases = [(rng.uniform(1e5, 1.2e6), rng.uniform(1e5, 1.2e6)) for _ in range(1000)]
    cases += [(u, u + rng.uniform(-40.0, 40.0)) for u in (rng.uniform(1e5, 1.2e6) for _ in range(1000))]
    cases += [(5e5, 5e5), (5e5 + 1e-3, 5e5), (5e5, 5e5 + 30.0)]
    expected = [HOSE_LAW.function((u + w) * (u - w), k_lam, q_crit, k_turb) for u, w in cases]
    assert [f(u, w) for u, w in cases] == expected
    slopes = {t for _, t in expected}
    assert k_lam in slopes and 0.0 in slopes and (len(slopes) > 2 or sign < 0)


def test_inlined_flow_function_gives_the_bits_of_its_function():
    """Choked, subsonic and laminar-segment ratios, and the boundaries between them."""
    from pneumaroll.orifice import FLOW_FUNCTION_LAW

    f = _inlined(FLOW_FUNCTION_LAW, {"r": "u / w", "b": "0.528", "laminar_ratio": "0.999"},
                 {"psi": "a", "dpsi": "b"}, "a, b")
    rng = random.Random(8)
    cases = [(rng.uniform(0.0, 1.0), 1.0) for _ in range(2000)]
    cases += [(0.528, 1.0), (0.999, 1.0), (1.0, 1.0), (0.9995, 1.0)]
    expected = [FLOW_FUNCTION_LAW.function(u / w, 0.528, 0.999) for u, w in cases]
    assert [f(u, w) for u, w in cases] == expected
