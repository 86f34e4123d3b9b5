"""The junction pressure solve and its tolerances (docs/model.md section 3).

A junction holds no air, so its pressure is the root of its flow balance.  The solve is a law
written once (:data:`SOLVE_JUNCTION_LAW`, a safeguarded Newton iteration) and inlined into the
kernels like the component laws; its pieces (the junction's flows, one term per hose and valve,
and what becomes of them) are the kernel generator's (:mod:`pneumaroll.kernel_source`).  It
stops by the tolerances below.
"""
from .hose import HOSE_LAW
from .inline import Law

JUNCTION_HOSE_LAW = Law("junction_hose_flow", ("p", "p_other", "k_lam", "q_crit", "k_turb"),
                        ("q", "slope"), """
    if p_other != p:
        q, slope = hose_flow_s((p_other + p) * (p_other - p), k_lam, q_crit, k_turb)
        slope *= -2.0 * p
    else:
        q = 0.0
        slope = -2.0 * p * k_lam
    """, uses=(HOSE_LAW,), doc="""Inflow into a junction at pressure ``p`` through a hose from
    ``p_other`` [kg/s] and its slope ``dq/dp`` (the laminar one where the ends are equal).""")
"""A junction's hose term written once (inlined by the kernels)."""

JUNCTION_RTOL = 1e-4
"""A junction's Newton iteration stops once its next step would change the junction's flows
by less than this fraction of their magnitude; the flows are then moved to the Newton point
along their slopes, which leaves a relative flow error of order ``JUNCTION_RTOL**2``
(about 1e-8)."""

JUNCTION_ATOL = 1e-3
"""... or once that step is below this many pascals: the flows' error after the slope
correction is then of order ``k_lam * step^2``, below 1e-15 kg/s (the relative test alone would
ask for a far smaller step where the hose pressure drops are tiny)."""

JUNCTION_MAX_ITER = 100
"""Iterations at most (bisection steps included); never reached in practice."""

SOLVE_JUNCTION_LAW = Law(
    "solve_junction",
    ("g", "p_empty", "flows", "settle", "reuse", "bracket", "laminar_sums",
     "rtol", "atol", "max_iter"), ("pj",), """
    done = False
    fst = False
    if g is not None and g > 0.0:
        f1, df1, size1 = flows(g, 1)
        fst = True
        if df1 < 0.0 and (abs(f1) <= rtol * size1 or abs(f1) <= -atol * df1):
            st = f1 / -df1
            settle(1, st)
            pj = g - f1 / df1
            done = True
    if not done:
        ends = bracket()
        if not ends:
            pd = p_empty
        else:
            lo = min(ends)
            hi = max(ends)
            pd = lo
        if not ends or hi - lo <= 1e-13 * hi:
            f3, df3, size3 = flows(pd, 3)
            st = 0.0
            settle(3, st)
            pj = pd
            done = True
        if not done:
            if g is not None and lo < g < hi:
                pv = g
            else:
                fst = False
                num, den = laminar_sums(ends)
                pv = math.sqrt(num / den) if den > 0.0 else 0.5 * (lo + hi)
                if not lo < pv < hi:
                    pv = 0.5 * (lo + hi)
            a_br, b_br, fa_br, fb_br = lo, hi, None, None
            f2, side, step = 0.0, 0, 0.0
            for _it in range(max_iter):
                if fst:
                    f2, df2, size2 = f1, df1, size1
                    reuse(1, 2)
                    fst = False
                else:
                    f2, df2, size2 = flows(pv, 2)
                if f2 > 0.0:
                    a_br, fa_br = pv, f2
                    if side > 0 and fb_br is not None:
                        fb_br *= 0.5
                    side = 1
                elif f2 < 0.0:
                    b_br, fb_br = pv, f2
                    if side < 0 and fa_br is not None:
                        fa_br *= 0.5
                    side = -1
                else:
                    break
                if df2 < 0.0:
                    step = -f2 / df2
                    if abs(f2) <= rtol * size2 or abs(step) <= atol:
                        pv += step
                        break
                    if a_br < pv + step < b_br:
                        pv += step
                        step = 0.0
                        continue
                    step = 0.0
                if b_br - a_br <= 1e-13 * b_br:
                    break
                if fa_br is None:
                    pv = a_br
                elif fb_br is None:
                    pv = b_br
                else:
                    pv = (a_br * fb_br - b_br * fa_br) / (fb_br - fa_br)
                    if not a_br < pv < b_br:
                        pv = 0.5 * (a_br + b_br)
            settle(2, step)
            pj = pv
    """, pieces=("flows", "settle", "reuse", "bracket", "laminar_sums"),
    defaults={"rtol": JUNCTION_RTOL, "atol": JUNCTION_ATOL, "max_iter": JUNCTION_MAX_ITER},
    doc="""The pressure ``pj`` of a junction whose flows balance, from the guess ``g`` (None
    or a pressure; the previous stage's solution carried forward, where nearly every solve
    ends after one evaluation).

    The pieces are the junction's: ``flows(p, n)`` evaluates its flows at ``p`` as set ``n``
    and returns their sum, the sum's slope ``d/dp`` and the sum of their magnitudes;
    ``settle(n, step)`` moves set ``n`` by ``step`` along their slopes and puts the residual
    onto the largest flow, so that the junction stores exactly nothing (the flows it
    delivers); ``reuse(m, n)`` makes set ``m`` set ``n``; ``bracket()`` gives the pressures
    the junction connects to (the hoses' other ends, the open valves' sources), empty when
    every valve is closed and there is no hose (the junction then sits at ``p_empty``);
    ``laminar_sums(ends)`` gives ``sum k_lam po^2`` and ``sum k_lam`` over the hoses.

    Safeguarded Newton: the bracket ``[lo, hi]`` (the lowest and highest end pressure)
    shrinks with the sign of every evaluation; a step that leaves it, or a flat spot (a
    choked valve and hoses on the Re = 2300 plateau), is replaced by an Illinois-weighted
    regula falsi step.  It starts at the guess inside the bracket, else at the closed-valve
    laminar balance ``sum k_lam (po^2 - p^2) = 0``.  Once the next step is below ``rtol`` of
    the flows (or ``atol`` pascals) the flows are settled at the Newton point.""")
"""The junction solve written once: inlined into the kernels with the junction's pieces."""
