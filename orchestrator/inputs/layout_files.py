"""Plumbing layouts as TOML files (docs/cli.md, "Layout files"), built-in or written by a user.

A layout file names the extra nodes, the hoses and the leveling valves; the four airsprings
``ml, mr, rl, rr`` always exist (the truck's coupling interface)::

    name = "my_layout"                  # data, never a path: output folders are derived from it
    description = "..."
    [defaults]                          # pneumatics parameters of this layout, with units
    dead_band = "4 mm"
    hose_diameter = "10.16 mm"          # of every hose that gives no diameter of its own
    [[junctions]]                       # algebraic tees (no volume)
    name = "valve.A"
    [[volumes]]                         # fixed volumes (auxiliary reservoirs)
    name = "aux_left"
    volume = "20 L"
    [[airsprings]]                      # optional: an airspring's own values
    name = "ml"
    volume = "12 L"                     # its volume at design height (else V0)
    [[hoses]]
    name = "valve-ml"
    a = "valve.A"
    b = "ml"
    length = "0.5 m"
    diameter = "6 mm"                   # optional
    delay = "20 ms"                     # optional: true (L / c), false or a time; only
                                        # between airsprings and volumes
    [[valves]]
    name = "valve"
    port = "valve.A"                    # the node it feeds and exhausts
    sensor = "ml"                       # the airspring whose height its arm senses, or
                                        # ["ml", "mr"]: their mean compression
    dead_band = "3 mm"                  # optional: the valve's own (else the layout's)
                                        # dead_band, x_ramp, area_supply, area_exhaust,
                                        # tau_valve

The built-in ``oe`` and ``balanced`` are such files, kept with the physics
(:data:`pneumaroll.layout.BUILTIN_DIR`) and written in SI numbers, which the physics reads
without units; a user's file goes through the same
:func:`pneumaroll.layout.layout_from_sections` once :func:`read_layout` has converted its
units.  Every refusal is one line (:class:`LayoutFileError`, a ``UserError``) naming the file
and the element, with a "did you mean" where a name is unknown.
"""
from __future__ import annotations

import re
from pathlib import Path

from pneumaroll.errors import UserError
from pneumaroll.fmus.builder.layout_fmu import layout_digest  # noqa: F401  (a layout's content digest)
from pneumaroll.layout import (BUILTIN_NAMES, CORNERS, SECTIONS, Layout, LayoutError, get_layout,
                               layout_from_sections)
from pneumaroll.naming import ELEMENT_NAME, did_you_mean, is_element_name
from pneumaroll.network import check_parameters
from pneumaroll.parameters import ELEMENT_PLAUSIBLE, ParameterError, Plausible, PneumaticParams

from .plausibility import check_plausible
from .quantities import QuantityError, quantity
from .tomlfile import names_a_file, read_toml

MAX_BYTES = 256 * 1024
"""A layout file larger than this is refused before it is parsed (a real one is a few kB)."""
MAX_ELEMENTS = 200
"""At most this many elements (junctions, volumes, hoses, valves) in one layout."""

NAME = ELEMENT_NAME
"""An element or layout name (:data:`pneumaroll.naming.ELEMENT_NAME`)."""

TOP_KEYS = ("name", "description", "defaults", *SECTIONS)
MAY_BE_ZERO = {("valves", "dead_band")}
"""Values that may be 0 (every other number must be > 0)."""


class LayoutFileError(UserError):
    """A layout file is unreadable or inconsistent; one line naming the file and element."""


def is_layout_file(spec):
    """True for a path-like or a string that names a file (``.toml`` or an existing file)."""
    if isinstance(spec, Path):
        return True
    return isinstance(spec, str) and (spec.endswith(".toml") or "/" in spec or names_a_file(spec))


def builtin_layout(name):
    """The built-in layout ``name`` (the physics' own, read from its shipped file)."""
    if name not in BUILTIN_NAMES:
        raise LayoutFileError(f"unknown layout {name!r} (built in: {', '.join(BUILTIN_NAMES)}, or "
                              f"a layout file){did_you_mean(name, BUILTIN_NAMES)}")
    return get_layout(name)


def resolve_layout(spec):
    """A :class:`~pneumaroll.layout.Layout` from a built-in name, a layout file or a Layout.

    A layout named like a built-in one must be it: results and folders are named after
    layouts, so two different ``oe`` would be confused."""
    if isinstance(spec, str) and not is_layout_file(spec):
        return builtin_layout(spec)
    if isinstance(spec, Layout):
        layout = spec
    elif is_layout_file(spec):
        layout = read_layout(spec)
    else:
        raise LayoutFileError(f"a layout is a name ({', '.join(BUILTIN_NAMES)}), a layout file "
                              f"or a Layout, not {spec!r}")
    if layout.name in BUILTIN_NAMES and layout != builtin_layout(layout.name):
        raise LayoutFileError(f"{spec if not isinstance(spec, Layout) else 'layout'}: the name "
                              f"{layout.name!r} is a built-in layout's; give yours another name")
    return layout


def resolve_trailer_layout(spec):
    """A semitrailer tandem's :class:`~pneumaroll.layout.Layout`: a shipped trailer layout by
    name (:data:`~pneumaroll.layout.TRAILER_LAYOUTS`) or a layout file (:func:`resolve_layout`)."""
    from pneumaroll.layout import TRAILER_LAYOUTS
    if isinstance(spec, str) and spec in TRAILER_LAYOUTS:
        return TRAILER_LAYOUTS[spec]
    if isinstance(spec, str) and not is_layout_file(spec):
        raise LayoutFileError(f"a semitrailer's layout is one of {', '.join(TRAILER_LAYOUTS)} or "
                              f"a layout file, not {spec!r}")
    return resolve_layout(spec)


def read_layout(path):
    """The layout of TOML file ``path``, checked (see the module docstring)."""
    path = Path(path)
    try:
        size = path.stat().st_size
    except OSError as exc:
        raise LayoutFileError(f"{path}: cannot read layout file ({exc.strerror})") from None
    if size > MAX_BYTES:
        raise LayoutFileError(f"{path}: layout file of {size} bytes (at most {MAX_BYTES})")
    doc, _ = read_toml(path, LayoutFileError, "layout file")
    try:
        return layout_from_document(doc)
    except (LayoutError, LayoutFileError, QuantityError, ParameterError) as exc:
        raise LayoutFileError(f"{path}: {exc}") from None


def _check_keys(keys, known, where):
    for key in keys:
        if key not in known:
            raise LayoutFileError(f"{where}: unknown key {key!r} (known: {', '.join(known)})"
                                  f"{did_you_mean(key, known)}")


def _name(value, where):
    if not is_element_name(value):
        raise LayoutFileError(f"{where}: name {value!r} must start with a letter and hold only "
                              "letters, digits, '_', '.', '-' (at most 64)")
    return value


def _elements(doc, section):
    """The checked entries of one array-of-tables section: dicts of SI values and names."""
    fields, required = SECTIONS[section]
    entries = doc.get(section, [])
    if not isinstance(entries, list) or not all(isinstance(e, dict) for e in entries):
        raise LayoutFileError(f"{section!r} must be an array of tables ([[{section}]])")
    out = []
    for k, entry in enumerate(entries):
        label = f"{section}[{k}]" if "name" not in entry else f"{section[:-1]} {entry['name']!r}"
        _check_keys(entry, list(fields), label)
        for key in required:
            if key not in entry:
                raise LayoutFileError(f"{label}: missing {key!r}")
        item = {}
        for key, value in entry.items():
            unit = fields[key]
            if unit is None:
                item[key] = _name(value, f"{label}: {key}")
            elif unit == "sensor":
                item[key] = _sensor(value, label)
            elif unit == "delay" and isinstance(value, bool):
                item[key] = value
            else:
                si_unit = "s" if unit == "delay" else unit
                number = quantity(value, f"{label}: {key}", si_unit)
                if not (number > 0 or (number == 0 and (section, key) in MAY_BE_ZERO)):
                    bound = ">= 0" if (section, key) in MAY_BE_ZERO else "> 0"
                    raise LayoutFileError(f"{label}: {key} must be {bound}, got {value!r}")
                item[key] = check_plausible(f"{label}: {key}", number, si_unit,
                                            _element_plausible(section, key), value)
        out.append(item)
    return out


def _sensor(value, label):
    """A valve's sensed airspring, or the pair whose mean compression it senses."""
    names = value if isinstance(value, list) else [value]
    if not 1 <= len(names) <= 2 or len(set(map(str, names))) != len(names):
        raise LayoutFileError(f"{label}: sensor is one airspring or a pair of two different "
                              f"ones ([\"ml\", \"mr\"]: their mean compression), not {value!r}")
    for name in names:
        if name not in CORNERS:
            raise LayoutFileError(f"{label}: senses {name!r}, which is not an airspring (one of "
                                  f"{', '.join(CORNERS)}){did_you_mean(str(name), CORNERS)}")
    return names[0] if len(names) == 1 else tuple(names)


_ELEMENT_RANGES = {("hoses", "length"): "hose_length", ("hoses", "delay"): "hose_delay",
                   ("volumes", "volume"): "volume"}
"""The element values whose plausible range is one of :data:`ELEMENT_PLAUSIBLE`'s; a valve's
own values have their parameter's (``dead_band``)."""


def _element_plausible(section, key):
    """The plausible range of an element's value ``key`` in ``section``, or None."""
    if (section, key) in _ELEMENT_RANGES:
        return Plausible(*ELEMENT_PLAUSIBLE[_ELEMENT_RANGES[section, key]])
    own = {("airsprings", "volume"): "V0", ("hoses", "diameter"): "hose_diameter",
           ("valves", "area_supply"): "valve_area_supply",
           ("valves", "area_exhaust"): "valve_area_exhaust"}.get((section, key), key)
    return PneumaticParams.plausible_ranges().get(own)


def _defaults(doc):
    defaults = doc.get("defaults", {})
    if not isinstance(defaults, dict):
        raise LayoutFileError("'defaults' must be a table of pneumatics parameters")
    units = {name: unit for name, _, unit, _, _ in PneumaticParams.table()}
    out = {}
    for key, value in defaults.items():
        if key not in units:
            raise LayoutFileError(f"defaults: unknown pneumatics parameter {key!r}"
                                  f"{did_you_mean(key, list(units))}")
        out[key] = check_plausible(f"defaults: {key}",
                                   quantity(value, f"defaults: {key}", units[key] or None),
                                   units[key], PneumaticParams.plausible_ranges().get(key), value)
    try:
        PneumaticParams(**out)  # each value checked as a parameter
    except ParameterError as exc:
        raise LayoutFileError(f"defaults: {exc}") from None
    return out


def layout_from_document(doc):
    """A checked :class:`Layout` from a parsed layout document (its values may carry units)."""
    _check_keys(doc, TOP_KEYS, "layout")
    if "name" not in doc:
        raise LayoutFileError("missing 'name' (the layout's name)")
    name = _name(doc["name"], "layout")
    description = doc.get("description", "")
    if not isinstance(description, str):
        raise LayoutFileError("'description' must be a string")
    sections = {section: _elements(doc, section) for section in SECTIONS}
    if sum(map(len, sections.values())) > MAX_ELEMENTS:
        raise LayoutFileError(f"layout {name!r}: more than {MAX_ELEMENTS} elements")
    si = {"name": name, "description": description, "defaults": _defaults(doc), **sections}
    layout = layout_from_sections(si)
    check_levelable(layout)
    # The elements' own parameters (names, values), consistent with the layout's defaults.
    check_parameters(layout, PneumaticParams.for_layout(layout))
    return layout


def groups(layout):
    """The connected groups of nodes (through hoses), each a frozenset of node names."""
    neighbours = {n.name: set() for n in layout.nodes}
    for hose in layout.hoses:
        neighbours[hose.a].add(hose.b)
        neighbours[hose.b].add(hose.a)
    out, done = [], set()
    for node in neighbours:
        if node in done:
            continue
        group, todo = set(), [node]
        while todo:
            here = todo.pop()
            if here not in group:
                group.add(here)
                todo.extend(neighbours[here] - group)
        done |= group
        out.append(frozenset(group))
    return out


def check_levelable(layout):
    """A static solution at the design height exists: every airspring and volume is reached
    through hoses from a valve port, and every valve senses an airspring it feeds (otherwise it
    never closes).  The error names the node or valve."""
    kinds = {n.name: n.kind for n in layout.nodes}
    for group in groups(layout):
        valves = [v for v in layout.valves if v.port in group]
        if not valves:
            for name in sorted(group, key=lambda n: (kinds[n] != "airspring", n)):
                if kinds[name] != "junction":
                    raise LayoutFileError(
                        f"{kinds[name]} {name!r}: no valve can reach it (no hose path to a "
                        "valve's port), so it has no static solution at the design height")
        for valve in valves:
            if not any(sensor in group for sensor in valve.sensors):
                sensed = " and ".join(repr(s) for s in valve.sensors)
                raise LayoutFileError(
                    f"valve {valve.name!r}: senses {sensed}, which it does not feed, so "
                    "it never closes (no static solution at the design height)")
    for valve in layout.valves:
        if not any(valve.port in (h.a, h.b) for h in layout.hoses) and kinds[valve.port] == "junction":
            raise LayoutFileError(f"valve {valve.name!r}: its port {valve.port!r} feeds nothing")


def safe_stem(name):
    """A folder or file stem from a layout name (data, never a path)."""
    stem = re.sub(r"[^A-Za-z0-9_-]", "_", name).strip("._-")
    return stem or "layout"
