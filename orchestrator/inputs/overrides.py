"""Parameter overrides by dotted name: ``truck.r_phi``, ``pneumatics.V0``.

Names are checked against the physics' parameter tables (for our own FMUs) with the closest
valid name suggested.  The truck's static airspring load ``F0`` follows the pneumatics'
``p0_gauge * A0`` unless set explicitly, so that a changed airspring pressure or area still
starts from a consistent static state.
"""
from __future__ import annotations


from pneumaroll.naming import did_you_mean
from pneumaroll.parameters import ParameterError, PneumaticParams, TruckParams

from .quantities import quantity

PREFIXES = {"truck": TruckParams, "pneumatics": PneumaticParams}


def _value(name, value, cls, dotted=None):
    default, unit = next((f[1], f[2]) for f in cls.table() if f[0] == name)
    if isinstance(default, bool):
        if isinstance(value, str):
            low = value.strip().lower()
            if low in ("true", "1", "yes", "on"):
                return True
            if low in ("false", "0", "no", "off"):
                return False
            raise ParameterError(f"{name}: expected true or false, got {value!r}")
        return bool(value)
    return quantity(value, dotted or name, unit, default)


def unit_of(dotted):
    """``(SI unit, default)`` of a parameter by dotted name; ``(None, None)`` if unknown."""
    prefix, _, name = str(dotted).partition(".")
    cls = PREFIXES.get(prefix)
    for row in (cls.table() if cls else []):
        if row[0] == name:
            return row[2], row[1]
    return None, None


def split_overrides(overrides, check=True):
    """``{"truck.r_phi": 1.1, ...}`` -> ``({"r_phi": 1.1}, {...pneumatics...})`` in SI.

    ``check`` is True (check both sides' names against the physics' tables), False, or a set
    of the prefixes to check (a swapped-in FMU's names are checked by the FMU instead)."""
    truck, pneu = {}, {}
    for dotted, value in overrides.items():
        prefix, _, name = str(dotted).partition(".")
        if prefix not in PREFIXES or not name:
            hint = did_you_mean(prefix, PREFIXES, f"'{{}}.{name}'") if name else ""
            raise ParameterError(f"parameter {dotted!r} must start with 'truck.' or 'pneumatics.'{hint}")
        cls = PREFIXES[prefix]
        checked = check if isinstance(check, bool) else prefix in check
        if checked and name in cls.NOT_PARAMETERS:
            raise ParameterError(f"{dotted!r} is not a parameter: {cls.NOT_PARAMETERS[name]}")
        if checked and name not in cls.names():
            hint = did_you_mean(name, cls.names(), f"'{prefix}.{{}}'")
            raise ParameterError(f"unknown parameter {dotted!r}{hint}")
        target = truck if prefix == "truck" else pneu
        if name in cls.names():
            target[name] = _value(name, value, cls, str(dotted))
        else:  # a parameter of a swapped-in FMU: numbers (with units) or booleans as given
            target[name] = value if isinstance(value, bool) else quantity(value, str(dotted))
    return truck, pneu


def resolve(layout_name, overrides, own_truck=True, own_pneumatics=True, layout=None):
    """Validated parameter objects and the FMU start values for one run (the pneumatics'
    defaults those of ``layout``, a Layout, when given: a layout file's own ``[defaults]``).

    Returns
    -------
    truck_params : TruckParams
    pneumatic_params : PneumaticParams
    truck_start, pneumatic_start : dict
        What to set in the FMUs: the overrides, plus the derived ``F0``.
    """
    checked = {p for p, own in (("truck", own_truck), ("pneumatics", own_pneumatics)) if own}
    truck, pneu = split_overrides(overrides, check=checked)
    own = {k: v for k, v in pneu.items() if k in PneumaticParams.names()}
    if layout is not None and layout.name not in PneumaticParams.LAYOUT_DEFAULTS:
        pneumatic_params = PneumaticParams(**{**layout.defaults, **own})
    else:
        pneumatic_params = PneumaticParams.for_layout(layout_name, **own)
    truck_start = dict(truck)
    truck_start.setdefault("F0", pneumatic_params.F0)
    truck_params = TruckParams(**{k: v for k, v in truck_start.items() if k in TruckParams.names()})
    return truck_params, pneumatic_params, truck_start, dict(pneu)
