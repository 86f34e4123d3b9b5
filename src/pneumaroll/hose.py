"""Pipes and hoses (paper eqs 9-11, docs/model.md 2.3).

Pressure loss ``dp = f (L/D) rho u^2 / 2`` with ``f = 64/Re`` (laminar) or Blasius
``f = 0.316 Re^-0.25`` (turbulent, hydraulically smooth).  Both laws are solved for the flow
explicitly given ``dp``, so no iteration is needed.  Between the two laws (the laminar solution
would have ``Re > 2300`` but the Blasius one ``Re < 2300``) the friction factor jumps; there
the flow is held at ``Re = 2300``, which keeps the flow a continuous, non-decreasing function
of ``dp`` (the junction solver and the integrators need that).  Density is taken at the mean
of the end pressures and the reference temperature, so that ``rho dp`` is ``(p1^2 - p2^2) /
(2 R T)`` and both laws are functions of ``s = p1^2 - p2^2`` alone (:func:`hose_flow_s`, the
one kernel that the network's inner loop and :func:`hose_flow` share; it also gives the slope
the junction solver's Newton iteration needs).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from .constants import MU_AIR, R_AIR, SPEED_OF_SOUND, T_REF
from .inline import Law

RE_CRITICAL = 2300.0


def hose_coefficients(length, diameter, T=T_REF, mu=MU_AIR):
    """Constants of the hose law written in ``s = p1**2 - p2**2`` (see :func:`hose_flow_s`).

    With the density at the mean pressure, ``rho dp = s / (2 R T)``; both friction laws then
    depend on ``s`` alone: laminar ``q = k_lam s``, Blasius ``q = k_turb |s|**(4/7)``.

    Returns
    -------
    tuple of float
        ``(k_lam, q_crit, k_turb)``: laminar coefficient [kg/(s Pa^2)], mass
        flow at ``Re = 2300`` [kg/s] and turbulent coefficient.
    """
    area = 0.25 * math.pi * diameter * diameter
    half_rho = 0.5 / (R_AIR * T)  # rho per unit of (p1 + p2)
    k_lam = half_rho * area * diameter * diameter / (32.0 * mu * length)
    # Mass flow at Re = 2300 is area * Re * mu / D whatever the density: the plateau.
    q_crit = area * RE_CRITICAL * mu / diameter
    c_turb = diameter**1.25 / (0.158 * length * mu**0.25)
    k_turb = area * (half_rho * c_turb) ** (4.0 / 7.0)
    return k_lam, q_crit, k_turb


HOSE_LAW = Law("hose_flow_s", ("s", "k_lam", "q_crit", "k_turb"), ("q", "slope"), """
    a = s if s > 0.0 else -s
    q = k_lam * a
    if q <= q_crit:
        slope = k_lam
    else:
        q = k_turb * a ** (4.0 / 7.0)
        if q > q_crit:
            slope = (4.0 / 7.0) * q / a
        else:
            q = q_crit
            slope = 0.0
    if s < 0.0:
        q = -q
    """, doc="""Mass flow from end 1 to end 2 for ``s = (p1 + p2) (p1 - p2)`` and the constants of
    :func:`hose_coefficients`, with its slope ``dq/ds``: ``(q, dq_ds)``.

    The laminar solution applies while its Reynolds number stays below 2300, i.e. while
    ``k_lam |s| <= q_crit``; beyond, Blasius, held at the ``Re = 2300`` plateau where its
    solution would fall below it (continuous and non-decreasing in ``s``).
    """)
"""The hose law written once (:class:`pneumaroll.inline.Law`): :func:`hose_flow_s` is its
function, the generated network kernels inline its statements."""

hose_flow_s = HOSE_LAW.function

HOSE_BETWEEN_LAW = Law("hose_flow_between", ("p_a", "p_b", "k_lam", "q_crit", "k_turb"), ("q",), """
    if p_a != p_b:
        q, slope = hose_flow_s((p_a + p_b) * (p_a - p_b), k_lam, q_crit, k_turb)
    else:
        q = 0.0
    """, uses=(HOSE_LAW,), doc="""Mass flow from end a at ``p_a`` to end b at ``p_b`` of a hose
    with the constants of :func:`hose_coefficients` [kg/s].""")
"""A hose between two known pressures, written once (hose_flow and the kernels)."""


def hose_flow(p1, p2, length, diameter, T=T_REF, mu=MU_AIR):
    """Mass flow from end 1 to end 2 of a hose driven by ``p1 - p2`` [kg/s]."""
    return HOSE_BETWEEN_LAW.function(p1, p2, *hose_coefficients(length, diameter, T, mu))


def pressure_drop(mdot, p_mean, length, diameter, T=T_REF, mu=MU_AIR):
    """Darcy-Weisbach pressure drop for a mass flow (the inverse law, for checks) [Pa]."""
    rho = p_mean / (R_AIR * T)
    u = abs(mdot) / (rho * 0.25 * math.pi * diameter**2)
    Re = rho * u * diameter / mu
    f = 64.0 / Re if Re < RE_CRITICAL else 0.316 * Re**-0.25
    return math.copysign(f * length / diameter * rho * u * u / 2.0, mdot)


@dataclass(frozen=True)
class HoseGeometry:
    """Length and inner diameter of one hose, with its derived volume and delay."""

    length: float
    diameter: float

    @property
    def volume(self):
        """Internal volume [m3]."""
        return 0.25 * math.pi * self.diameter**2 * self.length

    @property
    def delay(self):
        """Transport delay of the outlet flow behind the inlet, ``L / c`` (eq 9) [s]."""
        return self.length / SPEED_OF_SOUND

    def coefficients(self, T=T_REF):
        """``(k_lam, q_crit, k_turb)`` of :func:`hose_coefficients` for this hose."""
        return hose_coefficients(self.length, self.diameter, T)
