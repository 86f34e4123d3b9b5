"""Every parameter of the FMUs changes what they compute: a parameter no equation reads would
let a user change it and see nothing (the paper's values the model does not need are
deliberately not parameters, and saying so is the answer to setting one)."""
from __future__ import annotations

import dataclasses

import pytest

from pneumaroll import G, PneumaticNetwork, PneumaticParams, PneumaticStepper, TruckParams, TruckStepper
from pneumaroll.layout import LAYOUTS
from pneumaroll.orchestrator.cli import main

# Read by the pneumatic FMU's own check of the inputs (a logged warning, tested in
# test_fmu_interface) and the run summaries' validity warnings, not by the network's equations.
STROKES = {"T_wall", "stroke_jounce", "stroke_rebound", "bump_stop_rate", "bump_stop_depth",
           "rebound_stop_rate", "rebound_stop_depth", "bump_stop_damping",
           "rebound_stop_damping"}
"""The stroke limits and the end stops act only past the stroke, which the trace below stays
inside; tests/test_end_stops.py shows each of them changing the force there.  The wall
temperature acts only with the heat model on (tests/test_airspring_heat.py)."""
SPECIAL = {"heat_transfer_coefficient": 20.0, "laminar_ratio": 0.9, "radial_compliance": 1e-9, "tau_valve": 0.05, "max_substep": 5e-4,
           "substep_tolerance": 1e-6, "k_aux_roll": 1e5, "h_rc": 0.7,
           "h_unsprung": 0.5}


def _changed(params, name):
    value = getattr(params, name)
    if isinstance(value, bool):
        return {name: not value}
    if name in SPECIAL:
        return {name: SPECIAL[name]}
    return {name: value * 1.1}


def _compressions(t):
    """Left side into deep jounce (its pressure passes the tank's, so the valve flow goes
    through the near-equal-pressure law too), right side in rebound; then all in rebound (the
    valves exhaust)."""
    if t < 0.3:
        s = min(1.0, t / 0.1)
        return [0.07 * s, -0.02 * s, 0.07 * s, -0.02 * s]
    s = min(1.0, (t - 0.3) / 0.1)
    return [0.07 - 0.1 * s, -0.02 - 0.01 * s, 0.07 - 0.1 * s, -0.02 - 0.01 * s]


def _pneumatic_trace(params, layout, H=5e-3):
    stepper = PneumaticStepper(PneumaticNetwork(LAYOUTS[layout], params))
    trace = []
    for k in range(120):
        x0, x1 = _compressions(k * H), _compressions((k + 1) * H)
        u = x0 + [(b - a) / H for a, b in zip(x0, x1)]
        stepper.advance(H, u)
        trace += stepper.outputs(u)
    return trace


def _truck_trace(params):
    stepper = TruckStepper(params)
    u = [23353.0, 23000.0, 23353.0, 23700.0, -0.15 * G] + [0.0, 0.0, 0.01, 0.0, 0.0, 0.0]
    return [value for _ in range(100) for value in stepper.advance(1e-2, u)]


def test_every_pneumatic_parameter_changes_the_outputs():
    """In one layout at least: the transport delay, for one, applies to hoses between two
    airsprings, which only the OE layout has.  A layout's own parameters (the length of each
    of its hoses) in that layout."""
    unused = {f.name for f in dataclasses.fields(PneumaticParams)} - STROKES
    unused_own = set()
    for layout in ("oe", "balanced"):
        base = PneumaticParams.for_layout(layout)
        reference = _pneumatic_trace(base, layout)
        own = {f.name for f in dataclasses.fields(base)} - {f.name for f in dataclasses.fields(PneumaticParams)}
        assert len(own) == len(LAYOUTS[layout].hoses)
        unused, unused_own = ({name for name in names if _pneumatic_trace(
            dataclasses.replace(base, **_changed(base, name)), layout) == reference}
            for names in (unused, own | unused_own))
    assert unused == set() and unused_own == set()


def test_every_truck_parameter_changes_the_outputs():
    base = TruckParams()
    reference = _truck_trace(base)
    unused = [f.name for f in dataclasses.fields(TruckParams)
              if _truck_trace(dataclasses.replace(base, **_changed(base, f.name))) == reference]
    assert unused == []


@pytest.mark.parametrize("name", sorted(PneumaticParams.NOT_PARAMETERS))
def test_setting_a_paper_value_the_model_does_not_read_says_why(capsys, name, tmp_path):
    code = main(["run", "cornering", "--layout", "oe", "--set", f"pneumatics.{name}=1",
                 "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1
    assert f"'pneumatics.{name}' is not a parameter" in err[0]
    assert not (tmp_path / "out").exists()
