"""The SSP 1.0 profile pneumaroll writes: what libcosim, Ecos and fmpy.ssp all accept.

``version="1.0"`` (``"2.0"`` is refused by fmpy and Ecos); the literal prefixes ``ssd``,
``ssc``, ``ssv`` declared on the root element; components with an explicit media type and a
``source`` inside the archive; every connected variable declared as a connector of type
``ssc:Real``; connections naming both elements; parameters in ``.ssv`` files bound to their
component; a default experiment with the Open Simulation Platform's fixed-step annotation
(libcosim crashes on a package without a step size).  Linear transformations, parameter
mappings (``.ssm``) and units are left out: each tool treats them differently.
"""
from __future__ import annotations

SSD_FILE = "SystemStructure.ssd"
VERSION = "1.0"
NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
}
OSP_NS = "http://opensimulationplatform.com/SSP/OSPAnnotations"
OSP_ANNOTATION = "com.opensimulationplatform"
FMU_TYPE = "application/x-fmu-sharedlibrary"
SSV_TYPE = "application/x-ssp-parameter-set"
PARAMETER_SET = "pneumaroll"
"""Name of the parameter set of an exported package (Ecos applies a set only when it is named
at initialisation: ``sim.init(parameter_set="pneumaroll")``)."""


def q(prefix, name):
    """Clark notation ``{namespace}name`` of an SSP element."""
    return f"{{{NS[prefix] if prefix in NS else OSP_NS}}}{name}"
