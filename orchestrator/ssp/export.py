"""``pneumaroll export-ssp``: the coupled system of one scenario and layout as an SSP package.

The package holds the truck FMU, the pneumatic FMU of the layout and a scenario FMU built for
the scenario (it plays ``a_y`` and the road heights), the twelve connections of the coupling
interface plus the seven scenario signals, the parameter overrides as the parameter set
:data:`~.profile.PARAMETER_SET` (one ``.ssv`` per component) and the scenario's stop time and
step as the default experiment.  The archive is deterministic: the same scenario, layout,
overrides and FMU sources give the same bytes.

A steered vehicle on a steered scenario (``--vehicle tractor-semitrailer``) adds its yaw-plane
FMU (docs/model.md 10.6): the scenario FMU plays ``steer`` and ``speed`` to it instead of
``a_y``, the yaw plane gives the truck its ``a_y`` and takes the truck's tire loads
(:data:`~..engine.coupling.YAW_PLANE_CONNECTIONS`); its parameters (the vehicle's, and the
semitrailer's tire loads at rest, which no roll plane gives it yet) are its parameter set.
"""
from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

from lxml import etree

from pneumaroll import __version__
from pneumaroll.signal_data import to_data

from ..engine.coupling import CONNECTIONS, YAW_PLANE_CONNECTIONS
from ..inputs.overrides import resolve
from ..inputs.scenarios import TRUCK_INPUTS as SCENARIO_INPUTS, Scenario, load
from ..records.outdir import file_stamp, output_file
from ..records.storage import atomic_path
from . import SspError
from .archive import normalised_zip, zip_bytes
from .array_connectors import array_connections
from .profile import (FMU_TYPE, NS, OSP_ANNOTATION, OSP_NS, PARAMETER_SET, SSD_FILE, SSV_TYPE,
                      VERSION, q)

GENERIC_STEP = 1e-3
"""Default communication step of an exported package [s]. Generic masters (libcosim, Ecos,
fmpy.ssp) hold their inputs over a step (zero-order hold), so the package carries the step at
which a held exchange keeps the roll error near 1e-3 of its peak (docs/performance.md), not the
longer step that pneumaroll's own extrapolating master needs."""

SCENARIO_FMU = "ScenarioPlayer"
SCENARIO_FILE = "pneumaroll_scenario.json"  # the scenario FMU's resource (fmus/runtime/scenario_slave.py)
SCENARIO_FORMAT = 1
SCENARIO_SIGNALS = SCENARIO_INPUTS  # a_y and the six road heights
STEERED_SIGNALS = ("steer", "speed")
"""What the scenario FMU of a steered scenario plays to the yaw plane (besides the road)."""
OBSERVED = ("roll", "pitch", "heave")
"""Truck outputs declared as (unconnected) connectors: fmpy.ssp records connectors only."""


def scenario_document(scenario):
    """The scenario FMU's resource: the scenario's signals and times as JSON-able data."""
    return {"format": SCENARIO_FORMAT, "name": scenario.name,
            "description": scenario.description, "paper": scenario.paper,
            "stop_time": scenario.stop_time, "step": scenario.step,
            "output_interval": scenario.output_interval, "settle_from": scenario.settle_from,
            "inputs": {**{name: to_data(scenario.inputs[name])
                          for name in SCENARIO_SIGNALS if name in scenario.inputs},
                       **({"steer": to_data(scenario.steer), "speed": to_data(scenario.speed)}
                          if scenario.steer is not None else {})}}


def build_scenario_fmu(scenario, target, fmi_version=2):
    """Build the scenario FMU (FMI 2.0, or 3.0 with ``fmi_version=3``) playing ``scenario``
    into ``target``; returns the path."""
    from pneumaroll.fmus.builder.build import build_fmu
    text = json.dumps(scenario_document(scenario), indent=1, sort_keys=True) + "\n"
    return build_fmu(SCENARIO_FMU, resources={SCENARIO_FILE: text.encode()}, target=target,
                     fmi_version=fmi_version)


def _xml(root):
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)


def _number(value):
    return repr(float(value))


def parameter_set_xml(values, name=PARAMETER_SET):
    """An ``.ssv`` document of ``values`` (FMU variable names -> SI number or bool)."""
    root = etree.Element(q("ssv", "ParameterSet"), nsmap={"ssv": NS["ssv"], "ssc": NS["ssc"]},
                         version=VERSION, name=name)
    parameters = etree.SubElement(root, q("ssv", "Parameters"))
    for variable, value in sorted(values.items()):
        p = etree.SubElement(parameters, q("ssv", "Parameter"), name=variable)
        if isinstance(value, bool):
            etree.SubElement(p, q("ssv", "Boolean"), value=str(value).lower())
        else:
            etree.SubElement(p, q("ssv", "Real"), value=_number(value))
    return _xml(root)


def system_structure_xml(name, description, components, connections, stop_time, step):
    """The ``SystemStructure.ssd`` document.

    Parameters
    ----------
    components : list of dict
        ``{"name", "source", "connectors": [(name, kind)], "parameters": ssv path or None}``.
    connections : list of tuple
        ``(start element, start connector, end element, end connector)``.
    """
    nsmap = {"ssd": NS["ssd"], "ssc": NS["ssc"], "ssv": NS["ssv"], "osp": OSP_NS}
    root = etree.Element(q("ssd", "SystemStructureDescription"), nsmap=nsmap, version=VERSION,
                         name=name, generationTool=f"pneumaroll {__version__}")
    system = etree.SubElement(root, q("ssd", "System"), name=name, description=description)
    elements = etree.SubElement(system, q("ssd", "Elements"))
    for component in components:
        c = etree.SubElement(elements, q("ssd", "Component"), name=component["name"],
                             type=FMU_TYPE, source=component["source"])
        connectors = etree.SubElement(c, q("ssd", "Connectors"))
        for connector, kind in component["connectors"]:
            e = etree.SubElement(connectors, q("ssd", "Connector"), name=connector, kind=kind)
            etree.SubElement(e, q("ssc", "Real"))
        if component.get("parameters"):
            bindings = etree.SubElement(c, q("ssd", "ParameterBindings"))
            etree.SubElement(bindings, q("ssd", "ParameterBinding"), type=SSV_TYPE,
                             source=component["parameters"])
    links = etree.SubElement(system, q("ssd", "Connections"))
    for start, start_connector, end, end_connector in connections:
        etree.SubElement(links, q("ssd", "Connection"), startElement=start,
                         startConnector=start_connector, endElement=end,
                         endConnector=end_connector)
    experiment = etree.SubElement(root, q("ssd", "DefaultExperiment"), startTime="0.0",
                                  stopTime=_number(stop_time))
    annotations = etree.SubElement(experiment, q("ssd", "Annotations"))
    annotation = etree.SubElement(annotations, q("ssc", "Annotation"), type=OSP_ANNOTATION)
    algorithm = etree.SubElement(annotation, q("osp", "Algorithm"))
    etree.SubElement(algorithm, q("osp", "FixedStepAlgorithm"), baseStepSize=_number(step))
    return _xml(root)


def _coupling_connections(steered=False):
    """The connections of the coupling interface as SSD tuples (component names = roles),
    with the yaw plane's of a steered package."""
    out = []
    for source, target in CONNECTIONS + (YAW_PLANE_CONNECTIONS if steered else []):
        (a, ac), (b, bc) = source.split("."), target.split(".")
        out.append((a, ac, b, bc))
    return out


def _scenario_connections(steered):
    """The scenario FMU's connections: ``a_y`` and the road heights to the truck, or for a
    steered package ``steer`` and ``speed`` to the yaw plane and the road to the truck."""
    if not steered:
        return [("scenario", n, "truck", n) for n in SCENARIO_SIGNALS]
    return ([("scenario", n, "yaw", n) for n in STEERED_SIGNALS]
            + [("scenario", n, "truck", n) for n in SCENARIO_SIGNALS if n != "a_y"])


def package_members(scenario, layout, truck_start, pneu_start, fmus, yaw_start=None):
    """``[(archive name, bytes)]`` of the package; ``fmus`` maps role -> FMU path (and
    ``"yaw"`` with ``yaw_start``, the yaw plane's start values, for a steered package)."""
    steered = "yaw" in fmus
    coupling = _coupling_connections(steered)
    signals = _scenario_connections(steered)
    connections = array_connections(coupling + signals, fmus)  # FMI 3.0: x_ml ... -> x
    kinds = {}
    for start, sc, end, ec in connections:
        kinds.setdefault(start, []).append((sc, "output"))
        kinds.setdefault(end, []).append((ec, "input"))
    kinds["truck"] += [(name, "output") for name in OBSERVED]
    files = {role: f"resources/{Path(path).name}" for role, path in fmus.items()}
    parameters = {"truck": truck_start, "pneumatics": pneu_start, "yaw": yaw_start}
    roles = ("truck", "pneumatics", "scenario") + (("yaw",) if steered else ())
    components, members = [], []
    for role in roles:
        ssv = f"resources/{role}.ssv" if parameters.get(role) else None
        components.append({"name": role, "source": files[role],
                           "connectors": sorted(set(kinds[role]), key=kinds[role].index),
                           "parameters": ssv})
        if ssv:
            members.append((ssv, parameter_set_xml(parameters[role])))
    description = (f"pneumaroll scenario {scenario.name!r} with the {layout} pneumatic "
                   f"layout: {scenario.description}").strip()
    ssd = system_structure_xml(f"{scenario.name}-{layout}", description, components,
                               connections, scenario.stop_time, scenario.step)
    members += [(files[role], normalised_zip(fmus[role])) for role in roles]
    return [(SSD_FILE, ssd)] + sorted(members)


def export_ssp(scenario, layout, out, overrides=None, fmu_dir=None, step=GENERIC_STEP,
               fmi_version=2, vehicle=None):
    """Write the SSP package of ``scenario`` with the ``layout`` to ``out``.

    Parameters
    ----------
    scenario : str or Scenario
        A built-in name, a scenario file, or a loaded (vehicle) scenario.
    layout : str, path or Layout
        The pneumatic layout: ``"oe"``, ``"balanced"``, a layout file or a Layout.
    out : path-like
        The ``.ssp`` file to write (atomically).
    overrides : dict, optional
        Parameters by dotted name, merged over the scenario's; they become the package's
        parameter set (with the truck's ``F0`` derived from the pneumatics as for a run).
    fmu_dir : path-like, optional
        Folder of the built truck and pneumatic FMUs (built when missing).
    step : float
        The default experiment's communication step [s] (:data:`GENERIC_STEP`); it must
        divide the scenario's stop time.
    fmi_version : {2, 3}
        Package the FMI 2.0 FMUs (default) or the FMI 3.0 ones, whose drive-axle signals are
        connected as arrays (:mod:`.array_connectors`).
    vehicle : str, path or Vehicle, optional
        The vehicle, as ``run`` takes it (None: the paper's tractor, driven by ``a_y``); a
        steered one on a steered scenario adds its yaw-plane FMU (FMI 2.0).

    Returns
    -------
    pathlib.Path
    """
    from ..inputs.fmu_files import fmu_path
    if not isinstance(scenario, Scenario):
        scenario = load(scenario)
    if not scenario.co_simulated:
        raise SspError(f"scenario {scenario.name!r} is a bench ({scenario.kind}: one component alone); "
                       "only vehicle scenarios couple the FMUs into a system")
    vehicle, steered = _package_vehicle(vehicle, scenario, fmi_version)
    from ..inputs.fmu_files import pneumatics_fmu_path
    from ..inputs.layout_files import resolve_layout
    plumbing = resolve_layout(layout)  # a built-in name, a layout file or a Layout
    layout = plumbing.name
    out = Path(out)
    if out.suffix != ".ssp":
        raise SspError(f"the package file must end in .ssp, got {str(out)!r}")
    from ..inputs.grid import GridError, check_step
    try:
        check_step(step, scenario.stop_time, "--step")
    except GridError as exc:
        raise SspError(str(exc)) from None
    scenario = scenario.replace(step=step)
    from ..inputs.vehicles import VehicleError, split_overrides
    try:
        vehicle, merged, _ = split_overrides(vehicle, scenario.parameters, overrides)
    except VehicleError as exc:
        raise SspError(str(exc)) from None
    truck_params, _, truck_start, pneu_start = resolve(layout, merged, layout=plumbing)
    fmus = {"truck": fmu_path("truck", fmu_dir, fmi_version=fmi_version),
            "pneumatics": pneumatics_fmu_path(plumbing, fmu_dir, fmi_version=fmi_version)}
    yaw_start = None
    if steered:
        fmus["yaw"] = fmu_path("yaw", fmu_dir, fmi_version=fmi_version)
        yaw_start = _yaw_start(vehicle, truck_params)
    with output_file(out) as target:  # a new file, or a package pneumaroll wrote
        with tempfile.TemporaryDirectory(prefix=f"pneumaroll-ssp_export-{os.getpid()}-") as tmp:
            fmus["scenario"] = build_scenario_fmu(scenario, Path(tmp) / f"{SCENARIO_FMU}.fmu",
                                                  fmi_version)
            data = zip_bytes(package_members(scenario, layout, truck_start, pneu_start, fmus,
                                             yaw_start), comment=file_stamp("ssp").encode())
        with atomic_path(target) as partial:
            Path(partial).write_bytes(data)
    return out


def _package_vehicle(spec, scenario, fmi_version):
    """``(vehicle, steered)``: the package's vehicle and whether its yaw plane is in it (a
    steered vehicle on a steered scenario; else the truck and its pneumatics alone), refused
    in one line where vehicle and scenario do not fit (as a run refuses them), where a path
    driver steers (it is the pneumaroll master's) and for FMI 3.0."""
    from ..engine.single_run import vehicle_for
    from ..inputs.fmu_files import RunError
    try:
        vehicle = vehicle_for(spec, scenario)
    except RunError as exc:
        raise SspError(str(exc)) from None
    if not (vehicle.yaw_plane and scenario.steered):
        return vehicle, False
    if scenario.driver:
        raise SspError(f"scenario {scenario.name!r} is steered by a path driver, which is the "
                       "pneumaroll master's and not an FMU: only a scenario with a steer table "
                       "(lane-change, ramp-steer, j-turn) is exported with its yaw plane")
    if int(fmi_version) != 2:
        raise SspError("a steered vehicle's package is FMI 2.0 in this version (leave out "
                       "--fmi-version 3)")
    return vehicle, True


def _yaw_start(vehicle, truck_params):
    """The yaw plane's parameter set in a package: the vehicle's start values (as a run
    gives them) and the semitrailer's tire loads at rest, which in a run the master holds
    (the semitrailer has no roll plane yet), as the start values of those inputs."""
    from pneumaroll.yaw_parameters import YawPlaneParams
    from pneumaroll.yaw_plane import LOAD_CORNERS, static_tire_loads
    start = vehicle.yaw_start(truck_params)
    loads = dict(zip(LOAD_CORNERS, static_tire_loads(YawPlaneParams(**start))))
    trailer = {f"F_tire_{c}": v for c, v in loads.items() if c.startswith("t")}
    return {**start, **trailer}
