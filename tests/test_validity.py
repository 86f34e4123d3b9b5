"""States the model cannot represent are reported as warnings, with what, where, when, how far."""
from __future__ import annotations

import json

import numpy as np
import pytest

from pneumaroll import ALL_CORNERS, CORNERS
from pneumaroll.orchestrator.cli import main
from pneumaroll.orchestrator.studies.compare import report, table
from pneumaroll.orchestrator.report.validity import validity_warnings
from pneumaroll.parameters import PneumaticParams
from pneumaroll.results import SimulationResult

INCH, LBF, PSI = 0.0254, 4.4482216152605, 6894.757293168361
DEFAULTS = PneumaticParams.for_layout("oe")


def synthetic(**columns):
    t = np.linspace(0.0, 1.0, 101)
    base = {f"truck.x_{c}": np.zeros_like(t) for c in CORNERS}
    base.update({f"pneumatics.p_{c}": np.full_like(t, DEFAULTS.p0) for c in CORNERS})
    base.update({f"truck.F_tire_{c}": np.full_like(t, 20000.0) for c in ALL_CORNERS})
    base.update({k: v(t) for k, v in columns.items()})
    return SimulationResult.from_columns(t, base, metadata={
        "parameters": {"pneumatics": DEFAULTS.as_dict()}})


def only(warnings):
    assert len(warnings) == 1, [w["message"] for w in warnings]
    return warnings[0]


def test_defaults_fit_a_10_in_truck_airspring():
    assert 3 * INCH <= DEFAULTS.stroke_jounce <= 4 * INCH
    assert 4 * INCH <= DEFAULTS.stroke_rebound <= 5 * INCH
    assert DEFAULTS.stroke_jounce < 10 * INCH  # the bump stop before the spring's 10 in height


def test_a_quiet_run_has_no_warnings():
    assert validity_warnings(synthetic()) == []


def test_rebound_beyond_the_stroke():
    # x_rr = -8.4 in at t = 0.5 s, a triangle: beyond -4.5 in while |x| > 4.5 in.
    shape = lambda t: -8.4 * INCH * np.maximum(0.0, 1.0 - np.abs(t - 0.5) / 0.5)
    w = only(validity_warnings(synthetic(**{"truck.x_rr": shape})))
    assert w["where"] == "x_rr" and "rebound" in w["what"]
    assert w["worst"] == pytest.approx(-8.4) and w["worst_at_s"] == pytest.approx(0.5)
    assert w["limit"] == pytest.approx(-DEFAULTS.stroke_rebound / INCH)
    edge = 0.5 * DEFAULTS.stroke_rebound / (8.4 * INCH)  # where the triangle crosses the limit
    assert edge < w["from_s"] <= edge + 0.01 and 1 - edge - 0.01 <= w["to_s"] < 1 - edge
    assert "3.9 in beyond" in w["message"]


def test_jounce_lift_off_vacuum_over_tank_and_volume():
    jounce = lambda t: np.where(t > 0.8, 5.0 * INCH, 0.0)
    lift = lambda t: np.where((t > 0.2) & (t < 0.3), -6761.0, 20000.0)
    vacuum = lambda t: np.where(t > 0.6, DEFAULTS.p_atm - 5 * PSI, DEFAULTS.p0)
    over = lambda t: np.where(t > 0.4, 13.8e6, DEFAULTS.p0)
    found = validity_warnings(synthetic(**{"truck.x_ml": jounce, "truck.F_tire_mr": lift,
                                           "pneumatics.p_rl": vacuum, "pneumatics.p_mr": over}))
    by = {(w["where"], w["what"].split(" (")[0]): w for w in found}
    assert by["x_ml", "airspring stroke exceeded"]["worst"] == pytest.approx(5.0)
    assert by["F_tire_mr", "wheel off the ground"]["worst"] == pytest.approx(-6761.0 / LBF)
    assert by["F_tire_mr", "wheel off the ground"]["from_s"] == pytest.approx(0.21)
    assert by["p_rl", "airspring pressure below atmospheric"]["worst"] == pytest.approx(-5.0)
    tank = by["p_mr", "airspring pressure above the supply tank pressure"]
    assert tank["limit"] == pytest.approx(120.0, rel=1e-4)
    assert len(found) == 4
    # Compression past the volume: V0 - A0 (x + k x^2/2) <= 0 beyond about 0.21 m.
    deep = lambda t: np.where(t > 0.5, 0.3, 0.0)
    whats = {w["what"] for w in validity_warnings(synthetic(**{"truck.x_rr": deep}))}
    assert "airspring volume not positive" in whats


@pytest.fixture(scope="module")
def fmu_dir(fmus):
    return str(next(iter(fmus.values())).parent)


def test_a_0_2_g_step_steer_reports_the_exceeded_stroke(tmp_path, fmu_dir, capsys):
    scenario = tmp_path / "steer.toml"
    scenario.write_text('stop_time = 8.0\nsettle_from = 2.2\n[inputs.a_y]\ntype = "trapezoid"\n'
                        'amplitude = "-0.2 g"\nt_on = 2.0\nt_off = 100.0\nramp = 0.2\n')
    out = tmp_path / "run"
    assert main(["run", str(scenario), "--layout", "oe", "--quiet", "--fmu-dir", fmu_dir,
                 "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    stroke = [w for w in summary["warnings"] if w["where"] == "x_rr" and "rebound" in w["what"]]
    assert stroke and stroke[0]["worst"] < -DEFAULTS.stroke_rebound / INCH
    err = capsys.readouterr().err
    assert "warning: x_rr: airspring stroke exceeded (rebound" in err


def test_the_paper_cornering_has_no_warnings_and_reports_list_them(fmu_dir, tmp_path):
    from pneumaroll.orchestrator.report.output import summarise
    from pneumaroll.orchestrator import run
    cornering = summarise(run("cornering", "oe", stop_time=10.0, fmu_dir=fmu_dir), 7.2)
    assert cornering["warnings"] == []
    bad = dict(cornering, warnings=[{"message": "x_rr: airspring stroke exceeded (rebound)"}])
    text = report([], {"cornering": {"oe": bad, "balanced": cornering}},
                  {"algorithm": "jacobi", "step": 0.001, "overrides": None})
    assert "## Validity warnings" in text and "cornering OE: x_rr: airspring stroke exceeded" in text
    assert "undetermined" in table({"cornering": {"oe": cornering}})  # 10 s: settling unknown


def test_the_sweep_table_has_a_warnings_column(tmp_path):
    from pneumaroll.orchestrator.records import storage
    from pneumaroll.orchestrator.sweep import store
    from pneumaroll.orchestrator.sweep.spec import load_spec
    path = tmp_path / "spec.toml"
    path.write_text('scenario = "cornering"\nstop_time = 2.0\nlayouts = ["oe"]\n'
                    '[parameters]\n"truck.r_phi" = [1.0, 1.2]\n')
    spec = load_spec(path)
    first, second = spec.cases
    warning = {"where": "x_rr", "what": "airspring stroke exceeded (rebound, past full extension)",
               "message": "x_rr: ..."}
    storage.write_json(store.case_dir(tmp_path, first.id) / "summary.json",
                       {"status": "finished", "case": {"id": first.id}, "warnings": [warning]})
    storage.write_json(store.case_dir(tmp_path, second.id) / "summary.json",
                       {"status": "finished", "case": {"id": second.id}, "warnings": []})
    rows = {r["case_id"]: r for r in store.rows(spec, tmp_path, [])}
    assert rows[first.id]["n_warnings"] == 1
    assert rows[first.id]["warnings"] == "x_rr: airspring stroke exceeded (rebound, past full extension)"
    assert rows[second.id]["n_warnings"] == 0 and rows[second.id]["warnings"] == ""


def test_a_limit_crossed_between_samples_is_reported():
    """A lift-off that lasts less than a sample interval: the recorded samples show none, the
    state kept at the step of the lowest tire load shows it."""
    result = synthetic()
    assert validity_warnings(result) == []
    state = {name: [float(result[name][0])] for name in result.names if name != "time"}
    state["truck.F_tire_ml"] = [-1000.0 * LBF]
    result.metadata["step_extremes"] = {"time": [0.5051], **state}
    w = only(validity_warnings(result))
    assert w["where"] == "F_tire_ml" and w["worst_at_s"] == 0.5051
    assert w["worst"] == pytest.approx(-1000.0)


def test_validity_sees_every_step_of_a_real_run(fmu_dir, tmp_path):
    """A 4 in bump recorded every 0.1 s gives the warnings, with the same worst values, that it
    gives recorded every 2 ms (before, 0.1 s showed none)."""
    from pneumaroll.orchestrator import run
    from pneumaroll.orchestrator.inputs.scenarios import load
    bump = load("bump")
    bump = bump.replace(inputs={k: type(v)(height=4 * INCH, t_start=v.t_start, duration=v.duration)
                                for k, v in bump.inputs.items()})
    fine = validity_warnings(run(bump, "oe", fmu_dir=fmu_dir, output_interval=0.002))
    coarse = validity_warnings(run(bump, "oe", fmu_dir=fmu_dir, output_interval=0.1))
    lift = {w["where"]: w["worst"] for w in fine if "tire load" in w["what"]}
    assert lift and min(lift.values()) == 0.0  # a wheel left the ground (lift-off modelled)
    assert {w["where"]: w["worst"] for w in coarse if "tire load" in w["what"]} == \
        pytest.approx(lift, rel=1e-12)
    assert {(w["what"], w["where"]) for w in coarse} == {(w["what"], w["where"]) for w in fine}


def test_a_failed_run_prints_its_warnings(monkeypatch, capsys, tmp_path):
    from pneumaroll.orchestrator.studies import recording
    summary = {"status": "failed", "message": "fmi2DoStep failed",
               "warnings": [{"message": "F_tire_fl: negative tire load ..."}]}
    monkeypatch.setattr(recording, "record_run", lambda *a, **k: (1, summary))
    assert main(["run", "static", "--layout", "oe", "--quiet", "--out", str(tmp_path / "o")]) == 1
    assert "warning: F_tire_fl: negative tire load" in capsys.readouterr().err
