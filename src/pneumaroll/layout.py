"""Plumbing topologies as data (docs/model.md section 3).

A :class:`Layout` lists nodes (airsprings, extra volumes, algebraic junctions), hoses and
leveling valves by name.  The OE and balanced layouts of the paper are two such descriptions,
each read from its file in ``layouts/`` (:data:`BUILTIN_NAMES`, :data:`LAYOUTS`); a user writes
a third the same way, as a layout file, in Python or as a plain document read by
:meth:`Layout.from_dict`.

Two source nodes always exist: ``"tank"`` (ideal pressure source) and ``"atmosphere"``
(ideal sink).  The four airsprings must be named after their corners, ``ml, mr, rl, rr``:
that is the coupling interface every pneumatic model shares.
"""
from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from .naming import did_you_mean, is_element_name
from .errors import UserError
from .naming import xml_illegal

CORNERS = ("ml", "mr", "rl", "rr")
"""Drive-axle airspring corners, in the order used by every coupling vector."""

SOURCES = ("tank", "atmosphere")
NODE_KINDS = ("airspring", "volume", "junction")


class LayoutError(UserError):
    """A layout description is inconsistent; the message names the offending item."""


@dataclass(frozen=True)
class Node:
    """A pneumatic node.

    ``kind`` is ``"airspring"`` (name must be a corner), ``"volume"`` (a fixed capacitive
    volume [m3], e.g. an auxiliary reservoir, starting at the airsprings' static pressure) or
    ``"junction"`` (no volume: its pressure is algebraic, flows in balance; it may not connect
    to another junction).
    """

    name: str
    kind: str
    volume: float = 0.0


@dataclass(frozen=True)
class Hose:
    """A hose between nodes ``a`` and ``b``; ``diameter`` None means the parameter
    ``hose_diameter``.

    ``delay``: the hose's transport delay (docs/model.md 2.3), only between two capacitive
    nodes: None follows the parameter ``transport_delay``, True is the hose's own ``L / c``,
    False none, a number that delay [s] (the parameter ``hose_delay_<hose>``)."""

    name: str
    a: str
    b: str
    length: float
    diameter: float | None = None
    delay: bool | float | None = None

    @property
    def fixed_delay(self):
        """The hose's own delay in seconds, or None (none, or ``L / c``)."""
        return None if self.delay is None or isinstance(self.delay, bool) else self.delay


@dataclass(frozen=True)
class Valve:
    """A leveling valve: port A on node ``port``, arm sensing the compression of airspring
    ``sensor``, supplied from the tank through a check valve, exhausting to atmosphere.

    ``sensor`` may also be a pair of airsprings: the arm then senses their mean compression
    (a valve on a cross-member between them).  ``dead_band``, ``x_ramp``, ``area_supply``,
    ``area_exhaust``, ``tau_valve`` [m, m, m2, m2, s] are the valve's own values (the
    parameters ``dead_band_<valve>`` ...); None means the layout's parameter (``dead_band``
    ...)."""

    name: str
    port: str
    sensor: str | tuple
    dead_band: float | None = None
    x_ramp: float | None = None
    area_supply: float | None = None
    area_exhaust: float | None = None
    tau_valve: float | None = None

    def __post_init__(self):
        if isinstance(self.sensor, list | tuple):
            object.__setattr__(self, "sensor", tuple(self.sensor))

    @property
    def sensors(self):
        """The sensed airsprings: one, or the pair whose mean compression the arm senses."""
        return self.sensor if isinstance(self.sensor, tuple) else (self.sensor,)

    def own_parameters(self):
        """``{parameter name: value}`` of the valve's own values (see the class)."""
        return {name: getattr(self, field) for field, name in OWN_VALVE_PARAMETERS.items()
                if getattr(self, field) is not None}


VALVE_PARAMETERS = {"dead_band": "dead_band", "x_ramp": "x_ramp",
                    "area_supply": "valve_area_supply", "area_exhaust": "valve_area_exhaust"}
"""A valve's own opening values (:class:`Valve` and
:class:`~pneumaroll.valve.LevelingValveModel` fields) and the layout's parameters they
replace."""
OWN_VALVE_PARAMETERS = {**VALVE_PARAMETERS, "tau_valve": "tau_valve"}
"""Every own value of a valve: the opening's and its spool lag."""


def _check_text(layout):
    """Refuse a layout whose name or description holds a character XML cannot (its FMU's
    modelDescription.xml carries both), before anything is built from it."""
    for what, text in (("name", layout.name), ("description", layout.description)):
        if not isinstance(text, str):
            raise LayoutError(f"layout {what} must be text, got {type(text).__name__}")
        bad = xml_illegal(text)
        if bad is not None:
            raise LayoutError(f"layout {layout.name!r}: the {what} holds the control character "
                              f"{bad!r}, which an FMU's modelDescription.xml cannot carry")


@dataclass(frozen=True)
class Layout:
    """A complete plumbing description; validated on construction."""

    name: str
    nodes: tuple
    hoses: tuple
    valves: tuple = ()
    description: str = ""
    defaults: dict = field(default_factory=dict)

    def __post_init__(self):
        object.__setattr__(self, "nodes", tuple(self.nodes))
        object.__setattr__(self, "hoses", tuple(self.hoses))
        object.__setattr__(self, "valves", tuple(self.valves))
        _check_text(self)
        self.validate()

    def validate(self):
        for what, name in [("layout", self.name), *((n.kind, n.name) for n in self.nodes),
                           *(("hose", h.name) for h in self.hoses),
                           *(("valve", v.name) for v in self.valves)]:
            if not is_element_name(name):
                raise LayoutError(f"{what} name {name!r} must start with a letter and hold only "
                                  "letters, digits, '_', '.', '-' (at most 64)")
        names = [n.name for n in self.nodes]
        if len(set(names)) != len(names):
            raise LayoutError(f"layout {self.name!r}: duplicate node names")
        kinds = {n.name: n.kind for n in self.nodes}
        for n in self.nodes:
            if n.kind not in NODE_KINDS:
                raise LayoutError(f"node {n.name!r}: unknown kind {n.kind!r} (one of {NODE_KINDS})")
            if n.name in SOURCES:
                raise LayoutError(f"node {n.name!r}: the name is reserved for a source")
            if n.kind == "airspring" and n.name not in CORNERS:
                raise LayoutError(f"airspring {n.name!r}: airsprings are named {CORNERS}")
            if n.kind == "volume" and not n.volume > 0:
                raise LayoutError(f"volume node {n.name!r}: volume must be > 0")
            if n.kind == "airspring" and not n.volume >= 0:
                raise LayoutError(f"airspring {n.name!r}: volume must be > 0 (0: V0)")
        missing = [c for c in CORNERS if kinds.get(c) != "airspring"]
        if missing:
            raise LayoutError(f"layout {self.name!r}: missing airsprings {missing}")
        known = set(names) | set(SOURCES)
        for h in self.hoses:
            for end in (h.a, h.b):
                if end not in known:
                    raise LayoutError(f"hose {h.name!r}: unknown node {end!r}")
            if h.a == h.b:
                raise LayoutError(f"hose {h.name!r}: both ends on {h.a!r}")
            if not h.length > 0:
                raise LayoutError(f"hose {h.name!r}: length must be > 0")
            if h.diameter is not None and not h.diameter > 0:
                raise LayoutError(f"hose {h.name!r}: diameter must be > 0")
            if kinds.get(h.a) == "junction" and kinds.get(h.b) == "junction":
                raise LayoutError(f"hose {h.name!r}: junctions may not connect to each other "
                                  "(give one of them a volume)")
            if h.delay is not None and not isinstance(h.delay, bool) and not h.delay > 0:
                raise LayoutError(f"hose {h.name!r}: delay must be > 0 s (or true, false)")
            if h.delay not in (None, False) and not all(
                    kinds.get(end) in ("airspring", "volume") for end in (h.a, h.b)):
                raise LayoutError(f"hose {h.name!r}: a delay needs an airspring or volume at "
                                  "both ends (a junction or source has no storage for air in "
                                  "transit)")
        for v in self.valves:
            if v.port not in kinds:
                raise LayoutError(f"valve {v.name!r}: unknown port node {v.port!r}")
            if len(v.sensors) not in (1, 2) or len(set(v.sensors)) != len(v.sensors):
                raise LayoutError(f"valve {v.name!r}: senses one airspring or the mean of two "
                                  f"different ones, not {v.sensor!r}")
            for sensor in v.sensors:
                if kinds.get(sensor) != "airspring":
                    raise LayoutError(f"valve {v.name!r}: sensor {sensor!r} is not an airspring")
            for field, name in OWN_VALVE_PARAMETERS.items():
                value = getattr(v, field)
                if value is not None and not (value > 0 or (field == "dead_band" and value == 0)):
                    raise LayoutError(f"valve {v.name!r}: {field} must be > 0, got {value!r}")
        for n in self.nodes:
            if n.kind == "junction":
                degree = sum(n.name in (h.a, h.b) for h in self.hoses) + sum(
                    v.port == n.name for v in self.valves)
                if degree == 0:
                    raise LayoutError(f"junction {n.name!r} connects to nothing")

    @classmethod
    def from_dict(cls, doc):
        """Build a layout from a plain document (as parsed from TOML or JSON)::

            name = "my-layout"
            [[nodes]]   name = "ml"  kind = "airspring"   # ... all four corners
            [[hoses]]   name = "ml-rl"  a = "ml"  b = "rl"  length = 1.4
            [[valves]]  name = "valve"  port = "ml"  sensor = "ml"
        """
        try:
            return cls(
                name=str(doc["name"]),
                description=str(doc.get("description", "")),
                nodes=[Node(**n) for n in doc.get("nodes", [])],
                hoses=[Hose(**h) for h in doc.get("hoses", [])],
                valves=[Valve(**v) for v in doc.get("valves", [])],
                defaults=dict(doc.get("defaults", {})),
            )
        except (KeyError, TypeError) as exc:
            raise LayoutError(f"malformed layout document: {exc}") from None

    def to_dict(self):
        def strip(obj):
            return {k: list(v) if isinstance(v, tuple) else v for k, v in obj.__dict__.items()
                    if v is not None}
        return {"name": self.name, "description": self.description,
                "nodes": [strip(n) for n in self.nodes], "hoses": [strip(h) for h in self.hoses],
                "valves": [strip(v) for v in self.valves], "defaults": dict(self.defaults)}


SECTIONS = {
    # section of a layout file: ({field: SI unit, None for a name, "delay" or "sensor"},
    # required fields)
    "junctions": ({"name": None}, ("name",)),
    "volumes": ({"name": None, "volume": "m3"}, ("name", "volume")),
    "airsprings": ({"name": None, "volume": "m3"}, ("name", "volume")),
    "hoses": ({"name": None, "a": None, "b": None, "length": "m", "diameter": "m",
               "delay": "delay"}, ("name", "a", "b", "length")),
    "valves": ({"name": None, "port": None, "sensor": "sensor", "dead_band": "m",
                "x_ramp": "m", "area_supply": "m2", "area_exhaust": "m2", "tau_valve": "s"},
               ("name", "port", "sensor")),
}
"""The element sections of a layout file (docs/cli.md, "Layout files"): each field's SI unit
and the fields every entry needs.  Read by :func:`layout_from_sections` and by the
orchestrator's unit-aware reader of a user's file."""


def _named_elements(sections):
    """Refuse an element name given twice or taken by a corner or source; an airspring entry
    names a corner, once.  Returns the airsprings' own volumes by corner."""
    seen = {c: "airspring" for c in CORNERS} | {s: "source" for s in SOURCES}
    own_volume = {}
    for spring in sections["airsprings"]:
        if spring["name"] not in CORNERS:
            raise LayoutError(f"airspring {spring['name']!r}: airsprings are the corners "
                              f"{', '.join(CORNERS)}{did_you_mean(spring['name'], CORNERS)}")
        if spring["name"] in own_volume:
            raise LayoutError(f"airspring {spring['name']!r}: given twice")
        own_volume[spring["name"]] = spring["volume"]
    for section, items in sections.items():
        if section == "airsprings":
            continue
        for item in items:
            kind = section[:-1]
            if item["name"] in seen:
                raise LayoutError(f"{kind} {item['name']!r}: the name is already taken by "
                                  f"a {seen[item['name']]}")
            seen[item["name"]] = kind
    return own_volume


def _check_ends(sections, node_names):
    """Every hose end and valve port on a node of the layout (a hose on a source leaves its
    other end without a static solution)."""
    for hose in sections["hoses"]:
        for end in ("a", "b"):
            if hose[end] in SOURCES:
                raise LayoutError(
                    f"hose {hose['name']!r}: end {end} on the {hose[end]} ties its other end to "
                    f"the {hose[end]}'s pressure, so node {hose['b' if end == 'a' else 'a']!r} "
                    "has no static solution at the design load (the valves connect the tank and "
                    "the atmosphere)")
            if hose[end] not in node_names:
                raise LayoutError(f"hose {hose['name']!r}: end {end} on unknown node "
                                  f"{hose[end]!r}{did_you_mean(hose[end], node_names)}")
    for valve in sections["valves"]:
        if valve["port"] not in node_names:
            raise LayoutError(f"valve {valve['name']!r}: port on unknown node "
                              f"{valve['port']!r}{did_you_mean(valve['port'], node_names)}")


def _si_entry(section, entry):
    """An entry of a layout file's section with its numbers read as SI: floats (an integer
    written without its point is the same number, so that ``2`` and ``2.0`` make the same
    layout and digest)."""
    fields = SECTIONS[section][0]
    label = f"{section[:-1]} {entry.get('name', '?')!r}"
    out = {}
    for key, value in entry.items():
        if key not in fields:
            raise LayoutError(f"{label}: unknown key {key!r} (known: {', '.join(fields)})")
        if fields[key] in (None, "sensor") or isinstance(value, bool):
            out[key] = value
        elif isinstance(value, int | float):
            out[key] = float(value)
        else:
            raise LayoutError(f"{label}: {key} = {value!r} is not a number in SI units")
    return out


def layout_from_sections(doc):
    """The :class:`Layout` of a layout file's document whose values are SI numbers (the
    built-in files; the orchestrator converts a user's units first): ``name``,
    ``description``, ``defaults`` and the :data:`SECTIONS`, the four airsprings implied."""
    try:
        sections = {section: [_si_entry(section, entry) for entry in doc.get(section, [])]
                    for section in SECTIONS}
        own_volume = _named_elements(sections)
        nodes = [Node(c, "airspring", own_volume.get(c, 0.0)) for c in CORNERS]
        nodes += [Node(v["name"], "volume", v["volume"]) for v in sections["volumes"]]
        nodes += [Node(j["name"], "junction") for j in sections["junctions"]]
        _check_ends(sections, [n.name for n in nodes])
        return Layout(name=doc["name"], description=doc.get("description", ""), nodes=nodes,
                      hoses=[Hose(h["name"], h["a"], h["b"], h["length"], h.get("diameter"),
                                  h.get("delay")) for h in sections["hoses"]],
                      valves=[Valve(**v) for v in sections["valves"]],
                      defaults=dict(doc.get("defaults", {})))
    except (KeyError, TypeError, AttributeError) as exc:
        raise LayoutError(f"malformed layout document: {exc!r}") from None


BUILTIN_DIR = Path(__file__).with_name("layouts")
"""The built-in layouts' files (package data): the one description of each, read here."""

BASELINE = "oe"
"""The layout every other one is judged against (the paper's original equipment): first in
the list of the built-in layouts."""


def _read_builtin(path):
    """A built-in layout from its file, named as the file is."""
    with path.open("rb") as file:
        layout = layout_from_sections(tomllib.load(file))
    if layout.name != path.stem:
        raise LayoutError(f"{path}: the built-in layout is named {layout.name!r}, not after "
                          "its file")
    return layout


BUILTIN_NAMES = tuple(sorted((path.stem for path in BUILTIN_DIR.glob("*.toml")),
                             key=lambda stem: (stem != BASELINE, stem)))
"""The layouts pneumaroll ships, one file each in :data:`BUILTIN_DIR` (each has a prebuilt
FMU); the baseline first."""

_BUILTIN = {name: _read_builtin(BUILTIN_DIR / f"{name}.toml") for name in BUILTIN_NAMES}

OE = _BUILTIN["oe"]
"""Original equipment: one leveling valve feeding all four airsprings in series."""

BALANCED = _BUILTIN["balanced"]
"""Balanced: one leveling valve per side, no left-right connection."""

CLOSED = Layout(
    name="closed",
    description="Four closed airsprings, no hoses and no valves (constant air mass): the "
                "reference case for the truck's linear checks.",
    nodes=[Node(c, "airspring") for c in CORNERS], hoses=[], valves=[],
)
"""No plumbing at all: the physics' own reference case (no values, so no file; no FMU)."""

LAYOUTS = {**_BUILTIN, CLOSED.name: CLOSED}
"""The built-in layouts by name: the files' and :data:`CLOSED`."""

TRAILER_LAYOUT_DIR = BUILTIN_DIR / "trailer"
"""The semitrailer tandem's shipped layouts (package data), one file each: its four airsprings
are a network's four corners (docs/model.md 11.4).  Layout files, not built-in layouts: their
pneumatic FMU is a layout file's (``build-fmus --layout``)."""

TRAILER_LAYOUTS = {path.stem: _read_builtin(path)
                   for path in sorted(TRAILER_LAYOUT_DIR.glob("*.toml"))}
"""The semitrailer's shipped layouts by name: independent per side and cross-connected."""


def get_layout(name):
    """A built-in layout by name; an unknown name raises :class:`LayoutError` with a hint."""
    try:
        return LAYOUTS[name]
    except KeyError:
        hint = did_you_mean(name, list(LAYOUTS))
        raise LayoutError(f"unknown layout {name!r} (known: {', '.join(LAYOUTS)}){hint}") from None
