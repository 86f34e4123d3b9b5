"""The generated kernels (pneumaroll.kernel) against a slow, independent reference."""
import dataclasses
import math
import random

import pytest
from scipy.optimize import brentq

from pneumaroll import (BALANCED, OE, Hose, Layout, LevelingValveModel, Node, PneumaticNetwork,
                        PneumaticParams, PneumaticStepper, Valve)
from pneumaroll.airspring import POLYTROPIC_PRESSURE_LAW, Airspring
from pneumaroll.kernel import kernel_source
from pneumaroll.hose import hose_flow
from pneumaroll.layout import CLOSED, CORNERS
from pneumaroll.plan import NodeKind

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

# Each element its own values: valves with their own dead band, ramp and areas, a valve on a
# cross-member sensing the mean of ml and mr, an airspring and a volume of their own size, hoses
# with their own delay (computed, fixed, none).
OWN = Layout(
    name="own",
    nodes=[Node("ml", "airspring", 0.010), *_SPRINGS[1:], Node("aux", "volume", 0.006),
           Node("j", "junction"), Node("k", "junction")],
    hoses=[Hose("j-ml", "j", "ml", 1.5), Hose("j-mr", "j", "mr", 1.5),
           Hose("ml-rl", "ml", "rl", 1.4, delay=True), Hose("mr-rr", "mr", "rr", 1.4, delay=0.02),
           Hose("k-aux", "k", "aux", 0.5), Hose("aux-rl", "aux", "rl", 1.0, delay=False),
           Hose("k-rr", "k", "rr", 0.9)],
    valves=[Valve("cross", "j", ("ml", "mr"), dead_band=0.002, x_ramp=0.02),
            Valve("rear", "k", "rr", area_supply=7e-6, area_exhaust=3e-6)],
    defaults={"dead_band": 0.006, "hose_diameter": 0.008},
)
# ... and each valve its own spool lag (the layout's tau_valve 0).
OWN_LAG = dataclasses.replace(OWN, name="own_lag", valves=[
    dataclasses.replace(OWN.valves[0], tau_valve=0.01),
    dataclasses.replace(OWN.valves[1], tau_valve=0.05)])

CASES = [
    (OE, {}), (BALANCED, {}), (CLOSED, {}),
    (OE, {"transport_delay": True}), (BALANCED, {"tau_valve": 0.05}),
    (USER, {}), (USER, {"transport_delay": True, "tau_valve": 0.02}),
    (USER, {"radial_compliance": 1e-9, "lump_hose_volume": False}),
    (BALANCED, {"dead_band": 0.0, "laminar_ratio": 0.99, "critical_ratio": 0.4}),
    (OWN, {}), (OWN, {"transport_delay": True, "tau_valve": 0.03}), (OWN_LAG, {}),
]


def _network(layout, overrides, check_valve=True):
    params = PneumaticParams.for_layout(layout, **overrides)
    valve_model = None
    if not check_valve:  # reversed flow through the supply side
        valve_model = dataclasses.replace(LevelingValveModel.from_params(params), check_valve=False)
    return PneumaticNetwork(layout, params, valve_model)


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


def _reference(net, y, x, arrivals=None, balances_at=None):
    """The slow reference: each junction's pressure a bracketed root (``scipy.optimize.brentq``)
    of its flow balance, every flow from the component classes (``Airspring``, ``hose_flow``,
    ``LevelingValveModel.port_flows`` with their own orifice law), the node balances assembled
    from the layout.  Returns ``(dy, junction pressures, hose flows)``, or with
    ``balances_at`` (junction pressures) each junction's net inflow there."""
    plan, src, T0 = net.plan, net.source_pressure, net.T0
    layout = net.layout
    # Each valve's model from the layout's own values, the layout's parameters for the rest.
    vms = [dataclasses.replace(net.valve_model, **{
        f: getattr(lv, f) for f in ("dead_band", "x_ramp", "area_supply", "area_exhaust")
        if getattr(lv, f) is not None}) for lv in layout.valves]
    p = [net.springs[i].pressure(y[i], x[i]) for i in range(4)]
    s0 = net.springs[0]
    p += [s0.p0 * (y[i] / (s0.rho0 * V)) ** s0.n for i, V in zip(range(4, net.n_cap), net.volumes)]
    # The arm senses its airspring, or the mean of a pair's.
    arm = [sum(x[CORNERS.index(c)] for c in lv.sensors) / len(lv.sensors) for lv in layout.valves]
    sensed = [y[plan.i_lag + v.index] if plan.has_lag else arm[v.index] for v in plan.valves]
    ends_of = {n.name: n.kind for n in layout.nodes}
    delayed = [(net.params.transport_delay if h.delay is None else h.delay is not False)
               and ends_of.get(h.a) in ("airspring", "volume")
               and ends_of.get(h.b) in ("airspring", "volume") for h in layout.hoses]

    def valve(i, p_port, T_port):
        return vms[i].port_flows(sensed[i], p_port, T_port, src[0], T0, src[1], T0)

    def pressure(end, pj):
        return {NodeKind.CAPACITIVE: p, NodeKind.SOURCE: src, NodeKind.JUNCTION: pj}[end.kind][end.index]

    def hose(k, pa, pb):
        geom = net.hoses[k]
        return hose_flow(pa, pb, geom.length, geom.diameter, T0)

    def balance(junction, pj_value):
        f = 0.0
        for jh in junction.hoses:
            q = hose(jh.hose, pressure(jh.other, None), pj_value)  # other end -> junction
            f += q
        for v in junction.valves:
            supply, exhaust = valve(v, pj_value, T0)
            f += supply - exhaust
        return f

    if balances_at is not None:
        return [balance(j, pv) for j, pv in zip(plan.junctions, balances_at)]
    pj = []
    for junction in plan.junctions:
        ends = [pressure(jh.other, None) for jh in junction.hoses]
        ends += [src[0] for v in junction.valves if vms[v].flow_areas(sensed[v])[0]]
        ends += [src[1] for v in junction.valves if vms[v].flow_areas(sensed[v])[1]]
        lo, hi = min(ends), max(ends)
        f_lo, f_hi = balance(junction, lo), balance(junction, hi)
        if hi - lo <= 1e-13 * hi or f_lo <= 0.0:
            pj.append(lo)
        elif f_hi >= 0.0:
            pj.append(hi)
        else:
            pj.append(brentq(lambda q: balance(junction, q), lo, hi, xtol=1e-9, rtol=1e-15))
    dy = [0.0] * net.n_state
    hq = []
    for link in plan.hoses:
        q = hose(link.index, pressure(link.a, pj), pressure(link.b, pj))
        hq.append(q)
        leaves_a, arrives_b = q, q
        if delayed[link.index] and arrivals is not None:
            leaves_a, arrives_b = max(q, 0.0), -max(-q, 0.0)
        for end, change in ((link.a, -leaves_a), (link.b, arrives_b)):
            if end.kind == NodeKind.CAPACITIVE:
                dy[end.index] += change
            elif end.kind == NodeKind.SOURCE and end.index == 0:
                dy[plan.i_tank] -= change  # air into the tank is air not taken from it
            elif end.kind == NodeKind.SOURCE:
                dy[plan.i_vent] += change
    for v in plan.valves:
        p_port = pressure(v.port, pj)
        T_port = net.springs[0].temperature(p_port) if v.port.kind == NodeKind.CAPACITIVE else T0
        supply, exhaust = valve(v.index, p_port, T_port)
        dy[plan.i_tank] += supply
        dy[plan.i_vent] += exhaust
        if v.port.kind == NodeKind.CAPACITIVE:
            dy[v.port.index] += supply - exhaust
        if plan.has_lag:
            own = layout.valves[v.index].tau_valve
            tau = net.params.tau_valve if own is None else own
            dy[plan.i_lag + v.index] = (arm[v.index] - y[plan.i_lag + v.index]) / tau
    if arrivals is not None:
        for i in range(net.n_cap):
            dy[i] += arrivals[i]
    return dy, pj, hq


@pytest.mark.parametrize("check_valve", [True, False])
@pytest.mark.parametrize("case", CASES, ids=lambda c: f"{c[0].name}-{'-'.join(c[1]) or 'default'}")
def test_kernel_agrees_with_bracketed_reference(case, check_valve):
    """Derivatives, junction pressures and hose flows of the generated kernel against the slow
    reference, from guesses of every quality.  The junction solve stops at a relative flow
    error of order JUNCTION_RTOL**2 = 1e-8 of the junction's flows; the comparison allows
    1e-7 of the largest flow in the network (1e-6 in relative junction pressure)."""
    layout, overrides = case
    net = _network(layout, overrides, check_valve)
    rng = random.Random(7)
    nj = len(net.junction_names)
    for y, x, arrivals in _states(net, rng, 150):
        assert net.forces(y, x) == [s.force(y[i], x[i]) for i, s in enumerate(net.springs)]
        ref_dy, ref_pj, ref_hq = _reference(net, y, x, arrivals)
        flow_scale = max([abs(q) for q in ref_hq] + [abs(d) for d in ref_dy[:net.n_cap]]
                         + [1e-9])
        for guess in (None, ref_pj, [p * (1.0 + rng.uniform(-1e-6, 1e-6)) for p in ref_pj],
                      [p * rng.uniform(0.5, 1.5) for p in ref_pj], [0.0] * nj,
                      [rng.uniform(0.5e5, 12e5) for _ in range(nj)]):
            dy = [math.nan] * net.n_state
            net.rates(y, x, dy, arrivals, guess)
            n_mass = net.i_lag
            assert all(abs(a - b) <= 1e-7 * flow_scale for a, b in zip(dy[:n_mass], ref_dy[:n_mass]))
            assert all(abs(a - b) <= 1e-7 * flow_scale for a, b in zip(dy[net.i_tank:], ref_dy[net.i_tank:]))
            assert dy[n_mass:net.i_tank] == pytest.approx(ref_dy[n_mass:net.i_tank], rel=1e-14)
            assert all(abs(a - b) <= 1e-7 * flow_scale for a, b in zip(net.work.hq, ref_hq))
            # Pressure follows the flows through the balance's slope, flat where a valve is
            # choked or on its laminar segment near the atmosphere; where every hose on a
            # junction is on the Re = 2300 plateau the root is not unique, and the kernel's
            # must be one of the reference's balance.
            if net.work.pj != pytest.approx(ref_pj, rel=1e-6):
                at = _reference(net, y, x, arrivals, balances_at=net.work.pj)
                assert all(abs(f) <= 1e-7 * flow_scale for f in at)
            # The balance of each junction is exact to round-off (the residual fix-up).
            for junction in net.plan.junctions:
                inflow = sum(net.work.hq[jh.hose] * jh.sign for jh in junction.hoses)
                inflow += sum(net.work.sup[v] - net.work.exh[v] for v in junction.valves)
                assert abs(inflow) <= 1e-12 * flow_scale


def test_kernel_covers_every_regime():
    """The random states above reach the orifice regimes and both junction paths."""
    net = _network(BALANCED, {})
    rng = random.Random(7)
    ratios = []
    for y, x, _ in _states(net, rng, 400):
        net.rates(y, x, [0.0] * net.n_state)
        w = net.work
        ratios += [pj / net.source_pressure[0] for pj, s in zip(w.pj, w.s_in) if s]
        ratios += [net.source_pressure[1] / pj for pj, s in zip(w.pj, w.s_out) if s]
    b, lr = net.valve_model.b, net.valve_model.laminar_ratio
    assert any(r <= b for r in ratios)            # choked
    assert any(b < r <= lr for r in ratios)       # subsonic
    assert any(lr < r < 1.0 for r in ratios)      # laminar-ratio segment
    assert any(r > 1.0 for r in ratios)           # reversed


def _undelayed(layout):
    """``layout`` with no hose delayed (the plain RK4 below has no air in transit)."""
    return dataclasses.replace(layout, name=f"{layout.name}_undelayed", hoses=[
        dataclasses.replace(h, delay=None) for h in layout.hoses])


@pytest.mark.parametrize("case", [c for c in CASES if not c[1].get("transport_delay")
                                  and not any(h.delay for h in c[0].hoses)]
                         + [(_undelayed(OWN), {"tau_valve": 0.03}), (_undelayed(OWN_LAG), {})],
                         ids=lambda c: f"{c[0].name}-{'-'.join(c[1]) or 'default'}")
def test_fused_substep_agrees_with_plain_rk4(case):
    """The generated RK4 sub-step (junction solves warm-started from extrapolated guesses)
    against a plain RK4 written here on cold-started evaluations, over a drive that opens and
    closes the valves: the junction tolerance (flows to ~1e-8) is all that separates them."""
    layout, overrides = case
    net = _network(layout, overrides)
    stepper = PneumaticStepper(net)
    y = net.initial_state()
    # the stepper's sub-steps: 1 ms, or shorter where the network's fastest mode needs it
    n_sub = math.ceil(2e-3 / stepper.max_substep - 1e-9)
    h = 2e-3 / n_sub
    m_scale = max(y[:net.n_cap])

    def f(y, x):
        dy = [0.0] * net.n_state
        net.rates(y, x, dy)
        return dy

    for k in range(300):
        t = k * 2e-3
        x0 = [0.05 * math.sin(7.0 * t + i) for i in range(4)]
        v = [0.35 * math.cos(7.0 * t + i) for i in range(4)]
        stepper.step(2e-3, x0, v)  # n_sub sub-steps per step
        for s0 in [j * h for j in range(n_sub)]:
            xs = lambda s: [a + b * s for a, b in zip(x0, v)]  # noqa: E731
            k1 = f(y, xs(s0))
            k2 = f([a + 0.5 * h * b for a, b in zip(y, k1)], xs(s0 + 0.5 * h))
            k3 = f([a + 0.5 * h * b for a, b in zip(y, k2)], xs(s0 + 0.5 * h))
            k4 = f([a + h * b for a, b in zip(y, k3)], xs(s0 + h))
            y = [a + h / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
                 for a, b1, b2, b3, b4 in zip(y, k1, k2, k3, k4)]
    assert stepper.y[net.i_vent] > 0.0 or not net.n_valves  # the valves did work
    for a, b in zip(stepper.y, y):
        assert abs(a - b) <= 1e-8 * m_scale + 1e-12 * abs(b)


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


def _junction_pieces(ends, hoses, calls):
    """Python pieces of the junction solve law: hoses of the junction hose law to fixed
    pressures ``ends``; ``calls`` counts the evaluations, ``calls["settled"]`` the flows."""
    from pneumaroll.junction import JUNCTION_HOSE_LAW
    sets = {}

    def flows(p, n):
        calls["evaluations"] = calls.get("evaluations", 0) + 1
        sets[n] = [JUNCTION_HOSE_LAW.function(p, po, *k) for po, k in zip(ends, hoses)]
        return (sum(q for q, _ in sets[n]), sum(t for _, t in sets[n]),
                sum(abs(q) for q, _ in sets[n]))

    def settle(n, step):
        calls["settled"] = [q + t * step for q, t in sets[n]]

    def reuse(m, n):
        sets[n] = sets[m]

    def laminar_sums(pressures):
        return (sum(k[0] * po * po for k, po in zip(hoses, pressures)),
                sum(k[0] for k in hoses))
    return flows, settle, reuse, lambda: list(ends), laminar_sums


def test_the_junction_solve_law_as_a_function_finds_the_flow_balance():
    """The junction solve written once, called as a function with Python pieces (three of
    OE's hoses to fixed pressures): its pressure is the flow balance's root (brentq) within
    JUNCTION_ATOL (measured 3e-7 Pa), the settled flows balance to round-off; from that
    pressure as guess it takes one evaluation; with no ends the junction sits at p_empty."""
    from pneumaroll.junction import SOLVE_JUNCTION_LAW
    K = PneumaticNetwork(OE).kernel_constants()
    hoses = [(K[f"hose_laminar{k}"], K[f"hose_plateau_flow{k}"], K[f"hose_turbulent{k}"])
             for k in range(3)]
    ends = [3.1e5, 4.4e5, 5.2e5]
    calls = {}
    pieces = _junction_pieces(ends, hoses, calls)
    pj = SOLVE_JUNCTION_LAW.function(None, 1e5, *pieces)
    root = brentq(lambda p: pieces[0](p, 0)[0], min(ends), max(ends), xtol=1e-9, rtol=1e-15)
    assert pj == pytest.approx(root, abs=1e-3)  # JUNCTION_ATOL
    settled = calls["settled"]
    assert abs(sum(settled)) <= 1e-15 * sum(map(abs, settled))
    calls.clear()
    assert SOLVE_JUNCTION_LAW.function(pj, 1e5, *pieces) == pytest.approx(pj, abs=1e-3)
    assert calls["evaluations"] == 1
    assert SOLVE_JUNCTION_LAW.function(None, 1e5, *_junction_pieces([], [], {})) == 1e5


def test_the_inlined_junction_solve_gives_the_bits_of_its_function():
    """The junction solve inlined (its locals renamed, its pieces expanded in every branch)
    computes what its compiled function computes, from a cold start, a guess outside the
    bracket and one inside, and with no ends."""
    import ast
    from pneumaroll.inline import GLOBALS
    from pneumaroll.junction import JUNCTION_ATOL, JUNCTION_RTOL, SOLVE_JUNCTION_LAW
    K = PneumaticNetwork(BALANCED).kernel_constants()
    hoses = [(K[f"hose_laminar{k}"], K[f"hose_plateau_flow{k}"], K[f"hose_turbulent{k}"])
             for k in range(2)]

    def calling(name):  # the piece as a call of a callable named otherwise: none left unexpanded
        def expand(args, targets):
            call = f"piece_{name}({', '.join(map(ast.unparse, args))})"
            return ast.parse(f"{', '.join(targets)} = {call}" if targets else call).body
        return expand
    lines = []
    SOLVE_JUNCTION_LAW.inline(lines.append, {
        "g": "g", "p_empty": "1e5", "rtol": repr(JUNCTION_RTOL), "atol": repr(JUNCTION_ATOL),
        "max_iter": "100", **{name: calling(name) for name in SOLVE_JUNCTION_LAW.pieces}},
        {"pj": "out"}, prefix="_x_")
    source = (f"def f(g, {', '.join('piece_' + p for p in SOLVE_JUNCTION_LAW.pieces)}):\n"
              + "".join(f"    {ln}\n" for ln in lines) + "    return out\n")
    namespace = dict(GLOBALS)
    exec(source, namespace)
    for ends in ([2.9e5, 6.1e5], []):
        pieces = _junction_pieces(ends, hoses[:len(ends)], {})
        for g in (None, 1.5e5, 4.0e5):
            assert namespace["f"](g, *pieces) == SOLVE_JUNCTION_LAW.function(g, 1e5, *pieces)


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


def _law_cases(law, rng):
    """Arguments over each law's regimes (both signs, equal ends, choked to laminar ratios)."""
    from pneumaroll.hose import hose_coefficients

    kl, qc, kt = hose_coefficients(1.5, 0.01016)
    p = lambda: rng.choice([rng.uniform(0.3e5, 12e5), 101325.0, 9.28e5])  # noqa: E731
    near = lambda q: q * (1.0 + rng.choice([0.0, rng.uniform(-1e-4, 1e-4), rng.uniform(-0.5, 0.5)]))  # noqa: E731
    area = lambda: rng.choice([0.0, rng.uniform(0.0, 5e-6)])  # noqa: E731
    hose = {"k_lam": kl, "q_crit": qc, "k_turb": kt}
    orifice = {"ck": 0.0404 / math.sqrt(293.15), "b": 0.528, "laminar_ratio": 0.999}
    draw = {
        "hose_flow_s": lambda: {"s": rng.uniform(-1e11, 1e11) * rng.choice([1.0, 1e-6]), **hose},
        "flow_function_and_slope": lambda: {"r": rng.uniform(0.0, 1.0), "b": 0.528,
                                            "laminar_ratio": 0.999},
        "hose_flow_between": lambda: (lambda a: {"p_a": a, "p_b": near(a), **hose})(p()),
        "junction_hose_flow": lambda: (lambda a: {"p": a, "p_other": near(a), **hose})(p()),
        "valve_flow_areas": lambda: {"x_s": rng.uniform(-0.03, 0.03), "dead_band": 0.004,
                                     "x_ramp": 0.0127, "area_supply": 5e-6, "area_exhaust": 4e-6},
        "supply_flow_and_slope": lambda: {"p": near(9.28e5), "area": area(), "p_supply": 9.28e5,
                                          "check_valve": rng.random() < 0.5, **orifice},
        "exhaust_flow_and_slope": lambda: {"p": near(101325.0), "area": area(),
                                           "p_exhaust": 101325.0, **orifice},
        "airspring_volume": lambda: {"x": rng.uniform(-0.1, 0.1), "V_design": 0.02,
                                     "A0": 0.0484, "half_k": 0.39},
        "polytropic_pressure": lambda: {"m": rng.uniform(0.05, 0.3), "V": rng.uniform(0.01, 0.03),
                                        "p0": 5.8e5, "rho0": 6.9, "n": 1.4},
        "airspring_force": lambda: {"p": p(), "p_atm": 101325.0, "x": rng.uniform(-0.1, 0.1),
                                    "A0": 0.0484, "k": 0.78},
        "compliant_pressure": lambda: {"m": rng.uniform(0.05, 0.3),
                                       "V_geometric": rng.uniform(0.01, 0.03), "p0": 5.8e5,
                                       "rho0": 6.9, "n": 1.4,
                                       "C": rng.choice([1e-11, 1e-9, 3e-9])},
        "heated_pressure": lambda: {"m": rng.uniform(0.05, 0.3), "V": rng.uniform(0.01, 0.03),
                                    "theta": rng.uniform(250.0, 350.0), "p0": 5.8e5,
                                    "rho0": 6.9, "T0": 293.15, "n": 1.4},
        "airspring_heat": lambda: {"m": rng.uniform(0.05, 0.3), "V": rng.uniform(0.01, 0.03),
                                   "p": p(), "theta": rng.uniform(250.0, 350.0),
                                   "inflow": rng.uniform(-0.01, 0.01), "T_in": 293.15,
                                   "T_wall": rng.uniform(280.0, 310.0),
                                   "conductance": rng.choice([0.0, 5.9]), "n": 1.4,
                                   "R": 287.05},
        "end_stop_force": lambda: {"x": rng.uniform(-0.15, 0.15), "v": rng.uniform(-2.0, 2.0),
                                   "x_jounce": 0.0889, "x_rebound": 0.1143, "c_jounce": 4e7,
                                   "c_rebound": 2e8, "b_jounce": rng.choice([0.0, 8e5]),
                                   "b_rebound": rng.choice([0.0, 3e6])},
    }[law.name]
    return [draw() for _ in range(3000)]


def test_every_inlined_law_gives_the_bits_of_its_function():
    """Each law the kernels inline (nested laws expanded by the AST transformation) computes
    exactly what its compiled function computes, over all of its regimes."""
    from pneumaroll.inline import GLOBALS
    from pneumaroll.kernel import LAWS, law_namespace

    rng = random.Random(11)
    for law in LAWS:
        lines = []
        law.inline(lines.append, {p: f"a_{p}" for p in law.params},
                   {r: f"r_{r}" for r in law.results}, prefix="_t_")
        source = (f"def f({', '.join(f'a_{p}' for p in law.params)}):\n"
                  + "".join(f"    {line}\n" for line in lines)
                  + f"    return {', '.join(f'r_{r}' for r in law.results)}\n")
        text = "\n".join(lines)
        assert not any(f"{name}(" in text for name in law.uses), "a nested law was not expanded"
        namespace = dict(GLOBALS, **law_namespace())
        exec(source, namespace)
        inlined = namespace["f"]
        for args in _law_cases(law, rng):
            values = [args[p] for p in law.params]
            assert inlined(*values) == law.function(*values), (law.name, args)


def _fixed_point_pressure(spring, m, V_geometric):
    """The compliant bag's pressure as Airspring computed it before it was a law (its own
    loop, returning from inside): the bits the law must keep."""
    pressure = POLYTROPIC_PRESSURE_LAW.function
    p = pressure(m, V_geometric, spring.p0, spring.rho0, spring.n)
    for _ in range(50):
        V = V_geometric + spring.radial_compliance * (p - spring.p0)
        p_new = pressure(m, V, spring.p0, spring.rho0, spring.n)
        if abs(p_new - p) <= 1e-12 * p:
            return p_new
        p = p_new
    return p


def test_the_compliant_pressure_law_keeps_the_bits_of_the_airsprings_iteration():
    """Over random air masses, strokes and compliances where the fixed-point steps contract
    (their gain ``n C p / V`` below 1): the same bits as before, and, where they contract
    fast, the pressure that makes the bulged volume's polytropic consistent."""
    rng = random.Random(34)
    params = PneumaticParams.for_layout(OE)
    for _ in range(3000):
        compliance = rng.choice([1e-11, 1e-9, 3e-9])
        spring = Airspring.from_params(params.replace(radial_compliance=compliance),
                                       dead_volume=rng.uniform(0.0, 2e-3))
        m, x = spring.m0 * rng.uniform(0.1, 2.5), rng.uniform(-0.1, 0.1)
        V = spring.volume(x)
        p = spring.pressure(m, x)
        assert p == _fixed_point_pressure(spring, m, V)
        bulged = V + compliance * (p - spring.p0)
        if spring.n * compliance * p / bulged < 0.5:  # fast steps: converged, not capped
            assert p == pytest.approx(POLYTROPIC_PRESSURE_LAW.function(
                m, bulged, spring.p0, spring.rho0, spring.n), rel=1e-11)


def test_network_pickles_with_its_kernels_bound_again():
    """A network sent to a sweep worker (pickled) evaluates as the original does."""
    import pickle

    net = PneumaticNetwork(BALANCED, PneumaticParams.for_layout("balanced", dead_band=0.002))
    copy = pickle.loads(pickle.dumps(net))
    y, x = net.initial_state(), [0.01, -0.02, 0.005, 0.0]
    a, b = [0.0] * net.n_state, [0.0] * net.n_state
    net.rates(y, x, a)
    copy.rates(y, x, b)
    assert a == b and copy.work is not net.work


@pytest.mark.parametrize("layout", ["oe", "balanced"])
def test_the_kernels_read_only_constants_of_the_table(layout):
    """Every ``K_<name>`` the generated source reads is a row of the one table of kernel
    constants (``pneumaroll.kernel_constants``), which the network hands over."""
    import re

    from pneumaroll.kernel import kernel_source
    from pneumaroll.layout import LAYOUTS
    from pneumaroll.network import PneumaticNetwork
    from pneumaroll.parameters import PneumaticParams

    network = PneumaticNetwork(LAYOUTS[layout], PneumaticParams.for_layout(layout))
    given = set(network.kernel_constants())
    read = set(re.findall(r"\bK_(\w+)", kernel_source(network.plan)))
    assert read and read <= given
