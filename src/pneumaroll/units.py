"""Conversion factors between SI (used inside) and the paper's display units, and the one
table of display units (:data:`DISPLAY_UNITS`) that the interface tables, the FMUs'
``UnitDefinitions``, results, figures and ``pneumaroll params`` read.

Multiply a value in the named unit by the factor to get SI; divide an SI value by it to display.
"""
import math
from dataclasses import dataclass

from .constants import G

PSI = 6894.757293168361
"""One pound-force per square inch in Pa."""

INCH = 0.0254
"""One inch in m."""

LBF = 4.4482216152605
"""One pound-force in N."""

DEG = math.pi / 180.0
"""One degree in rad."""

IN2 = INCH**2
IN3 = INCH**3

POUND = 0.45359237
"""One pound (avoirdupois, mass) in kg, exact by definition."""


@dataclass(frozen=True)
class DisplayUnit:
    """A unit values are shown in: ``display = SI / factor + offset`` (``factor`` is the SI
    value of one display unit; only the Fahrenheit temperature has an offset)."""

    name: str
    factor: float
    offset: float = 0.0

    def from_si(self, value):
        """``value`` (SI, float or array) in this unit."""
        return value / self.factor + self.offset if self.offset else value / self.factor

    def to_si(self, value):
        """``value`` given in this unit, in SI."""
        return (value - self.offset) * self.factor if self.offset else value * self.factor


@dataclass(frozen=True)
class Unit:
    """One SI unit the model uses, with what every consumer needs of it.

    ``si`` is the unit as the tables write it (``N.m/rad``); ``dimension`` its name in messages
    (empty for a unit no user writes a value in: the output angle); ``base`` its exponents of
    the SI base units (FMI ``BaseUnit``); ``display`` the units it is shown in, the default
    first (FMI ``DisplayUnit``, figures, summaries); ``examples`` the other units a value of it
    is shown in when a message gives examples; ``likely`` the units a bare number of it was
    most likely meant in (pint spellings, tried for a plausible value)."""

    si: str
    dimension: str
    base: tuple = ()
    display: tuple = ()
    examples: tuple = ()
    likely: tuple = ()


_ = DisplayUnit
UNITS = (
    # The paper shows psi, in, lbf and deg; it gives no unit for air mass and flow, shown in
    # grams (an airspring holds about 85 g).  Row order is the order in which a dimension is
    # named in messages.
    Unit("m", "length", (("m", 1),), (_("in", INCH),), ("mm", "in"), ("mm", "cm", "in", "ft")),
    Unit("m2", "area", (("m", 2),), (_("in2", IN2),), ("cm2", "in2"), ("mm**2", "cm**2", "in**2")),
    Unit("m3", "volume", (("m", 3),), (_("in3", IN3),), ("L", "in3"), ("L", "cm**3", "in**3")),
    Unit("Pa", "pressure", (("kg", 1), ("m", -1), ("s", -2)), (_("psi", PSI),), ("kPa", "psi"),
         ("kPa", "psi", "bar", "MPa")),
    Unit("s", "time", (("s", 1),), (), ("ms", "min"), ("ms", "min")),
    Unit("Hz", "frequency", (("s", -1),), (), ("1/min",)),
    Unit("m/s2", "acceleration", (("m", 1), ("s", -2)), (_("g", G),), ("g",), ("g",)),
    Unit("m/s", "velocity", (("m", 1), ("s", -1)), (_("in/s", INCH), _("km/h", 1.0 / 3.6)),
         ("km/h", "in/s")),
    Unit("N", "force", (("kg", 1), ("m", 1), ("s", -2)), (_("lbf", LBF),), ("kN", "lbf"),
         ("kN", "lbf")),
    Unit("kg", "mass", (("kg", 1),), (_("lb", POUND), _("g", 1e-3)), ("lb",), ("t", "lb", "g")),
    Unit("kg.m2", "moment of inertia", (("kg", 1), ("m", 2)), (_("lbf.in.s2", LBF * INCH),),
         ("lb.in2",), ("lbf*in*s**2", "lb*in**2")),
    Unit("N/m", "stiffness", (("kg", 1), ("s", -2)), (_("lbf/in", LBF / INCH),), ("lbf/in",),
         ("kN/m", "N/mm", "lbf/in")),
    Unit("N.s/m", "damping", (("kg", 1), ("s", -1)), (_("lbf.s/in", LBF / INCH),), ("lbf.s/in",),
         ("kN*s/m", "lbf*s/in")),
    Unit("N.m/rad", "roll stiffness", (("kg", 1), ("m", 2), ("s", -2), ("rad", -1)),
         (_("lbf.in/deg", LBF * INCH / DEG),), ("N.m/deg",), ("kN*m/rad", "N*m/deg", "lbf*in/deg")),
    Unit("N.m", "moment", (("kg", 1), ("m", 2), ("s", -2)), (_("lbf.in", LBF * INCH),),
         ("kN.m", "lbf.in"), ("kN*m", "lbf*in")),
    Unit("K", "temperature", (("K", 1),), (_("degF", 1.0 / 1.8, -459.67),), ("degC", "degF"),
         ("degC", "degF")),
    Unit("W/(m2.K)", "heat transfer coefficient", (("kg", 1), ("s", -3), ("K", -1))),
    Unit("m3/Pa", "compliance", (("kg", -1), ("m", 4), ("s", 2)), (_("in3/psi", IN3 / PSI),),
         ("L/bar", "in3/psi"), ("L/bar", "in**3/psi")),
    Unit("1/m", "inverse length", (("m", -1),), (_("1/in", 1.0 / INCH),), ("1/in",),
         ("1/in", "1/mm")),
    Unit("kg/s", "mass flow", (("kg", 1), ("s", -1)), (_("g/s", 1e-3), _("lb/s", POUND)), ("g/s",)),
    Unit("1", "dimensionless number", (), (), ("%",)),
    Unit("rad", "", (("rad", 1),), (_("deg", DEG),)),
    # The yaw plane (docs/model.md 10): yaw rates, cornering stiffnesses and coefficients.
    Unit("rad/s", "angular velocity", (("rad", 1), ("s", -1)), (_("deg/s", DEG),), ("deg/s",),
         ("deg/s",)),
    Unit("N/rad", "cornering stiffness", (("kg", 1), ("m", 1), ("s", -2), ("rad", -1)),
         (_("lbf/deg", LBF / DEG),), ("kN/rad", "N/deg"), ("N/deg", "lbf/deg")),
    Unit("1/rad", "cornering coefficient", (("rad", -1),), (_("1/deg", 1.0 / DEG),), ("1/deg",),
         ("1/deg",)),
)
"""Every SI unit the model uses: the one unit table (display units, FMI unit definitions, the
units a user may write, the likely units of a bare number)."""
del _

UNIT_OF = {unit.si: unit for unit in UNITS}

DISPLAY_UNITS = {unit.si: unit.display for unit in UNITS if unit.display}
"""The display units of every SI unit the model uses (FMI ``DisplayUnit`` rows)."""


def display_unit(si, name=None):
    """The display unit ``name`` of SI unit ``si`` (its default when ``name`` is None), or
    None when ``si`` has none (dimensionless values, flags)."""
    shown = DISPLAY_UNITS.get(si, ())
    if name is None:
        return shown[0] if shown else None
    for unit in shown:
        if unit.name == name:
            return unit
    raise KeyError(f"{name!r} is not a display unit of {si!r} "
                   f"(one of {', '.join(u.name for u in shown) or 'none'})")
