"""A thin fmpy host for the FMU tests: one :class:`Instance` per FMU instance.

Extraction is cached per FMU file; every instance gets its own logger that records the FMU's
messages (``instance.messages``) so that tests can assert on logged reasons.
"""
from __future__ import annotations

import functools

from fmpy import extract, read_model_description
from fmpy.fmi2 import (FMU2Slave, defaultCallbacks, fmi2CallbackFunctions,
                       fmi2CallbackLoggerTYPE)

from pneumaroll.interface import pneumatic_interface
from pneumaroll.layout import CLOSED, CORNERS

PNEU_IN = pneumatic_interface(CLOSED).input_names
PNEU_F = [f"F_{c}" for c in CORNERS]
TRUCK_XV = [f"{q}_{c}" for q in ("x", "v") for c in CORNERS]


@functools.lru_cache(maxsize=None)
def unpacked(path):
    """(model description, unzip folder) of an FMU, extracted once per session."""
    return read_model_description(str(path)), extract(str(path))


class Instance:
    """An initialised co-simulation instance.

    Parameters
    ----------
    path : path-like
        The .fmu file.
    name : str
        Instance name.
    params : dict, optional
        Parameter values set before initialisation (bool values go through setBoolean).
    start : dict, optional
        Input values set before initialisation.
    """

    def __init__(self, path, name="instance", params=None, start=None, initialise=True):
        self.md, folder = unpacked(path)
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.vr = {n: v.valueReference for n, v in self.vars.items()}
        self.messages = []
        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = fmi2CallbackLoggerTYPE(self._log)
        self._callbacks.allocateMemory = defaultCallbacks.allocateMemory
        self._callbacks.freeMemory = defaultCallbacks.freeMemory
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=folder,
                             modelIdentifier=self.md.coSimulation.modelIdentifier,
                             instanceName=name)
        self.fmu.instantiate(callbacks=self._callbacks, loggingOn=True)
        self.t = 0.0
        if initialise:
            self.initialise(params, start)

    def _log(self, env, instance, status, category, message):
        self.messages.append((status, message.decode("utf-8", "replace")))

    def initialise(self, params=None, start=None):
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.set_values(params or {})
        self.set(**(start or {}))
        self.fmu.exitInitializationMode()
        self.t = 0.0

    def set_values(self, values):
        for name, value in values.items():
            if isinstance(value, bool):
                self.fmu.setBoolean([self.vr[name]], [value])
            else:
                self.fmu.setReal([self.vr[name]], [float(value)])

    def set(self, **values):
        if values:
            self.fmu.setReal([self.vr[n] for n in values], [float(v) for v in values.values()])

    def get(self, names):
        return self.fmu.getReal([self.vr[n] for n in names])

    def step(self, H):
        self.fmu.doStep(currentCommunicationPoint=self.t, communicationStepSize=H)
        self.t += H

    def free(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


def coupled_run(truck, pneu, n, H, record=("roll",)):
    """Truck and pneumatics coupled with libcosim's fixed-step ordering (Jacobi): outputs read
    after a step become the other side's inputs for the next step; returns the recorded truck
    outputs after each step, a list per name."""
    out = {name: [] for name in record}
    for _ in range(n):
        xv = truck.get(TRUCK_XV)
        F = pneu.get(PNEU_F)
        pneu.set(**dict(zip(PNEU_IN, xv)))
        truck.set(**dict(zip(PNEU_F, F)))
        truck.step(H)
        pneu.step(H)
        for name, value in zip(record, truck.get(list(record))):
            out[name].append(value)
    return out


def play(path, steps, inputs=None, step_sizes=(1e-3,)):
    """``[outputs after each step]`` of the FMU ``path`` (FMI 2.0 or 3.0) from t = 0: before
    step ``k`` the inputs (in the modelDescription's order) are set to ``inputs(t)``; the
    step size cycles through ``step_sizes``.  Every output in the description's order (an
    FMI 3.0 array's values flattened)."""
    import numpy as np
    from fmpy.fmi3 import FMU3Slave
    md, folder = unpacked(path)
    fmi3 = md.fmiVersion.startswith("3")
    slave = (FMU3Slave if fmi3 else FMU2Slave)(unzipDirectory=folder, guid=md.guid,
                                               modelIdentifier=md.coSimulation.modelIdentifier)
    slave.instantiate()
    size = lambda v: int(np.prod([int(d.start) for d in v.dimensions])) if v.dimensions else 1  # noqa: E731
    ins = [v for v in md.modelVariables if v.causality == "input"]
    outs = [v for v in md.modelVariables if v.causality == "output"]
    vr_in, vr_out = [v.valueReference for v in ins], [v.valueReference for v in outs]
    if fmi3:
        n_out = sum(size(v) for v in outs)
        put, get = (lambda u: slave.setFloat64(vr_in, u)), (lambda: slave.getFloat64(vr_out, n_out))
        slave.enterInitializationMode(startTime=0.0)
    else:
        put, get = (lambda u: slave.setReal(vr_in, u)), (lambda: slave.getReal(vr_out))
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
    slave.exitInitializationMode()
    rows, t = [], 0.0
    for k in range(steps):
        if inputs is not None:
            put(list(inputs(t)))
        h = step_sizes[k % len(step_sizes)]
        slave.doStep(t, h)
        t += h
        rows.append(list(get()))
    slave.terminate()
    slave.freeInstance()
    return rows
