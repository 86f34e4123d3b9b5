"""Numbers with units, checked for their dimension: ``-0.15`` (SI) or ``"-0.15 g"``, ``"3 in"``.

Every value a user writes (``--set``, scenario files, sweep specs) goes through
:func:`quantity` together with the SI unit the target expects (the unit the parameter
dataclasses carry in their field metadata, or the unit of a scenario field).  The conversion is
done by `pint <https://pint.readthedocs.io>`_; a value whose dimension does not match is refused
with one line that names the target, what was given and what is expected, with examples.

Two conventions on top of pint's units:

- ``g`` is the standard acceleration of gravity where an acceleration is expected (pint's ``g``
  is the gram, which is never what a vehicle input means).
- ``psig``, ``barg``, ``kPag`` (gauge) and ``psia``, ``bara``, ``kPaa`` (absolute) name the
  pressure reference explicitly: a gauge unit is accepted only by a gauge parameter (name ending
  in ``_gauge``), an absolute one only by an absolute pressure, so that ``p_atm = "14.7 psig"``
  cannot silently mean two atmospheres.  Plain ``psi``, ``bar``, ``Pa`` are accepted by both.

Every number must be finite and at most :data:`MAX_MAGNITUDE` in size (in SI units): ``nan``,
``inf`` and ``1e300`` are refused with the target named.  A unit is checked against a small
grammar before pint sees it (:func:`check_unit_text`): unit names, ``*``, ``.``, ``/``,
parentheses and integer powers of at most two digits, one power per factor, at most
:data:`MAX_UNIT_CHARS` characters; pint evaluates its unit strings as arithmetic, and
``kg**9**9**9`` would otherwise be computed for ever.
"""
from __future__ import annotations

import functools
import math
import re

from pneumaroll.errors import UserError

MAX_MAGNITUDE = 1e12
"""A value larger than this in SI units is refused as out of range (no model quantity comes
near: the largest, a stiffness, is about 1e7)."""
MAX_UNIT_CHARS = 64
_UNIT_TOKEN = re.compile(r"\s*(?:(?P<name>(?:[^\W\d]|[%°])+)(?P<suffix>\d{1,2})?(?!\d)|(?P<power>\*\*|\^)"
                         r"\s*(?P<exp>[+-]?\d{1,2})(?!\d)|(?P<op>[*/.])|(?P<paren>[()])|(?P<one>1))")
_NUMBER = re.compile(r"^\s*([+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)\s*(.*?)\s*$")
_GAUGE_UNITS = {"psig": "psi", "barg": "bar", "kpag": "kPa", "pag": "Pa"}
_ABSOLUTE_UNITS = {"psia": "psi", "bara": "bar", "kpaa": "kPa"}


def _dimension_table(text):
    """``[(name, (unit, ...)), ...]`` from the lines ``name: unit unit ...`` of ``text``."""
    rows = []
    for line in text.strip().splitlines():
        name, units = line.split(":")
        rows.append((name.strip(), tuple(units.split())))
    return rows


# Name and example units of each dimension the model uses (first unit: SI as written in the
# parameter tables).  Also the order in which a given dimension is named in messages.
DIMENSIONS = _dimension_table("""
    length:                m mm in
    area:                  m2 cm2 in2
    volume:                m3 L in3
    pressure:              Pa kPa psi
    time:                  s ms min
    frequency:             Hz 1/min
    acceleration:          m/s2 g
    velocity:              m/s km/h in/s
    force:                 N kN lbf
    mass:                  kg lb
    moment of inertia:     kg.m2 lb.in2
    stiffness:             N/m lbf/in
    damping:               N.s/m lbf.s/in
    roll stiffness:        N.m/rad N.m/deg
    temperature:           K degC degF
    heat transfer coefficient: W/(m2.K)
    compliance:            m3/Pa L/bar in3/psi
    inverse length:        1/m 1/in
    mass flow:             kg/s g/s
    dimensionless number:  1 %
""")


class QuantityError(UserError):
    """A value that is not a number, has an unknown unit or the wrong dimension."""


@functools.lru_cache(maxsize=1)
def registry():
    """The shared pint registry (created on first use: importing pint costs a fraction of a s)."""
    import pint
    return pint.UnitRegistry()


def pint_unit(text):
    """The pint spelling of a unit as the model writes it: ``m2`` -> ``m**2``, ``N.s/m`` ->
    ``N*s/m``, ``/in`` -> ``1/in``, ``1`` or ``""`` -> dimensionless."""
    text = text.strip()
    if text in ("", "1"):
        return "dimensionless"
    text = re.sub(r"(?<=[A-Za-z)])\.(?=[A-Za-z(])", "*", text)
    text = re.sub(r"(?<=[A-Za-z])(\d+)", r"**\1", text)
    if text.startswith("/"):
        text = "1" + text
    return text.replace("^", "**")


@functools.lru_cache(maxsize=256)
def _units(text):
    return registry().parse_units(pint_unit(text))


def _angle_power(units):
    """The power of radian in ``units`` (pint counts angles as dimensionless)."""
    return registry().Quantity(1, units).to_root_units().units._units.get("radian", 0)


def dimension_name(units):
    """A readable name of the dimension of pint ``units`` (``"pressure"``, ``"volume"``)."""
    dim = registry().Quantity(1, units).dimensionality
    if not dim and _angle_power(units) == 1:
        return "angle"
    for name, examples in DIMENSIONS:
        if _units(examples[0]).dimensionality == dim:
            return name
    return f"of dimension {dim}"


def _article(name):
    if name.startswith("of "):
        return name
    return ("an " if name[0] in "aeiou" else "a ") + name


def examples(si_unit, value=None):
    """``"0.0123 m3, 12.3 L, 750 in3"``: ``value`` [SI] written in units of its dimension."""
    ureg = registry()
    target = _units(si_unit)
    dim = ureg.Quantity(1, target).dimensionality
    value = 1.0 if value is None or value == 0 or isinstance(value, bool) else float(value)
    units = next((ex for _, ex in DIMENSIONS if _units(ex[0]).dimensionality == dim), (si_unit,))
    out = []
    for u in units:
        try:
            shown = ureg.Quantity(value, target).to(_units(_DISPLAY_ALIASES.get(u, u))).magnitude
        except Exception:  # noqa: BLE001 - an example unit that does not apply: skip it
            continue
        out.append(_short(shown) if u == "1" else f"{_short(shown)} {u}")
    return ", ".join(out)


_DISPLAY_ALIASES = {"g": "standard_gravity"}


def _short(number):
    """Three significant digits, without an exponent for everyday magnitudes."""
    text = f"{number:.3g}"
    return f"{number:.0f}" if "e+" in text and abs(number) < 1e7 else text


def _split(text, what):
    if len(text) > 200:
        raise QuantityError(f"{what}: {text[:40]!r}... is not a number with a unit (more than 200 "
                            "characters)")
    match = _NUMBER.match(text)
    if not match:
        raise QuantityError(f"{what}: {text!r} is not a number with a unit (e.g. '3 in', '-0.15 g')")
    return _finite(float(match.group(1)), what, text), match.group(2)


def _finite(number, what, shown=None):
    """``number`` unless it is NaN, infinite or beyond :data:`MAX_MAGNITUDE`."""
    shown = number if shown is None else shown
    if not math.isfinite(number):
        raise QuantityError(f"{what}: {shown!r} is not a finite number")
    if abs(number) > MAX_MAGNITUDE:
        raise QuantityError(f"{what}: {shown!r} is out of range (at most {MAX_MAGNITUDE:g} in SI "
                            "units)")
    return number


def check_unit_text(unit, what):
    """Refuse a unit string outside the grammar pint is given (see the module docstring)."""
    bad = QuantityError(f"{what}: {unit!r} is not a unit pneumaroll reads (unit names with "
                        "'*', '.', '/', parentheses and small integer powers, e.g. 'N.s/m', "
                        "'in**3', 'm2')")
    if len(unit) > MAX_UNIT_CHARS:
        raise bad
    depth, pos, last = 0, 0, None
    while pos < len(unit.rstrip()):
        match = _UNIT_TOKEN.match(unit, pos)
        if not match:
            raise bad
        kind = match.lastgroup if match.lastgroup != "suffix" else "name"
        if kind == "exp":
            kind = "power"
            if last not in ("name", "paren_close", "one"):
                raise bad  # a power of a power (9**9**9) or of nothing
        if kind == "paren":
            depth += 1 if match.group("paren") == "(" else -1
            if depth < 0 or depth > 3:
                raise bad
            kind = "paren_close" if match.group("paren") == ")" else "paren_open"
        last, pos = kind, match.end()
    if depth != 0:
        raise bad


def _reference_unit(unit, what, gauge):
    """Strip an explicit gauge/absolute suffix after checking it fits the target."""
    low = unit.lower()
    if low in _GAUGE_UNITS:
        if gauge is False:
            raise QuantityError(f"{what}: {unit!r} is a gauge pressure but {what.rsplit('.', 1)[-1]} "
                                "is absolute (write e.g. psi, psia, kPa)")
        return _GAUGE_UNITS[low]
    if low in _ABSOLUTE_UNITS:
        if gauge is True:
            raise QuantityError(f"{what}: {unit!r} is an absolute pressure but "
                                f"{what.rsplit('.', 1)[-1]} is a gauge pressure (write e.g. psi, psig, kPa)")
        return _ABSOLUTE_UNITS[low]
    return unit


def quantity(value, what="value", unit=None, default=None):
    """Convert a number or a ``"<number> <unit>"`` string to the SI unit ``unit``.

    Parameters
    ----------
    value : float or str
        A bare number (taken as SI) or a string with a unit.
    what : str
        The name of the target, for messages (``"pneumatics.V0"``).
    unit : str, optional
        The SI unit expected, as the parameter tables write it (``"m3"``, ``"N.s/m"``, ``"1"``).
        ``None``: any unit, converted to SI base units (for names whose unit is not known).
    default : float, optional
        A typical value [SI], shown in the examples of a refusal.

    Raises
    ------
    QuantityError
        Not a number, unknown unit, or a dimension that is not the expected one.
    """
    if isinstance(value, bool):
        raise QuantityError(f"{what}: expected a number, got {value!r}")
    if isinstance(value, (int, float)):
        try:
            return _finite(float(value), what, value)
        except OverflowError:  # an integer beyond any float
            raise QuantityError(f"{what}: {value!r} is out of range") from None
    if not isinstance(value, str):
        raise QuantityError(f"{what}: expected a number, got {value!r}")
    number, given = _split(value, what)
    if not given:
        return number
    check_unit_text(given, what)
    import pint
    ureg = registry()
    name = what.rsplit(".", 1)[-1]
    gauge = None
    if unit is not None and _units(unit).dimensionality == _units("Pa").dimensionality:
        gauge = name.endswith("_gauge")
    given = _reference_unit(given, what, gauge)
    if given == "g" and (unit is None or _units(unit).dimensionality == _units("m/s2").dimensionality):
        given = "standard_gravity"  # not the gram
    try:
        parsed = ureg.Quantity(number, ureg.parse_units(pint_unit(given)))
    except (pint.errors.UndefinedUnitError, pint.errors.DefinitionSyntaxError, AttributeError,
            TypeError, ValueError, KeyError, AssertionError, SyntaxError):
        raise QuantityError(f"{what}: unknown unit {given!r} in {value!r}") from None
    target = _units(unit) if unit is not None else parsed.to_base_units().units
    try:
        given_angle = _angle_power(parsed.units)
        if unit is not None and given_angle and given_angle != _angle_power(target):
            raise pint.errors.DimensionalityError(parsed.units, target)
        si = parsed.to(target).magnitude
    except pint.errors.DimensionalityError:
        expected = dimension_name(target)
        raise QuantityError(
            f"{what}: {value!r} is {_article(dimension_name(parsed.units))}; {name} is "
            f"{_article(expected)} (e.g. {examples(unit, default)})") from None
    except pint.errors.OffsetUnitCalculusError:
        raise QuantityError(f"{what}: {value!r} cannot be converted to {unit}") from None
    _finite(si, what, value)
    # 15 significant digits: "12.3 L" is 0.0123 m3, not pint's 0.012300000000000004.
    return float(f"{si:.15g}")
