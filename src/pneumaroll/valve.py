"""Leveling valve and check valve (docs/model.md 2.2).

A three-position, three-port proportional valve: port P (supply, from the tank through a check
valve), port A (to the airsprings), port T (exhaust to atmosphere).  Its arm senses the
compression ``x_s`` of one airspring: body low (``x_s`` above the dead band) opens P->A,
body high opens A->T, and nothing flows inside the dead band.
"""
from __future__ import annotations

from dataclasses import dataclass

from .inline import Law
from .orifice import FLOW_FUNCTION_LAW, orifice_flow

VALVE_AREAS_LAW = Law("valve_flow_areas", ("x_s", "dead_band", "x_ramp", "area_supply",
                                           "area_exhaust"), ("s_in", "s_out"), """
    if x_s > dead_band:
        s_in = min((x_s - dead_band) / x_ramp, 1.0) * area_supply
        s_out = 0.0
    elif x_s < -dead_band:
        s_in = 0.0
        s_out = min((-x_s - dead_band) / x_ramp, 1.0) * area_exhaust
    else:
        s_in = 0.0
        s_out = 0.0
    """, doc="""Effective areas ``(S_supply, S_exhaust)`` [m2] of a leveling valve at sensed
    compression ``x_s``: closed inside the dead band, opening linearly over ``x_ramp``
    beyond it (body low opens the supply, body high the exhaust).""")
"""The valve opening law written once: :meth:`LevelingValveModel.flow_areas` calls it, the
generated kernels inline it."""

SUPPLY_FLOW_LAW = Law("supply_flow_and_slope", ("p", "area", "ck", "p_supply", "b",
                                                "laminar_ratio", "check_valve"), ("q", "slope"), """
    q = 0.0
    slope = 0.0
    if area:
        if p < p_supply:
            psi, dpsi = flow_function_and_slope(p / p_supply, b, laminar_ratio)
            q, slope = area * ck * p_supply * psi, area * ck * dpsi
        elif p > p_supply and not check_valve:
            psi, dpsi = flow_function_and_slope(p_supply / p, b, laminar_ratio)
            q = -area * ck * p * psi
            slope = -area * ck * (psi - (p_supply / p) * dpsi)
    """, uses=(FLOW_FUNCTION_LAW,), doc="""Supply flow P->A [kg/s] into a port at pressure ``p``
    through ``area`` from the tank at ``p_supply`` (air at the reference temperature: ``ck``
    is ``C / sqrt(T0)``), and its slope ``dq/dp``; reversed only without a check valve.""")
"""Port flow from the tank written once (the junction solve's supply term)."""

EXHAUST_FLOW_LAW = Law("exhaust_flow_and_slope", ("p", "area", "ck", "p_exhaust", "b",
                                                  "laminar_ratio"), ("q", "slope"), """
    q = 0.0
    slope = 0.0
    if area:
        if p > p_exhaust:
            r = p_exhaust / p
            psi, dpsi = flow_function_and_slope(r, b, laminar_ratio)
            q, slope = area * ck * p * psi, area * ck * (psi - r * dpsi)
        elif p < p_exhaust:
            psi, dpsi = flow_function_and_slope(p / p_exhaust, b, laminar_ratio)
            q, slope = -area * ck * p_exhaust * psi, -area * ck * dpsi
    """, uses=(FLOW_FUNCTION_LAW,), doc="""Exhaust flow A->T [kg/s] out of a port at pressure ``p``
    through ``area`` to the atmosphere at ``p_exhaust``, and its slope ``dq/dp``.""")
"""Port flow to the atmosphere written once (the junction solve's exhaust term)."""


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
        return VALVE_AREAS_LAW.function(x_s, self.dead_band, self.x_ramp, 1.0, 1.0)

    def flow_areas(self, x_s):
        """Effective areas ``(S_supply, S_exhaust)`` [m2] at sensed compression ``x_s``
        (:data:`VALVE_AREAS_LAW`)."""
        return VALVE_AREAS_LAW.function(x_s, self.dead_band, self.x_ramp, self.area_supply,
                                        self.area_exhaust)

    def port_flows(self, x_s, p_A, T_A, p_supply, T_supply, p_exhaust, T_exhaust):
        """Mass flows ``(supply, exhaust)`` [kg/s]: supply is P->A (>= 0 with the check
        valve), exhaust is A->T (negative if the port is below atmosphere)."""
        S_in, S_out = self.flow_areas(x_s)
        q_in = orifice_flow(S_in, p_supply, T_supply, p_A, T_A, self.b, self.laminar_ratio) if S_in else 0.0
        if self.check_valve and q_in < 0.0:
            q_in = 0.0
        q_out = orifice_flow(S_out, p_A, T_A, p_exhaust, T_exhaust, self.b, self.laminar_ratio) if S_out else 0.0
        return q_in, q_out
