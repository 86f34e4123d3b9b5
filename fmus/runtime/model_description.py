"""The modelDescription.xml of a pneumaroll slave (written by the slave itself at build time).

pythonfmu asks the slave for its description (``Fmi2Slave.to_xml``); this writes a complete
one: units and display units, descriptions, start values, capability flags that agree with the
build options and the model's interface table (``canInterpolateInputs``,
``maxOutputDerivativeOrder``), and a ModelStructure whose output dependencies are the direct feedthrough of
the model's interface table.  The runtime never reads it.
"""
from __future__ import annotations

import importlib
import uuid
from xml.etree.ElementTree import Element, SubElement

from pythonfmu import Boolean, Fmi2Causality

from . import units


def model_description(slave, meta, dependencies):
    """The ``fmiModelDescription`` element of ``slave`` (a ``PneumarollSlave``).

    ``meta[vr]`` is ``(unit, start, display unit or None)`` of value reference ``vr``; ``dependencies`` maps each
    output to the inputs it depends on directly.
    """
    guid = uuid.uuid5(uuid.NAMESPACE_URL, f"pneumaroll:{slave.modelName}:{slave.manifest['hash']}")
    root = Element("fmiModelDescription", {
        "fmiVersion": "2.0", "modelName": slave.modelName, "guid": f"{{{guid}}}",
        "description": slave.description, "version": slave.version,
        "generationTool": f"pneumaroll {slave.version} (sources {slave.manifest['hash']}) with PythonFMU",
        "variableNamingConvention": "flat", "numberOfEventIndicators": "0"})
    SubElement(root, "CoSimulation", {
        "modelIdentifier": slave.modelName, "needsExecutionTool": "true",
        "canHandleVariableCommunicationStepSize": "true",
        "canInterpolateInputs": str(bool(getattr(slave, "can_interpolate_inputs", False))).lower(),
        "maxOutputDerivativeOrder": str(int(getattr(slave, "max_output_derivative_order", 0))),
        "canRunAsynchronuously": "false",
        "canBeInstantiatedOnlyOncePerProcess": "false",
        "canNotUseMemoryManagementFunctions": "true", "canGetAndSetFMUstate": "true",
        "canSerializeFMUstate": "true", "providesDirectionalDerivative": "false"})
    units_module = shared_elements(root, slave, meta)
    variables = SubElement(root, "ModelVariables")
    index = {}
    for vr, var in slave.vars.items():
        index[var.name] = vr + 1
        variables.append(_variable_xml(vr, var, *meta[vr], units_module))
    structure = SubElement(root, "ModelStructure")
    outputs = [v for v in slave.vars.values() if v.causality == Fmi2Causality.output]
    deps = dependencies
    node = SubElement(structure, "Outputs")
    for var in outputs:
        ids = sorted(index[name] for name in deps.get(var.name, ()))
        SubElement(node, "Unknown", index=str(index[var.name]),
                   dependencies=" ".join(map(str, ids)))
    node = SubElement(structure, "InitialUnknowns")
    for var in outputs:
        # No dependency list: after initialisation an output may depend on any input or
        # parameter (the conservative statement).
        SubElement(node, "Unknown", index=str(index[var.name]))
    return root


def check_xml_text(root, illegal):
    """Refuse (``ValueError`` naming the element and attribute) a description holding text XML
    cannot carry (``illegal``: :func:`pneumaroll.naming.xml_illegal`); the readers refuse such
    text already, this is the last net before the file is written."""
    for element in root.iter():
        for key, value in [*element.attrib.items(), ("text", element.text or "")]:
            bad = illegal(value)
            if bad is not None:
                raise ValueError(f"modelDescription.xml: {element.tag} {key} holds the control "
                                 f"character {bad!r}, which XML cannot carry")


def _variable_xml(vr, var, unit, start, display, units_module):
    attrib = {"name": var.name, "valueReference": str(vr), "description": var.description,
              "causality": var.causality.name, "variability": var.variability.name}
    if var.initial is not None:
        attrib["initial"] = var.initial.name
    element = Element("ScalarVariable", attrib)
    if isinstance(var, Boolean):
        SubElement(element, "Boolean", start=str(bool(start)).lower())
        return element
    typ = {}
    if unit:
        typ["unit"] = unit
        shown = units_module.display_unit(unit, display)
        if shown:
            typ["displayUnit"] = shown.name
    if start is not None:
        typ["start"] = repr(float(start))
    SubElement(element, "Real", typ)
    return element


def shared_elements(root, slave, meta):
    """Append what both FMI versions' descriptions hold alike after the interface element:
    ``UnitDefinitions`` of the units ``meta`` uses, ``LogCategories``, ``DefaultExperiment``;
    returns the bundled physics' ``units`` module (for the variables' display units)."""
    units_module = _units_module(slave)
    root.append(units.unit_definitions({unit for unit, _, _ in meta if unit}, units_module))
    cats = SubElement(root, "LogCategories")
    for name, text in slave.log_categories.items():
        SubElement(cats, "Category", name=name, description=text)
    de = slave.default_experiment
    SubElement(root, "DefaultExperiment", startTime=repr(de.start_time),
               stopTime=repr(de.stop_time), stepSize=repr(de.step_size))
    return units_module


def _units_module(slave):
    # The physics package's __init__ does not import its units module; fetch it as a submodule.
    return importlib.import_module(f"{slave.phys.__name__}.units")


def mark_native(root, source_files):
    """Make ``root`` (an FMI 2.0 ``fmiModelDescription``) the description of a native FMU,
    whose whole run time is its C binary: ``needsExecutionTool="false"``, and the C files the
    FMU carries in ``sources/`` listed in ``<SourceFiles>`` (any earlier list replaced)."""
    cosim = root.find("CoSimulation")
    cosim.set("needsExecutionTool", "false")
    for old in cosim.findall("SourceFiles"):
        cosim.remove(old)
    files = SubElement(cosim, "SourceFiles")
    for name in source_files:
        SubElement(files, "File", name=name)
    return root
