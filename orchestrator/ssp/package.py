"""Reading an SSP package and finding the coupled system in it (``pneumaroll run FILE.ssp``).

A package is accepted when its ``SystemStructure.ssd`` validates against the SSP 1.0 schema
that fmpy ships and its connections name the coupling interface: twelve connections between
two components, ``x_c`` and ``v_c`` from the truck to the pneumatics and ``F_c`` back, for the
four drive corners ``c``, with the same connector name on both ends.  The truck's other inputs
(``a_y``, ``z_r_*``) must be connected from a pneumaroll scenario FMU (its signals are then
played by the master, computed by the same code) or left unconnected (they keep their start
values).  Parameter bindings (``.ssv`` files in the archive, or inline values) become start
values; the default experiment gives the stop time and, through the OSP annotation, the step.

The schema is fmpy's own (``fmpy/ssp/schema``, no network).  fmpy's reader
(``fmpy.ssp.ssd.read_ssd``) is not used for the rest: it reports a failed validation as one
bare ``Exception`` carrying the whole schema log, and keeps neither connector types nor the
OSP step; this reader turns the first problem into one line that names it.
"""
from __future__ import annotations

import io
import json
import math
import re
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

from lxml import etree

from pneumaroll.layout import CORNERS
from pneumaroll.signal_data import SignalDataError, from_data

from ..inputs.tomlfile import special_file
from ..engine.coupling import CONNECTIONS, TRUCK_COUPLING_OUTPUTS, TRUCK_INPUTS
from ..records.safe_names import inside
from . import SspError
from .array_connectors import element_connections
from .export import SCENARIO_FILE, SCENARIO_FORMAT, SCENARIO_SIGNALS
from .members import MAX_FMU_BYTES, MAX_XML_BYTES, check_members, copy_member, read_member
from .profile import NS, OSP_ANNOTATION, OSP_NS, SSD_FILE

_NS = dict(NS, osp=OSP_NS)


@dataclass
class Component:
    name: str
    source: str
    connectors: dict = field(default_factory=dict)   # name -> kind
    parameters: dict = field(default_factory=dict)   # FMU variable name -> value
    parameter_sets: tuple = ()                       # names of the sets bound


@dataclass
class Package:
    """What a package says: components, connections and the default experiment."""

    path: Path
    name: str
    components: dict
    connections: list          # (start element, start connector, end element, end connector)
    start_time: float = 0.0
    stop_time: float | None = None
    step: float | None = None


def _schema(name):
    import fmpy.ssp
    return etree.XMLSchema(file=str(Path(fmpy.ssp.__file__).parent / "schema" / name))


MAX_NAME_CHARS = 200
"""A component name longer than this is refused (it only ever appears in messages)."""
MAX_SCENARIO_FMU_BYTES = 256 << 20
"""A scenario FMU (read into memory for its signal data) larger than this is refused."""
_CONTROL = re.compile(r"[\x00-\x1f\x7f]")
_PARSER = etree.XMLParser(resolve_entities=False, no_network=True, huge_tree=False)


def finite_number(text, where, positive=False, allow_zero=True):
    """A finite float from an attribute's text; one line naming ``where`` otherwise."""
    try:
        value = float(text)
    except (TypeError, ValueError):
        raise SspError(f"{where} is {text!r}, not a number") from None
    if not math.isfinite(value):
        raise SspError(f"{where} is {text!r}; it must be a finite number")
    if positive and not (value > 0 or (allow_zero and value == 0)):
        raise SspError(f"{where} is {text!r}; it must be {'>= 0' if allow_zero else '> 0'}")
    return value


def _one_line(text):
    """A library's message (lxml's may span lines) as one line."""
    return " ".join(str(text).split())


def _component_name(name, what):
    shown = repr(name[:40] + "...") if name and len(name) > 40 else repr(name)
    if not name or len(name) > MAX_NAME_CHARS or _CONTROL.search(name):
        raise SspError(f"{what}: component name {shown} is not usable (empty, control "
                       f"characters or more than {MAX_NAME_CHARS} characters)")
    if "/" in name or "\\" in name or name in (".", ".."):
        # Harmless here (names never become paths), but never what a component is called.
        raise SspError(f"{what}: component name {shown} looks like a path; a component name "
                       "is a name (no '/' or '\\')")
    return name


def _parse(archive, member, schema, what, version=None):
    try:
        root = etree.fromstring(read_member(archive, member, what, MAX_XML_BYTES), _PARSER)
    except etree.XMLSyntaxError as exc:
        raise SspError(f"{what}: {member} is not well-formed XML: {_one_line(exc)}") from None
    if version is not None and not str(root.get("version", "")).startswith(version):
        raise SspError(f"{what}: SSP version {root.get('version')!r}; pneumaroll reads "
                       f"{version}x")
    checker = _schema(schema)
    if not checker.validate(root):
        error = checker.error_log[0]
        raise SspError(f"{what}: {member} does not validate against SSP 1.0 (line {error.line}: "
                       f"{_one_line(error.message)})")
    return root


def _value(element, where):
    """A parameter value of an ``ssv:Parameter``: Real as float, Boolean as bool."""
    real = element.find("ssv:Real", _NS)
    if real is not None:
        return finite_number(real.get("value"), f"{where}: parameter {element.get('name')!r}")
    boolean = element.find("ssv:Boolean", _NS)
    if boolean is not None:
        return boolean.get("value") in ("true", "1")
    integer = element.find("ssv:Integer", _NS)
    if integer is not None:
        return finite_number(integer.get("value"), f"{where}: parameter {element.get('name')!r}")
    raise SspError(f"{where}: parameter {element.get('name')!r} is not Real, Integer or Boolean")


def _parameter_sets(archive, element, what):
    """``(values, set names)`` of an element's parameter bindings."""
    values, names = {}, []
    for binding in element.findall("ssd:ParameterBindings/ssd:ParameterBinding", _NS):
        if binding.find("ssd:ParameterMapping", _NS) is not None:
            raise SspError(f"{what}: parameter mappings are not supported (component "
                           f"{element.get('name')!r}); give the values by FMU variable name")
        prefix = binding.get("prefix", "")
        sets = binding.findall("ssd:ParameterValues/ssv:ParameterSet", _NS)
        if binding.get("source"):
            sets.append(_parse(archive, binding.get("source"),
                               "SystemStructureParameterValues.xsd", what))
        for parameter_set in sets:
            names.append(parameter_set.get("name"))
            for p in parameter_set.findall("ssv:Parameters/ssv:Parameter", _NS):
                name = p.get("name")
                if prefix and name.startswith(prefix):
                    name = name[len(prefix):]
                values[name] = _value(p, what)
    return values, tuple(names)


def _osp_step(root, what):
    step = root.find("ssd:DefaultExperiment/ssd:Annotations/ssc:Annotation"
                     f"[@type='{OSP_ANNOTATION}']//osp:FixedStepAlgorithm", _NS)
    if step is None:
        return None
    return finite_number(step.get("baseStepSize"), f"{what}: the OSP baseStepSize", positive=True,
                   allow_zero=False)


def read_package(path):
    """Read and validate the package at ``path``; returns a :class:`Package`."""
    path = Path(path)
    what = path.name
    special = special_file(path)
    if special:  # refused unopened: opening a FIFO waits for a writer forever
        raise SspError(f"SSP package {str(path)!r} is a {special}, not a regular file")
    if not path.is_file():
        raise SspError(f"SSP package {str(path)!r} does not exist")
    try:
        archive = zipfile.ZipFile(path)
    except (zipfile.BadZipFile, zipfile.LargeZipFile, ValueError, EOFError, NotImplementedError) as exc:
        raise SspError(f"{what} is not an SSP package (not a readable zip archive: {exc})") from None
    except OSError as exc:
        raise SspError(f"cannot read SSP package {str(path)!r}: {exc.strerror or exc}") from None
    with archive:
        check_members(archive, what)
        root = _parse(archive, SSD_FILE, "SystemStructureDescription.xsd", what, version="1.")
        system = root.find("ssd:System", _NS)
        if system.find("ssd:Elements/ssd:System", _NS) is not None:
            raise SspError(f"{what}: nested systems are not supported; put the components in "
                           "the top-level system")
        components = {}
        for c in system.findall("ssd:Elements/ssd:Component", _NS):
            name, source = _component_name(c.get("name"), what), c.get("source")
            if name in components:
                raise SspError(f"{what}: two components are named {name!r}")
            kind = c.get("type", "application/x-fmu-sharedlibrary")
            if kind != "application/x-fmu-sharedlibrary":
                raise SspError(f"{what}: component {name!r} is a {kind}, not an FMU")
            if source not in archive.namelist():
                raise SspError(f"{what}: component {name!r} has source {source!r}, which is "
                               "not in the archive")
            values, sets = _parameter_sets(archive, c, what)
            connectors = {e.get("name"): e.get("kind")
                          for e in c.findall("ssd:Connectors/ssd:Connector", _NS)}
            components[name] = Component(name, source, connectors, values, sets)
        connections = []
        for e in system.findall("ssd:Connections/ssd:Connection", _NS):
            if e.find("ssc:LinearTransformation", _NS) is not None or \
                    e.find("ssd:LinearTransformation", _NS) is not None:
                raise SspError(f"{what}: connection {e.get('startElement')}.{e.get('startConnector')}"
                               " has a transformation; pneumaroll couples variables one to one")
            start, end = e.get("startElement"), e.get("endElement")
            if not start or not end:
                raise SspError(f"{what}: connection {e.get('startConnector')} -> "
                               f"{e.get('endConnector')} must name startElement and endElement "
                               "(system connectors are not supported)")
            # FMI 3.0 FMUs connect the drive-axle signals as arrays: read as their elements.
            connections += element_connections((start, e.get("startConnector"), end, e.get("endConnector")))
        experiment = root.find("ssd:DefaultExperiment", _NS)
        start_time, stop = 0.0, None
        if experiment is not None:
            start_time = finite_number(experiment.get("startTime", 0.0),
                                 f"{what}: the default experiment's startTime")
            if experiment.get("stopTime") is not None:
                stop = finite_number(experiment.get("stopTime"),
                               f"{what}: the default experiment's stopTime", positive=True,
                               allow_zero=False)
        return Package(path, root.get("name"), components, connections, start_time, stop,
                       _osp_step(root, what))


@dataclass
class CoupledSystem:
    """The coupled system found in a package.

    ``truck`` and ``pneumatics`` are the components of the coupling interface; ``scenario``
    is the pneumaroll scenario FMU feeding the truck's other inputs (or None).
    """

    package: Package
    truck: Component
    pneumatics: Component
    scenario: Component | None


def coupling_roles(package):
    """Find truck and pneumatics by the coupling connections; refuse with one line otherwise."""
    what = package.path.name
    names = package.components
    pairs = {}
    for start, sc, end, ec in package.connections:
        for element in (start, end):
            if element not in names:
                raise SspError(f"{what}: connection names element {element!r}, which is not a "
                               "component of the system")
        pairs.setdefault((start, end), set()).add((sc, ec))
    forward = {(f"x_{c}", f"x_{c}") for c in CORNERS} | {(f"v_{c}", f"v_{c}") for c in CORNERS}
    backward = {(f"F_{c}", f"F_{c}") for c in CORNERS}
    found = [(a, b) for (a, b), links in pairs.items()
             if forward <= links and backward <= pairs.get((b, a), set())]
    if len(found) != 1:
        missing = ", ".join(f"{a.split('.')[1]} -> {b.split('.')[1]}" for a, b in CONNECTIONS)
        how = "no" if not found else "more than one"
        raise SspError(f"{what}: {how} pair of components is connected by the coupling "
                       f"interface (truck -> pneumatics and back: {missing})")
    truck, pneumatics = (names[n] for n in found[0])
    scenario = None
    drives = {(truck.name, n, n) for n in TRUCK_COUPLING_OUTPUTS}
    for start, sc, end, ec in package.connections:
        if end == pneumatics.name and (start, sc, ec) not in drives:
            raise SspError(f"{what}: pneumatic input {ec!r} comes from {start}.{sc}; only the "
                           "truck's x and v may drive the pneumatics")
        if end != truck.name:
            continue
        if start == pneumatics.name and sc == ec and ec in TRUCK_INPUTS[:4]:
            continue
        if ec not in SCENARIO_SIGNALS or sc != ec:
            raise SspError(f"{what}: truck input {ec!r} comes from {start}.{sc}; pneumaroll "
                           "plays a_y and z_r_* only from a scenario FMU of the same names")
        if scenario is not None and scenario.name != start:
            raise SspError(f"{what}: the truck's scenario inputs come from two components "
                           f"({scenario.name!r} and {start!r})")
        scenario = names[start]
    return CoupledSystem(package, truck, pneumatics, scenario)


def scenario_document(package, component):
    """The scenario data inside a scenario FMU of the package; refuses any other FMU."""
    what = package.path.name
    with zipfile.ZipFile(package.path) as archive:
        data = read_member(archive, component.source, what, MAX_SCENARIO_FMU_BYTES)
    try:
        fmu = zipfile.ZipFile(io.BytesIO(data))
    except (zipfile.BadZipFile, zipfile.LargeZipFile, ValueError, EOFError, NotImplementedError):
        raise SspError(f"{what}: component {component.name!r} ({component.source}) is not an "
                       "FMU (not a zip archive)") from None
    member = f"resources/{SCENARIO_FILE}"
    with fmu:
        inner = f"{what}: {component.source}"
        check_members(fmu, inner)
        if member not in fmu.namelist():
            raise SspError(f"{what}: component {component.name!r} feeds the truck's scenario "
                           "inputs but is not a pneumaroll scenario FMU (no "
                           f"resources/{SCENARIO_FILE}); pneumaroll cannot play it")
        text = read_member(fmu, member, inner, MAX_SCENARIO_FMU_BYTES)
    try:
        doc = json.loads(text)
    except (ValueError, RecursionError) as exc:
        raise SspError(f"{what}: {component.name}'s {SCENARIO_FILE} is not JSON: "
                       f"{str(exc).splitlines()[0] if str(exc) else type(exc).__name__}") from None
    if not isinstance(doc, dict):
        raise SspError(f"{what}: {component.name}'s {SCENARIO_FILE} is not a JSON object")
    if doc.get("format") != SCENARIO_FORMAT:
        raise SspError(f"{what}: {component.name}'s scenario has format {doc.get('format')!r}, "
                       f"pneumaroll reads {SCENARIO_FORMAT}")
    return doc


_ROLE = re.compile(r"[a-z]+\Z")


def extract_fmu(package, component, folder, role):
    """Copy the component's FMU into ``folder`` (a folder the caller made) as ``<role>.fmu``;
    returns its path.  ``role`` is the project's word for the component (``"truck"``,
    ``"pneumatics"``): the component's name and source are data and never become a path."""
    if not _ROLE.fullmatch(role):
        raise ValueError(f"role {role!r} is not a plain word")
    target = inside(folder, Path(folder) / f"{role}.fmu")
    with zipfile.ZipFile(package.path) as archive:
        return copy_member(archive, component.source, target, package.path.name, MAX_FMU_BYTES)


def scenario_signals(package, component):
    """``{input: signal}`` of the scenario FMU ``component``."""
    doc = scenario_document(package, component)
    inputs = doc.get("inputs", {})
    if not isinstance(inputs, dict):
        raise SspError(f"{package.path.name}: {component.name}'s scenario 'inputs' is not a "
                       "table of signals")
    try:
        return doc, {name: from_data(spec, f"{component.name}.{name}")
                     for name, spec in inputs.items()}
    except SignalDataError as exc:
        raise SspError(f"{package.path.name}: {exc}") from None
