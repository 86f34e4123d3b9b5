"""The Semitrailer FMU (FMI 2.0 and 3.0, native by default): its variables from the interface
table, its steps the physics stepper's through a lift-off and the lash (to the native model's
documented bound, tests/test_native_semitrailer.py), a bad input an FMI discard with the reason
logged and the host alive."""
from __future__ import annotations

import math

import numpy as np
import pytest
from fmpy.validation import validate_fmu

from pneumaroll.constants import G
from pneumaroll.interface import semitrailer_interface
from pneumaroll.orchestrator.engine.fmu import FMUError
from pneumaroll.orchestrator.engine.fmu3 import open_fmu
from pneumaroll.semitrailer import OUTPUT_NAMES
from pneumaroll.semitrailer_parameters import SemitrailerParams
from pneumaroll.semitrailer_stepper import SemitrailerStepper

VERSIONS = {"2": "Semitrailer", "3": "Semitrailer_fmi3"}
BOUND = 1e-8
"""The native semitrailer's bound against its stepper (tests/test_native_semitrailer.py)."""


def _fmu(fmus, version):
    path = fmus["Semitrailer"]
    return path if version == "2" else path.with_name(f"{VERSIONS[version]}.fmu")


def test_fmi2_description_validates(fmus):
    assert validate_fmu(str(fmus["Semitrailer"])) == []


@pytest.mark.parametrize("version", VERSIONS)
def test_steps_are_the_steppers(fmus, version):
    table = semitrailer_interface()
    inst = open_fmu(_fmu(fmus, version), "semitrailer")
    try:
        assert [n for n, v in inst.variables.items() if v.causality == "output"] == list(
            OUTPUT_NAMES)
        params = {"h_cg": 2.4, "k_roll_fifth_wheel": 2.0e6}
        inst.setup(0.0, parameters=params)
        inst.exit_initialization()
        inputs, outputs = inst.port(table.input_names), inst.port(table.output_names)
        p = SemitrailerParams(**params)
        stepper = SemitrailerStepper(p)
        H, lifted = 0.01, False
        for k in range(400):  # a right turn to 0.6 g, the tractor rolling with it
            a_y = -G * 0.15 * k * H
            u = [p.airspring_load] * 4 + [a_y] + [0.0] * 6 + [0.01 * a_y]
            inst.set(inputs, u)
            inst.do_step(k * H, H)
            stepper.advance(H, u)
            got, want = np.array(inst.get(outputs)), np.array(stepper.outputs(u))
            assert np.max(np.abs(got - want) / np.maximum(np.abs(want), 1e-3)) <= BOUND
            lifted = lifted or any(stepper._airborne[:4])
        assert lifted and stepper._airborne[4:] == (True, False)  # the lash taken up
    finally:
        inst.free()


@pytest.mark.parametrize("version", VERSIONS)
def test_a_bad_input_is_a_discard_and_the_host_survives(fmus, version):
    table = semitrailer_interface()
    inst = open_fmu(_fmu(fmus, version), "semitrailer")
    try:
        inst.setup(0.0)
        inst.exit_initialization()
        u = [SemitrailerParams().airspring_load] * 4 + [math.nan] + [0.0] * 7
        inst.set(inst.port(table.input_names), u)
        with pytest.raises(FMUError) as caught:
            inst.do_step(0.0, 0.01)
        assert caught.value.status == "discard"
        assert "semitrailer input a_y is not finite" in caught.value.reason
    finally:
        inst.free()
