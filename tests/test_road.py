"""ISO 8608 roads (src/pneumaroll/road.py, orchestrator/inputs/roads.py; docs/model.md 6.2):
the generated PSD in its class band with slope -2, the tracks' coherence as documented, the
axles' delays, profile files and the ``road`` command."""
from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from pneumaroll import road
from pneumaroll.orchestrator.cli import main
from pneumaroll.orchestrator.inputs import roads, scenarios
from pneumaroll.parameters import TruckParams

DX = road.DEFAULT_DX


@pytest.fixture(scope="module")
def class_c():
    return road.generate("C", 2000.0, seed=1)


def _welch(z):
    return signal.welch(z, fs=1.0 / DX, nperseg=4096)


@pytest.mark.parametrize("road_class", ["B", "C", "D"])
def test_generated_psd_is_in_its_class_band_with_slope_minus_two(road_class):
    profile = road.generate(road_class, 2000.0, seed=3)
    for track in (profile.z_left, profile.z_right):
        n, psd = _welch(track)
        fitted = (n > 0.05) & (n < 2.0)
        slope, intercept = np.polyfit(np.log10(n[fitted]), np.log10(psd[fitted]), 1)
        gd_n0 = 10 ** (intercept + slope * np.log10(road.N0))
        gd = road.ROAD_CLASSES[road_class]
        assert slope == pytest.approx(-road.WAVINESS, abs=0.1)
        assert gd / road.CLASS_BAND < gd_n0 < gd * road.CLASS_BAND  # inside the class band
        assert gd_n0 == pytest.approx(gd, rel=0.15)  # and near its geometric mean


def test_track_variance_is_the_integral_of_the_psd(class_c):
    n = np.linspace(road.N_MIN, road.N_MAX, 200001)
    variance = np.trapezoid(road.class_psd("C", n), n)
    assert np.var(class_c.z_left) == pytest.approx(variance, rel=0.15)


def test_tracks_coherence_is_the_documented_model():
    long_road = road.generate("C", 8000.0, seed=5)
    n, coh = signal.coherence(long_road.z_left, long_road.z_right, fs=1.0 / DX, nperseg=4096)
    for low, high in ((0.015, 0.03), (0.03, 0.06), (0.06, 0.12)):  # long waves, where it is high
        band = (n >= low) & (n < high)
        expected = np.mean(road.track_coherence(n[band]) ** 2)
        assert coh[band].mean() == pytest.approx(expected, abs=0.06)
    # short waves: next to incoherent (Welch's bias with ~20 averages is about 1/20)
    assert coh[(n > 0.8) & (n < 2.5)].mean() < 0.1
    assert road.track_coherence(0.1, 2.0) == pytest.approx(np.exp(-0.6))


def test_same_seed_same_road_other_seed_other_road(class_c):
    again = road.generate("C", 2000.0, seed=1)
    assert np.array_equal(again.z_left, class_c.z_left)
    assert not np.allclose(road.generate("C", 2000.0, seed=2).z_left, class_c.z_left)


def test_each_axle_meets_the_same_profile_delayed_by_distance_over_speed(class_c):
    p, speed = TruckParams(), 20.0
    tables = road.corner_tables(class_c, speed, p, stop_time=30.0)
    t = np.linspace(1.0, 25.0, 50)
    delay = (p.a + p.b2) / speed
    front = np.interp(t, *tables["fl"])
    rear = np.interp(t + delay, *tables["rl"])
    assert np.allclose(front, rear, atol=1e-12)
    assert not np.allclose(np.interp(t, *tables["fl"]), np.interp(t, *tables["fr"]))
    with pytest.raises(road.RoadError, match="needs"):
        road.corner_tables(class_c, speed, p, stop_time=200.0)


def test_unknown_class_is_refused_in_one_line():
    with pytest.raises(road.RoadError, match="not an ISO 8608 class"):
        road.generate("Z", 100.0, 0)


def test_road_command_writes_a_profile_read_back_by_scenarios(tmp_path, capsys):
    out = tmp_path / "road.csv"
    assert main(["road", "--class", "C", "--length", "0.2 km", "--out", str(out)]) == 0
    # its own file is overwritten
    assert main(["road", "--class", "C", "--length", "0.2 km", "--seed", "1", "--out", str(out)]) == 0
    profile = roads.read_profile(out)
    expected = road.generate("C", 200.0, seed=1)
    assert profile.x[-1] == pytest.approx(200.0)
    assert np.allclose(profile.z_left, expected.z_left, atol=1e-12)
    # a scenario on the measured profile: the same heights under the wheels as the file's
    (tmp_path / "s.toml").write_text('name = "m"\nstop_time = 5.0\n'
                                     'road = { file = "road.csv", speed = "72 km/h", lead_in = 0 }\n')
    s = scenarios.load(tmp_path / "s.toml")
    offset = max(road.axle_offsets(TruckParams()))
    assert s.inputs["z_r_fr"](2.0) == pytest.approx(np.interp(offset + 40.0, profile.x, profile.z_right))


def test_a_scenario_road_is_six_tables_and_bad_roads_are_refused(tmp_path):
    s = scenarios.from_dict({"stop_time": 2.0, "road": {"class": "B", "speed": "60 km/h", "seed": 4}})
    assert sorted(s.inputs) == [f"z_r_{c}" for c in ("fl", "fr", "ml", "mr", "rl", "rr")]
    assert s.inputs["z_r_ml"](0.0) == 0.0  # the lead-in: the truck starts on a level road
    for bad, words in ((dict(speed="60 km/h"), "either class"),
                       (dict(**{"class": "C"}), "speed is required"),
                       (dict(**{"class": "C"}, speed="60 km/h", seed=-1), "seed"),
                       (dict(**{"class": "C"}, speed="60 km/h", width=3), "unknown key"),
                       (dict(**{"class": "C"}, speed="60 km/h", lead_in=-1), "lead_in"),
                       (dict(**{"class": "C"}, speed="0 km/h"), "speed must be > 0")):
        with pytest.raises(scenarios.ScenarioError, match=words):
            scenarios.from_dict({"stop_time": 2.0, "road": bad})
    with pytest.raises(scenarios.ScenarioError, match="given too"):
        scenarios.from_dict({"stop_time": 2.0, "inputs": {"z_r_fl": 0.01},
                             "road": {"class": "C", "speed": 20.0}})


@pytest.mark.parametrize("text, words", [
    ("x,z\n0,0\n", "header"), ("x,z_left,z_right\n0,0,0\n0,0,0\n", "increase"),
    ("x,z_left,z_right\n0,0,0\n1,2,0\n", "0.5 m"), ("x,z_left,z_right\n0,0\n", "cannot read|three")])
def test_bad_profile_files_are_refused_in_one_line(tmp_path, text, words):
    path = tmp_path / "p.csv"
    path.write_text(text)
    with pytest.raises(roads.RoadFileError, match=words) as info:
        roads.read_profile(path)
    assert "\n" not in str(info.value)


def test_a_longer_run_builds_its_road_again_a_shorter_one_keeps_it():
    ride = scenarios.load("ride")
    longer = ride.replace(stop_time=ride.stop_time + 30.0)
    assert longer.inputs["z_r_rl"].time[-1] == pytest.approx(ride.stop_time + 30.0)
    assert ride.replace(stop_time=10.0).inputs is ride.inputs


def test_a_sweep_varies_the_road_class_speed_and_seed(tmp_path):
    from pneumaroll.orchestrator.sweep.spec import SweepError, apply_scenario_changes, load_spec
    from pneumaroll.orchestrator.sweep.plots import _categories
    example = "ride-sweep"  # the built-in sweep
    spec = load_spec(example)
    assert len(spec.cases) == 18  # 3 classes x 3 speeds x 2 layouts
    assert {c.parameters["scenario.road.class"] for c in spec.cases} == {"B", "C", "D"}
    assert {round(c.parameters["scenario.road.speed"] * 3.6) for c in spec.cases} == {60, 75, 90}
    ride = scenarios.load("ride")
    rougher = apply_scenario_changes(ride, {"scenario.road.class": "D"})
    # the same seed draws the same waves: a class four times the PSD is twice the height
    t = np.linspace(6.0, 60.0, 500)
    heights = [np.array([s.inputs["z_r_fl"](v) for v in t]) for s in (ride, rougher)]
    assert heights[1] == pytest.approx(2.0 * heights[0], rel=1e-9, abs=1e-12)
    for bad, words in (('"scenario.road.width" = [1, 2]', "swept fields"),
                       ('"scenario.road.class" = ["C", "Z"]', "not an ISO 8608 class")):
        path = tmp_path / "bad.toml"
        path.write_text(f'scenario = "ride"\n[parameters]\n{bad}\n')
        with pytest.raises(SweepError, match=words):
            load_spec(path)
    import pandas as pd
    frame, labels = _categories(pd.DataFrame({"scenario.road.class": ["D", "B", "C"]}),
                                "scenario.road.class")
    assert labels == ["B", "C", "D"] and list(frame["scenario.road.class"]) == [2.0, 0.0, 1.0]
