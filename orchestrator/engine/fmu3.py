"""A thin typed layer over fmpy's FMI 3.0 Co-Simulation calls, with :class:`.fmu.FMUInstance`'s
interface, so that every master runs an FMI 3.0 FMU unchanged.

The masters address signals by their scalar names (``x_ml``, ``F_rr``); an FMI 3.0 FMU of this
project holds the per-corner signals as ``Float64`` arrays (``x``, ``F``; docs/fmus.md).
:class:`FMU3Instance` therefore presents every array element as a variable of its own,
named ``<array>_<label>`` with the element labels its modelDescription gives the array (the
``pneumaroll.elements`` annotation, :func:`array_labels`) and ``<array>[<i>]`` otherwise, and a port reads or writes the arrays it touches with one
``fmi3GetFloat64`` / ``fmi3SetFloat64`` call.  :func:`open_fmu` picks the class from the
file's ``fmiVersion``.
"""
from __future__ import annotations

import ctypes
from dataclasses import dataclass
from pathlib import Path

from .fmu import FMUError, FMUInstance, RawFunctions, extract_once


@dataclass(frozen=True)
class ElementVariable:
    """One scalar of an FMI 3.0 variable, as fmpy's FMI 2.0 ``ScalarVariable`` shows it to the
    masters: ``valueReference`` is ``(vr of the variable, index in it)``."""

    name: str
    causality: str
    variability: str
    type: str
    unit: str | None
    valueReference: tuple
    declaredType: object = None


def element_names(variable, labels=()):
    """The scalar names of an FMI 3.0 variable's elements (fmpy ``ModelVariable``):
    ``<array>_<label>`` with the labels its modelDescription gives it (:func:`array_labels`),
    else ``<array>[<i>]``."""
    size = 1
    for dimension in variable.dimensions:
        size *= int(dimension.start or 0)
    if not variable.dimensions:
        return [variable.name]
    if len(labels) == size:
        return [f"{variable.name}_{label}" for label in labels]
    return [f"{variable.name}[{i}]" for i in range(size)]


def array_labels(unzip_dir):
    """``{array name: element labels}`` of the arrays whose variable in the FMU's
    modelDescription carries pneumaroll's elements annotation (``fmi3_arrays``)."""
    import xml.etree.ElementTree as ET

    from pneumaroll.fmus.runtime.fmi3_arrays import ELEMENTS_ANNOTATION
    root = ET.parse(Path(unzip_dir) / "modelDescription.xml").getroot()
    labels = {}
    variables = root.find("ModelVariables")
    for variable in variables if variables is not None else ():
        for note in variable.iterfind("Annotations/Annotation"):
            if note.get("type") == ELEMENTS_ANNOTATION and note.text:
                labels[variable.get("name")] = tuple(note.text.split())
    return labels


def fmi_version(path):
    """The ``fmiVersion`` of an FMU file ("2.0", "3.0"), read from its modelDescription."""
    _, md, _ = extract_once(path)
    return md.fmiVersion


def open_fmu(path, name, logger=None, debug_logging=False, fmi_version_wanted=None):
    """An :class:`.fmu.FMUInstance` or :class:`FMU3Instance`, as the file's ``fmiVersion``
    says; ``fmi_version_wanted`` ("2" or "3") refuses a file of the other version."""
    version = fmi_version(path)
    if fmi_version_wanted is not None and not version.startswith(str(fmi_version_wanted)):
        raise FMUError(name, "check", "invalid",
                       reason=f"{path} is an FMI {version} FMU, not FMI {fmi_version_wanted}")
    cls = FMU3Instance if version.startswith("3.") else FMUInstance
    return cls(path, name, logger=logger, debug_logging=debug_logging)


class Float64Port:
    """A fixed list of scalar names, read or written with one FMI call over the arrays they
    belong to (an array only partly named is read first when written)."""

    def __init__(self, instance, names):
        self.instance = instance
        self.names = list(names)
        refs = [instance.vr(n) for n in self.names]
        arrays = list(dict.fromkeys(vr for vr, _ in refs))
        offsets, total = {}, 0
        for vr in arrays:
            offsets[vr] = total
            total += instance.sizes[vr]
        self.positions = [offsets[vr] + i for vr, i in refs]
        self.partial = total != len(set(self.positions))
        self.n = len(refs)
        self.n_vr = len(arrays)
        self.n_values = total
        self.vr = (ctypes.c_uint32 * len(arrays))(*arrays)
        self.buffer = (ctypes.c_double * total)()


class FMU3Instance(FMUInstance):
    """One instantiated FMI 3.0 Co-Simulation FMU (the interface of :class:`.fmu.FMUInstance`,
    whose status checks, look-ups and context manager it shares).

    Parameters
    ----------
    path : str or Path
        The ``.fmu`` file.
    name : str
        Instance name (also the signal prefix, e.g. ``"truck"``).
    logger : logging.Logger, optional
        Where the FMU's log messages go (default ``pneumaroll.fmu.<name>``).
    """

    FMI_VERSION = "3.0"
    PREFIX = "fmi3"
    STATE = "FMUState"

    def __init__(self, path, name, logger=None, debug_logging=False):
        from fmpy.fmi3 import FMU3Slave
        self._open(path, name, logger, debug_logging)
        self._index_variables()
        self._slave = self._load(FMU3Slave, self.md.instantiationToken)
        try:
            self._slave.instantiate(loggingOn=True, logMessage=self._on_log3)
        except Exception:  # fmpy raises a bare Exception when the instantiation returns NULL
            raise FMUError(name, "fmi3InstantiateCoSimulation", "error",
                           reason=self.last_message or "failed to instantiate (is numpy installed?)") from None
        self._c = self._slave.component
        self._raw = RawFunctions(self._slave.dll)
        self._doStep = self._raw["fmi3DoStep"]
        self._setFloat64 = self._raw["fmi3SetFloat64"]
        self._getFloat64 = self._raw["fmi3GetFloat64"]
        self._step_flags = [ctypes.c_bool() for _ in range(3)] + [ctypes.c_double()]
        self._step_refs = [ctypes.byref(f) for f in self._step_flags]

    def _index_variables(self):
        """``variables``: every scalar element by name (:class:`ElementVariable`); ``sizes``:
        the number of elements of each value reference; ``arrays``: the FMI 3.0 variables."""
        self.variables, self.sizes, self.arrays = {}, {}, {}
        labels = array_labels(self.unzip_dir)
        for var in self.md.modelVariables:
            if var.causality == "independent":
                continue
            names = element_names(var, labels.get(var.name, ()))
            self.sizes[var.valueReference] = len(names)
            self.arrays[var.name] = var
            kind = "Real" if var.type == "Float64" else var.type
            for i, element in enumerate(names):
                self.variables[element] = ElementVariable(
                    element, var.causality, var.variability, kind, getattr(var, "unit", None),
                    (var.valueReference, i), var.declaredType)

    def _on_log3(self, env, status, category, message):
        # FMI 3.0's logger has no instance name; the rest is FMI 2.0's.
        self._on_log(env, None, status, category, message)

    # ------------------------------------------------------------------ variables
    # vr(name) is FMUInstance's: here it gives (value reference, element index).

    def port(self, names):
        return Float64Port(self, names)

    @property
    def can_interpolate_inputs(self):
        """False: FMI 3.0 Co-Simulation has no input derivatives (the standard dropped
        ``fmi2SetRealInputDerivatives``; its way to inputs inside a step is intermediate
        update), so the masters give an FMI 3.0 FMU step means, as with
        ``input_derivatives=False``."""
        return False

    def _read(self, port):
        self._check("fmi3GetFloat64", self._getFloat64(self._c, port.vr, port.n_vr, port.buffer, port.n_values))

    def set(self, port, values):
        if port.partial:
            self._read(port)
        buf = port.buffer
        for position, v in zip(port.positions, values):
            buf[position] = v
        self._check("fmi3SetFloat64", self._setFloat64(self._c, port.vr, port.n_vr, buf, port.n_values))

    def get(self, port):
        self._read(port)
        buf = port.buffer
        return [buf[p] for p in port.positions]

    def _set_boolean(self, var, value):
        vr = (ctypes.c_uint32 * 1)(var.valueReference[0])
        self._check("fmi3SetBoolean", self._raw["fmi3SetBoolean"](self._c, vr, 1, (ctypes.c_bool * 1)(value), 1))

    def _set_real(self, name, var, value):
        self.set(self.port([name]), [value])

    # ------------------------------------------------------------------ life cycle
    def setup(self, start_time=0.0, stop_time=None, parameters=None):
        """Parameters, then enter initialisation mode (FMI 3.0 has no setupExperiment)."""
        self.time = start_time
        if parameters:
            self.set_parameters(parameters)
        self._check("fmi3EnterInitializationMode", self._raw["fmi3EnterInitializationMode"](
            self._c, False, 0.0, start_time, stop_time is not None, stop_time or 0.0))

    def do_step(self, t, h):
        self.time = t
        status = self._doStep(self._c, t, h, True, *self._step_refs)
        if status:
            self._check("fmi3DoStep", status)
