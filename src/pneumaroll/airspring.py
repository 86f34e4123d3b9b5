"""Rolling-lobe airspring (paper eqs 1-6, docs/model.md 2.1).

The state is the air mass ``m``.  Pressure then follows algebraically from the polytropic law,
so air-mass conservation is exact and the paper's eq (4) (with the sign its text demands:
inflow raises pressure) is implied rather than integrated:
``dp/dt = (n R T / V) mdot - (n p / V) dV/dt``.

Compression ``x`` (jounce) is positive.  All functions take plain floats: they sit in the
integrators' inner loop.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from .constants import R_AIR
from .inline import Law

AIRSPRING_VOLUME_LAW = Law("airspring_volume", ("x", "V_design", "A0", "half_k"), ("V",), """
    V = V_design - A0 * (x + half_k * x * x)
    """, doc="""Gas volume at compression ``x`` of a spring of volume ``V_design`` at design
    height, area ``A0 (1 + 2 half_k x)``: ``V_design - A0 (x + half_k x^2)``, the integral of
    ``-A(x) dx`` (which makes the spring conservative).""")
"""The airspring volume written once (:meth:`Airspring.volume`; inlined by the kernels)."""

POLYTROPIC_PRESSURE_LAW = Law("polytropic_pressure", ("m", "V", "p0", "rho0", "n"), ("p",), """
    p = p0 * (m / (rho0 * V)) ** n
    """, doc="""Absolute pressure of air mass ``m`` in volume ``V`` on the polytropic through
    ``(p0, rho0)`` with exponent ``n`` (eq 2).""")
"""The polytropic law written once (airsprings and volumes; inlined by the kernels)."""

COMPLIANT_PRESSURE_LAW = Law("compliant_pressure", ("m", "V_geometric", "p0", "rho0", "n", "C"),
                             ("p",), """
    p = polytropic_pressure(m, V_geometric, p0, rho0, n)
    for _it in range(50):
        V = V_geometric + C * (p - p0)
        p_new = polytropic_pressure(m, V, p0, rho0, n)
        if abs(p_new - p) <= 1e-12 * p:
            p = p_new
            break
        p = p_new
    """, uses=(POLYTROPIC_PRESSURE_LAW,), doc="""Absolute pressure of air mass ``m`` in a bag
    of geometric volume ``V_geometric`` that bulges with gauge pressure (paper eq 5 option):
    ``V = V_geometric + C (p - p0)``, ``p`` on the polytropic through ``(p0, rho0)``.  Solved by
    fixed-point steps from the rigid bag's pressure (the correction is small, ``C p0 / V0 << 1``
    for real bags) until a step changes ``p`` by at most ``1e-12 p``, 50 steps at most.""")
"""The compliant airspring's pressure written once (:meth:`Airspring.pressure`; inlined by
the kernels)."""

HEATED_PRESSURE_LAW = Law("heated_pressure", ("m", "V", "theta", "p0", "rho0", "T0", "n"), ("p",), """
    p = p0 * (theta / T0) * (m / (rho0 * V)) ** n
    """, doc="""Absolute pressure of air mass ``m`` in volume ``V`` whose potential temperature
    (its temperature brought back to the density ``rho0`` without heat) is ``theta``:
    ``p0 (theta / T0) (m / (rho0 V))^n``, the ideal gas with ``T = theta (rho / rho0)^(n - 1)``;
    the polytropic law of eq (2) while ``theta = T0``.""")
"""The airspring pressure of the heat model written once (inlined by the kernels)."""

AIRSPRING_HEAT_LAW = Law("airspring_heat", ("m", "V", "p", "theta", "inflow", "T_in", "T_wall",
                                            "conductance", "n", "R"), ("dtheta",), """
    T = p * V / (m * R)
    gain = (n - 1.0) * conductance * (T_wall - T)
    if inflow > 0.0:
        gain = gain + n * R * inflow * (T_in - T)
    dtheta = theta * gain / (m * R * T)
    """, doc="""Rate of the potential temperature ``theta`` of the air in a spring [K/s]: the
    energy balance ``d(m c_v T)/dt = c_p T_in mdot_in - c_p T mdot_out - p dV/dt + Q`` with
    ``T = theta (rho / rho0)^(n - 1)`` leaves ``m c_v (T / theta) dtheta/dt = c_p mdot_in
    (T_in - T) + Q``: the wall's heat ``Q = conductance (T_wall - T)`` and the inflow
    (the net ``inflow`` when positive, arriving at ``T_in``) change ``theta``; the volume
    change and the outflow do not (``c_v = R / (n - 1)``, ``c_p = n c_v``).""")
"""The airspring's energy balance written once (inlined by the kernels)."""

AIRSPRING_AREA_LAW = Law("airspring_area", ("x", "A0", "k"), ("A",), """
    A = A0 * (1.0 + k * x)
    """, doc="""Effective area at compression ``x`` of a spring of area ``A0`` at design height
    and area gradient ``k`` (the paper's area law, linear about design height).""")
"""The effective area written once (:meth:`Airspring.area`, the force law, the validity
check)."""

AIRSPRING_FORCE_LAW = Law("airspring_force", ("p", "p_atm", "x", "A0", "k"), ("F",), """
    A = airspring_area(x, A0, k)
    F = (p - p_atm) * A
    """, doc="""Force of the air on body (up) and axle (down), ``(p - p_atm) A(x)`` (eq 6).""",
    uses=(AIRSPRING_AREA_LAW,))
"""The air force written once (:meth:`Airspring.force`; inlined by the force kernels)."""


@dataclass(frozen=True)
class Airspring:
    """Geometry and reference state of one airspring.

    Parameters
    ----------
    A0 : float
        Effective area at design height [m2].
    k_area : float
        Area gradient [1/m]: ``A(x) = A0 (1 + k x)``.
    V0 : float
        Volume at design height [m3].
    p0 : float
        Reference (static) absolute pressure [Pa] at mass ``m0`` and volume ``V0 + dead_volume``.
    n : float
        Polytropic exponent.
    T0 : float
        Reference temperature [K].
    p_atm : float
        Atmospheric pressure [Pa]; the force acts on the gauge pressure.
    dead_volume : float
        Extra constant volume connected to the spring (half-hose volumes) [m3].
    radial_compliance : float
        Optional elastic volume change per unit gauge pressure [m3/Pa] (paper eq 5); 0 = off.
    """

    A0: float
    k_area: float
    V0: float
    p0: float
    n: float
    T0: float
    p_atm: float
    dead_volume: float = 0.0
    radial_compliance: float = 0.0

    @classmethod
    def from_params(cls, params, dead_volume=0.0, V0=None):
        """The airspring described by a :class:`~pneumaroll.parameters.PneumaticParams`
        (``V0``: its own volume at design height instead of the parameter's)."""
        return cls(A0=params.A0, k_area=params.k_area, V0=params.V0 if V0 is None else V0,
                   p0=params.p0, n=params.n,
                   T0=params.T0, p_atm=params.p_atm, dead_volume=dead_volume,
                   radial_compliance=params.radial_compliance)

    @property
    def rho0(self):
        """Reference density p0 / (R T0) [kg/m3]."""
        return self.p0 / (R_AIR * self.T0)

    @property
    def m0(self):
        """Static air mass at design height and static pressure [kg]."""
        return self.rho0 * (self.V0 + self.dead_volume)

    def area(self, x):
        """Effective area at compression ``x`` [m2]."""
        return AIRSPRING_AREA_LAW.function(x, self.A0, self.k_area)

    def volume(self, x):
        """Gas volume (spring plus dead volume) at compression ``x`` [m3].

        ``V0 - A0 (x + k x^2 / 2)`` is the integral of ``-A(x) dx``, which makes the spring
        conservative (its force is the gradient of its stored energy).
        """
        return AIRSPRING_VOLUME_LAW.function(x, self.V0 + self.dead_volume, self.A0,
                                             0.5 * self.k_area)

    def pressure(self, m, x):
        """Absolute pressure of air mass ``m`` at compression ``x`` (polytropic law, eq 2)."""
        V = self.volume(x)
        if self.radial_compliance == 0.0:
            return POLYTROPIC_PRESSURE_LAW.function(m, V, self.p0, self.rho0, self.n)
        return COMPLIANT_PRESSURE_LAW.function(m, V, self.p0, self.rho0, self.n,
                                               self.radial_compliance)

    def temperature(self, p):
        """Air temperature at pressure ``p`` along the polytropic (eq 3) [K]."""
        return self.T0 * (p / self.p0) ** ((self.n - 1.0) / self.n)

    def force(self, m, x):
        """Force on body (up) and axle (down), ``(p - p_a) A(x)`` (eq 6) [N]."""
        return AIRSPRING_FORCE_LAW.function(self.pressure(m, x), self.p_atm, x, self.A0,
                                            self.k_area)

    def small_signal_rate(self):
        """Linearised closed-spring rate ``n p0 A0^2 / V + (p0 - p_a) k A0`` [N/m]."""
        return (self.n * self.p0 * self.A0**2 / (self.V0 + self.dead_volume)
                + (self.p0 - self.p_atm) * self.k_area * self.A0)

    def stored_energy(self, m, x):
        """Work done on a closed spring (mass ``m``) from design height to ``x``, minus the
        static load's work: the spring's potential energy about static equilibrium [J]."""
        V0 = self.volume(0.0)
        V = self.volume(x)
        p_ref = self.pressure(m, 0.0)
        n = self.n
        if abs(n - 1.0) < 1e-12:
            work_gas = p_ref * V0 * math.log(V0 / V)
        else:
            work_gas = p_ref * V0**n * (V ** (1.0 - n) - V0 ** (1.0 - n)) / (n - 1.0)
        work_atm = self.p_atm * (V - V0)
        static = (p_ref - self.p_atm) * self.A0 * x
        return work_gas + work_atm - static

    def wall_area(self):
        """The air's wall area [m2] for the heat model: a cylinder of the effective area
        ``A0`` and of the height ``V0 / A0`` that holds the design volume, both ends included,
        ``2 A0 + 2 sqrt(pi A0) V0 / A0`` (0.295 m2 by default; assumed geometry)."""
        return 2.0 * self.A0 + 2.0 * math.sqrt(math.pi * self.A0) * self.V0 / self.A0

    def stroke_ok(self, x):
        """True while area and volume stay positive at compression ``x``."""
        return self.area(x) > 0.0 and self.volume(x) > 0.0
