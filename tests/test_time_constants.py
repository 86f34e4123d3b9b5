"""The pneumatic sub-step chosen from the network's fastest time constant, and rest kept to
round-off at the default steps."""
import dataclasses
import math

import numpy as np
import pytest

from pneumaroll.constants import MU_AIR
from pneumaroll.layout import LAYOUTS
from pneumaroll.network import PneumaticNetwork
from pneumaroll.parameters import PneumaticParams
from pneumaroll.stepper import PneumaticStepper
from pneumaroll.time_constants import RK4_STABILITY, fastest_time_constant


def test_balanced_time_constant_is_the_laminar_equalisation_of_one_side():
    """Two equal springs (capacitance m0 / (n p0) each, half-hose volumes included) through
    3 m of 10.16 mm hose in series: tau = C / (2 G), G the Hagen-Poiseuille conductance
    pi D^4 rho / (128 mu L) of the laminar law."""
    params = PneumaticParams.for_layout("balanced")
    network = PneumaticNetwork(LAYOUTS["balanced"], params)
    spring = network.springs[0]
    C = spring.m0 / (params.n * spring.p0)
    G = math.pi * params.hose_diameter**4 * spring.rho0 / (128 * MU_AIR * 3.0)
    assert fastest_time_constant(network) == pytest.approx(C / (2 * G), rel=1e-6)


@pytest.mark.parametrize("layout", ["oe", "balanced"])
def test_fixed_substeps_never_exceed_the_stable_substep(layout):
    params = dataclasses.replace(PneumaticParams.for_layout(layout), max_substep=0.01)
    stepper = PneumaticStepper(PneumaticNetwork(LAYOUTS[layout], params))
    tau = fastest_time_constant(stepper.network)
    assert stepper.max_substep <= min(0.01, RK4_STABILITY * tau)


@pytest.mark.parametrize("layout", ["oe", "balanced"])
def test_a_static_minute_stays_at_rest(layout, tmp_path):
    """60 s of the static scenario at the defaults (the masters' sub-step choice included):
    no deflection moves by 1e-9 m (a sub-step beyond RK4's stability once left the balanced
    network at a spurious equilibrium 7e-7 m away)."""
    from pneumaroll.orchestrator import run

    result = run("static", layout, stop_time=60.0)
    assert result.success, result.message
    moved = max(np.max(np.abs(result[f"truck.x_{c}"])) for c in ("ml", "mr", "rl", "rr"))
    assert moved < 1e-9
