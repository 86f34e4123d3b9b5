"""A value a user gives, checked against the plausible range of what it sets.

Every parameter of the physics' tables with a dimension has a plausible range
(:class:`pneumaroll.parameters.Plausible`, listed by ``pneumaroll params``), and so do the
truck inputs a scenario drives (:data:`.scenarios.INPUT_PLAUSIBLE`).  A value outside it is
refused in one line, with or without a unit: the range is physical plausibility, not a
property of bare numbers.  A bare number (taken as SI) outside it is most often a number in
another unit, so its refusal suggests the usual unit of the same dimension that puts it inside
(``pneumatics.dead_band = 4 m is outside 0-200 mm; did you mean 4 mm?``): of those that do,
the one nearest the parameter's default on a log scale (without a default: the range's
middle on a log scale, or a tenth of its top for a range from 0).
"""
from __future__ import annotations

import functools
import logging
import math

from pneumaroll.units import UNITS

from .quantities import QuantityError, _NUMBER, _short, _units, dimension_name, pint_unit, quantity, registry

SUGGESTED_UNITS = {unit.dimension: unit.likely for unit in UNITS if unit.likely}
"""Units tried, per dimension, for a bare number (each unit's ``likely`` in the one unit table,
:data:`pneumaroll.units.UNITS`)."""


class ImplausibleValue(QuantityError):
    """A value outside the plausible range of what it sets; names the range and a likely unit."""


def is_bare(value):
    """Whether ``value`` is a number without a unit (a number, or a string of one)."""
    if isinstance(value, bool):
        return False
    if isinstance(value, (int, float)):
        return True
    match = _NUMBER.match(value) if isinstance(value, str) else None
    return bool(match) and not match.group(2)


def _inside(value, plausible):
    return plausible.low <= value <= plausible.high


def _in_unit(si_value, si_unit, unit):
    """``si_value`` [``si_unit``] in ``unit`` (a pint spelling or the tables' own)."""
    ureg = registry()
    return ureg.Quantity(si_value, _units(si_unit)).to(ureg.parse_units(pint_unit(unit))).magnitude


def range_text(plausible, si_unit):
    """``"0-200 mm"``, ``"-2 to 2 g"``: the range in its own unit."""
    unit = "standard_gravity" if plausible.unit == "g" else plausible.unit
    low, high = (_in_unit(v, si_unit, unit) for v in (plausible.low, plausible.high))
    joined = f"{_short(low)} to {_short(high)}" if low < 0 else f"{_short(low)}-{_short(high)}"
    return f"{joined} {plausible.unit}"


def _typical(plausible, default=None):
    """The value a guess is compared with: the default, else the range's middle on a log
    scale, else (a range from 0) a tenth of its top."""
    if default:
        return abs(default)
    if plausible.low > 0:
        return math.sqrt(plausible.low * plausible.high)
    return max(abs(plausible.low), abs(plausible.high)) / 10


def likely_unit(number, si_unit, plausible, default=None, what="value"):
    """The unit of :data:`SUGGESTED_UNITS` in which ``number`` lands inside ``plausible``
    (nearest ``default`` on a log scale), or None."""
    if number == 0:
        return None
    reference = _typical(plausible, default)
    fits = []
    for unit in SUGGESTED_UNITS.get(dimension_name(_units(si_unit)), ()):
        try:
            si = quantity(f"{number!r} {unit}", what, si_unit)
        except QuantityError:
            continue
        if _inside(si, plausible) and si:
            fits.append((abs(math.log(abs(si) / reference)) if reference else 0.0, unit))
    return min(fits)[1].replace("**", "^") if fits else None


def check_plausible(what, si_value, si_unit, plausible, given=None, default=None):
    """Raise :class:`ImplausibleValue` when ``si_value`` [``si_unit``] lies outside
    ``plausible`` (None: no range).  ``given`` is the value as the user wrote it: a bare
    number gets the likely unit suggested."""
    if plausible is None or isinstance(si_value, bool) or _inside(si_value, plausible):
        return si_value
    shown_range = range_text(plausible, si_unit)
    name = str(what)
    if given is None or is_bare(given):
        unit = likely_unit(si_value, si_unit, plausible, default, name)
        hint = (f"; did you mean {si_value:g} {unit}?" if unit
                else f" ({plausible.why})")
        raise ImplausibleValue(f"{name} = {si_value:g} {si_unit} is outside "
                               f"{shown_range}{hint}")
    raise ImplausibleValue(f"{name} = {given!r} ({_short(si_value)} {si_unit}) is outside "
                           f"{shown_range} ({plausible.why})")


@functools.lru_cache(maxsize=256)
def note_once(logger, message):
    """Log ``message`` as a warning of ``logger``, once per process (a note about a value is
    worth one line, not one per sweep case that reads it)."""
    logging.getLogger(logger).warning(message)
