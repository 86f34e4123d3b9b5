"""The FMI calls one coupled step makes, timed per FMU: what the master pays each FMU through
fmpy's ctypes, native FMU or Python runtime alike (``pneumaroll bench``'s ``calls``).

Each FMU is initialised and stepped ``count`` times by 1 ms with its inputs set before each
step and all its outputs read after it, as the Jacobi master does; the fastest of ``repeat``
rounds, per call, in microseconds.  ``native`` says which runtime the FMU has (its
modelDescription's ``needsExecutionTool`` is false).
"""
from __future__ import annotations

import time

from ..engine.fmu import FMUInstance


def _round(inst, inputs, outputs, values, count):
    """Seconds of ``count`` set / doStep / get rounds, split per call kind."""
    spent = {"set": 0.0, "do_step": 0.0, "get": 0.0}
    t = inst.time
    for _ in range(count):
        t0 = time.perf_counter()
        inst.set(inputs, values)
        t1 = time.perf_counter()
        inst.do_step(t, 1e-3)
        t2 = time.perf_counter()
        inst.get(outputs)
        t3 = time.perf_counter()
        spent["set"] += t1 - t0
        spent["do_step"] += t2 - t1
        spent["get"] += t3 - t2
        t += 1e-3
    inst.time = t
    return spent


def time_calls(path, name, count=2000, repeat=3):
    """``{"native": bool, "set_us", "do_step_us", "get_us"}`` of the FMU at ``path``."""
    inst = FMUInstance(path, f"bench-calls-{name}")
    try:
        inst.setup(0.0, 1e6)
        inst.exit_initialization()
        variables = inst.md.modelVariables
        inputs = inst.port([v.name for v in variables if v.causality == "input"])
        outputs = inst.port([v.name for v in variables if v.causality == "output"])
        values = inst.get(inputs)  # the start values: a valid, steady input
        best = None
        for _ in range(max(1, int(repeat))):
            spent = _round(inst, inputs, outputs, values, count)
            best = spent if best is None else {k: min(best[k], spent[k]) for k in spent}
        native = not inst.md.coSimulation.needsExecutionTool
    finally:
        inst.free()
    return {"native": native, **{f"{k}_us": 1e6 * v / count for k, v in best.items()}}
