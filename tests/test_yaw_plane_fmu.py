"""The YawPlane FMU (FMI 2.0 and 3.0): its variables from the interface table, its steps the
physics stepper's bit for bit, a bad input an FMI discard with the reason logged."""
from __future__ import annotations

import math

import pytest
from fmpy.validation import validate_fmu

from pneumaroll.interface import yaw_plane_interface
from pneumaroll.orchestrator.engine.fmu import FMUError
from pneumaroll.orchestrator.engine.fmu3 import open_fmu
from pneumaroll.yaw_parameters import YawPlaneParams
from pneumaroll.yaw_plane import OUTPUT_NAMES, static_tire_loads
from pneumaroll.yaw_stepper import YawPlaneStepper

VERSIONS = {"2": "YawPlane", "3": "YawPlane_fmi3"}


def _fmu(fmus, version):
    path = fmus["YawPlane"]
    return path if version == "2" else path.with_name(f"{VERSIONS[version]}.fmu")


def test_fmi2_description_validates(fmus):
    assert validate_fmu(str(fmus["YawPlane"])) == []


@pytest.mark.parametrize("version", VERSIONS)
def test_steps_are_the_steppers_bit_for_bit(fmus, version):
    table = yaw_plane_interface()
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
        for k in range(100):
            u = [0.03 * math.sin(0.5 * k * H), 20.0] + loads
            inst.set(inputs, u)
            inst.do_step(k * H, H)
            stepper.advance(H, u)
            assert inst.get(outputs) == stepper.outputs(u)
    finally:
        inst.free()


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
        assert "speed = 0.0 m/s" in caught.value.reason
    finally:
        inst.free()
