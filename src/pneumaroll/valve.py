"""Leveling valve and check valve (MODEL.md 2.2).

A three-position, three-port proportional valve: port P (supply, from the tank through a check
valve), port A (to the airsprings), port T (exhaust to atmosphere).  Its arm senses the
compression ``x_s`` of one airspring: body low (``x_s`` above the dead band) opens P->A,
body high opens A->T, and nothing flows inside the dead band.
"""
from __future__ import annotations

from dataclasses import dataclass

from .orifice import orifice_flow


@dataclass(frozen=True)
class LevelingValveModel:
    """Opening law and orifice areas of one leveling valve.

    Parameters
    ----------
    dead_band : float
        Half-width of the neutral zone of the sensed compression [m].
    x_ramp : float
        Travel beyond the dead band to full opening [m].
    area_supply, area_exhaust : float
        Maximum effective areas of P->A and A->T [m2] (the paper reports non-symmetric flows).
    b, laminar_ratio : float
        Orifice critical and regularisation ratios.
    check_valve : bool
        A check valve between the tank and port P blocks flow from A back to the tank.
    """

    dead_band: float
    x_ramp: float
    area_supply: float
    area_exhaust: float
    b: float = 0.528
    laminar_ratio: float = 0.999
    check_valve: bool = True

    @classmethod
    def from_params(cls, params):
        return cls(dead_band=params.dead_band, x_ramp=params.x_ramp,
                   area_supply=params.valve_area_supply, area_exhaust=params.valve_area_exhaust,
                   b=params.critical_ratio, laminar_ratio=params.laminar_ratio)

    def openings(self, x_s):
        """Fractional openings ``(u_in, u_out)`` in [0, 1] for sensed compression ``x_s``."""
        if x_s > self.dead_band:
            return min((x_s - self.dead_band) / self.x_ramp, 1.0), 0.0
        if x_s < -self.dead_band:
            return 0.0, min((-x_s - self.dead_band) / self.x_ramp, 1.0)
        return 0.0, 0.0

    def flow_areas(self, x_s):
        """Effective areas ``(S_supply, S_exhaust)`` [m2] at sensed compression ``x_s``."""
        u_in, u_out = self.openings(x_s)
        return u_in * self.area_supply, u_out * self.area_exhaust

    def port_flows(self, x_s, p_A, T_A, p_supply, T_supply, p_exhaust, T_exhaust):
        """Mass flows ``(supply, exhaust)`` [kg/s]: supply is P->A (>= 0 with the check
        valve), exhaust is A->T (negative if the port is below atmosphere)."""
        S_in, S_out = self.flow_areas(x_s)
        q_in = orifice_flow(S_in, p_supply, T_supply, p_A, T_A, self.b, self.laminar_ratio) if S_in else 0.0
        if self.check_valve and q_in < 0.0:
            q_in = 0.0
        q_out = orifice_flow(S_out, p_A, T_A, p_exhaust, T_exhaust, self.b, self.laminar_ratio) if S_out else 0.0
        return q_in, q_out
