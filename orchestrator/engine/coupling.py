"""The FMU pair and its connections (the paper's Figure 20).

The truck sends each drive-axle airspring its compression ``x_c`` and rate ``v_c``; the
pneumatic model returns the airspring forces ``F_c``.  The truck's other inputs are the
scenario's ``a_y`` and road heights.  :class:`CoupledFMUs` owns the two instances and the value
reference ports the master exchanges through, one FMI call per direction.
"""
from __future__ import annotations

from pneumaroll.interface import ALL_CORNERS, pneumatic_interface, truck_interface
from pneumaroll.layout import CLOSED, CORNERS

from .fmu import FMUError
from .fmu3 import open_fmu

_TRUCK = truck_interface()
_PNEUMATICS = pneumatic_interface(CLOSED)  # the rows every layout shares

TRUCK_INPUTS = _TRUCK.input_names
PNEUMATIC_INPUTS = _PNEUMATICS.input_names
PNEUMATIC_COUPLING_OUTPUTS = [f"F_{c}" for c in CORNERS]
TRUCK_COUPLING_OUTPUTS = [f"x_{c}" for c in CORNERS] + [f"v_{c}" for c in CORNERS]

CONNECTIONS = ([(f"truck.x_{c}", f"pneumatics.x_{c}") for c in CORNERS]
               + [(f"truck.v_{c}", f"pneumatics.v_{c}") for c in CORNERS]
               + [(f"pneumatics.F_{c}", f"truck.F_{c}") for c in CORNERS])
"""Signal paths of every connection, source first."""

YAW_PLANE_CONNECTIONS = ([("yaw.a_y_tractor", "truck.a_y")]
                         + [(f"truck.F_tire_{c}", f"yaw.F_tire_{c}") for c in ALL_CORNERS])
"""A steered vehicle's connections of its yaw plane beside the pair (docs/model.md 10.6,
:mod:`.yaw_coupling`), source first: the tractor's lateral acceleration to the truck, the
truck's tire loads back (the same names on both sides)."""


def _required(interface, outputs):
    """``(name, causality, unit)`` of every input and of the ``outputs`` named, from the
    model's interface table."""
    rows = list(interface.inputs) + [interface[name] for name in outputs]
    return [(v.name, v.causality.value, v.unit) for v in rows]


# What a swapped-in FMU must offer: (name, causality, unit).
REQUIRED = {
    "truck": _required(_TRUCK, TRUCK_COUPLING_OUTPUTS + ["roll", "pitch"]),
    "pneumatics": _required(_PNEUMATICS, PNEUMATIC_COUPLING_OUTPUTS),
}


def real_outputs(instance):
    """Every Real output of an FMU instance, in its model description's order."""
    return [v.name for v in instance.variables.values() if v.causality == "output" and v.type == "Real"]


def check_interface(instance, role):
    """Refuse an FMU that lacks a coupling variable or has it with the wrong causality or
    unit; the error names the variable."""
    for name, causality, unit in REQUIRED[role]:
        var = instance.variables.get(name)
        if var is None:
            raise FMUError(instance.name, "interface check", "invalid",
                           reason=f"{instance.path.name} has no variable {name!r} (needed as {causality})")
        if var.causality != causality:
            raise FMUError(instance.name, "interface check", "invalid",
                           reason=f"{name!r} in {instance.path.name} is {var.causality}, needs {causality}")
        declared = getattr(var, "unit", None) or (var.declaredType.unit if var.declaredType else None)
        if declared is not None and declared != unit:
            raise FMUError(instance.name, "interface check", "invalid",
                           reason=f"{name!r} in {instance.path.name} has unit {declared!r}, needs {unit!r}")


class CoupledFMUs:
    """The truck and pneumatic instances with their exchange ports.

    Attributes
    ----------
    truck_out_names, pneumatic_out_names : list of str
        Every Real output of each FMU, in the order the ports return them.
    """

    def __init__(self, truck_path, pneumatics_path, debug_logging=False):
        self.truck = open_fmu(truck_path, "truck", debug_logging=debug_logging)
        try:
            self.pneumatics = open_fmu(pneumatics_path, "pneumatics", debug_logging=debug_logging)
        except Exception:
            self.truck.free()
            raise
        try:
            check_interface(self.truck, "truck")
            check_interface(self.pneumatics, "pneumatics")
        except FMUError:
            self.free()
            raise
        t, p = self.truck, self.pneumatics
        self.truck_out_names = real_outputs(t)
        self.pneumatic_out_names = real_outputs(p)
        self.truck_in = t.port(TRUCK_INPUTS)
        self.truck_out = t.port(self.truck_out_names)
        self.pneu_in = p.port(PNEUMATIC_INPUTS)
        self.pneu_out = p.port(self.pneumatic_out_names)
        # Positions of the coupling signals inside the full output vectors.
        self.idx_xv = [self.truck_out_names.index(n) for n in TRUCK_COUPLING_OUTPUTS]
        self.idx_F = [self.pneumatic_out_names.index(n) for n in PNEUMATIC_COUPLING_OUTPUTS]

    def free(self):
        for inst in (getattr(self, "pneumatics", None), getattr(self, "truck", None)):
            if inst is not None:
                inst.free()

    def describe(self):
        return {"truck": self.truck.describe(), "pneumatics": self.pneumatics.describe()}
