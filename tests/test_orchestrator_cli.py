"""The command line: results on disk, summaries recomputed from the CSV, errors exit 2."""
import json
import subprocess
import sys

import numpy as np
import pytest
from fmpy.util import read_csv

from pneumaroll.layout import CORNERS
from pneumaroll.orchestrator.report.conclusions import evaluate
from pneumaroll.orchestrator.engine.registry import DEFAULT_ALGORITHM, DEFAULT_EXTRAPOLATION
from pneumaroll.orchestrator.report.summary import key_figures
from pneumaroll.results import SimulationResult
from pneumaroll.units import DEG, INCH, PSI


def pneumaroll(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "pneumaroll.orchestrator.cli", *args],
                          capture_output=True, text=True, cwd=cwd, timeout=600)


@pytest.fixture(scope="module")
def fmu_dir(fmus):
    return str(next(iter(fmus.values())).parent)


@pytest.fixture(scope="module")
def cornering_run(tmp_path_factory, fmu_dir):
    out = tmp_path_factory.mktemp("run")
    proc = pneumaroll("run", "cornering", "--layout", "oe", "--out", str(out), "--quiet",
                      "--fmu-dir", fmu_dir, "--stop-time", "15")
    assert proc.returncode == 0, proc.stderr
    return out


def test_result_csv_reads_back_with_fmpy(cornering_run):
    data = read_csv(str(cornering_run / "result.csv"))
    assert data.dtype.names[0] == "time"
    for name in ("truck.roll", "truck.pitch", "pneumatics.p_ml", "pneumatics.F_rr", "truck.x_ml",
                 "pneumatics.m_tank_used", "master.energy_residual"):
        assert name in data.dtype.names
    assert data["time"][-1] == pytest.approx(15.0)
    assert np.allclose(np.diff(data["time"]), 0.01)


def test_summary_agrees_with_values_recomputed_from_csv(cornering_run):
    data = read_csv(str(cornering_run / "result.csv"))
    summary = json.loads((cornering_run / "summary.json").read_text())
    assert summary["status"] == "finished"
    assert summary["peak_roll_deg"] == pytest.approx(np.max(np.abs(data["truck.roll"])) / DEG, rel=1e-12)
    assert summary["peak_pitch_deg"] == pytest.approx(np.max(np.abs(data["truck.pitch"])) / DEG, rel=1e-12)
    side = np.maximum(np.abs(data["pneumatics.p_ml"] - data["pneumatics.p_mr"]),
                      np.abs(data["pneumatics.p_rl"] - data["pneumatics.p_rr"]))
    assert summary["peak_side_to_side_pressure_difference_psi"] == pytest.approx(side.max() / PSI, rel=1e-12)
    x = np.max(np.abs([data[f"truck.x_{c}"] for c in CORNERS]))
    assert summary["peak_deflection_in"] == pytest.approx(x / INCH, rel=1e-12)
    assert summary["air_used_kg"] == pytest.approx(data["pneumatics.m_tank_used"][-1], rel=1e-12)
    assert summary["energy_residual_J"] == pytest.approx(data["master.energy_residual"][-1], rel=1e-3)
    # Settling: OE roll is still creeping at 15 s, so the figure is undetermined, with a reason.
    assert summary["roll_settling_time_s"] is None
    assert "run at least" in summary["undetermined"]["roll_settling_time_s"]
    # Provenance: the run used the default configuration (Jacobi, quadratic extrapolation,
    # the scenario's step of 5 ms).
    settings = summary["settings"]
    assert (settings["scenario"], settings["layout"], settings["algorithm"], settings["step"],
            settings["extrapolation"]) == ("cornering", "oe", "jacobi", 0.005, 2)
    assert (DEFAULT_ALGORITHM, DEFAULT_EXTRAPOLATION) == ("jacobi", 2)
    assert len(summary["fmus"]["truck"]["sha256"]) == 64
    assert {"pneumaroll", "fmpy", "numpy"} <= set(summary["versions"])


def test_run_writes_plots(cornering_run):
    assert (cornering_run / "fig19_roll_pitch.png").stat().st_size > 10_000


@pytest.mark.parametrize("args, message", [
    (["run", "cornerin", "--layout", "oe"], "did you mean 'cornering'"),
    (["run", "cornering", "--layout", "oe", "--set", "truck.r_ph=1"], "did you mean 'truck.r_phi'"),
    (["run", "cornering", "--layout", "oe", "--set", "pneumatics.V0=-1"], "V0 must be > 0"),
    (["run", "cornering", "--layout", "middle"], "unknown layout 'middle'"),
    (["run", "cornering", "--layout", "oe", "--step", "-1"], "must be > 0"),
    (["run", "cornering", "--layout", "oe", "--truck-fmu", "/nonexistent/x.fmu"], "x.fmu"),
])
def test_cli_errors_exit_2_with_one_line(args, message, fmu_dir):
    proc = pneumaroll(*args, "--fmu-dir", fmu_dir) if args[0] == "run" else pneumaroll(*args)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], proc.stderr
    assert "Traceback" not in proc.stderr


def test_malformed_scenario_names_file_and_line(tmp_path, fmu_dir):
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\nstop_time = 2.0\nstep = = 0.001\n')
    proc = pneumaroll("run", str(bad), "--layout", "oe", "--fmu-dir", fmu_dir)
    assert proc.returncode == 2
    assert "bad.toml" in proc.stderr and "line 3" in proc.stderr


def test_user_scenario_with_table_from_csv(tmp_path, fmu_dir):
    (tmp_path / "ay.csv").write_text('"time","a_y"\n0,0\n0.5,0\n1.0,-1.0\n3.0,-1.0\n')
    (tmp_path / "mine.toml").write_text(
        'name = "mine"\nstop_time = 3.0\nstep = 0.002\noutput_interval = 0.02\n'
        '[inputs.a_y]\ntype = "table"\nfile = "ay.csv"\ncolumn = "a_y"\n'
        '[parameters]\n"truck.r_phi" = 1.2\n"pneumatics.V0" = "700 in3"\n')
    out = tmp_path / "out"
    proc = pneumaroll("run", str(tmp_path / "mine.toml"), "--layout", "balanced", "--out", str(out),
                      "--quiet", "--fmu-dir", fmu_dir)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["parameters"]["truck"]["r_phi"] == 1.2
    assert summary["parameters"]["pneumatics"]["V0"] == pytest.approx(700 * INCH**3)
    data = read_csv(str(out / "result.csv"))
    assert data["input.a_y"][-1] == -1.0 and data["truck.roll"][-1] < 0


def test_scenarios_command_lists_the_six():
    proc = pneumaroll("scenarios")
    assert proc.returncode == 0
    for name in ("static", "cornering", "s-turn", "bump", "airspring-bench", "valve-bench"):
        assert name in proc.stdout


# ------------------------------------------------------------------------- conclusions
def _synthetic(roll_peak, dp_side, dp_front_rear, x_peak, p_swing, lag=0.0):
    """A result whose key figures are set by the arguments (body rolls left: left in jounce;
    the deflections follow the load, a right-hand turn from 2 to 7 s, ``lag`` seconds late)."""
    t = np.linspace(0, 10, 1001)
    shape = np.where((t > 2) & (t < 7), 1.0, 0.0)
    late = np.where((t > 2 + lag) & (t < 7 + lag), 1.0, 0.0)
    p0 = 101325 + 482633
    cols = {"truck.roll": -roll_peak * shape, "truck.pitch": 0.1 * roll_peak * shape,
            "input.a_y": -1.47 * shape,
            "truck.x_ml": x_peak * late, "truck.x_rl": x_peak * late,
            "truck.x_mr": -x_peak * late, "truck.x_rr": -x_peak * late,
            "pneumatics.p_ml": p0 + p_swing * shape, "pneumatics.p_rl": p0 + (p_swing - dp_front_rear) * shape,
            "pneumatics.p_mr": p0 - (dp_side - p_swing) * shape, "pneumatics.p_rr": p0 - (dp_side - p_swing) * shape,
            "pneumatics.m_tank_used": 0 * t}
    for c in CORNERS:
        cols[f"pneumatics.F_{c}"] = (cols[f"pneumatics.p_{c}"] - 101325) * 0.048387
    return SimulationResult.from_columns(t, cols, metadata={"p_atm": 101325.0})


def test_verdicts_are_computed_from_the_data():
    good = _synthetic(roll_peak=0.01, dp_side=90e3, dp_front_rear=100.0, x_peak=0.01, p_swing=50e3)
    poor = _synthetic(roll_peak=0.05, dp_side=30e3, dp_front_rear=5e3, x_peak=0.03, p_swing=10e3,
                      lag=0.3)
    pair = lambda oe, bal: {"cornering": {"oe": (oe, key_figures(oe, 7.0)), "balanced": (bal, key_figures(bal, 7.0))}}
    verdicts = [v["verdict"] for v in evaluate(pair(poor, good))]
    assert verdicts == ["reproduced"] * 5
    flipped = [v["verdict"] for v in evaluate(pair(good, poor))]
    assert all(v != "reproduced" for v in flipped)
    assert flipped[2] == "not reproduced"
