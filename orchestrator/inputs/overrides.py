"""Parameter overrides by dotted name: ``truck.r_phi``, ``pneumatics.V0``.

Names are checked against the physics' parameter tables (for our own FMUs) with the closest
valid name suggested.  The truck's static airspring load ``F0`` follows the pneumatics'
``p0_gauge * A0`` unless set explicitly, so that a changed airspring pressure or area still
starts from a consistent static state; a changed sprung mass ``truck.m`` (a payload) sets
``p0_gauge`` to the pressure that carries it at design height (:func:`relevel`).  A payload
(``payload.mass``, ``payload.cg_height``, ``payload.roll_inertia``) is folded into the truck's
``m``, ``r_phi`` and ``I_r`` first (:func:`add_payload`).  Every value is checked against its
parameter's plausible range (:mod:`.plausibility`).
"""
from __future__ import annotations


from pneumaroll.layout import LAYOUTS, Layout
from pneumaroll.network import check_parameters
from pneumaroll.naming import did_you_mean
from pneumaroll.parameters import (ParameterError, Payload, PneumaticParams, TruckParams,
                                   element_parameters, hose_length_name, with_hoses)

from .plausibility import check_plausible, note_once
from .quantities import quantity

PREFIXES = {"truck": TruckParams, "pneumatics": PneumaticParams, "payload": Payload}


def parameter_classes(layout=None):
    """``{prefix: parameter class}`` of a run of ``layout`` (a name or a
    :class:`~pneumaroll.layout.Layout`): the pneumatics' include one ``hose_length_<hose>``
    per hose of the layout and each element's own values (``dead_band_<valve>``, ...); of
    every built-in layout's hoses when ``layout`` is None (a name checked before the layout is
    known), and of those and every layout of a list when ``layout`` is a list (the names of
    a sweep over several layouts)."""
    if layout is None or isinstance(layout, list | tuple):
        pneumatics = _union([*LAYOUTS.values(), *(layout or ())])
    else:
        pneumatics = type(PneumaticParams.for_layout(layout))
    return {"truck": TruckParams, "pneumatics": pneumatics, "payload": Payload}


def _union(layouts):
    """A parameter class with the parameters of every layout of ``layouts`` (the first
    layout's default where two share a name): for checking names and units only."""
    hoses, elements = {}, {}
    for layout in layouts:
        for hose in layout.hoses:
            hoses.setdefault(hose_length_name(hose.name), (hose.name, hose.length))
        for row in element_parameters(layout):
            elements.setdefault(row[0], row)
    return with_hoses(tuple(hoses.values()), tuple(elements.values()))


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
    what = dotted or name
    si = cls.check_one(name, quantity(value, what, unit, default))  # valid first, then plausible
    return check_plausible(what, si, unit, cls.plausible_ranges().get(name), value, default)


def unit_of(dotted, layouts=()):
    """``(SI unit, default)`` of a parameter by dotted name (of the built-in layouts or of
    ``layouts``, see :func:`parameter_classes`); ``(None, None)`` if unknown."""
    prefix, _, name = str(dotted).partition(".")
    cls = parameter_classes(list(layouts)).get(prefix)
    for row in (cls.table() if cls else []):
        if row[0] == name:
            return row[2], row[1]
    return None, None


def plausible_value(dotted, si, given, default=None, layouts=(), what=None):
    """``si`` [SI] of the parameter named ``dotted`` (of the built-in layouts or of
    ``layouts``), checked against its plausible range (``given`` as the user wrote it: a bare
    number gets the likely unit suggested; ``what`` names it in messages, default ``dotted``);
    a value its validity check refuses is left for :func:`resolve` to refuse in the usual
    words."""
    prefix, _, name = str(dotted).partition(".")
    cls = parameter_classes(list(layouts)).get(prefix)
    if cls is None or name not in cls.names():
        return si
    try:
        cls.check_one(name, si)
    except ParameterError:
        return si
    return check_plausible(what or dotted, si, unit_of(dotted, layouts)[0],
                           cls.plausible_ranges().get(name), given, default)


def split_overrides(overrides, check=True, layout=None, with_payload=False):
    """``{"truck.r_phi": 1.1, ...}`` -> ``({"r_phi": 1.1}, {...pneumatics...})`` in SI.

    ``check`` is True (check both sides' names against the physics' tables), False, or a set
    of the prefixes to check (a swapped-in FMU's names are checked by the FMU instead).
    ``layout`` names the hoses whose lengths are parameters (:func:`parameter_classes`).
    ``payload.*`` names are checked always; ``with_payload`` returns their values as a third
    dict (:func:`resolve` folds them into the truck's)."""
    classes = parameter_classes(layout)
    sides = {prefix: {} for prefix in PREFIXES}
    for dotted, value in overrides.items():
        prefix, name, cls = _checked_name(dotted, classes, check)
        if name in cls.names():
            sides[prefix][name] = _value(name, value, cls, str(dotted))
        else:  # a parameter of a swapped-in FMU: numbers (with units) or booleans as given
            sides[prefix][name] = value if isinstance(value, bool) else quantity(value, str(dotted))
    if with_payload:
        return sides["truck"], sides["pneumatics"], sides["payload"]
    return sides["truck"], sides["pneumatics"]


def check_name(dotted, layout=None):
    """Raise :class:`ParameterError` for a dotted name that is no parameter (the closest
    suggested), without a value (:func:`split_overrides` checks both)."""
    _checked_name(dotted, parameter_classes(layout), True)


def _checked_name(dotted, classes, check):
    """``(prefix, name, class)`` of a dotted parameter name, checked against ``classes``
    where ``check`` says (as :func:`split_overrides`; ``payload.*`` always)."""
    prefix, _, name = str(dotted).partition(".")
    if prefix not in PREFIXES or not name:
        hint = did_you_mean(prefix, PREFIXES, f"'{{}}.{name}'") if name else ""
        raise ParameterError(f"parameter {dotted!r} must start with 'truck.', "
                             f"'pneumatics.' or 'payload.'{hint}")
    cls = classes[prefix]
    checked = prefix == "payload" or (check if isinstance(check, bool) else prefix in check)
    if checked and name in cls.NOT_PARAMETERS:
        raise ParameterError(f"{dotted!r} is not a parameter: {cls.NOT_PARAMETERS[name]}")
    if checked and name not in cls.names():
        hint = did_you_mean(name, cls.names(), f"'{prefix}.{{}}'")
        raise ParameterError(f"unknown parameter {dotted!r}{hint}")
    return prefix, name, cls


def add_payload(truck, payload, own=True):
    """The truck overrides with a payload folded in (:meth:`TruckParams.with_payload`): its
    ``m``, ``r_phi`` and ``I_r`` become the combined ones.  ``payload.mass`` needs
    ``payload.cg_height``; a payload needs our truck FMU (its parameters are combined here).
    Without a payload, a changed ``truck.m`` logs once what it keeps fixed."""
    if not payload:
        _note_what_mass_keeps(truck)
        return truck
    if not own:
        raise ParameterError("payload.* needs the project's truck FMU (it is folded into "
                             "truck.m, truck.r_phi and truck.I_r); set those instead")
    missing = [n for n in ("mass", "cg_height") if n not in payload]
    if missing:
        raise ParameterError(f"a payload needs payload.{missing[0]} (payload.mass [kg] and "
                             "payload.cg_height [m], its CG above the roll axis as truck.r_phi)")
    body = TruckParams(**{k: v for k, v in truck.items() if k in TruckParams.names()})
    loaded = body.with_payload(payload["mass"], payload["cg_height"], payload.get("roll_inertia"))
    return dict(truck, m=loaded.m, r_phi=loaded.r_phi, I_r=loaded.I_r)


def _note_what_mass_keeps(truck):
    """One logged line (once per value) where ``truck.m`` changes alone: the roll inertia and
    the CG height stay, which a payload would move too."""
    if "m" not in truck or {"I_r", "r_phi"} & set(truck):
        return
    body = TruckParams(**{k: v for k, v in truck.items() if k in TruckParams.names()})
    note_once("pneumaroll.parameters", f"truck.m = {body.m:g} kg keeps truck.I_r = {body.I_r:g} kg.m2 and truck.r_phi "
               f"= {body.r_phi:g} m (the CG height) as they are; a payload (payload.mass, "
               "payload.cg_height) moves them with the mass")


def relevel(truck, pneu, own=True):
    """The load case: a changed sprung mass ``truck.m`` (the payload) re-levels the truck.
    The leveling valves bring it back to design height, so the static airspring pressure
    ``pneumatics.p0_gauge`` becomes the one that carries the new load there
    (:meth:`~pneumaroll.parameters.TruckParams.levelled_airspring_load` over ``A0``), and
    ``F0`` follows it.  Nothing changes where ``p0_gauge`` or ``truck.F0`` is set too (then
    the user chose the static state), or for a swapped-in FMU.  Returns the pneumatic
    overrides to use."""
    if not own or "m" not in truck or "p0_gauge" in pneu or "F0" in truck:
        return pneu
    geometry = TruckParams(**{k: v for k, v in truck.items() if k in TruckParams.names()})
    area = pneu.get("A0", PneumaticParams().A0)
    return dict(pneu, p0_gauge=geometry.levelled_airspring_load() / area)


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
    plumbing = layout if layout is not None else layout_name
    truck, pneu, payload = split_overrides(overrides, check=checked, layout=plumbing,
                                           with_payload=True)
    truck = add_payload(truck, payload, own_truck)
    pneu = relevel(truck, pneu, own_truck and own_pneumatics)
    names = parameter_classes(plumbing)["pneumatics"].names()
    pneumatic_params = PneumaticParams.for_layout(
        plumbing, **({k: v for k, v in pneu.items() if k in names}))
    target = plumbing if isinstance(plumbing, Layout) else LAYOUTS.get(plumbing)
    if own_pneumatics and target is not None:  # what our FMU would refuse, in one line now
        check_parameters(target, pneumatic_params)
    truck_start = dict(truck)
    truck_start.setdefault("F0", pneumatic_params.F0)
    truck_params = TruckParams(**{k: v for k, v in truck_start.items() if k in TruckParams.names()})
    return truck_params, pneumatic_params, truck_start, dict(pneu)
