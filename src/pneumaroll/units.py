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


DISPLAY_UNITS = {
    # SI unit -> its display units, the default first. The paper shows psi, in, lbf and deg;
    # it gives no unit for air mass and flow, shown in grams (an airspring holds about 85 g).
    "Pa": (DisplayUnit("psi", PSI),),
    "m": (DisplayUnit("in", INCH),),
    "m/s": (DisplayUnit("in/s", INCH),),
    "m/s2": (DisplayUnit("g", G),),
    "N": (DisplayUnit("lbf", LBF),),
    "rad": (DisplayUnit("deg", DEG),),
    "m2": (DisplayUnit("in2", IN2),),
    "m3": (DisplayUnit("in3", IN3),),
    "1/m": (DisplayUnit("1/in", 1.0 / INCH),),
    "N/m": (DisplayUnit("lbf/in", LBF / INCH),),
    "N.s/m": (DisplayUnit("lbf.s/in", LBF / INCH),),
    "N.m/rad": (DisplayUnit("lbf.in/deg", LBF * INCH / DEG),),
    "kg": (DisplayUnit("lb", POUND), DisplayUnit("g", 1e-3)),
    "kg/s": (DisplayUnit("g/s", 1e-3), DisplayUnit("lb/s", POUND)),
    "kg.m2": (DisplayUnit("lbf.in.s2", LBF * INCH),),
    "m3/Pa": (DisplayUnit("in3/psi", IN3 / PSI),),
    "K": (DisplayUnit("degF", 1.0 / 1.8, -459.67),),
    "W/(m2.K)": (),  # the heat model's coefficient: the paper has none, shown in SI
}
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
