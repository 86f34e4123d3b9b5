"""The YawPlane FMU (FMI 2.0 and 3.0): its variables from the interface table, its steps the
physics stepper's (bit for bit with the Python runtime, to the documented bound native), a bad
input an FMI discard with the reason logged."""
from __future__ import annotations

import math
import zipfile

import numpy as np
import pytest
from fmpy.validation import validate_fmu

from pneumaroll.interface import yaw_plane_interface
from pneumaroll.orchestrator.engine.fmu import FMUError
from pneumaroll.orchestrator.engine.fmu3 import open_fmu
from pneumaroll.yaw_parameters import YawPlaneParams
from pneumaroll.yaw_plane import OUTPUT_NAMES, static_tire_loads
from pneumaroll.yaw_stepper import YawPlaneStepper

VERSIONS = {"2": "YawPlane", "3": "YawPlane_fmi3"}


def _is_native(path):
    with zipfile.ZipFile(path) as archive:
        return 'needsExecutionTool="false"' in archive.read("modelDescription.xml").decode()


def _fmu(fmus, version):
    path = fmus["YawPlane"]
    return path if version == "2" else path.with_name(f"{VERSIONS[version]}.fmu")


def test_fmi2_description_validates(fmus):
    assert validate_fmu(str(fmus["YawPlane"])) == []


@pytest.mark.parametrize("version", VERSIONS)
def test_steps_are_the_steppers(fmus, version):
    """Bit for bit with the Python runtime; the native FMU to its documented bound."""
    table = yaw_plane_interface()
    native = _is_native(_fmu(fmus, version))
    inst = open_fmu(_fmu(fmus, version), "yaw")
    try:
        assert [n for n, v in inst.variables.items() if v.causality == "output"] == list(
            OUTPUT_NAMES)
        params = {"trailer_mass": 20000.0}
        inst.setup(0.0, parameters=params)
        inst.exit_initialization()
        inputs = inst.port(table.input_names)
        outputs = inst.port(table.output_names)
        stepper = YawPlaneStepper(YawPlaneParams(**params))
        loads = static_tire_loads(YawPlaneParams())  # the FMU's start loads: the defaults'
        H = 0.01
        fmu, python = [], []
        for k in range(100):
            u = [0.03 * math.sin(0.5 * k * H), 20.0] + loads
            inst.set(inputs, u)
            inst.do_step(k * H, H)
            stepper.advance(H, u)
            fmu.append(inst.get(outputs))
            python.append(stepper.outputs(u))
    finally:
        inst.free()
    if not native:
        assert fmu == python
        return
    # The native FMU: within the bound of docs/native.md (the matrix exponential's rounding).
    fmu, python = np.array(fmu), np.array(python)
    scale = np.maximum(np.abs(python).max(axis=0), 1e-6)
    assert (np.abs(fmu - python).max(axis=0) / scale).max() <= 1e-11


@pytest.mark.parametrize("version", VERSIONS)
def test_a_speed_below_the_domain_is_a_discard_and_the_host_survives(fmus, version):
    table = yaw_plane_interface()
    inst = open_fmu(_fmu(fmus, version), "yaw")
    try:
        inst.setup(0.0)
        inst.exit_initialization()
        inputs = inst.port(table.input_names)
        inst.set(inputs, [0.01, 0.0] + static_tire_loads(YawPlaneParams()))
        with pytest.raises(FMUError) as caught:
            inst.do_step(0.0, 0.01)
        assert caught.value.status == "discard"
        assert "speed = 0" in caught.value.reason
        assert "m/s is outside [1, 60] m/s" in caught.value.reason
    finally:
        inst.free()


@pytest.mark.parametrize("version", VERSIONS)
def test_a_refused_parameter_set_fails_initialisation_with_its_rule_and_the_host_survives(
        fmus, version):
    inst = open_fmu(_fmu(fmus, version), "yaw")
    try:
        inst.setup(0.0, parameters={"friction": 3.0})
        with pytest.raises(FMUError) as caught:
            inst.exit_initialization()
        assert caught.value.status == "error"
        assert "friction must lie in [0.05, 2]" in caught.value.reason
    finally:
        inst.free()
    again = open_fmu(_fmu(fmus, version), "yaw")  # the process and the FMU go on
    try:
        again.setup(0.0)
        again.exit_initialization()
    finally:
        again.free()
