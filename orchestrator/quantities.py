"""Numbers with units in scenario files: ``-0.15`` (SI) or ``"-0.15 g"``, ``"3 in"``."""
from __future__ import annotations

from pneumaroll.units import DEG, INCH, LBF, PSI
from pneumaroll.errors import UserError

UNITS = {
    "": 1.0, "m": 1.0, "mm": 1e-3, "cm": 1e-2, "in": INCH, "s": 1.0, "ms": 1e-3,
    "g": 9.80665, "m/s2": 1.0, "m/s^2": 1.0, "Pa": 1.0, "kPa": 1e3, "bar": 1e5, "psi": PSI,
    "N": 1.0, "lbf": LBF, "rad": 1.0, "deg": DEG, "Hz": 1.0, "m3": 1.0, "L": 1e-3,
    "in3": INCH**3, "m2": 1.0, "in2": INCH**2, "kg": 1.0,
}


class QuantityError(UserError):
    """A value with an unknown unit or that is not a number."""


def quantity(value, what="value"):
    """Convert a number or ``"<number> <unit>"`` string to SI."""
    if isinstance(value, bool):
        raise QuantityError(f"{what}: expected a number, got {value!r}")
    if isinstance(value, (int, float)):
        return float(value)
    if isinstance(value, str):
        parts = value.strip().split(None, 1)
        try:
            number = float(parts[0])
        except (ValueError, IndexError):
            raise QuantityError(f"{what}: {value!r} is not a number with a unit") from None
        unit = parts[1].strip() if len(parts) > 1 else ""
        if unit not in UNITS:
            raise QuantityError(f"{what}: unknown unit {unit!r} (known: {', '.join(u for u in UNITS if u)})")
        return number * UNITS[unit]
    raise QuantityError(f"{what}: expected a number, got {value!r}")
