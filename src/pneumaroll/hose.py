"""Pipes and hoses (paper eqs 9-11, MODEL.md 2.3).

Pressure loss ``dp = f (L/D) rho u^2 / 2`` with ``f = 64/Re`` (laminar) or Blasius
``f = 0.316 Re^-0.25`` (turbulent, hydraulically smooth).  Both laws are solved for the flow
explicitly given ``dp``, so no iteration is needed.  Between the two laws (the laminar solution
would have ``Re > 2300`` but the Blasius one ``Re < 2300``) the friction factor jumps; there
the flow is held at ``Re = 2300``, which keeps the flow a continuous, non-decreasing function
of ``dp`` (the junction solver and the integrators need that).  Density is taken at the mean
of the end pressures and the reference temperature.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from .constants import MU_AIR, R_AIR, SPEED_OF_SOUND

RE_CRITICAL = 2300.0


def hose_flow(p1, p2, length, diameter, T=293.15, mu=MU_AIR):
    """Mass flow from end 1 to end 2 of a hose driven by ``p1 - p2`` [kg/s]."""
    dp = p1 - p2
    if dp == 0.0:
        return 0.0
    adp = abs(dp)
    rho = 0.5 * (p1 + p2) / (R_AIR * T)
    area = 0.25 * math.pi * diameter * diameter
    u = adp * diameter * diameter / (32.0 * mu * length)
    q = rho * area * u
    if rho * u * diameter / mu > RE_CRITICAL:
        u_turbulent = (adp * diameter**1.25 / (0.158 * length * rho**0.75 * mu**0.25)) ** (1.0 / 1.75)
        # Mass flow at Re = 2300 is area * Re * mu / D whatever the density: the plateau.
        q = max(rho * area * u_turbulent, area * RE_CRITICAL * mu / diameter)
    return q if dp > 0.0 else -q


def pressure_drop(mdot, p_mean, length, diameter, T=293.15, mu=MU_AIR):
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

    def flow(self, p1, p2, T=293.15):
        return hose_flow(p1, p2, self.length, self.diameter, T)
