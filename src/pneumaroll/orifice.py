"""Compressible orifice flow (paper eqs 7-8, docs/model.md 2.2).

``mdot = C S p_u / sqrt(T_u) psi(r)`` with ``C = sqrt(gamma / R) (2/(gamma+1))^((gamma+1)/(2(gamma-1)))``
and ``r = p_d / p_u``.  ``psi = 1`` when choked (``r <= b``) and
``sqrt(1 - ((r - b)/(1 - b))^2)`` above (the paper prints ``p_d`` where the ratio belongs).
That law has an infinite slope at ``r = 1``; above ``laminar_ratio`` it is replaced by the
straight line to zero that meets it there, which keeps the flow continuous and the ODE
non-stiff.  The flow reverses with the pressure difference.
"""
from __future__ import annotations

import math

from .constants import GAMMA, R_AIR
from .inline import Law

FLOW_CONSTANT = math.sqrt(GAMMA / R_AIR) * (2.0 / (GAMMA + 1.0)) ** (
    (GAMMA + 1.0) / (2.0 * (GAMMA - 1.0)))
"""``C`` above, 0.0404 sqrt(K) s/m for air."""


def flow_function(r, b=0.528, laminar_ratio=0.999):
    """Dimensionless flow ``psi(r)`` for pressure ratio ``0 <= r <= 1``."""
    return flow_function_and_slope(r, b, laminar_ratio)[0]


FLOW_FUNCTION_LAW = Law("flow_function_and_slope", ("r", "b", "laminar_ratio"), ("psi", "dpsi"), """
    if r <= b:
        psi = 1.0
        dpsi = 0.0
    elif r <= laminar_ratio:
        s = (r - b) / (1.0 - b)
        psi = math.sqrt(1.0 - s * s)
        dpsi = -s / ((1.0 - b) * psi)
    else:
        s = (laminar_ratio - b) / (1.0 - b)
        dpsi = -math.sqrt(1.0 - s * s) / (1.0 - laminar_ratio)
        psi = -dpsi * (1.0 - r)
    """, doc="""``(psi(r), dpsi/dr)`` for ``0 <= r <= 1`` (the slope feeds the junction solver's
    Newton iteration; it is 0 when choked and finite on the laminar segment).""",
    defaults={"b": 0.528, "laminar_ratio": 0.999})
"""The flow function written once (:class:`pneumaroll.inline.Law`):
:func:`flow_function_and_slope` is its function, the generated network kernels inline it."""

flow_function_and_slope = FLOW_FUNCTION_LAW.function


def orifice_flow(area, p1, T1, p2, T2, b=0.528, laminar_ratio=0.999):
    """Mass flow from side 1 to side 2 through an orifice of effective area ``area`` [kg/s].

    Negative when ``p2 > p1`` (air flows from 2 to 1, with side 2's temperature upstream).
    """
    if area <= 0.0 or p1 == p2:
        return 0.0
    if p1 > p2:
        return area * FLOW_CONSTANT * p1 / math.sqrt(T1) * flow_function(p2 / p1, b, laminar_ratio)
    return -area * FLOW_CONSTANT * p2 / math.sqrt(T2) * flow_function(p1 / p2, b, laminar_ratio)
