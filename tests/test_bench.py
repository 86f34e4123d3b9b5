"""``pneumaroll bench --json``: the documented keys with sane types (no timing assertions:
speed is reported as ratios measured in one run, never asserted)."""
from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest

from pneumaroll.orchestrator.studies import bench


@pytest.fixture(scope="module")
def result(fmus, tmp_path_factory):
    fmu_dir = next(iter(fmus.values())).parent
    work = tmp_path_factory.mktemp("bench")
    proc = subprocess.run(
        [sys.executable, "-m", "pneumaroll.orchestrator.cli", "bench", "--json", "--stop-time", "0.5",
         "--fmu-dir", str(fmu_dir), "--work-dir", str(work), "--no-sweep"],
        capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return json.loads(proc.stdout), work


def _positive(value):
    return isinstance(value, float) and math.isfinite(value) and value > 0.0


def test_documented_top_level_keys(result):
    res, _ = result
    for key in bench.TOP_KEYS:
        assert key in res, key
    for key in ("cosim_wall_s", "floor_wall_s", "floor_ratio", "realtime_factor",
                "monolithic_wall_s", "load_s", "peak_rss_mb"):
        assert _positive(res[key]), (key, res[key])
    assert res["simulated_s"] == 0.5 and res["steps"] == 500 and res["step_s"] == 1e-3
    assert isinstance(res["cpu"]["model"], str) and res["cpu"]["cores"] >= 1
    assert {"pneumaroll", "fmpy", "numpy", "python", "pythonfmu"} <= set(res["versions"])
    assert set(res["load"]["per_fmu"]) == {"TruckMultibody", "PneumaticSuspensionOE",
                                           "PneumaticSuspensionBalanced"}


def test_per_layout_entries_and_worst_case(result):
    res, _ = result
    layouts = res["layouts"]
    assert set(layouts) == {"oe", "balanced"}
    for entry in layouts.values():
        assert set(entry) == set(bench.LAYOUT_KEYS)
        for key in bench.LAYOUT_KEYS:
            assert isinstance(entry[key], float) and math.isfinite(entry[key]), key
        assert entry["floor_ratio"] == pytest.approx(entry["cosim_wall_s"] / entry["floor_wall_s"])
        assert entry["realtime_factor"] == pytest.approx(0.5 / entry["cosim_wall_s"])
        # The co-simulation really ran the physics: it follows the reference closely.
        assert 0.0 <= entry["roll_error_rel"] < 0.05
    assert res["floor_ratio"] == max(e["floor_ratio"] for e in layouts.values())
    assert res["realtime_factor"] == min(e["realtime_factor"] for e in layouts.values())
    assert res["cosim_wall_s"] == max(e["cosim_wall_s"] for e in layouts.values())


def test_floor_fmus_copy_the_interface_under_unique_names(result, fmus):
    from pneumaroll.orchestrator.studies.bench_floor import interface
    _, work = result
    built = sorted(work.glob("pneumaroll_floor_*.fmu"))
    assert len(built) == 3
    stems = {p.stem.rsplit("_", 1)[0] for p in built}
    assert stems == {"pneumaroll_floor_truck", "pneumaroll_floor_oe", "pneumaroll_floor_balanced"}
    by_kind = {p.stem.rsplit("_", 1)[0].split("_")[-1]: p for p in built}
    real = {"truck": "TruckMultibody", "oe": "PneumaticSuspensionOE",
            "balanced": "PneumaticSuspensionBalanced"}
    for kind, path in by_kind.items():
        assert interface(path) == interface(fmus[real[kind]])


def test_accuracy_per_cost_figures(result):
    from pneumaroll.orchestrator.studies.accuracy_goals import GOAL_KEYS, GOALS
    res, _ = result
    assert set(res["accuracy"]) == {"oe", "balanced"}
    for layout, goals in res["accuracy"].items():
        assert set(goals) == {g.name for g in GOALS}
        cosim = res["layouts"][layout]["cosim_wall_s"]
        for name, entry in goals.items():
            assert set(entry) == set(GOAL_KEYS)
            assert _positive(entry["wall_s"]) and entry["roll_error_rel"] >= 0.0
            assert entry["error_met"] == (entry["roll_error_rel"] <= entry["goal_error"])
            assert entry["wall_met"] == (entry["wall_s"] <= entry["goal_wall_s"])
            assert entry["speedup_vs_1ms"] == pytest.approx(cosim / entry["wall_s"])


def test_the_fmi_calls_of_a_step_are_timed_per_fmu_with_its_runtime(result):
    res, _ = result
    calls = res["calls"]
    assert set(calls) == {"TruckMultibody", "PneumaticSuspensionOE", "PneumaticSuspensionBalanced"}
    assert calls["TruckMultibody"]["native"] is True  # the default build's truck
    for entry in calls.values():
        assert isinstance(entry["native"], bool)
        for key in ("set_us", "do_step_us", "get_us"):
            assert _positive(entry[key]), key


def test_the_fmus_are_timed_on_one_and_two_threads_with_their_runtime(result):
    res, _ = result
    threads = res["threads"]
    assert set(threads) == {"TruckMultibody", "PneumaticSuspensionOE", "PneumaticSuspensionBalanced"}
    assert threads["TruckMultibody"]["native"] is True
    for entry in threads.values():
        rates = entry["steps_per_s"]
        assert set(rates) == {"1", "2"} and all(_positive(r) for r in rates.values())
        assert entry["scaling"] == pytest.approx(rates["2"] / rates["1"])
def test_the_masters_own_python_per_step_is_timed_per_layout(result):
    res, _ = result
    assert set(res["master"]) == {"oe", "balanced"}
    for entry in res["master"].values():
        assert set(entry) == {"hold_us", "hold_cpu_us", "default_us", "default_cpu_us"}
        assert all(_positive(v) for v in entry.values()), entry
