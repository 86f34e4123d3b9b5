"""A layout file's pneumatic FMU (examples/layouts/balanced_aux.toml) under other FMI hosts:
libcosim (libcosimpy) and Ecos (ecospy) run it coupled to the truck FMU and give fmpy's roll."""
from __future__ import annotations

import pytest

import pneumaroll as P

from ecos_host import ecos_values
from fmu_host import Instance, coupled_run
from libcosim_host import libcosim_roll

H = 1e-3
N = 600
A_Y = -0.15 * P.G  # right-hand turn as a constant step from t = 0 (an initial value)


@pytest.fixture(scope="module")
def example_fmu(layout_fmu_dir):
    """The example layout's FMU in the folder that also holds the truck's."""
    (path,) = layout_fmu_dir.glob("PneumaticSuspension_balanced_aux_*.fmu")
    return path


@pytest.fixture(scope="module")
def fmpy_roll(layout_fmu_dir, example_fmu):
    truck = Instance(layout_fmu_dir / "TruckMultibody.fmu", "truck", start={"a_y": A_Y})
    pneu = Instance(example_fmu, "pneu")
    roll = coupled_run(truck, pneu, N, H)["roll"]
    truck.free()
    pneu.free()
    return roll


def test_libcosim_runs_a_layout_file_s_fmu_as_fmpy_does(layout_fmu_dir, example_fmu, fmpy_roll):
    roll = libcosim_roll(layout_fmu_dir / "TruckMultibody.fmu", example_fmu, H, N, A_Y)
    assert min(roll) < -0.01  # it rolls, outward (to the left)
    assert max(abs(a - b) for a, b in zip(roll, fmpy_roll)) < 1e-9


def test_ecos_runs_a_layout_file_s_fmu_as_fmpy_does(layout_fmu_dir, example_fmu, fmpy_roll):
    roll = ecos_values(H, N, fmu_folder=layout_fmu_dir, a_y=A_Y, pneumatics=example_fmu.name)
    assert max(abs(a - b) for a, b in zip(roll, fmpy_roll)) < 1e-9


def test_a_layout_file_s_fmu_has_its_elements_parameters(example_fmu):
    """The FMU's parameters are the layout's set (pneumaroll.parameters.PneumaticParams.for_layout):
    a length per hose and a size per volume, with the file's values; a larger reservoir holds
    rho0 dV more air at the static pressure."""
    from pneumaroll import PneumaticNetwork
    from pneumaroll.orchestrator.inputs.layout_files import read_layout
    from conftest import EXAMPLE_LAYOUT
    plain = Instance(example_fmu, "plain")
    assert plain.vars["volume_aux_left"].start == "0.01"
    assert float(plain.vars["hose_length_aux_left_line"].start) == 0.5
    bigger = Instance(example_fmu, "bigger", params={"volume_aux_left": 0.015})
    (m0,), (m1,) = plain.get(["m_total"]), bigger.get(["m_total"])
    plain.free()
    bigger.free()
    rho0 = PneumaticNetwork(read_layout(EXAMPLE_LAYOUT)).springs[0].rho0
    assert m1 - m0 == pytest.approx(rho0 * 0.005, rel=1e-9)


def test_the_cross_member_fmu_is_its_python_stepper_bit_for_bit(tmp_path):
    """The FMU of examples/layouts/cross_member.toml (a valve sensing a pair's mean with its
    own dead band and ramp, own airspring volumes, two delayed hoses) steps exactly as the
    physics' stepper of the same layout, with an own value set as an FMU parameter; the air in
    transit is in its total air mass."""
    import math
    from pneumaroll import PneumaticNetwork, PneumaticParams, PneumaticStepper
    from pneumaroll.fmus.builder.layout_fmu import build_layout_fmu
    from pneumaroll.orchestrator.inputs.layout_files import read_layout
    from conftest import EXAMPLE_LAYOUT
    layout = read_layout(EXAMPLE_LAYOUT.with_name("cross_member.toml"))
    fmu = Instance(build_layout_fmu(layout, tmp_path), "cross", params={"dead_band_cross": 0.003})
    stepper = PneumaticStepper(PneumaticNetwork(
        layout, PneumaticParams.for_layout(layout, dead_band_cross=0.003)))
    names = P.interface.pneumatic_interface(layout).output_names
    for k in range(400):
        t = k * 5e-3
        u = [0.02 * math.sin(2.0 * t + i) + 0.006 for i in range(4)]
        u += [0.04 * math.cos(2.0 * t + i) for i in range(4)]
        fmu.set(**dict(zip([f"{q}_{c}" for q in "xv" for c in P.CORNERS], u)))
        fmu.step(5e-3)
        stepper.advance(5e-3, u)
        assert fmu.get(names) == stepper.outputs(u)
    assert stepper.mass_in_transit() > 0.0 and stepper.y[stepper.network.i_tank] > 0.0
    fmu.free()
