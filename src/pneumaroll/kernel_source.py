"""The source of a network plan's kernels: ``rates``, the RK4 sub-step and the airspring outputs
written out as Python for one :class:`~pneumaroll.plan.NetworkPlan`.

Nodes, hoses and valves are unrolled, intermediates kept in local variables, and every law
inlined from its one definition (:class:`pneumaroll.inline.Law`).  Parameter values are not in
the source: the module's ``make(K, ...)`` receives them as a mapping and each kernel starts by
unpacking the ones it uses into fast locals, together with the expressions of parameters alone
that constant folding computed when they were literals (:class:`_Hoist`).  The junction
pressures are solved in the generated code too (the junction solve is a law as well,
:data:`pneumaroll.junction.SOLVE_JUNCTION_LAW`, inlined with each junction's flows).  How the
source becomes running code is :mod:`pneumaroll.kernel`'s.
"""
from __future__ import annotations

import ast
import math
import pprint
import textwrap

from .airspring import (AIRSPRING_FORCE_LAW, AIRSPRING_HEAT_LAW, AIRSPRING_VOLUME_LAW,
                        COMPLIANT_PRESSURE_LAW, HEATED_PRESSURE_LAW, POLYTROPIC_PRESSURE_LAW)
from .end_stops import END_STOP_LAW
from .hose import HOSE_BETWEEN_LAW, HOSE_LAW
from .inline import GLOBALS as INLINE_GLOBALS
from .junction import (JUNCTION_ATOL, JUNCTION_HOSE_LAW, JUNCTION_MAX_ITER, JUNCTION_RTOL,
                       SOLVE_JUNCTION_LAW)
from .orifice import FLOW_FUNCTION_LAW
from .plan import NodeKind, Source
from .valve import EXHAUST_FLOW_LAW, SUPPLY_FLOW_LAW, VALVE_AREAS_LAW


def _lit(value):
    """Exact Python literal of a structural number (a sign, a tolerance), parenthesised when
    negative so that ``**`` and unary minus bind as they would on a variable."""
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"cannot inline {value!r}")
    text = repr(value)
    return f"({text})" if text.startswith("-") else text


class _Writer:
    """Indented source lines, and the parameter names (``K_...``) they use."""

    def __init__(self, depth=0):
        self.lines = []
        self.depth = depth
        self.used = set()

    def __call__(self, line):
        self.lines.append("    " * self.depth + line)

    def indent(self, n=1):
        self.depth += n

    def k(self, name):
        """The local that holds parameter ``name`` (:mod:`pneumaroll.kernel_constants`)."""
        self.used.add(name)
        return f"K_{name}"


# ------------------------------------------------------------------------ laws
LAWS = (HOSE_LAW, FLOW_FUNCTION_LAW, HOSE_BETWEEN_LAW, JUNCTION_HOSE_LAW, VALVE_AREAS_LAW,
        SUPPLY_FLOW_LAW, EXHAUST_FLOW_LAW, AIRSPRING_VOLUME_LAW, POLYTROPIC_PRESSURE_LAW,
        AIRSPRING_FORCE_LAW, END_STOP_LAW, HEATED_PRESSURE_LAW, AIRSPRING_HEAT_LAW,
        COMPLIANT_PRESSURE_LAW)
"""The laws the kernels inline."""


def law_namespace():
    """The globals a kernel module needs: what the laws' statements use (``math``) and, for
    reading, each law's function by its name."""
    return dict(INLINE_GLOBALS, **{law.name: law.function for law in LAWS})


def _law(w, law, args, results):
    """``results = law(args)``: the law's statements inlined (a call costs about what a law
    does; the code is compiled once per plan)."""
    law.inline(w, args, results, prefix=f"_{law.name[:2]}_")


def _hose_args(w, k):
    return {"k_lam": w.k(f"hose_laminar{k}"), "q_crit": w.k(f"hose_plateau_flow{k}"),
            "k_turb": w.k(f"hose_turbulent{k}")}


# ------------------------------------------------------------------------ junctions
def _emit_terms(w, plan, junction, pv, n, pressure, sums):
    """The junction's flows at the pressure ``pv``: ``q{n}_0, ...``, slopes ``t{n}_0, ...``
    and into the names ``sums`` their sum, its slope and their magnitudes' sum.  Returns the
    list of (flow, slope) names.  The laws are inlined in every evaluation (the rarer ones
    too: the code is compiled once per plan, and a call costs about what the law does)."""
    ck, PT, PA = w.k("orifice_constant"), w.k("p_tank"), w.k("p_atm")
    orifice = {"ck": ck, "b": w.k("critical_ratio"), "laminar_ratio": w.k("laminar_ratio")}
    terms = []
    for t, jh in enumerate(junction.hoses):
        q, s = f"q{n}_{t}", f"t{n}_{t}"
        _law(w, JUNCTION_HOSE_LAW, {"p": pv, "p_other": pressure(plan.pressure_slot(jh.other)),
                                    **_hose_args(w, jh.hose)}, {"q": q, "slope": s})
        terms.append((q, s))
    for v in junction.valves:
        t = len(terms)
        q, s = f"q{n}_{t}", f"t{n}_{t}"
        _law(w, SUPPLY_FLOW_LAW, {"p": pv, "area": f"si{v}", "p_supply": PT,
                                  "check_valve": repr(plan.check_valve), **orifice},
             {"q": q, "slope": s})
        terms.append((q, s))
        q, s = f"q{n}_{t + 1}", f"t{n}_{t + 1}"
        _law(w, EXHAUST_FLOW_LAW, {"p": pv, "area": f"so{v}", "p_exhaust": PA, **orifice},
             {"q": q, "slope": s})
        w(f"{q} = -{q}")  # exhaust counts as an inflow of -q
        w(f"{s} = -{s}")
        terms.append((q, s))
    f, df, size = sums
    w(f"{f} = 0.0 + {' + '.join(q for q, _ in terms)}")
    w(f"{df} = 0.0 + {' + '.join(s for _, s in terms)}")
    w(f"{size} = 0.0 + " + " + ".join(f"({q} if {q} > 0.0 else -{q})" for q, _ in terms))
    return terms


def _emit_finish(w, junction, terms, step, buffers):
    """A junction's flows once solved: each moved by the local ``step`` along
    their slopes, the residual put onto the largest, stored as hose flows ``h{k}`` and valve
    supply and exhaust ``s{v}`` / ``e{v}``."""
    n_hoses = len(junction.hoses)
    w(f"if {step}:")
    for q, s in terms:
        w(f"    {q} = {q} + {s} * {step}")
    w(f"res = 0.0 + {' + '.join(q for q, _ in terms)}")  # round-off left by the correction
    w("big = -1.0")
    w("where = -1")
    for t, (q, _) in enumerate(terms):
        w(f"a = {q} if {q} >= 0.0 else -{q}")
        w("if a > big:" if t < n_hoses else f"if a > big and {q} != 0.0:")
        w("    big = a")
        w(f"    where = {t}")
    w("if res != 0.0 and where >= 0:")
    for t, (q, _) in enumerate(terms):
        w(f"    {'if' if t == 0 else 'elif'} where == {t}:")
        w(f"        {q} -= res")
    for t, jh in enumerate(junction.hoses):
        k = jh.hose
        w(f"h{k} = {terms[t][0]} * {_lit(jh.sign)}")
        if buffers:
            w(f"HQ[{k}] = h{k}")
    t = n_hoses
    for v in junction.valves:
        w(f"s{v} = {terms[t][0]}")
        w(f"e{v} = -{terms[t + 1][0]}")
        if buffers:
            w(f"SUP[{v}] = s{v}")
            w(f"EXH[{v}] = e{v}")
        t += 2


def _emit_ends(w, plan, junction, pressure, ends):
    """``ends``: the pressures the junction connects to (hoses' other ends, open valves'
    sources), which bracket its own."""
    w(f"{ends} = [" + ", ".join(pressure(plan.pressure_slot(jh.other))
                                for jh in junction.hoses) + "]")
    for v in junction.valves:
        w(f"if si{v}:")
        w(f"    {ends}.append({w.k('p_tank')})")
        w(f"if so{v}:")
        w(f"    {ends}.append({w.k('p_atm')})")


def _emit_laminar_sums(w, junction, ends, sums):
    """``num, den``: ``sum k_lam po^2`` and ``sum k_lam`` over the junction's hoses (its
    start point where every valve is closed)."""
    num, den = sums
    w(f"{num} = 0.0")
    w(f"{den} = 0.0")
    for t, jh in enumerate(junction.hoses):
        kl = w.k(f"hose_laminar{jh.hose}")
        w(f"{num} += {kl} * {ends}[{t}] * {ends}[{t}]")
        w(f"{den} += {kl}")


def _junction_pieces(w, plan, junction, pressure, buffers):
    """The pieces of :data:`~pneumaroll.junction.SOLVE_JUNCTION_LAW` for ``junction``, each
    writing its statements (the flows' sets of names are numbered as the law numbers them)."""
    sets = {}

    def piece(emit):
        def expand(args, targets):
            sub = _Writer()
            sub.used = w.used  # the parameters the pieces read are the kernel's
            emit(sub, [ast.unparse(arg) for arg in args], targets)
            return ast.parse("\n".join(sub.lines)).body
        return expand

    def flows(sub, args, targets):
        p, n = args
        sets[n] = _emit_terms(sub, plan, junction, p, n, pressure, targets)

    def settle(sub, args, targets):
        n, step = args
        _emit_finish(sub, junction, sets[n], step, buffers)

    def reuse(sub, args, targets):
        m, n = args
        sets[n] = [(f"q{n}_{t}", f"t{n}_{t}") for t in range(len(sets[m]))]
        for (q1, t1), (q2, t2) in zip(sets[m], sets[n]):
            sub(f"{q2} = {q1}")
            sub(f"{t2} = {t1}")

    return {"flows": piece(flows), "settle": piece(settle), "reuse": piece(reuse),
            "bracket": piece(lambda sub, args, targets: _emit_ends(
                sub, plan, junction, pressure, targets[0])),
            "laminar_sums": piece(lambda sub, args, targets: _emit_laminar_sums(
                sub, junction, args[0], targets))}


def _emit_junction(w, plan, junction, pressure, buffers):
    """Junction ``j``'s pressure into ``pjv{j}`` and its flows into ``h{k}``, ``s{v}``,
    ``e{v}``, from the guess in ``g{j}`` (None or a float): the solve of
    :data:`~pneumaroll.junction.SOLVE_JUNCTION_LAW` inlined with this junction's pieces."""
    j = junction.index
    args = {"g": f"g{j}", "p_empty": w.k("p_atm"), "rtol": _lit(JUNCTION_RTOL),
            "atol": _lit(JUNCTION_ATOL), "max_iter": repr(JUNCTION_MAX_ITER),
            **_junction_pieces(w, plan, junction, pressure, buffers)}
    _law(w, SOLVE_JUNCTION_LAW, args, {"pj": f"pjv{j}"})
    if buffers:
        w(f"PJ[{j}] = pjv{j}")


# ------------------------------------------------------------------------ one evaluation
def _sensed(valve, xv):
    """The compression a valve's arm senses: its airspring's, or the mean of a pair's
    (``0.5 * (a + b)``: exactly ``a`` when both are equal)."""
    if len(valve.sensors) == 1:
        return xv(valve.sensors[0])
    a, b = valve.sensors
    return f"0.5 * ({xv(a)} + {xv(b)})"


def _emit_spring_pressures(w, plan, yv, xv):
    """Locals ``x{i}`` (compression) and ``p{i}`` (pressure) of the four airsprings (the
    expressions of :meth:`pneumaroll.airspring.Airspring.pressure`)."""
    for i in range(4):
        w(f"x{i} = {xv(i)}")
        _law(w, AIRSPRING_VOLUME_LAW, {"x": f"x{i}", "V_design": w.k(f"spring_volume{i}"),
                                       "A0": w.k(f"spring_area{i}"),
                                       "half_k": w.k(f"half_area_gradient{i}")},
             {"V": f"V{i}"})
        if plan.compliant_springs:
            _law(w, COMPLIANT_PRESSURE_LAW, {"m": yv(i), "V_geometric": f"V{i}",
                                             "p0": w.k(f"p_ref{i}"), "rho0": w.k(f"rho_ref{i}"),
                                             "n": w.k(f"polytropic_n{i}"),
                                             "C": w.k(f"radial_compliance{i}")},
                 {"p": f"p{i}"})
            continue
        if plan.has_heat:
            _law(w, HEATED_PRESSURE_LAW, {"m": yv(i), "V": f"V{i}", "theta": yv(plan.i_heat + i),
                                          "p0": w.k(f"p_ref{i}"), "rho0": w.k(f"rho_ref{i}"),
                                          "T0": w.k("T_ref"), "n": w.k(f"polytropic_n{i}")},
                 {"p": f"p{i}"})
            continue
        _law(w, POLYTROPIC_PRESSURE_LAW, {"m": yv(i), "V": f"V{i}", "p0": w.k(f"p_ref{i}"),
                                          "rho0": w.k(f"rho_ref{i}"),
                                          "n": w.k(f"polytropic_n{i}")},
             {"p": f"p{i}"})


def _emit_rates(w, plan, yv, xv, out, buffers):
    """Write the statements of one ``rates`` evaluation.

    ``yv(i)`` / ``xv(i)`` give the expressions of state ``i`` and compression ``i``; the junction
    guesses are in the locals ``g0, g1, ...`` (``None`` or a float).  The derivatives end up in
    the locals ``{out}0, {out}1, ...`` (state order), junction pressures in ``pjv0, ...`` and,
    per delayed hose ``k``, the departures in ``fa{k}{out}`` / ``fb{k}{out}``.  With
    ``buffers`` the pressures, openings and flows are also stored into the work lists (for
    ``evaluate``).
    """
    n_cap = plan.n_cap

    def pressure(slot):
        """Expression of entry ``slot`` of the pressure list (nodes, then sources)."""
        if slot < n_cap:
            return f"p{slot}"
        return w.k("p_tank") if slot - n_cap == Source.TANK else w.k("p_atm")

    _emit_spring_pressures(w, plan, yv, xv)
    for i in range(4, n_cap):
        _law(w, POLYTROPIC_PRESSURE_LAW, {"m": yv(i), "V": w.k(f"volume{i}"), "p0": w.k("p_ref0"),
                                          "rho0": w.k("rho_ref0"), "n": w.k("polytropic_n0")},
             {"p": f"p{i}"})
    _emit_valve_openings(w, plan, yv, xv)
    # The work lists are read by evaluate() (with buffers) and by the flow of a valve on a
    # capacitive node.
    if buffers or plan.cap_valves:
        _emit_store(w, plan)
    for junction in plan.junctions:
        _emit_junction(w, plan, junction, pressure, buffers)
    for i in plan.cap_valves:
        w(f"s{i}, e{i} = cap_valve_flows({i}, P)")
        w(f"SUP[{i}] = s{i}")
        w(f"EXH[{i}] = e{i}")
    _emit_balances(w, plan, yv, xv, out, buffers, pressure)


def _emit_valve_openings(w, plan, yv, xv):
    """Each valve's sensed compression ``xs{i}`` and its openings ``si{i}`` / ``so{i}``
    (LevelingValveModel.openings times the areas), each valve its own values."""
    for valve in plan.valves:
        i = valve.index
        sensed = yv(plan.i_lag + i) if plan.has_lag else _sensed(valve, xv)
        w(f"xs{i} = {sensed}")
        _law(w, VALVE_AREAS_LAW, {"x_s": f"xs{i}", "dead_band": w.k(f"dead_band{i}"),
                                  "x_ramp": w.k(f"x_ramp{i}"),
                                  "area_supply": w.k(f"area_supply{i}"),
                                  "area_exhaust": w.k(f"area_exhaust{i}")},
             {"s_in": f"si{i}", "s_out": f"so{i}"})


def _emit_store(w, plan):
    """The pressures, arm positions and openings into the work lists."""
    for i in range(plan.n_cap):
        w(f"P[{i}] = p{i}")
    for i in range(plan.n_valves):
        w(f"SENSED[{i}] = xs{i}")
        w(f"SIN[{i}] = si{i}")
        w(f"SOUT[{i}] = so{i}")


def _emit_balances(w, plan, yv, xv, out, buffers, pressure):
    """The node balances into ``{out}0, ...``: valve flows, hoses between capacitive nodes,
    hoses at junctions and sources, delayed arrivals, the spools' lag, tank and vent."""
    # The valve sums are written as sum() of a float list adds, ((0.0 + a) + b) + ..., and
    # the integer 0 for no valves.
    n_cap, n_v = plan.n_cap, plan.n_valves
    w("tank = " + ("0.0 + " + " + ".join(f"s{v}" for v in range(n_v)) if n_v else "0"))
    w("vent = " + ("0.0 + " + " + ".join(f"e{v}" for v in range(n_v)) if n_v else "0"))
    d = [f"{out}{i}" for i in range(plan.n_state)]
    for i in range(n_cap):
        w(f"{d[i]} = 0.0")
    for i in plan.cap_valves:
        w(f"{d[plan.valves[i].port.index]} += s{i} - e{i}")
    for hose in plan.cap_hoses:
        _emit_cap_hose(w, hose, d, out, buffers)
    for k, i, sign in plan.junction_cap_ends:
        w(f"{d[i]} += {_lit(sign)} * h{k}")
    for hose in plan.source_hoses:
        _emit_source_hose(w, plan, hose, d, buffers, pressure)
    if n_cap:
        w("if arrivals is not None:")
        for i in range(n_cap):
            w(f"    {d[i]} += arrivals[{i}]")
    if plan.has_lag:
        for valve in plan.valves:
            i = plan.i_lag + valve.index
            w(f"{d[i]} = ({_sensed(valve, xv)} - {yv(i)}) / {w.k(f'tau_valve{valve.index}')}")
    if plan.has_heat:
        for i in range(4):
            _law(w, AIRSPRING_HEAT_LAW, {
                "m": yv(i), "V": f"V{i}", "p": f"p{i}", "theta": yv(plan.i_heat + i),
                "inflow": d[i], "T_in": w.k("T_ref"), "T_wall": w.k("T_wall"),
                "conductance": w.k(f"wall_conductance{i}"), "n": w.k(f"polytropic_n{i}"),
                "R": w.k("gas_constant")}, {"dtheta": d[plan.i_heat + i]})
    w(f"{d[plan.i_tank]} = tank")
    w(f"{d[plan.i_vent]} = vent")


def _emit_cap_hose(w, hose, d, out, buffers):
    """A hose between two capacitive nodes: its flow ``h{k}`` out of ``a`` into ``b``; a
    delayed one's departures instead where the integrator carries the air in transit."""
    k, ia, ib = hose.index, hose.a.index, hose.b.index
    _law(w, HOSE_BETWEEN_LAW, {"p_a": f"p{ia}", "p_b": f"p{ib}", **_hose_args(w, k)},
         {"q": f"h{k}"})
    if buffers:
        w(f"HQ[{k}] = h{k}")
    if hose.delayed:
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


def _emit_source_hose(w, plan, hose, d, buffers, pressure):
    """A hose at a source (tank or atmosphere): its flow (solved with the junction where one
    end is a junction) into the node balances and the tank and vent totals."""
    cap, junction, source = NodeKind.CAPACITIVE, NodeKind.JUNCTION, NodeKind.SOURCE
    k, a, b = hose.index, hose.a, hose.b
    if a.kind != junction and b.kind != junction:
        _law(w, HOSE_BETWEEN_LAW, {"p_a": pressure(plan.pressure_slot(a)),
                                   "p_b": pressure(plan.pressure_slot(b)),
                                   **_hose_args(w, k)}, {"q": f"h{k}"})
        if buffers:
            w(f"HQ[{k}] = h{k}")
    if a.kind == cap:
        w(f"{d[a.index]} -= h{k}")
    elif a.kind == source:
        w(f"tank += h{k}" if a.index == Source.TANK else f"vent -= h{k}")
    if b.kind == cap:
        w(f"{d[b.index]} += h{k}")
    elif b.kind == source:
        w(f"tank -= h{k}" if b.index == Source.TANK else f"vent += h{k}")


# ------------------------------------------------------------------------ the module
class _Hoist(ast.NodeTransformer):
    """Replace each largest arithmetic expression of parameters alone (``1.0 - K_b``,
    ``-K_db``) by a name ``C_<n>``, computed once per network instead of once per
    evaluation: what constant folding did when parameters were literals.  The expression is
    evaluated with the same operations on the same values, so the bits do not change."""

    def __init__(self):
        self.hoisted = {}  # ast.dump of the expression -> (name, expression tree)

    def _hoist(self, node):
        if not (_is_parameter_expression(node) and _mentions_parameter(node)):
            return self.generic_visit(node)
        key = ast.dump(node)
        if key not in self.hoisted:
            self.hoisted[key] = (f"C_{len(self.hoisted)}", node)
        return ast.copy_location(ast.Name(self.hoisted[key][0], ast.Load()), node)

    visit_BinOp = visit_UnaryOp = _hoist


def _is_parameter_expression(node):
    if isinstance(node, ast.Constant):
        return isinstance(node.value, float | int) and not isinstance(node.value, bool)
    if isinstance(node, ast.Name):
        return node.id.startswith("K_")
    if isinstance(node, ast.BinOp):
        return _is_parameter_expression(node.left) and _is_parameter_expression(node.right)
    if isinstance(node, ast.UnaryOp):
        return isinstance(node.op, ast.USub) and _is_parameter_expression(node.operand)
    return False


def _mentions_parameter(node):
    return any(isinstance(n, ast.Name) and n.id.startswith("K_") for n in ast.walk(node))


class _FromMapping(ast.NodeTransformer):
    """``K_name`` -> ``K['name']``: a hoisted expression as ``make`` evaluates it."""

    def visit_Name(self, node):
        if node.id.startswith("K_"):
            return ast.Subscript(ast.Name("K", ast.Load()), ast.Constant(node.id[2:]), ast.Load())
        return node


def function_parts(emit):
    """The syntax tree of the body that ``emit(writer)`` writes, with the expressions of
    parameters alone hoisted (:class:`_Hoist`), the names of the parameters and hoisted
    expressions it reads (in the order ``make`` unpacks them) and, by name, the expression of
    each in the mapping ``K`` (source text).  The one tree both the Python module and the C
    kernels (:mod:`pneumaroll.kernel_c`) are written from."""
    body = _Writer()
    emit(body)
    tree = ast.parse("\n".join(body.lines))
    hoist = _Hoist()
    tree = hoist.visit(tree)
    values = {f"K_{n}": f"K[{n!r}]" for n in body.used}
    values.update({name: ast.unparse(_FromMapping().visit(expr))
                   for name, expr in hoist.hoisted.values()})
    used = {n.id for n in ast.walk(tree) if isinstance(n, ast.Name) and n.id in values}
    used = sorted(used, key=lambda n: (n[0], int(n[2:]) if n[0] == "C" else 0, n))
    return tree, used, values


def _function(out, signature, emit):
    """Write ``def signature:`` into ``out``: the unpacking of the parameters (and of the
    expressions of parameters alone, see :class:`_Hoist`) the body uses into fast locals,
    then the body that ``emit(writer)`` writes."""
    tree, used, values = function_parts(emit)
    name = signature.split("(", 1)[0]
    if used:
        out(f"    k_{name} = (")
        for line in textwrap.wrap(" ".join(f"{values[n]}," for n in used), 88):
            out(f"        {line}")
        out("    )")
    out(f"    def {signature}:")
    if used:
        out("        (")
        for line in textwrap.wrap(" ".join(f"{n}," for n in used), 84):
            out(f"            {line}")
        out(f"        ) = k_{name}")
    out.lines.extend(textwrap.indent(ast.unparse(tree), " " * 8).split("\n"))


def _rates_body(plan, buffers=True):
    """``rates``; without ``buffers`` the derivatives alone (the compiled ``pr_rates`` of
    :mod:`pneumaroll.kernel_c`, for the monolithic reference)."""
    def emit(w):
        for j in range(len(plan.junctions)):
            w(f"g{j} = None if guess is None else guess[{j}]")
        _emit_rates(w, plan, lambda i: f"y[{i}]", lambda i: f"x[{i}]", "d", buffers=buffers)
        for i in range(plan.n_state):
            w(f"dy[{i}] = d{i}")
    return emit


def _substep_body(plan):
    """The four classical RK4 stages of one sub-step with everything in local variables
    (junction guesses extrapolated linearly in time); returns the new state and,
    per delayed hose, the air that left each end.  Argument names must not clash with the
    evaluation's locals (``s0`` is valve 0's supply)."""
    n, nj = plan.n_state, len(plan.junctions)

    def emit(w):
        for i in range(n):
            w(f"y{i} = y[{i}]")
        for i in range(4):
            w(f"a{i} = x0[{i}]")
            w(f"v{i} = v[{i}]")
            w(f"ja{i} = 0.5 * acc[{i}]")
        w("hh = 0.5 * h")
        w("s_mid = off + hh")
        w("s_end = off + h")
        stages = (("off", None, None), ("s_mid", "hh", 1), ("s_mid", "hh", 2), ("s_end", "h", 3))
        for stage, (s, c, base) in enumerate(stages, start=1):
            # Junction guesses, linear in time.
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
                w(f"c{i} = a{i} + v{i} * {s} + ja{i} * {s} * {s}")
            if base is None:
                yv = lambda i: f"y{i}"  # noqa: E731
            else:
                for i in range(n):
                    w(f"z{i} = y{i} + {c} * k{base}_{i}")
                yv = lambda i: f"z{i}"  # noqa: E731
            _emit_rates(w, plan, yv, lambda i: f"c{i}", f"k{stage}_", buffers=False)
        w("w = h / 6.0")
        w("new = [" + ", ".join(f"y{i} + w * (k1_{i} + 2.0 * k2_{i} + 2.0 * k3_{i} + k4_{i})"
                                for i in range(n)) + "]")
        if plan.delayed_hoses:
            w("if arrivals is None:")
            w("    return new, None")
            pairs = []
            for k in plan.delayed_hoses:
                a, b = (f"w * ({side}{k}k1_ + 2.0 * {side}{k}k2_ + 2.0 * {side}{k}k3_ + "
                        f"{side}{k}k4_)" for side in ("fa", "fb"))
                pairs.append(f"({a}, {b})")
            w(f"return new, ({', '.join(pairs)},)")
        else:
            w("return new, None")
    return emit


def _airsprings_body(plan, with_pressures):
    """The airspring forces ``(p - p_a) A(x)`` plus the end stops' at the compression rates
    ``v`` (None: at rest; and the four pressures): what a master reads at most steps, without
    a junction solve."""
    def emit(w):
        _emit_spring_pressures(w, plan, lambda i: f"y[{i}]", lambda i: f"x[{i}]")
        for i in range(4):
            w(f"vs{i} = 0.0 if v is None else v[{i}]")
            _law(w, END_STOP_LAW, {"x": f"x{i}", "v": f"vs{i}", "x_jounce": w.k("stroke_jounce"),
                                   "x_rebound": w.k("stroke_rebound"),
                                   "c_jounce": w.k("bump_stop_progression"),
                                   "c_rebound": w.k("rebound_limit_progression"),
                                   "b_jounce": w.k("bump_stop_damping_progression"),
                                   "b_rebound": w.k("rebound_limit_damping_progression")},
                 {"F": f"fs{i}"})
            _law(w, AIRSPRING_FORCE_LAW, {"p": f"p{i}", "p_atm": w.k("p_atm"), "x": f"x{i}",
                                          "A0": w.k(f"spring_area{i}"),
                                          "k": w.k(f"area_gradient{i}")},
                 {"F": f"fair{i}"})
        forces = [f"fair{i} + fs{i}" for i in range(4)]
        if with_pressures:
            forces += [f"p{i}" for i in range(4)]
        w("return [" + ", ".join(forces) + "]")
    return emit


def kernel_functions(plan):
    """``(signature, emit)`` of each kernel of ``plan``, in the order ``make`` returns them."""
    return (("rates(y, x, dy, arrivals=None, guess=None)", _rates_body(plan)),
            ("substep(y, x0, v, acc, off, h, arrivals, pj, dpj)", _substep_body(plan)),
            ("forces(y, x, v=None)", _airsprings_body(plan, False)),
            ("airsprings(y, x, v=None)", _airsprings_body(plan, True)))


def derivatives_function(plan):
    """``(signature, emit)`` of ``rates`` without the work lists' stores: the derivatives
    alone, what the compiled kernel offers the monolithic reference."""
    return "derivatives(y, x, dy, arrivals, guess)", _rates_body(plan, buffers=False)


def kernel_source(plan):
    """Python source of the kernel module of ``plan``: a function ``make(K, P, PJ, HQ, SUP,
    EXH, SIN, SOUT, SENSED, DEP, cap_valve_flows, springs)`` that returns the kernels
    bound to the parameter values ``K`` and the work lists (see :func:`build_kernels`)."""
    out = _Writer()
    # The docstring is a string literal written by repr(): a layout name reaches the code only
    # escaped, whatever it holds (quotes, newlines, backslashes) and whichever way it came.
    out(repr(f"Generated kernels of the pneumatic layout {plan.layout!r} "
             "(pneumaroll.kernel_source; do not edit)."))
    out("PLAN = " + pprint.pformat(plan, width=95).replace("\n", "\n       "))
    out("")
    out("")
    out("def make(K, P, PJ, HQ, SUP, EXH, SIN, SOUT, SENSED, DEP, cap_valve_flows, springs):")
    for k in plan.delayed_hoses:
        out(f"    dep{k} = DEP[{k}]")
    for signature, emit in kernel_functions(plan):
        _function(out, signature, emit)
    out("    return rates, substep, forces, airsprings")
    return "\n".join(out.lines) + "\n"
