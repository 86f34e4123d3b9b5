"""FMI 3.0 intermediate update of the native pneumatic FMU against the Python-runtime one: a
host that reads the outputs and sets the inputs at every intermediate point (the RK4 sub-steps
of a step), one that sets nothing there, one that ends a step early at an intermediate point,
and one that frees the instance from the callback, each recorded bit for bit equal."""
import math
import shutil

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi3 import FMU3Slave, fmi3IntermediateUpdateCallback, fmi3True

from pneumaroll.fmus.builder import native_network
from pneumaroll.fmus.builder.build import build_fmu, fmu_file_name, is_stale
from pneumaroll.layout import OE

H = 5e-3
"""A communication step of five sub-steps (the OE network's capped max_substep is 1 ms)."""


@pytest.fixture(scope="module")
def oe_fmi3(fmus, tmp_path_factory):
    """``(native, python)``: the FMI 3.0 OE FMUs, the native one for linux64 only, its
    variables from the Python-runtime FMUs of the built set."""
    folder = tmp_path_factory.mktemp("intermediate")
    built = fmus["PneumaticSuspensionOE"].parent
    python2, python3 = (built / fmu_file_name("PneumaticSuspensionOE", v) for v in (2, 3))
    if is_stale(built, fmi_version=3):  # only the one needed, not the whole FMI 3.0 set
        python3 = build_fmu("PneumaticSuspensionOE", folder, fmi_version=3, runtime="python")
    native = native_network.build_native(python2, folder / "native_fmi3.fmu", python3,
                                         platforms=["linux64"], layout=OE)
    return native, python3


def _inputs(t):
    w = [2.0 * math.pi * (1.0 + 0.3 * i) for i in range(4)]
    return ([0.03 * math.sin(w[i] * t + i) for i in range(4)]
            + [0.03 * w[i] * math.cos(w[i] * t + i) for i in range(4)])


def _record(path, set_inside=True, end_after=None, free_at=None, steps=60, start=None):
    """What a host sees: at each intermediate point its time and outputs (setting the inputs
    of the sine path there with ``set_inside``; asking to end the step at the first point past
    ``end_after``; freeing the instance at the first past ``free_at``), after each step its
    result and outputs."""
    md = read_model_description(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    outputs = [vr["F"], vr["p"], vr["m_total"]]
    unzipped = extract(path)
    record, asked = [], []
    fmu = FMU3Slave(guid=md.guid, unzipDirectory=unzipped,
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="host")

    def update(_env, t, _set, _get, _finished, can_return_early, requested, when):
        record.append(("point", t, tuple(fmu.getFloat64(outputs, nValues=9))))
        if set_inside:
            fmu.setFloat64([vr["x"], vr["v"]], _inputs(t))
        if free_at is not None and t > free_at and not asked:
            asked.append(t)
            fmu.fmi3FreeInstance(fmu.component)
        if end_after is not None and t > end_after and not asked and can_return_early:
            asked.append(t)
            requested[0], when[0] = fmi3True, t

    callback = fmi3IntermediateUpdateCallback(update)
    fmu.instantiate(earlyReturnAllowed=end_after is not None, intermediateUpdate=callback)
    if start:
        fmu.setFloat64([vr[k] for k in start], list(start.values()))
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    t = 0.0
    try:
        for _ in range(steps):
            fmu.setFloat64([vr["x"], vr["v"]], _inputs(t))
            result = fmu.doStep(t, H)
            record.append(("step", t, tuple(result), tuple(fmu.getFloat64(outputs, nValues=9))))
            t = result[3]
        fmu.terminate()
        fmu.freeInstance()
    except Exception as error:  # the freed instance: its doStep said fmi3Error
        record.append(("error", t, str(error)))
    shutil.rmtree(unzipped, ignore_errors=True)
    return record


@pytest.mark.parametrize("host", [
    dict(),                                  # reads and sets at every point
    dict(set_inside=False),                  # sets nothing inside: the inputs move on their own
    dict(end_after=0.1005),                  # ends one step at an intermediate point
    dict(start={"tau_valve": 0.05}),         # another plan variant
    dict(start={"radial_compliance": 2e-9}),  # radially compliant airsprings
])
def test_the_native_intermediate_update_is_the_pythons_bit_for_bit(oe_fmi3, host):
    native, python = (_record(path, **host) for path in oe_fmi3)
    points = [r[1] for r in native if r[0] == "point"]
    # four inner points of each step of five sub-steps (fewer where a valve event ends one)
    assert len(points) == 4 * 60 if "end_after" not in host else len(points) > 100
    assert native == python
    if "end_after" in host:
        asked = min(t for t in points if t > host["end_after"])
        ended = [r for r in native if r[0] == "step" and r[2][2] and r[2][3] == asked]
        assert len(ended) == 1 and asked < ended[0][1] + H


def test_a_free_from_the_callback_ends_the_step_as_the_pythons(oe_fmi3):
    native, python = (_record(path, free_at=0.05) for path in oe_fmi3)
    assert native[-1][0] == "error" and native == python
