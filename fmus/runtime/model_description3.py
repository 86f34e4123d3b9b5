"""The FMI 3.0 modelDescription.xml of a pneumaroll slave (written by the slave at build time).

The same table as the FMI 2.0 description (:mod:`.model_description`) drives it: the slave's
registered variables with their units, display units, start values and the direct
feedthrough of the interface table.  Per-corner signals become ``Float64`` arrays
(:mod:`.fmi3_arrays`); an array's output dependencies are the union of its elements'.
The runtime never reads it.
"""
from __future__ import annotations

import re
import uuid
from xml.etree.ElementTree import Element, SubElement

from pythonfmu import Boolean

from .fmi3_arrays import ELEMENTS_ANNOTATION, fmi3_variables, time_reference
from .fmi3_events import has_valves, offers_early_return
from .model_description import shared_elements

CO_SIMULATION = {
    "needsExecutionTool": "true", "canBeInstantiatedOnlyOncePerProcess": "false",
    "canGetAndSetFMUState": "true", "canSerializeFMUState": "true",
    "providesDirectionalDerivatives": "false", "providesAdjointDerivatives": "false",
    "providesPerElementDependencies": "false", "canHandleVariableCommunicationStepSize": "true",
    "maxOutputDerivativeOrder": "0", "providesIntermediateUpdate": "false",
    "mightReturnEarlyFromDoStep": "false", "canReturnEarlyAfterIntermediateUpdate": "false",
    "hasEventMode": "false", "providesEvaluateDiscreteStates": "false",
}
"""Capability attributes of the ``CoSimulation`` element; the binary (``fmi3_cs.c``) agrees."""

EARLY_RETURN = {"mightReturnEarlyFromDoStep": "true"}
"""What the truck and the pneumatic FMUs add (:mod:`.fmi3_events`): a step may end at a valve
opening or closing, or at a wheel's lift-off or landing."""
IN_STEP = {"providesIntermediateUpdate": "true", "canReturnEarlyAfterIntermediateUpdate": "true"}
"""What a pneumatic FMU adds: it offers the host its sub-step points to set the spring motion
at (its inputs and outputs carry ``intermediateUpdate="true"``)."""


def instantiation_token(slave):
    """The FMU's instantiation token: from its model name and source hash, distinct from the
    FMI 2.0 FMU's GUID of the same model."""
    token = uuid.uuid5(uuid.NAMESPACE_URL,
                       f"pneumaroll-fmi3:{slave.modelName}:{slave.manifest['hash']}")
    return f"{{{token}}}"


def model_description(slave, meta, dependencies):
    """The FMI 3.0 ``fmiModelDescription`` element of ``slave`` (a ``PneumarollSlave``).

    ``meta[vr]`` is ``(unit, start, display unit or None)`` of the slave's value reference
    ``vr``; ``dependencies`` maps each output (FMI 2.0 name) to the inputs it depends on
    directly.
    """
    root = Element("fmiModelDescription", {
        "fmiVersion": "3.0", "modelName": slave.modelName,
        "instantiationToken": instantiation_token(slave), "description": slave.description,
        "version": slave.version,
        "generationTool": f"pneumaroll {slave.version} (sources {slave.manifest['hash']})",
        "variableNamingConvention": "flat"})
    in_step = has_valves(slave)
    SubElement(root, "CoSimulation", {"modelIdentifier": slave.modelName, **CO_SIMULATION,
                                      **(EARLY_RETURN if offers_early_return(slave) else {}),
                                      **(IN_STEP if in_step else {})})
    units_module = shared_elements(root, slave, meta)
    variables = SubElement(root, "ModelVariables")
    SubElement(variables, "Float64", name="time", valueReference=str(time_reference(slave)),
               causality="independent", variability="continuous",
               description="Simulation time")
    table = fmi3_variables(slave)
    for var in table:
        element = _variable_xml(slave, var, meta, units_module)
        if in_step and element.get("causality") in ("input", "output"):
            element.set("intermediateUpdate", "true")
        variables.append(element)
    _model_structure(root, slave, table, dependencies)
    return root


def _model_structure(root, slave, table, dependencies):
    owner = {name: var for var in table for name in var.element_names()}
    structure = SubElement(root, "ModelStructure")
    outputs = [v for v in table if slave.vars[v.value_reference].causality.name == "output"]
    for var in outputs:
        inputs = {owner[i].value_reference for name in var.element_names()
                  for i in dependencies.get(name, ())}
        SubElement(structure, "Output", valueReference=str(var.value_reference),
                   dependencies=" ".join(map(str, sorted(inputs))))
    for var in outputs:
        # No dependency list: after initialisation an output may depend on any input or
        # parameter (the conservative statement).
        SubElement(structure, "InitialUnknown", valueReference=str(var.value_reference))


def _variable_xml(slave, var, meta, units_module):
    first = slave.vars[var.value_reference]
    description = first.description
    if var.is_array:
        generic = re.sub(rf"\b{var.corners[0]}\b", "<corner>", description)
        description = f"{generic} (array over the corners {', '.join(var.corners)})"
    attrib = {"name": var.name, "valueReference": str(var.value_reference),
              "description": description, "causality": first.causality.name,
              "variability": first.variability.name}
    if first.initial is not None:
        attrib["initial"] = first.initial.name
    settable = first.causality.name in ("parameter", "input") or attrib.get("initial") in ("exact", "approx")
    starts = [meta[vr][1] for vr in var.elements]
    if isinstance(first, Boolean):
        if settable:
            attrib["start"] = " ".join(str(bool(s)).lower() for s in starts)
        return Element("Boolean", attrib)
    unit, _, display = meta[var.value_reference]
    if unit:
        attrib["unit"] = unit
        shown = units_module.display_unit(unit, display)
        if shown:
            attrib["displayUnit"] = shown.name
    if settable and all(s is not None for s in starts):
        attrib["start"] = " ".join(repr(float(s)) for s in starts)
    element = Element("Float64", attrib)
    if var.is_array:
        annotations = SubElement(element, "Annotations")
        SubElement(annotations, "Annotation", type=ELEMENTS_ANNOTATION).text = " ".join(var.corners)
        SubElement(element, "Dimension", start=str(len(var.elements)))
    return element


def mark_native(root):
    """Make ``root`` (an FMI 3.0 ``fmiModelDescription``) the description of a native FMU,
    whose whole run time is its C binary: ``needsExecutionTool="false"`` (its sources are
    listed in ``sources/buildDescription.xml``, :func:`build_description`)."""
    root.find("CoSimulation").set("needsExecutionTool", "false")
    return root


def build_description(model_identifier, source_files, language="C11"):
    """The ``fmiBuildDescription`` element (FMI 3.0, section 2.4.8) of a native FMU: one build
    configuration, every platform, the C files in ``sources/`` compiled together with that
    folder as include directory, linked with the C math library."""
    root = Element("fmiBuildDescription", fmiVersion="3.0")
    config = SubElement(root, "BuildConfiguration", modelIdentifier=model_identifier)
    files = SubElement(config, "SourceFileSet", language=language)
    for name in source_files:
        SubElement(files, "SourceFile", name=name)
    SubElement(files, "IncludeDirectory", name=".")
    SubElement(config, "Library", name="m", external="true",
               description="the C math library (libm; part of the C library on Windows)")
    return root
