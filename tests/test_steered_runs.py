"""Vehicles as files, steered scenarios and the yaw-plane FMU coupled to the truck
(docs/cli.md "Vehicle files", docs/model.md 10.6): refusals in one line, the tractor vehicle
the run it always was, the coupling's exchange, the path driver's circle, the key figures."""
from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from pneumaroll.constants import G
from pneumaroll.orchestrator.engine.single_run import run
from pneumaroll.orchestrator.inputs.fmu_files import RunError
from pneumaroll.orchestrator.inputs.scenarios import ScenarioError, from_dict
from pneumaroll.orchestrator.inputs.vehicles import VehicleError, load_vehicle
from pneumaroll.orchestrator.report.yaw_stability import figures as yaw_figures
from pneumaroll.results import SimulationResult
from pneumaroll.units import DEG
from pneumaroll.yaw_parameters import YawPlaneParams
from pneumaroll.yaw_plane import INPUT_NAMES, LOAD_CORNERS, static_tire_loads
from pneumaroll.yaw_stepper import YawPlaneStepper


def test_builtin_vehicles():
    tractor, combination = load_vehicle("tractor"), load_vehicle("tractor-semitrailer")
    assert not tractor.yaw_plane and tractor.trailer is None
    assert combination.yaw_plane and combination.trailer.kind == "semitrailer"
    # The shipped file writes out the yaw plane's defaults: it is the vehicle they describe.
    start = combination.yaw_start(__import__("pneumaroll").TruckParams())
    assert YawPlaneParams(**start) == YawPlaneParams()


@pytest.mark.parametrize("text, message", [
    ('[[units]]\nkind = "tractor"\ncolour = 1\n', "unknown key 'colour'"),
    ('[[units]]\nkind = "tractor"\n[[units]]\nkind = "semitrailer"\n',
     "a semitrailer needs the yaw plane"),
    ('yaw_plane = true\n[[units]]\nkind = "tractor"\n[[units]]\nkind = "semitrailer"\n'
     'layout = "oe"\n', "a semitrailer's layout is a trailer layout"),
    ('yaw_plane = true\n[[units]]\nkind = "tractor"\n[[units]]\nkind = "semitrailer"\n'
     '[units.parameters]\ntrailer_mas = 1000.0\n', "did you mean 'trailer_mass'"),
    ('yaw_plane = true\n[[units]]\nkind = "tractor"\n[[units]]\nkind = "semitrailer"\n'
     '[units.parameters]\nkingpin_to_cg = "13 m"\nkingpin_to_axles = "12 m"\n',
     "must be less than kingpin_to_axles"),
    ('[[units]]\nkind = "semitrailer"\n', "one tractor, first"),
    ('[[units]]\nkind = "tractor"\n[units.parameters]\nr_phi = "3 kg"\n', "is a mass"),
    ('yaw_plane = true\n[[units]]\nkind = "tractor"\n[[units]]\nkind = "semitrailer"\n'
     '[units.parameters]\ntrailer_mass = 22.68\n', "did you mean 22.68 t?"),
])
def test_a_bad_vehicle_file_is_refused_in_one_line_naming_it(tmp_path, text, message):
    path = tmp_path / "v.toml"
    path.write_text(text)
    with pytest.raises(VehicleError) as caught:
        load_vehicle(path)
    assert message in str(caught.value) and str(path) in str(caught.value)
    assert "\n" not in str(caught.value)
    assert path.read_text() == text  # the user's file untouched


def test_steered_scenario_tables_are_checked():
    base = {"stop_time": 10.0, "speed": "80 km/h"}
    with pytest.raises(ScenarioError, match="needs a speed and either a steer or a driver"):
        from_dict(base)
    with pytest.raises(ScenarioError, match="leave inputs.a_y out"):
        from_dict({**base, "steer": "1 deg", "inputs": {"a_y": "0.1 g"}})
    with pytest.raises(ScenarioError, match="give one of them"):
        from_dict({**base, "steer": "1 deg", "driver": {"radius": "100 m"}})
    s = from_dict({**base, "steer": {"type": "sine", "amplitude": "2 deg", "frequency": 0.5}})
    assert s.steered and s.speed(3.0) == pytest.approx(80 / 3.6)
    assert s.steer(0.5) == pytest.approx(2 * DEG)


def test_a_steered_scenario_needs_a_steered_vehicle_and_back():
    with pytest.raises(RunError, match="needs a vehicle with a yaw plane"):
        run("lane-change", "oe")
    with pytest.raises(RunError, match="run it on a steered scenario"):
        run("cornering", "oe", vehicle="tractor-semitrailer")


def test_the_tractor_vehicle_is_the_run_without_one_bit_for_bit(fmus):
    plain = run("cornering", "oe", stop_time=2.5)
    named = run("cornering", "oe", stop_time=2.5, vehicle="tractor")
    assert plain.data.dtype.names == named.data.dtype.names
    for name in plain.data.dtype.names:
        assert np.array_equal(plain[name], named[name]), name


def _constant_radius(speed, stop_time):
    return from_dict({"name": "circle", "stop_time": stop_time, "step": 0.005,
                      "output_interval": 0.005, "speed": speed, "driver": {"radius": "100 m"}})


def test_the_coupling_feeds_the_truck_loads_and_holds_the_yaw_planes_a_y(fmus):
    """The coupled run's yaw plane is a stand-alone stepper given the truck's recorded tire
    loads and the driver's recorded steer one communication point before (to the native FMU's
    bound); the truck's a_y over
    each step is the yaw plane's a_y_tractor at the step's start."""
    result = run(_constant_radius("10 m/s", 3.0), "balanced", vehicle="tractor-semitrailer")
    assert result.success
    stepper = YawPlaneStepper(YawPlaneParams())
    at_rest = static_tire_loads(YawPlaneParams())
    n_tractor = 6
    H = 0.005
    for k in range(len(result.time) - 1):
        loads = (at_rest[:n_tractor] if k == 0 else
                 [result[f"truck.F_tire_{c}"][k] for c in LOAD_CORNERS[:n_tractor]])
        u = [result["input.steer"][k], result["input.speed"][k]] + loads + at_rest[n_tractor:]
        # The native yaw plane within its documented bound (docs/native.md): a load or a steer
        # fed one step off would differ by far more.
        assert stepper.outputs(u)[0] == pytest.approx(result["yaw.a_y_tractor"][k], rel=1e-11,
                                                      abs=1e-12)
        stepper.advance(H, u)
    assert np.array_equal(result["input.a_y"], result["yaw.a_y_tractor"])
    assert INPUT_NAMES[:2] == ("steer", "speed")


def test_fmi3_steered_run_equals_fmi2_without_input_derivatives(fmus):
    scenario = _constant_radius("10 m/s", 1.0)
    three = run(scenario, "oe", vehicle="tractor-semitrailer", fmi_version=3)
    two = run(scenario, "oe", vehicle="tractor-semitrailer", input_derivatives=False)
    for name in ("yaw.a_y_trailer", "yaw.articulation", "truck.roll", "input.a_y"):
        assert np.array_equal(three[name], two[name]), name


@pytest.mark.parametrize("scenario, vehicle, fmi_version, message", [
    ("lane-change", None, 2, "steers: it needs a vehicle with a yaw plane"),
    ("steady-circle", "tractor-semitrailer", 2, "steered by a path driver"),
    ("lane-change", "tractor-semitrailer", 3, "FMI 2.0 in this version"),
    ("cornering", "tractor-semitrailer", 2, "is steered (its yaw plane gives the truck"),
])
def test_a_steered_package_that_cannot_be_is_refused_in_one_line(tmp_path, scenario, vehicle,
                                                                 fmi_version, message):
    from pneumaroll.orchestrator.ssp import SspError
    from pneumaroll.orchestrator.ssp.export import export_ssp
    with pytest.raises(SspError) as caught:
        export_ssp(scenario, "oe", tmp_path / "lc.ssp", vehicle=vehicle, fmi_version=fmi_version)
    assert message in str(caught.value) and "\n" not in str(caught.value)
    assert list(tmp_path.iterdir()) == []


def test_the_path_driver_holds_the_radius(fmus):
    result = run(_constant_radius("12 m/s", 20.0), "balanced", vehicle="tractor-semitrailer")
    curvature = result["yaw.yaw_rate_tractor"][-1] / result["input.speed"][-1]
    assert curvature == pytest.approx(1 / 100.0, rel=2e-3)
    assert result["input.a_y"][-1] == pytest.approx(12.0 ** 2 / 100.0, rel=2e-3)
    # Both units on one circle: equal yaw rates.
    assert result["yaw.yaw_rate_trailer"][-1] == pytest.approx(
        result["yaw.yaw_rate_tractor"][-1], rel=1e-3)


def test_understeer_gradient_and_rearward_amplification_from_the_signals():
    t = np.linspace(0.0, 100.0, 1001)
    a_y = np.linspace(0.0, 0.4 * G, 1001)
    speed = np.sqrt(a_y * 100.0 + 1.0)
    K, L = 0.9 * DEG / G, 5.2  # rad per m/s2, m
    columns = {"yaw.a_y_tractor": a_y, "yaw.a_y_trailer": 1.2 * a_y,
               "yaw.articulation": np.full(1001, 2.0 * DEG), "input.speed": speed,
               "yaw.yaw_rate_tractor": speed / 100.0, "input.steer": L / 100.0 + K * a_y}
    reasons = {}
    out = yaw_figures(SimulationResult.from_columns(t, columns), reasons)
    assert out["understeer_gradient"] == pytest.approx(0.9, rel=1e-9)
    assert out["rearward_amplification"] == pytest.approx(1.2, rel=1e-12)
    assert out["peak_articulation_deg"] == pytest.approx(2.0)
    columns["yaw.yaw_rate_tractor"] = speed / 100.0 * (1 + t / 100.0)  # the radius not held
    out = yaw_figures(SimulationResult.from_columns(t, columns), reasons)
    assert out["understeer_gradient"] is None
    assert "not applicable" in reasons["understeer_gradient"]


def test_cli_lists_vehicles_and_refuses_vehicle_where_not_supported():
    cli = [sys.executable, "-m", "pneumaroll.orchestrator.cli"]
    listed = subprocess.run(cli + ["vehicles"], capture_output=True, text=True, timeout=120)
    assert listed.returncode == 0
    assert [line.split(":")[0] for line in listed.stdout.splitlines()] == [
        "tractor", "tractor-semitrailer"]
    refused = subprocess.run(cli + ["convergence", "lane-change", "--vehicle", "tractor"],
                             capture_output=True, text=True, timeout=120)
    assert refused.returncode == 2
    assert refused.stderr.strip().splitlines() == [
        "pneumaroll convergence: --vehicle is not supported by convergence in this version "
        "(only by run, compare, export-ssp, sweep, optimize, sensitivity)"]


def test_a_vehicle_files_tractor_layout_serves_when_the_run_names_none(fmus, tmp_path):
    from pneumaroll.orchestrator.cli import main
    vehicle = tmp_path / "combo.toml"
    vehicle.write_text('yaw_plane = true\n[[units]]\nkind = "tractor"\nlayout = "oe"\n'
                       '[[units]]\nkind = "semitrailer"\n')
    scenario = tmp_path / "circle.toml"
    scenario.write_text('stop_time = 0.5\nstep = 0.005\nspeed = "10 m/s"\n'
                        'driver = { radius = "-100 m" }\n')
    out = tmp_path / "run"
    assert main(["run", str(scenario), "--vehicle", str(vehicle), "--quiet", "--no-plots",
                 "--out", str(out)]) == 0
    header = (out / "result.csv").read_text().splitlines()[0].split(",")
    assert '"pneumatics.mdot_valve"' in header  # OE's one valve, not balanced's two
    assert '"pneumatics.mdot_valve_left"' not in header


def test_compare_judges_both_layouts_on_the_combination(fmus, tmp_path):
    from pneumaroll.orchestrator.cli import main
    scenario = tmp_path / "short-lane-change.toml"
    scenario.write_text('name = "short-lane-change"\nstop_time = 4.0\nstep = 0.005\n'
                        'speed = "88 km/h"\n[steer]\ntype = "sine"\namplitude = "-1.15 deg"\n'
                        'frequency = 0.4\nt_start = 1.0\n')
    out = tmp_path / "cmp"
    assert main(["compare", str(scenario), "--vehicle", "tractor-semitrailer", "--quiet",
                 "--no-plots", "--out", str(out)]) == 0
    report = (out / "report.md").read_text()
    assert "short-lane-change, rearward amplification: OE" in report


@pytest.mark.slow
def test_steady_circle_finds_the_tractors_rollover_threshold(fmus):
    result = run("steady-circle", "balanced", vehicle="tractor-semitrailer")
    from pneumaroll.orchestrator.report.summary import key_figures
    figures = key_figures(result)
    assert 0.3 < figures["first_lift_off_g"] <= figures["rollover_threshold_g"] < 0.8
    assert figures["understeer_gradient"] is not None


def test_yaw_parameters_are_set_by_dotted_name_over_the_vehicles(fmus):
    scenario = _constant_radius("10 m/s", 0.1)
    result = run(scenario, "oe", vehicle="tractor-semitrailer",
                 overrides={"yaw.trailer_mass": "25 t", "yaw.friction": 0.6})
    assert result.metadata["parameters"]["yaw"]["trailer_mass"] == 25000.0
    assert result.metadata["parameters"]["yaw"]["friction"] == 0.6
    with pytest.raises(RunError, match="yaw.friction must lie in"):
        run(scenario, "oe", vehicle="tractor-semitrailer", overrides={"yaw.friction": 5.0})
    with pytest.raises(RunError, match="it is the truck's: set truck.a"):
        run(scenario, "oe", vehicle="tractor-semitrailer", overrides={"yaw.a": 3.0})
    with pytest.raises(RunError, match="has no yaw plane"):
        run("cornering", "oe", overrides={"yaw.friction": 0.6})


def test_params_lists_the_yaw_planes_parameters_but_not_the_trucks_twice():
    from pneumaroll.orchestrator.cli.params import rows
    listed = {r["name"]: r for r in rows("oe")}
    assert listed["yaw.cornering_coefficient"]["display_unit"] == "1/deg"
    assert listed["yaw.trailer_mass"]["source"] == "assumed"
    assert "yaw.a" not in listed and "yaw.trailer" not in listed and "truck.a" in listed
