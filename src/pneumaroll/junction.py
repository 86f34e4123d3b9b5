"""Tolerances of the junction pressure solve (docs/model.md section 3).

A junction holds no air, so its pressure is the root of its flow balance.  The solve (a
safeguarded Newton iteration generated into the kernels, see
:func:`pneumaroll.kernel_source._emit_junction`) stops by these numbers.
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
