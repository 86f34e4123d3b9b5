"""Per-layout generated kernels: ``rates`` and the RK4 sub-step (issue 7, round 2).

Why: the interpreted :meth:`PneumaticNetwork.rates_reference` walks tables of tuples in every
call, unpacks them, looks up attributes and stores every intermediate in lists, and the
stepper's RK4 stage loop copies states and guesses between lists.  At a few dozen floats per
evaluation that bookkeeping, not the arithmetic, was most of the pneumatic FMU's step.  The
layout is data, fixed at construction, so the loops can be unrolled once.

How: :func:`rates_source` writes Python source for one layout and parameter set, with every
constant inlined as a literal (``repr`` round-trips floats exactly), nodes, hoses and valves
unrolled, and intermediates held in local variables.  The statements are the interpreted
path's statements in the interpreted path's order, so the kernels give the same bits (tested).
The flow laws are not duplicated: the hose law and the orifice flow function are each written
once as a :class:`pneumaroll.inline.Law`, whose statements the kernels inline (a call with its
argument and result tuples cost about what the law's arithmetic does) and whose compiled
function the interpreted path calls.  Of the
junction solve, the generated code holds the guess's evaluation and one more Newton
evaluation inside the bracket (where nearly every solve ends); anything else (no usable guess,
a flat spot, a third iteration) calls the interpreted ``PneumaticNetwork._solve_junction``.

Two functions come out: ``rates(y, x, dy, arrivals, guess)``, a drop-in for
``rates_reference`` that also fills the network's work buffers (``_p``, ``_pj``, ``_hq``,
``_sup``, ``_exh``, ``_S_in``, ``_S_out``, ``_sensed``, ``_dep``), and
``substep(y, x0, v, off, h, arrivals, pj, dpj)``, the four RK4 stages of
``PneumaticStepper._substep_reference`` in one function with everything in local variables.

Compiled code objects are cached by source text, so networks of the same layout and
parameters compile once per process (about 25 ms for the balanced layout, a
further network then takes about 3 ms to build).  ``tests/test_kernel.py`` checks both
kernels against the interpreted path.  numpy is not used: on vectors of four to eight floats
plain float arithmetic is faster.
"""
from __future__ import annotations

import math

from .hose import HOSE_LAW
from .inline import GLOBALS as INLINE_GLOBALS
from .orifice import FLOW_FUNCTION_LAW

_CAP, _JUNCTION, _SOURCE = 0, 1, 2
_TANK = 0

_CACHE = {}


def _lit(value):
    """Exact Python literal of a float (parenthesised when negative, so that ``**`` and unary
    minus bind as they would on a variable)."""
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"cannot inline {value!r}")
    text = repr(value)
    return f"({text})" if text.startswith("-") else text


class _Writer:
    """Indented source lines."""

    def __init__(self):
        self.lines = []
        self.depth = 0

    def __call__(self, line):
        self.lines.append("    " * self.depth + line)

    def indent(self, n=1):
        self.depth += n

    def text(self):
        return "\n".join(self.lines) + "\n"


def _hose(w, s, kl, qc, kt, q, slope, depth=0, inline=True):
    """``q, slope = hose_flow_s(s, kl, qc, kt)``, inlined (:data:`pneumaroll.hose.HOSE_LAW`)
    on the hot paths, called on the rare ones (less code to compile at instantiation)."""
    w.indent(depth)
    if inline:
        HOSE_LAW.inline(w, {"s": s, "k_lam": _lit(kl), "q_crit": _lit(qc), "k_turb": _lit(kt)},
                        {"q": q, "slope": slope}, prefix="_hl_")
    else:
        w(f"{q}, {slope} = hose_flow_s({s}, {_lit(kl)}, {_lit(qc)}, {_lit(kt)})")
    w.indent(-depth)


def _hose_between(w, k, kl, qc, kt):
    """Flow ``h{k}`` of hose ``k`` between the pressures in locals ``pa`` and ``pb``."""
    w("if pa != pb:")
    _hose(w, "(pa + pb) * (pa - pb)", kl, qc, kt, f"h{k}", "_hl_unused", depth=1)
    w("else:")
    w(f"    h{k} = 0.0")


def _flow_function(w, r, b, lr, depth=0, inline=True):
    """``psi, dpsi = flow_function_and_slope(r, b, lr)``, inlined
    (:data:`pneumaroll.orifice.FLOW_FUNCTION_LAW`) or, off the hot paths, called."""
    w.indent(depth)
    if inline:
        FLOW_FUNCTION_LAW.inline(w, {"r": r, "b": b, "laminar_ratio": lr},
                                 {"psi": "psi", "dpsi": "dpsi"}, prefix="_ff_")
    else:
        w(f"psi, dpsi = ff({r}, {b}, {lr})")
    w.indent(-depth)


def _emit_terms(w, net, plan, pv, n, pressure):
    """PneumaticNetwork._junction_terms of junction ``plan`` at the pressure in local ``pv``:
    flows ``q{n}_0, ...``, slopes ``t{n}_0, ...`` and their sums ``f{n}, df{n}, size{n}``.
    Returns the list of (flow, slope) names.  The laws are inlined in the evaluation at the
    guess (``n == 1``, nearly every solve); the rarer ones call them."""
    inline = n == 1
    hoses, valves, _ = plan
    vm = net.valve_model
    b, lr, ck = _lit(vm.b), _lit(vm.laminar_ratio), _lit(net._orifice_k)
    PT, PA = _lit(net.source_pressure[0]), _lit(net.source_pressure[1])
    terms = []
    for t, (_, _, idx, _, kl, qc, kt) in enumerate(hoses):
        q, s = f"q{n}_{t}", f"t{n}_{t}"
        w(f"po = {pressure(idx)}")
        w(f"if po != {pv}:")
        _hose(w, f"(po + {pv}) * (po - {pv})", kl, qc, kt, q, s, depth=1, inline=inline)
        w(f"    {s} *= -2.0 * {pv}")
        w("else:")
        w(f"    {q} = 0.0")
        w(f"    {s} = -2.0 * {pv} * {_lit(kl)}")
        terms.append((q, s))
    for v in valves:
        t = len(terms)
        q, s = f"q{n}_{t}", f"t{n}_{t}"
        w(f"{q} = {s} = 0.0")
        w(f"if si{v}:")
        w(f"    if {pv} < {PT}:")
        _flow_function(w, f"{pv} / {PT}", b, lr, depth=2, inline=inline)
        w(f"        {q}, {s} = si{v} * {ck} * {PT} * psi, si{v} * {ck} * dpsi")
        if not vm.check_valve:
            w(f"    elif {pv} > {PT}:")
            _flow_function(w, f"{PT} / {pv}", b, lr, depth=2, inline=inline)
            w(f"        {q} = -si{v} * {ck} * {pv} * psi")
            w(f"        {s} = -si{v} * {ck} * (psi - ({PT} / {pv}) * dpsi)")
        terms.append((q, s))
        q, s = f"q{n}_{t + 1}", f"t{n}_{t + 1}"
        w(f"{q} = {s} = 0.0")
        w(f"if so{v}:")
        w(f"    if {pv} > {PA}:")
        w(f"        r = {PA} / {pv}")
        _flow_function(w, "r", b, lr, depth=2, inline=inline)
        w(f"        {q}, {s} = so{v} * {ck} * {pv} * psi, so{v} * {ck} * (psi - r * dpsi)")
        w(f"    elif {pv} < {PA}:")
        _flow_function(w, f"{pv} / {PA}", b, lr, depth=2, inline=inline)
        w(f"        {q}, {s} = -so{v} * {ck} * {PA} * psi, -so{v} * {ck} * dpsi")
        w(f"{q} = -{q}")  # exhaust counts as an inflow of -q
        w(f"{s} = -{s}")
        terms.append((q, s))
    w(f"f{n} = 0.0 + {' + '.join(q for q, _ in terms)}")
    w(f"df{n} = 0.0 + {' + '.join(s for _, s in terms)}")
    w(f"size{n} = 0.0 + " + " + ".join(f"({q} if {q} > 0.0 else -{q})" for q, _ in terms))
    return terms


def _emit_finish(w, plan, terms, step, buffers):
    """PneumaticNetwork._finish_junction: the flows moved by the local ``step`` along their
    slopes, the residual put onto the largest, stored as hose flows ``h{k}`` and valve supply
    and exhaust ``s{v}`` / ``e{v}``."""
    hoses, valves, slots = plan
    w(f"if {step}:")
    for q, s in terms:
        w(f"    {q} = {q} + {s} * {step}")
    w(f"res = 0.0 + {' + '.join(q for q, _ in terms)}")  # round-off left by the correction
    w("big = -1.0")
    w("where = -1")
    for t, (q, _) in enumerate(terms):
        w(f"a = {q} if {q} >= 0.0 else -{q}")
        w("if a > big:" if t < len(hoses) else f"if a > big and {q} != 0.0:")
        w("    big = a")
        w(f"    where = {t}")
    w("if res != 0.0 and where >= 0:")
    for t, (q, _) in enumerate(terms):
        w(f"    {'if' if t == 0 else 'elif'} where == {t}:")
        w(f"        {q} -= res")
    for t, (k, sign) in enumerate(slots):
        w(f"h{k} = {terms[t][0]} * {_lit(sign)}")
        if buffers:
            w(f"HQ[{k}] = h{k}")
    t = len(slots)
    for v in valves:
        w(f"s{v} = {terms[t][0]}")
        w(f"e{v} = -{terms[t + 1][0]}")
        if buffers:
            w(f"SUP[{v}] = s{v}")
            w(f"EXH[{v}] = e{v}")
        t += 2


def _emit_junction(w, net, j, plan, pressure, buffers, store):
    """Junction ``j``'s pressure into ``pjv{j}`` and its flows into ``h{k}``, ``s{v}``,
    ``e{v}``: the statements _solve_junction executes when it ends within two Newton
    evaluations from the guess in ``g{j}``; anything else calls it."""
    from .network import JUNCTION_ATOL, JUNCTION_RTOL

    hoses, valves, slots = plan
    rtol, atol, natol = _lit(JUNCTION_RTOL), _lit(JUNCTION_ATOL), _lit(-JUNCTION_ATOL)
    w(f"g = g{j}")
    w("done = False")
    if hoses or valves:
        w("if g is not None and g > 0.0:")
        w.indent()
        terms = _emit_terms(w, net, plan, "g", 1, pressure)
        w(f"if df1 < 0.0 and (abs(f1) <= {rtol} * size1 or abs(f1) <= {natol} * df1):")
        w.indent()  # the fast path
        w("st = f1 / -df1")
        _emit_finish(w, plan, terms, "st", buffers)
        w(f"pjv{j} = g - f1 / df1")
        w("done = True")
        w.indent(-1)
        # The loop's first two iterations, when the guess is inside the bracket.
        ends = [pressure(hose[2]) for hose in hoses]
        w("else:")
        w.indent()
        # The same min / max as _solve_junction's over its list of ends (order irrelevant for
        # min and max of floats without NaN).
        ends_v = []
        for v in valves:
            ends_v += [(f"si{v}", _lit(net.source_pressure[0])),
                       (f"so{v}", _lit(net.source_pressure[1]))]
        w("ends = [" + ", ".join(ends) + "]" if ends else "ends = []")
        for cond, value in ends_v:
            w(f"if {cond}:")
            w(f"    ends.append({value})")
        w("if ends:")
        w.indent()
        w("lo = min(ends)")
        w("hi = max(ends)")
        w("if hi - lo <= 1e-13 * hi:")
        w.indent()  # every end at one pressure (a closed valve and one hose): the junction too
        w("pd = lo")
        terms3 = _emit_terms(w, net, plan, "pd", 3, pressure)
        w("st = 0.0")
        _emit_finish(w, plan, terms3, "st", buffers)
        w(f"pjv{j} = pd")
        w("done = True")
        w.indent(-1)
        w("elif lo < g < hi and f1 != 0.0 and df1 < 0.0:")
        w.indent()
        w("step = -f1 / df1")
        w(f"if abs(f1) <= {rtol} * size1 or abs(step) <= {atol}:")
        w.indent()
        _emit_finish(w, plan, terms, "step", buffers)
        w(f"pjv{j} = g + step")
        w("done = True")
        w.indent(-1)
        w("else:")
        w.indent()
        w("a_br, b_br = (g, hi) if f1 > 0.0 else (lo, g)")
        w("pn = g + step")
        w("if a_br < pn < b_br:")
        w.indent()
        terms2 = _emit_terms(w, net, plan, "pn", 2, pressure)
        w("if f2 == 0.0:")
        w.indent()
        w("st = 0.0")
        _emit_finish(w, plan, terms2, "st", buffers)
        w(f"pjv{j} = pn")
        w("done = True")
        w.indent(-1)
        w("elif df2 < 0.0:")
        w.indent()
        w("step = -f2 / df2")
        w(f"if abs(f2) <= {rtol} * size2 or abs(step) <= {atol}:")
        w.indent()
        _emit_finish(w, plan, terms2, "step", buffers)
        w(f"pjv{j} = pn + step")
        w("done = True")
        w.indent(-8)
    w("if not done:")
    if store is not None:  # the interpreted solver reads the pressures and openings
        w.indent()
        store()
        w.indent(-1)
    w(f"    pjv{j} = solve(plans[{j}], P, g)")
    for k, _ in slots:
        w(f"    h{k} = HQ[{k}]")
    for v in valves:
        w(f"    s{v} = SUP[{v}]")
        w(f"    e{v} = EXH[{v}]")
    if buffers:
        w(f"PJ[{j}] = pjv{j}")


def _emit_spring_pressures(w, net, yv, xv):
    """Locals ``x{i}`` (compression) and ``p{i}`` (pressure) of the four airsprings:
    PneumaticNetwork._spring_pressures."""
    for i, (Vt, A0, hk, p0, rho0, n, _) in enumerate(net._spring_consts):
        w(f"x{i} = {xv(i)}")
        if net._spring_fast:
            w(f"p{i} = {_lit(p0)} * ({yv(i)} / ({_lit(rho0)} * ({_lit(Vt)} - {_lit(A0)} * "
              f"(x{i} + {_lit(hk)} * x{i} * x{i})))) ** {_lit(n)}")
        else:
            w(f"p{i} = springs[{i}].pressure({yv(i)}, x{i})")


def _emit_rates(w, net, yv, xv, out, buffers):
    """Write the statements of one ``rates`` evaluation.

    ``yv(i)`` / ``xv(i)`` give the expressions of state ``i`` and compression ``i``; the junction
    guesses are in the locals ``g0, g1, ...`` (``None`` or a float).  The derivatives end up in
    the locals ``{out}0, {out}1, ...`` (state order), junction pressures in ``pjv0, ...`` and,
    per delayed hose ``k``, the departures in ``fa{k}{out}`` / ``fb{k}{out}``.  With
    ``buffers`` the flows are also stored into the network's work lists (for ``evaluate``);
    the pressures and valve openings always are (the interpreted junction solve reads them).
    """
    n_cap = net.n_cap
    p_src = net.source_pressure

    def pressure(idx):
        """Expression for entry ``idx`` of the interpreted ``pc`` list (nodes, then sources)."""
        return f"p{idx}" if idx < n_cap else _lit(p_src[idx - n_cap])

    # Capacitive pressures (PneumaticNetwork._pressures).
    _emit_spring_pressures(w, net, yv, xv)
    for k, (p0, rho0V, n) in enumerate(net._volume_consts):
        i = 4 + k
        w(f"p{i} = {_lit(p0)} * ({yv(i)} / {_lit(rho0V)}) ** {_lit(n)}")

    def store():
        """The pressures, arm positions and openings into the network's work lists."""
        for i in range(n_cap):
            w(f"P[{i}] = p{i}")
        for i in range(net.n_valves):
            w(f"SENSED[{i}] = xs{i}")
            w(f"SIN[{i}] = si{i}")
            w(f"SOUT[{i}] = so{i}")

    # Valve openings.
    if net.n_valves:
        db, xr, a_in, a_out = (_lit(c) for c in net._valve_consts)
        for i in range(net.n_valves):
            w(f"xs{i} = xs = {yv(net.i_lag + i) if net.has_lag else xv(net._valve_sensor[i])}")
            w(f"if xs > {db}:")
            w(f"    si{i} = min((xs - {db}) / {xr}, 1.0) * {a_in}")
            w(f"    so{i} = 0.0")
            w(f"elif xs < -{db}:")
            w(f"    si{i} = 0.0")
            w(f"    so{i} = min((-xs - {db}) / {xr}, 1.0) * {a_out}")
            w("else:")
            w(f"    si{i} = so{i} = 0.0")

    # Junctions: PneumaticNetwork._solve_junction's first two Newton iterations from the
    # guess (nearly every solve ends there), otherwise the interpreted solve.
    # With buffers (rates: evaluate() reads them) or a valve on a capacitive node (its
    # interpreted flow reads them) the work lists are written now; otherwise only before the
    # rare call of the interpreted junction solver.
    lazy = not buffers and not net._cap_valves
    if not lazy:
        store()
    for j, plan in enumerate(net._junction_plan):
        _emit_junction(w, net, j, plan, pressure, buffers, store if lazy else None)
    for i in net._cap_valves:
        w(f"s{i}, e{i} = cap_valve_flows({i}, P)")
        w(f"SUP[{i}] = s{i}")
        w(f"EXH[{i}] = e{i}")

    # Node balances, in the interpreted path's order of additions.  sum() of a float list is
    # ((0.0 + a) + b) + ..., and the integer 0 for no valves.
    n_v = net.n_valves
    w("tank = " + ("0.0 + " + " + ".join(f"s{v}" for v in range(n_v)) if n_v else "0"))
    w("vent = " + ("0.0 + " + " + ".join(f"e{v}" for v in range(n_v)) if n_v else "0"))
    d = [f"{out}{i}" for i in range(net.n_state)]
    for i in range(n_cap):
        w(f"{d[i]} = 0.0")
    for i in net._cap_valves:
        w(f"{d[net._valve_port[i][1]]} += s{i} - e{i}")
    delayed = set(net.delayed_hoses)
    for k, ia, ib, kl, qc, kt in net._cap_hoses:
        w(f"pa = p{ia}")
        w(f"pb = p{ib}")
        _hose_between(w, k, kl, qc, kt)
        if buffers:
            w(f"HQ[{k}] = h{k}")
        if k in delayed:
            fa, fb = f"fa{k}{out}", f"fb{k}{out}"
            w("if arrivals is not None:")
            w(f"    {fa}, {fb} = (h{k}, 0.0) if h{k} > 0.0 else (0.0, -h{k})")
            if buffers:
                w(f"    dep{k}[0] = {fa}")
                w(f"    dep{k}[1] = {fb}")
            w(f"    {d[ia]} -= {fa}")
            w(f"    {d[ib]} -= {fb}")
            w("else:")
            w(f"    {d[ia]} -= h{k}")
            w(f"    {d[ib]} += h{k}")
        else:
            w(f"{d[ia]} -= h{k}")
            w(f"{d[ib]} += h{k}")
    for k, i, sign in net._junction_cap_ends:
        w(f"{d[i]} += {_lit(sign)} * h{k}")
    for k, ka, ia, kb, ib, kl, qc, kt in net._source_hoses:
        if ka != _JUNCTION and kb != _JUNCTION:
            w(f"pa = {f'p{ia}' if ka == _CAP else _lit(p_src[ia])}")
            w(f"pb = {f'p{ib}' if kb == _CAP else _lit(p_src[ib])}")
            _hose_between(w, k, kl, qc, kt)
            if buffers:
                w(f"HQ[{k}] = h{k}")
        if ka == _CAP:
            w(f"{d[ia]} -= h{k}")
        elif ka == _SOURCE:
            w(f"tank += h{k}" if ia == _TANK else f"vent -= h{k}")
        if kb == _CAP:
            w(f"{d[ib]} += h{k}")
        elif kb == _SOURCE:
            w(f"tank -= h{k}" if ib == _TANK else f"vent += h{k}")
    if n_cap:
        w("if arrivals is not None:")
        for i in range(n_cap):
            w(f"    {d[i]} += arrivals[{i}]")
    if net.has_lag:
        tau = _lit(net.params.tau_valve)
        for i, s in enumerate(net._valve_sensor):
            w(f"{d[net.i_lag + i]} = ({xv(s)} - {yv(net.i_lag + i)}) / {tau}")
    w(f"{d[net.i_tank]} = tank")
    w(f"{d[net.i_vent]} = vent")


def rates_source(net):
    """Source of ``make(...)``, which returns the kernels of network ``net``:
    ``rates(y, x, dy, arrivals, guess)``, ``substep(y, x0, v, off, h, arrivals, pj, dpj)`` and
    ``forces(y, x)`` (see :func:`build_kernels`)."""
    n, nj = net.n_state, len(net.junction_names)
    w = _Writer()
    w("def make(P, PJ, HQ, SUP, EXH, SIN, SOUT, SENSED, DEP, solve, plans, cap_valve_flows,")
    w("         springs):")
    w.indent()
    for k in net.delayed_hoses:
        w(f"dep{k} = DEP[{k}]")

    # rates: one evaluation, list in, list out.
    w("def rates(y, x, dy, arrivals=None, guess=None):")
    w.indent()
    for j in range(nj):
        w(f"g{j} = None if guess is None else guess[{j}]")
    _emit_rates(w, net, lambda i: f"y[{i}]", lambda i: f"x[{i}]", "d", buffers=True)
    for i in range(n):
        w(f"dy[{i}] = d{i}")
    w.indent(-1)

    # substep: PneumaticStepper._substep_reference's four RK4 stages with everything in local
    # variables; returns the new state and, per delayed hose, the air that left each end.
    # (Argument names must not clash with the evaluation's locals: s0 is valve 0's supply.)
    w("def substep(y, x0, v, off, h, arrivals, pj, dpj):")
    w.indent()
    for i in range(n):
        w(f"y{i} = y[{i}]")
    for i in range(4):
        w(f"a{i} = x0[{i}]")
        w(f"v{i} = v[{i}]")
    w("hh = 0.5 * h")
    w("s_mid = off + hh")
    w("s_end = off + h")
    stages = (("off", None, None), ("s_mid", "hh", 1), ("s_mid", "hh", 2), ("s_end", "h", 3))
    for stage, (s, c, base) in enumerate(stages, start=1):
        # Junction guesses, linear in time (as in _substep_reference).
        for j in range(nj):
            if stage == 1:
                w(f"g{j} = pj[{j}] + dpj[{j}]")
            elif stage == 2:
                w(f"if pj[{j}] > 0.0:")
                w(f"    dpj[{j}] = pjv{j} - pj[{j}]")
                w(f"pj[{j}] = pjv{j}")
                w(f"g{j} = pjv{j} + 0.5 * dpj[{j}]")
            elif stage == 3:
                w(f"g{j} = pjv{j}")
            else:
                w(f"g{j} = pjv{j} + 0.5 * dpj[{j}]")
        for i in range(4):
            w(f"c{i} = a{i} + v{i} * {s}")
        if base is None:
            yv = lambda i: f"y{i}"  # noqa: E731
        else:
            for i in range(n):
                w(f"z{i} = y{i} + {c} * k{base}_{i}")
            yv = lambda i: f"z{i}"  # noqa: E731
        _emit_rates(w, net, yv, lambda i: f"c{i}", f"k{stage}_", buffers=False)
    w("w = h / 6.0")
    w("new = [" + ", ".join(f"y{i} + w * (k1_{i} + 2.0 * k2_{i} + 2.0 * k3_{i} + k4_{i})"
                            for i in range(n)) + "]")
    if net.delayed_hoses:
        w("if arrivals is None:")
        w("    return new, None")
        deps = []
        for k in net.delayed_hoses:
            for side in ("fa", "fb"):
                deps.append(f"w * ({side}{k}k1_ + 2.0 * {side}{k}k2_ + 2.0 * {side}{k}k3_ + "
                            f"{side}{k}k4_)")
        pairs = [f"({deps[2 * m]}, {deps[2 * m + 1]})" for m in range(len(net.delayed_hoses))]
        w(f"return new, ({', '.join(pairs)},)")
    else:
        w("return new, None")
    w.indent(-1)

    # forces: the airspring forces alone, (p - p_a) A(x) (PneumaticNetwork._spring_pressures
    # and network._forces), what a master reads at most steps.
    w("def forces(y, x):")
    w.indent()
    p_atm = _lit(net.params.p_atm)
    _emit_spring_pressures(w, net, lambda i: f"y[{i}]", lambda i: f"x[{i}]")
    w("return [" + ", ".join(f"(p{i} - {p_atm}) * ({_lit(c[1])} * (1.0 + {_lit(c[6])} * x{i}))"
                             for i, c in enumerate(net._spring_consts)) + "]")
    w.indent(-1)
    w("return rates, substep, forces")
    return w.text()


def build_kernels(net):
    """The generated kernels of network ``net``: ``(rates, substep, forces)``.

    ``rates(y, x, dy, arrivals=None, guess=None)`` has the signature, results and work
    buffers of ``net.rates_reference``; ``substep(y, x0, v, off, h, arrivals, pj, dpj)`` does
    what ``PneumaticStepper._substep_reference`` does with ``rates_reference`` (updating the
    junction guesses ``pj``, ``dpj`` in place) and returns ``(new_y, departures)``;
    ``forces(y, x)`` is ``net.forces_reference(y, x)``, bit for bit.
    """
    source = rates_source(net)
    code = _CACHE.get(source)
    if code is None:
        code = _CACHE[source] = compile(source, f"<pneumaroll kernel {net.layout.name}>", "exec")
    # What inlined laws may use (math), and the laws themselves for the rare paths.
    namespace = dict(INLINE_GLOBALS, hose_flow_s=HOSE_LAW.function, ff=FLOW_FUNCTION_LAW.function)
    exec(code, namespace)
    return namespace["make"](
        net._p, net._pj, net._hq, net._sup, net._exh, net._S_in, net._S_out, net._sensed,
        net._dep, net._solve_junction, net._junction_plan, net._cap_valve_flows, net.springs)
