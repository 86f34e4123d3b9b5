"""The semitrailer and its tandem's pneumatics co-simulated (the two steppers exchanging every
5 ms, the forces extrapolated over the step as the master's first-order extrapolation does)
against their monolithic reference (:class:`pneumaroll.reference.SemitrailerSystem`): the roll
within 1e-4 rad, for both shipped trailer layouts."""
from __future__ import annotations

import numpy as np
import pytest

from pneumaroll.constants import G
from pneumaroll.layout import TRAILER_LAYOUTS
from pneumaroll.reference import SemitrailerSystem, simulate_reference
from pneumaroll.semitrailer_parameters import SemitrailerParams
from pneumaroll.semitrailer_stepper import SemitrailerStepper
from pneumaroll.stepper import PneumaticStepper

H, STOP = 0.005, 3.0


def _a_y(t):
    return -0.2 * G * min(t, 1.0)  # a right turn to 0.2 g in 1 s, held


def _cosimulation(system, p):
    network, trailer = PneumaticStepper(system.network), SemitrailerStepper(p)
    out = trailer.outputs([p.airspring_load] * 4 + [0.0] * 8)
    forces = previous = network.outputs(out[3:11], 4)[:4]
    rolls = [out[0]]
    for k in range(int(round(STOP / H))):
        network.advance(H, out[3:11])
        # The step means of the forces extrapolated linearly and of a_y.
        mean = [f + 0.5 * (f - g) for f, g in zip(forces, previous)]
        out = trailer.advance(H, mean + [_a_y((k + 0.5) * H)] + [0.0] * 7)
        previous, forces = forces, network.outputs(out[3:11], 4)[:4]
        rolls.append(out[0])
    return np.array(rolls)


@pytest.mark.parametrize("layout", ["trailer_cross",
                                    pytest.param("trailer_per_side", marks=pytest.mark.slow)])
def test_roll_within_1e_4_of_the_monolithic_reference(layout):
    p = SemitrailerParams()
    system = SemitrailerSystem(TRAILER_LAYOUTS[layout], semitrailer=p, a_y=_a_y)
    reference = simulate_reference(None, system=system, stop_time=STOP, output_interval=H)
    assert reference.success
    roll = reference["semitrailer.roll"]
    assert np.max(np.abs(roll)) > 0.02  # 1.6 deg: a turn, not rest
    error = np.max(np.abs(_cosimulation(system, p) - roll))
    assert error < 1e-4  # measured 4.8e-6 (cross) and 2.4e-6 rad (per side)
