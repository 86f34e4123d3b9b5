"""The ramp steer, the J-turn and the tilt table (docs/model.md 6, 10.7): their scenario
files, refusals in one line, and each one's key figure against an analytic value: the ramp
steer's yaw-rate gain against the combination's steady circle, the tilt table's angle
against a rigid vehicle's t / 2h; the yaw plane's lateral accelerations against the
ground-fixed kinematics of both units (the rearward amplification's inputs)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from pneumaroll import signals
from pneumaroll.constants import G
from pneumaroll.orchestrator.inputs.scenarios import ScenarioError, from_dict, load
from pneumaroll.orchestrator.report import roll_stability, yaw_stability
from pneumaroll.parameters import TruckParams
from pneumaroll.results import SimulationResult
from pneumaroll.signal_data import from_data, to_data
from pneumaroll.truck_stepper import TruckStepper
from pneumaroll.units import DEG
from pneumaroll.yaw_parameters import YawPlaneParams
from pneumaroll.yaw_plane import OUTPUT_NAMES, static_tire_loads
from pneumaroll.yaw_stepper import YawPlaneStepper

from test_yaw_plane import _combination_equilibrium

TRACK = 1.9304


def _yaw_run(scenario, params, H):
    """The yaw plane alone (tire loads at rest) driven by ``scenario``'s steer and speed:
    the recorded columns the key figures read."""
    stepper = YawPlaneStepper(params)
    loads = static_tire_loads(params)
    t = np.arange(0.0, scenario.stop_time, H)
    rows = []
    for tk in t:
        u = [scenario.steer(tk), scenario.speed(tk)] + loads
        rows.append(stepper.outputs(u) + u[:2])
        stepper.advance(H, u)
    rows = np.array(rows)
    columns = {f"yaw.{name}": rows[:, i] for i, name in enumerate(OUTPUT_NAMES)}
    columns.update({"input.steer": rows[:, -2], "input.speed": rows[:, -1]})
    return SimulationResult.from_columns(t, columns)


def test_the_new_scenarios_load_and_say_what_they_need():
    ramp, j_turn, tilt = load("ramp-steer"), load("j-turn"), load("tilt-table")
    assert ramp.steered and j_turn.steered and not tilt.steered and tilt.tilted
    assert ramp.speed(50.0) == pytest.approx(88 / 3.6) and j_turn.speed(3.0) == pytest.approx(20.0)
    assert ramp.steer(21.0) == pytest.approx(-1.0 * DEG)  # 0.05 deg/s from t = 1 s, right
    assert j_turn.steer(2.0) == pytest.approx(-4.5 * DEG)
    # The tilt table's a_y is g tan of the platform angle, which data carries (SSP, sweeps).
    angle = tilt.tilt(101.0)
    assert angle == pytest.approx(-25.0 * DEG)
    assert tilt.inputs["a_y"](101.0) == pytest.approx(G * math.tan(angle), rel=1e-15)
    assert from_data(to_data(tilt.inputs["a_y"])) == tilt.inputs["a_y"]


@pytest.mark.parametrize("text, message", [
    ('tilt = "10 deg"\n[inputs.a_y]\ntype = "constant"\nvalue = "0.1 g"\n', "inputs.a_y and tilt"),
    ('tilt = "10 deg"\nsteer = "1 deg"\nspeed = "10 m/s"\n', "tilt and speed"),
    ('tilt = "10 kg"\n', "tilt: '10 kg' is a mass"),
    ('tilt = 60.0\n', "tilt"),  # 60 rad: a number meant in deg
])
def test_a_bad_tilt_table_is_refused_in_one_line(tmp_path, text, message):
    path = tmp_path / "tilt.toml"
    path.write_text("stop_time = 10.0\n" + text)
    with pytest.raises(ScenarioError) as caught:
        load(path)
    assert message in str(caught.value) and str(path) in str(caught.value)
    assert "\n" not in str(caught.value)
    assert path.read_text() == "stop_time = 10.0\n" + text


def test_ramp_steer_yaw_rate_gain_is_the_combinations_steady_gain():
    """Slow enough (0.05 deg/s) that the yaw rate follows its steady state behind a constant
    lag, so the slope of yaw rate against steer over 0.05-0.25 g is the steady gain ``r /
    delta`` of the combination's free-body equilibrium (tests/test_yaw_plane.py); tire
    loads at rest (the coupled run's load transfer bends it, docs/model.md 10.7)."""
    scenario = load("ramp-steer").replace(stop_time=81.0)
    params = YawPlaneParams()
    result = _yaw_run(scenario, params, H=0.05)
    reasons = {}
    gain = yaw_stability.figures(result, reasons)["yaw_rate_gain"]
    steer = 0.01
    expected = _combination_equilibrium(params, steer, 88 / 3.6)["yaw_rate"] / steer
    assert gain == pytest.approx(expected, rel=1e-8)


def test_yaw_rate_gain_is_not_applicable_to_a_step_or_a_speed_ramp():
    scenario = load("j-turn")
    reasons = {}
    result = _yaw_run(scenario.replace(stop_time=4.0), YawPlaneParams(), H=0.01)
    assert yaw_stability.figures(result, reasons)["yaw_rate_gain"] is None
    assert "not ramped" in reasons["yaw_rate_gain"]
    circle = from_dict({"stop_time": 100.0, "steer": {"type": "table", "time": [0, 100],
                                                      "value": ["0 deg", "-4 deg"]},
                        "speed": {"type": "table", "time": [0, 100],
                                  "value": ["10 m/s", "25 m/s"]}})
    result = _yaw_run(circle, YawPlaneParams(), H=0.1)
    assert yaw_stability.figures(result, reasons)["yaw_rate_gain"] is None
    assert "the speed is not held" in reasons["yaw_rate_gain"]


def test_lateral_accelerations_are_those_of_the_ground_fixed_kinematics():
    """Each unit's ``a_y`` at its CG (what the rearward amplification divides) against the
    second derivative of its CG's lateral position in ground axes, the positions integrated
    from the yaw rates and velocities and the trailer's CG placed through the hitch with the
    exact angles: the hitch kinematics and the outputs, independently of the equations'
    small-angle elimination."""
    params = YawPlaneParams()
    stepper, loads, H, u = YawPlaneStepper(params), static_tire_loads(params), 1e-3, 88 / 3.6
    g = stepper.model.geometry
    psi = y = 0.0
    rows = []
    for k in range(4000):
        t = k * H
        steer = -1.5 * DEG * math.sin(2 * math.pi * 0.4 * (t - 0.5)) if 0.5 <= t <= 3.0 else 0.0
        inputs = [steer, u] + loads
        out = dict(zip(OUTPUT_NAMES, stepper.outputs(inputs)))
        v, r, theta = stepper.state[:3]
        rows.append((y, psi, psi - theta, out["a_y_tractor"], out["a_y_trailer"]))
        stepper.advance(H, inputs)
        # midpoint rule over the step for the heading and the ground-fixed lateral position
        r_next, v_next = stepper.state[1], stepper.state[0]
        psi_mid = psi + 0.5 * H * r
        y += H * (u * math.sin(psi_mid) + 0.5 * (v + v_next) * math.cos(psi_mid))
        psi += 0.5 * H * (r + r_next)
    y1, psi1, psi2, a1, a2 = np.array(rows).T
    y2 = y1 - g.hitch * np.sin(psi1) - g.kingpin_to_cg * np.sin(psi2)
    for position, heading, a_y in ((y1, psi1, a1), (y2, psi2, a2)):
        kinematic = np.gradient(np.gradient(position, H), H) * np.cos(heading)
        inner = slice(10, -10)
        assert np.max(np.abs(kinematic[inner] - a_y[inner])) < 5e-3 * np.max(np.abs(a_y))


def test_tilt_table_angle_of_a_rigid_vehicle_is_atan_of_track_over_twice_cg_height():
    """The rigid truck (stiff suspension and tires, unsprung masses negligible, as
    tests/test_lift_off.py) on the tilt table's platform: all high-side wheels leave at
    ``tan(angle) = t / (2 h)``, ``h`` the CG height (``r_phi + h_rc``); the key figure reads
    the platform angle back from the recorded ``a_y``."""
    scenario = load("tilt-table")
    p = TruckParams(k_aux_roll=5e7, k_f=5e7, k_tf=5e8, k_tr=5e8, m_uf=1.0, m_ur=1.0, c=TRACK,
                    c_f=5e4, c_r=5e4, h_rc=0.7)
    stepper, H = TruckStepper(p), 0.01
    t, a_y, ltr = [], [], []
    for k in range(int(scenario.stop_time / H)):
        a_y.append(scenario.inputs["a_y"](k * H))
        out = stepper.advance(H, [p.F0] * 4 + [a_y[-1]] + [0.0] * 6)
        t.append((k + 1) * H)
        ltr.append(out[-1])
        if abs(out[-1]) >= 1.0 - 1e-12:
            break
    result = SimulationResult.from_columns(np.array(t), {"input.a_y": np.array(a_y),
                                                         "truck.ltr": np.array(ltr)})
    result.metadata.update(stop_at_rollover=True, tilt_table=True)
    reasons = {}
    out = roll_stability.figures(result, reasons)
    rigid = TRACK / (2 * (p.r_phi + p.h_rc))
    assert out["rollover_threshold_g"] == pytest.approx(rigid, rel=3e-3)
    assert out["tilt_angle_deg"] == pytest.approx(math.atan(rigid) / DEG, rel=3e-3)
    assert math.tan(out["tilt_angle_deg"] * DEG) == pytest.approx(out["rollover_threshold_g"],
                                                                 rel=1e-12)


def test_the_tilt_signal_is_g_tan_of_its_angle():
    lateral = signals.TiltLateral(signals.Constant(-0.3))
    assert lateral(5.0) == pytest.approx(G * math.tan(-0.3), rel=1e-15)


def test_j_turn_settles_on_the_combinations_steady_circle():
    """After the step (4.5 deg over 0.25 s at 72 km/h), the yaw plane alone (rest loads)
    settles on the steady circle of the combination's free-body equilibrium: yaw rate per
    steer, and both units at one lateral acceleration (a steady rearward amplification of 1)."""
    scenario = load("j-turn")
    params = YawPlaneParams()
    result = _yaw_run(scenario, params, H=0.01)
    steer = scenario.steer(scenario.stop_time)
    expected = _combination_equilibrium(params, 0.01, 20.0)["yaw_rate"] / 0.01
    assert result["yaw.yaw_rate_tractor"][-1] / steer == pytest.approx(expected, rel=1e-4)
    assert result["yaw.a_y_trailer"][-1] == pytest.approx(result["yaw.a_y_tractor"][-1], rel=1e-4)


def test_a_steered_vehicle_stands_on_the_tilt_table_with_its_yaw_plane_idle(fmus):
    """The tilt table runs every roll plane of the vehicle: on the combination the tractor's
    is the run of the tractor alone, to the bit (the semitrailer's is coupled one way), the
    semitrailer's stands on the same platform, and the run records the platform's figure."""
    from pneumaroll.orchestrator.engine.single_run import run
    from pneumaroll.orchestrator.report.summary import evaluate
    fmu_dir = next(iter(fmus.values())).parent
    alone = run("tilt-table", "balanced", stop_time=20.0, fmu_dir=fmu_dir)
    towed = run("tilt-table", "balanced", stop_time=20.0, fmu_dir=fmu_dir,
                vehicle="tractor-semitrailer")
    assert "yaw.a_y_tractor" not in towed and towed.metadata["tilt_table"]
    assert np.array_equal(towed["truck.roll"], alone["truck.roll"])
    assert np.array_equal(towed["input.a_y"], alone["input.a_y"])
    assert np.array_equal(towed["input.a_y_trailer"], alone["input.a_y"])
    figures, reasons = evaluate(towed)
    assert figures["tilt_angle_deg"] is None and "did not roll over" in reasons["tilt_angle_deg"]
