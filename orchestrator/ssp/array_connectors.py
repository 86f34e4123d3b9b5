"""The connectors of an SSP package whose FMUs are FMI 3.0 ones.

The coupling is written with the scalar names of the interface table (``truck.x_ml`` to
``pneumatics.x_ml``).  An FMI 3.0 FMU of this project holds the drive-axle signals as arrays
(``x`` over ml, mr, rl, rr; docs/fmus.md), so there a connector is the array, and the four
element connections are one array connection.  A name the FMU has as it is (every name of an
FMI 2.0 FMU) stays.
"""
from __future__ import annotations

import zipfile
import xml.etree.ElementTree as ET


def variable_names(fmu_file):
    """``{name: is an array}`` of the variables in an FMU file's modelDescription."""
    with zipfile.ZipFile(fmu_file) as archive:
        root = ET.fromstring(archive.read("modelDescription.xml"))
    variables = root.find("ModelVariables")
    return {v.get("name"): v.find("Dimension") is not None for v in variables}


def connector_name(name, names):
    """The connector of scalar signal ``name`` in an FMU with variables ``names``."""
    if name in names:
        return name
    stem = name.rpartition("_")[0]
    return stem if names.get(stem) else name


def array_connections(connections, fmus):
    """``connections`` ``(start, connector, end, connector)`` with each connector named as
    the FMU of its component has it (:func:`connector_name`), repeated ones dropped."""
    names = {role: variable_names(path) for role, path in fmus.items()}
    out = []
    for start, sc, end, ec in connections:
        renamed = (start, connector_name(sc, names[start]), end, connector_name(ec, names[end]))
        if renamed not in out:
            out.append(renamed)
    return out


def element_connections(connection):
    """The scalar connections of one package connection: an array connection between two
    FMI 3.0 FMUs (``truck.x`` to ``pneumatics.x``: both connectors a stem of the drive-axle
    signals) as its four element connections (``x_ml`` ... ``x_rr``), any other as it is."""
    from pneumaroll import CORNERS
    start, sc, end, ec = connection
    if sc == ec and sc in COUPLED_ARRAYS:
        return [(start, f"{sc}_{c}", end, f"{ec}_{c}") for c in CORNERS]
    return [connection]


COUPLED_ARRAYS = ("x", "v", "F", "z_r")
"""The FMI 3.0 arrays of the signals a package connects: compressions, rates, forces, road
heights over the drive-axle corners."""
