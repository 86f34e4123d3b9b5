"""Design studies: spec refusals, SALib indices of analytic functions through the study's own
code path, the Pareto logic and figures, and with the real FMUs on Dask: the same front twice
from spec and seed, and a study interrupted by SIGINT that resumes without re-running stored
evaluations.

The FMU tests use tiny studies (population 4, cornering to 1.5 s at H = 5 ms, a fraction of
a second per run) on one LocalCluster of two workers.
"""
from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from pneumaroll.orchestrator import cli
from pneumaroll.orchestrator.design.evaluate import Design, Evaluation, evaluation_of
from pneumaroll.orchestrator.design.optimize import non_dominated, run_optimize
from pneumaroll.orchestrator.design.sensitivity import run_sensitivity
from pneumaroll.orchestrator.design.spec import DesignError, load_spec

BASE = """
scenarios = ["cornering"]
layouts = ["balanced"]
stop_time = 1.5
step = 0.005
seed = 3
"""
OPT = BASE + """
[parameters]
"pneumatics.hose_diameter" = {min = "4 mm", max = "16 mm"}
"truck.r_phi" = {min = 0.75, max = 1.3}
[[objectives]]
figure = "peak_roll_deg"
[[objectives]]
figure = "peak_side_to_side_pressure_difference_psi"
sense = "max"
[optimize]
population = 4
generations = 3
"""


def write(tmp_path, text, name="study.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


# ------------------------------------------------------------------ refusals (no runs)
def _replace(old, new):
    assert old in OPT
    return OPT.replace(old, new)


BAD = [
    (_replace('"truck.r_phi"', '"truck.r_phy"'), "unknown parameter 'truck.r_phy'; did you mean 'truck.r_phi'?"),
    (_replace('min = "4 mm"', 'min = "4 kg"'), "'4 kg' is a mass; hose_diameter is a length"),
    (_replace('max = "16 mm"', 'max = "4 mm"'), "empty range: min ('4 mm') must be below max ('4 mm')"),
    (_replace('min = "4 mm"', 'min = "-1 mm"'), "parameters.pneumatics.hose_diameter: balanced:"),
    (_replace('{min = 0.75, max = 1.3}', '[0.75, 1.3]'), "expected bounds {min = ..., max = ...}"),
    (_replace('"peak_roll_deg"', '"peak_rol_deg"'), "'peak_rol_deg' is not a key figure; did you mean 'peak_roll_deg'?"),
    (_replace('"peak_roll_deg"', '"s-turn:peak_roll_deg"'), "'s-turn' is not one of the study's scenarios"),
    (_replace('sense = "max"', 'sense = "most"'), "must be 'min' or 'max'"),
    (_replace("population = 4", "population = 2"), "optimize.population: must be a whole number >= 4, got 2"),
    (_replace("generations = 3", "generations = 0"), "optimize.generations: must be a whole number >= 1"),
    (_replace("seed = 3", ""), "an integer seed is required"),
    (_replace("[optimize]", "[optimise]"), "unknown key; did you mean 'optimize'?"),
    (OPT + '[sensitivity]\nsamples = 12\n', "needs a power of 2 >= 4, got 12"),
    (OPT + '[sensitivity]\nmethod = "morris"\nlevels = 3\n', "an even number of levels, got 3"),
    (OPT + '[sensitivity]\nmethod = "sobel"\n', "unknown method 'sobel'; did you mean 'sobol'?"),
    (OPT + '[fixed]\n"truck.r_phi" = 1.0\n', "is also in [fixed]"),
    (_replace("stop_time = 1.5", "stop_time = 1.5\ntime_limit = -1"), "time_limit: must be > 0"),
    # sizes past their bounds (orchestrator/inputs/limits.py), refused before anything is drawn
    (_replace("population = 4", "population = 1000000000"),
     "optimize.population: 1000000000 is more than the limit of 2000 (designs per generation "
     "of optimize; give --limit population=N to allow more)"),
    (_replace("population = 4", "population = 1000000000000000000"), "--limit population=N"),
    (_replace("generations = 3", "generations = 1e9"), "optimize.generations: must be a whole number, got 1000000000.0"),
    (_replace("generations = 3", "generations = 1000000"), "--limit generations=N"),
    (_replace("population = 4", "population = 1000").replace("generations = 3", "generations = 1000"),
     "optimize (runs of the study): 1000000 is more than the limit of 100000 (cases"),
    (_replace("seed = 3", "seed = -1"), "seed: must be a whole number >= 0, got -1"),
    (_replace("seed = 3", "seed = 18446744073709551616"), "--limit seed=N"),
    (OPT + '[sensitivity]\nsamples = 1099511627776\n', "sensitivity.samples: 1099511627776 is more than the limit of 65536"),
    (OPT + '[sensitivity]\nresamples = 1000000000000000\n', "sensitivity.resamples: 1000000000000000 is more than the limit"),
    (OPT + '[sensitivity]\nmethod = "morris"\nlevels = 100000\n', "--limit levels=N"),
    (OPT + '[sensitivity]\nsamples = 65536\nresamples = 100000\n',
     "sensitivity: samples x resamples: 6553600000 is more than the limit of 50000000"),
    (OPT + '[[constraints]]\nfigure = "peak_roll_deg"\nmax = nan\n', "constraints[0].max: expected a finite number in the key figure's unit, got nan"),
    (OPT + '[[constraints]]\nfigure = "peak_roll_deg"\nmin = -inf\n', "constraints[0].min: expected a finite number"),
]


@pytest.mark.parametrize("body, message", BAD)
def test_bad_specs_are_refused_naming_the_key(tmp_path, body, message):
    with pytest.raises(DesignError) as info:
        load_spec(write(tmp_path, body))
    text = str(info.value)
    assert message in text and "\n" not in text and text.startswith(str(tmp_path))


@pytest.mark.parametrize("command, body, message", [
    ("optimize", _replace("[[objectives]]\nfigure = \"peak_roll_deg\"\n", ""),
     "a Pareto front needs at least two [[objectives]], got 1"),
    ("optimize", BASE + '[parameters]\n"truck.r_phi" = {min = 0.75, max = 1.3}\n', "no [optimize] table"),
    ("sensitivity", OPT, "no [sensitivity] table"),
    ("optimize", _replace('"truck.r_phi"', '"truck.r_phy"'), "did you mean 'truck.r_phi'?"),
    ("optimize", _replace("seed = 3", "seed = -1"), "seed: must be a whole number >= 0, got -1"),
    ("optimize", _replace("population = 4", "population = 1000000000"), "--limit population=N"),
])
def test_cli_refuses_before_any_run_one_line_exit_2(tmp_path, capsys, command, body, message):
    out = tmp_path / "out"
    assert cli.main([command, str(write(tmp_path, body)), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1
    assert not out.exists()  # nothing started, nothing written


def test_a_bound_is_raised_by_limit_and_checked_again(tmp_path, capsys):
    """``--limit population=N`` moves the bound (the spec then fails only at the next bound);
    a --limit naming no bound or a bad value is one line, exit 2."""
    from pneumaroll.orchestrator.inputs.limits import overridden
    spec = write(tmp_path, _replace("population = 4", "population = 20000"))
    with overridden({"population": 20_000}):
        assert load_spec(spec).optimize["population"] == 20_000
    with pytest.raises(DesignError, match="limit of 2000"):
        load_spec(spec)  # the override ends with its block
    for limit, message in (("populaton=5", "did you mean 'population'?"),
                           ("population=lots", "expected a whole number >= 4"),
                           ("dpi=nan", "expected a number >= 1")):
        assert cli.main(["--limit", limit, "optimize", str(spec), "--quiet"]) == 2
        err = capsys.readouterr().err.strip()
        assert message in err and len(err.splitlines()) == 1, err


def test_key_figures_are_taken_from_the_summary_at_run_time(tmp_path, monkeypatch):
    """A key figure added to the summary is an objective without any change to the studies."""
    from pneumaroll.orchestrator.sweep import spec as sweep_spec
    known = sweep_spec.key_figure_names()
    monkeypatch.setattr(sweep_spec, "key_figure_names", lambda: known + ["peak_ltr"])
    import pneumaroll.orchestrator.design.spec as design_spec
    monkeypatch.setattr(design_spec, "key_figure_names", sweep_spec.key_figure_names)
    spec = load_spec(write(tmp_path, _replace('"peak_roll_deg"', '"peak_ltr"')))
    assert spec.objectives[0].ref.figure == "peak_ltr" and spec.objectives[0].ref.unit == "-"


# ------------------------------------------------------------------ analytic functions
class FunctionEvaluator:
    """Evaluates designs by a function of their parameter values (no runs): the study code
    around it (sampling, pymoo, SALib, tables, figures, report) is the one the CLI runs."""

    def __init__(self, fn, invalid=lambda p: False):
        self.fn, self.invalid, self.calls = fn, invalid, 0

    def evaluate(self, designs, desc=""):
        out = []
        for d in designs:
            self.calls += 1
            figures = {f"cornering:{k}": v for k, v in self.fn(d.layout, d.parameters).items()}
            problems = ["cornering: stroke: made invalid by the test"] if self.invalid(d.parameters) else []
            out.append(Evaluation(d, figures, {"cornering": "finished"}, {"cornering": "x"}, problems))
        return out


SOBOL = BASE + """
[parameters]
"truck.r_phi" = {min = 0.5, max = 1.5}
"truck.r_theta" = {min = 0.5, max = 1.5}
"truck.b1" = {min = 0.5, max = 1.5}
[sensitivity]
samples = 1024
figures = ["peak_roll_deg"]
"""


def ishigami(layout, p):
    """Ishigami's function of the three parameters mapped onto [-pi, pi]: S1 = (0.3139, 0.4424,
    0), ST = (0.5576, 0.4424, 0.2437) (a = 7, b = 0.1; Sobol' and Levitan 1999)."""
    x = [(-math.pi + 2 * math.pi * (p[k] - 0.5)) for k in ("truck.r_phi", "truck.r_theta", "truck.b1")]
    y = math.sin(x[0]) + 7 * math.sin(x[1]) ** 2 + 0.1 * x[2] ** 4 * math.sin(x[0])
    return {"peak_roll_deg": y}


def test_sobol_indices_of_ishigami_through_the_study(tmp_path):
    spec = load_spec(write(tmp_path, SOBOL))
    ev = FunctionEvaluator(ishigami)
    outcome = run_sensitivity(spec, tmp_path / "out", evaluator=ev, progress=False)
    assert ev.calls == 1024 * (3 + 2)
    frame = outcome["frame"].set_index("parameter")
    exact = {"truck.r_phi": (0.3139, 0.5576), "truck.r_theta": (0.4424, 0.4424), "truck.b1": (0.0, 0.2437)}
    for name, (s1, st) in exact.items():
        row = frame.loc[name]
        assert abs(row["S1"] - s1) < max(0.05, 2 * row["S1_conf"]), (name, row["S1"], s1)
        assert abs(row["ST"] - st) < max(0.05, 2 * row["ST_conf"]), (name, row["ST"], st)
    assert list(frame.sort_values("rank").index) == ["truck.r_phi", "truck.r_theta", "truck.b1"]
    written = (tmp_path / "out" / "sensitivity.csv").read_text()
    assert written.splitlines()[0].startswith("layout,figure,unit,parameter,rank,S1,S1_conf,ST,ST_conf")
    report = (tmp_path / "out" / "report.md").read_text()
    assert "Matters: `truck.r_phi`, `truck.r_theta`, `truck.b1`" in report


def test_morris_mu_star_of_a_linear_function_is_slope_times_range(tmp_path):
    spec = load_spec(write(tmp_path, SOBOL.replace("samples = 1024", 'method = "morris"\nsamples = 10')))
    slopes = {"truck.r_phi": 3.0, "truck.r_theta": -1.0, "truck.b1": 0.0}
    ev = FunctionEvaluator(lambda layout, p: {"peak_roll_deg": sum(slopes[k] * p[k] for k in slopes)})
    frame = run_sensitivity(spec, tmp_path / "out", evaluator=ev, progress=False,
                            plots=False)["frame"].set_index("parameter")
    assert ev.calls == 10 * (3 + 1)
    for name, slope in slopes.items():  # every elementary effect of a linear function is exact
        assert frame.loc[name, "mu_star"] == pytest.approx(abs(slope) * 1.0, abs=1e-9)
        assert frame.loc[name, "sigma"] == pytest.approx(0.0, abs=1e-9)
    # report.md: mu* with its interval (exact effects: an interval of 0)
    assert "| truck.r_phi | 1 | 3 ± 0 |" in (tmp_path / "out" / "report.md").read_text()


def test_undetermined_figure_gets_no_indices_and_says_why(tmp_path):
    spec = load_spec(write(tmp_path, SOBOL.replace("samples = 1024", "samples = 8")))
    ev = FunctionEvaluator(lambda layout, p: {"peak_roll_deg": None if p["truck.b1"] > 1.4 else p["truck.b1"]})
    frame = run_sensitivity(spec, tmp_path / "out", evaluator=ev, progress=False, plots=False)["frame"]
    assert frame["S1"].isna().all() and frame["why"].str.startswith("undetermined at").all()


TWO = BASE + """
[parameters]
"truck.r_phi" = {min = 0.0, max = 1.0}
"truck.r_theta" = {min = 0.0, max = 1.0}
[[objectives]]
figure = "peak_roll_deg"
[[objectives]]
figure = "peak_pitch_deg"
[optimize]
population = 12
generations = 15
"""


def zdt1(layout, p):
    """ZDT1 with two variables: the front is r_theta = 0, f2 = 1 - sqrt(f1)."""
    default = {"oe": (0.6, 0.5), "balanced": (0.4, 0.1)}[layout]  # the references: no parameters
    x1, x2 = p.get("truck.r_phi", default[0]), p.get("truck.r_theta", default[1])
    g = 1 + 9 * x2
    return {"peak_roll_deg": x1, "peak_pitch_deg": g * (1 - math.sqrt(x1 / g))}


def _optimize_analytic(tmp_path, invalid=lambda p: False, plots=True):
    spec = load_spec(write(tmp_path, TWO))
    ev = FunctionEvaluator(zdt1, invalid)
    return spec, run_optimize(spec, tmp_path / "out", evaluator=ev, progress=False, plots=plots), ev


def test_nsga2_finds_the_analytic_front_and_never_an_invalid_design(tmp_path):
    # Designs with r_phi < 0.3 are declared invalid although they are best in peak roll.
    spec, outcome, ev = _optimize_analytic(tmp_path, invalid=lambda p: p.get("truck.r_phi", 1.0) < 0.3)
    assert ev.calls <= 12 * 15 + 2
    front = outcome["document"]["front"]
    assert len(front) >= 4
    for d in front:
        x1, x2 = d["parameters"]["truck.r_phi"], d["parameters"]["truck.r_theta"]
        assert x1 >= 0.3                                     # infeasible, never on the front
        f = d["objectives"]
        gap = f["cornering:peak_pitch_deg"] - (1 - math.sqrt(f["cornering:peak_roll_deg"]))
        assert 0 <= gap < 0.25, (x1, x2, gap)                # near the analytic front
    rows = [line.split(",") for line in (tmp_path / "out" / "pareto.csv").read_text().splitlines()]
    assert rows[0][:5] == ["label", "chosen_as", "layout", "truck.r_phi [in]", "truck.r_theta [in]"]
    assert {r[0] for r in rows[1:]} >= {"A", "B"}


def test_front_is_the_non_dominated_set():
    F = np.array([[1, 5], [2, 4], [3, 4.5], [2, 2], [5, 1], [6, 1]], float)
    assert sorted(non_dominated(F)) == [0, 3, 4]


def test_an_evaluation_with_a_warning_or_a_failed_run_is_invalid():
    d = Design.of("balanced", {"truck.r_phi": 1.0})
    fine = evaluation_of(d, {"cornering": {"status": "finished", "peak_roll_deg": 1.5, "warnings": []}}, {})
    warned = evaluation_of(d, {"cornering": {"status": "finished", "peak_roll_deg": 1.2, "warnings": [
        {"what": "stroke", "message": "truck.x_rr: rebound beyond the stroke"}]}}, {})
    failed = evaluation_of(d, {"cornering": {"status": "failed", "message": "FMU refused"}}, {})
    assert fine.valid and not warned.valid and not failed.valid
    assert warned.problems == ["cornering: truck.x_rr: rebound beyond the stroke"]
    assert fine.value(from_dict_ref()) == 1.5 and failed.value(from_dict_ref()) is None


def from_dict_ref():
    from pneumaroll.orchestrator.design.spec import FigureRef
    return FigureRef("cornering", "peak_roll_deg")


def test_pareto_figure_shows_front_references_and_labelled_choices(tmp_path):
    import matplotlib
    matplotlib.use("Agg")
    from pneumaroll.orchestrator.design import plots as design_plots  # noqa: F401
    from pneumaroll.orchestrator.records import storage as design_storage
    captured = {}
    original = design_storage.write_figure

    def keep(path, fig, dpi=200):
        captured["fig"] = fig
        original(path, fig, dpi)
    design_storage.write_figure = keep
    try:
        spec, outcome, _ = _optimize_analytic(tmp_path)
    finally:
        design_storage.write_figure = original
    assert outcome["plots"][0].is_file()
    ax = captured["fig"].axes[0]
    gids = {a.get_gid() for a in ax.get_children()}
    assert {"front", "evaluated", "reference-oe", "reference-balanced", "chosen-A", "chosen-B"} <= gids
    assert ax.get_xlabel() == "peak roll angle, cornering [deg]"
    assert ax.get_ylabel() == "peak pitch angle, cornering [deg]"
    front = next(a for a in ax.get_lines() if a.get_gid() == "front")
    shown = sorted(zip(*front.get_data()))
    expected = sorted((d["objectives"]["cornering:peak_roll_deg"], d["objectives"]["cornering:peak_pitch_deg"])
                      for d in outcome["document"]["front"])
    assert np.allclose(shown, expected)


def test_sobol_chart_is_ranked_with_confidence_intervals(tmp_path):
    from pneumaroll.orchestrator.design.display import parameter_label
    from pneumaroll.orchestrator.design.plots import sensitivity_figure
    spec = load_spec(write(tmp_path, SOBOL.replace("samples = 1024", "samples = 256")))
    outcome = run_sensitivity(spec, tmp_path / "out", evaluator=FunctionEvaluator(ishigami),
                              progress=False, plots=False)
    import matplotlib.pyplot as plt
    captured = {}
    from pneumaroll.orchestrator.design import plots as design_plots  # noqa: F401
    from pneumaroll.orchestrator.records import storage as design_storage
    original = design_storage.write_figure
    design_storage.write_figure = lambda path, fig, dpi=200: captured.setdefault("fig", fig)
    try:
        sensitivity_figure(outcome["frame"], "sobol", "cornering:peak_roll_deg", "t", tmp_path / "s.png")
    finally:
        design_storage.write_figure = original
    ax = captured["fig"].axes[0]
    labels = [t.get_text() for t in ax.get_yticklabels()]
    names = ["truck.b1", "truck.r_theta", "truck.r_phi"]  # ascending ST from the bottom
    assert [l.replace("\n", " ") for l in labels] == [parameter_label(n) for n in names]  # words, unit
    assert all("[in]" in label and "." not in label for label in labels), labels
    frame = outcome["frame"].set_index("parameter")
    st = [b for b in ax.patches if b.get_gid() == "ST"]
    assert np.allclose([b.get_width() for b in st], [frame.loc[n, "ST"] for n in names])
    plt.close("all")


# ------------------------------------------------------------------ real FMUs on Dask
@pytest.fixture(scope="module")
def fmu_dir(fmus):
    return str(next(iter(fmus.values())).parent)


@pytest.fixture(scope="module")
def client(fmu_dir):
    from distributed import Client, LocalCluster
    os.environ["PNEUMAROLL_FMU_DIR"] = fmu_dir
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as c:
        yield c


def _front(out):
    doc = json.loads((out / "pareto.json").read_text())
    return [(d["parameters"], d["objectives"]) for d in doc["front"]]


def test_same_front_twice_from_spec_and_seed(tmp_path, client, fmu_dir):
    spec_path = write(tmp_path, OPT.replace("generations = 3", "generations = 2"))
    first = run_optimize(load_spec(spec_path), tmp_path / "a", client=client, fmu_dir=fmu_dir,
                         progress=False, plots=False)
    assert first["ran"] == first["evaluations"] + 2 and first["served"] == 0  # + OE, balanced
    second = run_optimize(load_spec(spec_path), tmp_path / "b", client=client, fmu_dir=fmu_dir,
                          progress=False, plots=False)
    assert second["ran"] == first["ran"]  # a fresh folder: everything ran again
    assert _front(tmp_path / "a") == _front(tmp_path / "b") and _front(tmp_path / "a")
    # Running again into the same folder serves every evaluation from the store.
    third = run_optimize(load_spec(spec_path), tmp_path / "a", client=client, fmu_dir=fmu_dir,
                         progress=False, plots=False)
    assert third["ran"] == 0 and _front(tmp_path / "a") == _front(tmp_path / "b")
    summary = json.loads(next((tmp_path / "a" / "cases").glob("*/summary.json")).read_text())
    assert summary["status"] == "finished" and "peak_roll_deg" in summary  # a sweep case's record


def test_interrupted_study_resumes_without_rerunning_stored_evaluations(tmp_path, client, fmu_dir):
    spec_path = write(tmp_path, OPT.replace("generations = 3", "generations = 4"))
    out = tmp_path / "study"
    cmd = [sys.executable, "-m", "pneumaroll.orchestrator.cli", "optimize", str(spec_path),
           "--out", str(out), "--workers", "2", "--fmu-dir", fmu_dir, "--quiet", "--no-plots"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if len(list(out.glob("cases/*/summary.json"))) >= 7:  # references and generation 1
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    first = {p.parent.name: json.loads(p.read_text()) for p in out.glob("cases/*/summary.json")}
    assert len(first) >= 7
    done = json.loads((out / "generations.json").read_text())["completed"]
    assert 1 <= done < 4, "interrupt came too late to test a resume"

    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=240)
    assert proc.returncode == 0, proc.stderr
    manifest = json.loads((out / "manifest.json").read_text())
    interrupted, resumed = manifest["invocations"]
    assert interrupted["state"] == "interrupted" and resumed["state"] == "finished"
    final = {p.parent.name: json.loads(p.read_text()) for p in out.glob("cases/*/summary.json")}
    for cid, summary in first.items():  # nothing stored was run again
        assert final[cid]["invocation"] == 0 and final[cid]["finished_at"] == summary["finished_at"]
    assert resumed["served"] >= len(first) and resumed["ran"] == len(final) - len(first)
    assert json.loads((out / "generations.json").read_text())["completed"] == 4
    # The resumed study ends where an uninterrupted one does.
    whole = tmp_path / "whole"
    run_optimize(load_spec(spec_path), whole, client=client, fmu_dir=fmu_dir, progress=False, plots=False)
    assert _front(out) == _front(whole)


def test_shipped_studies_are_valid_and_sized_as_documented():
    from pathlib import Path

    from pneumaroll.orchestrator.design.sensitivity import sample
    from pneumaroll.orchestrator.design.spec import require_optimize, require_sensitivity
    examples = Path(__file__).resolve().parents[1] / "examples"
    opt = load_spec(examples / "optimize_balanced.toml")
    require_optimize(opt)
    assert opt.optimize["population"] * opt.optimize["generations"] == 128
    roll_ride = load_spec(examples / "optimize_roll_ride.toml")
    require_optimize(roll_ride)
    assert roll_ride.optimize["population"] * roll_ride.optimize["generations"] == 24
    assert [o.ref.unit for o in roll_ride.objectives] == ["deg", "m/s2", "kg"]
    sens = load_spec(examples / "sensitivity_assumed.toml")
    require_sensitivity(sens)
    assert len(sample(sens)) * len(sens.layouts) == 768 == 64 * (4 + 2) * 2


def test_several_layouts_make_the_layout_a_design_variable(tmp_path):
    from pneumaroll.orchestrator.design.optimize import Problem
    spec = load_spec(write(tmp_path, _replace('layouts = ["balanced"]', 'layouts = ["oe", "balanced"]')))
    problem = Problem(spec)
    assert list(problem.xl[-1:]) == [-0.5] and list(problem.xu[-1:]) == [1.5]
    assert problem.decode([0.008, 1.0, 0.49]).layout == "oe"
    assert problem.decode([0.008, 1.0, 0.51]) == Design.of("balanced", {"pneumatics.hose_diameter": 0.008,
                                                                         "truck.r_phi": 1.0})


def test_constraints_keep_violating_designs_off_the_front(tmp_path):
    body = TWO + '[[constraints]]\nfigure = "peak_pitch_deg"\nmax = 0.6\n'
    spec = load_spec(write(tmp_path, body))
    outcome = run_optimize(spec, tmp_path / "out", evaluator=FunctionEvaluator(zdt1), progress=False,
                           plots=False)
    front = outcome["document"]["front"]
    assert front and all(d["objectives"]["cornering:peak_pitch_deg"] <= 0.6 for d in front)
    # ZDT1 below f2 = 0.6 needs f1 >= 0.16: the front starts there, not at f1 = 0.
    assert min(d["objectives"]["cornering:peak_roll_deg"] for d in front) >= 0.16 - 1e-9


# ------------------------------------------------------------------ layouts from files
def _aux_spec(tmp_path, text=None, name="aux.toml", stop_time=1.5):
    import shutil

    from conftest import EXAMPLE_LAYOUT
    if text is None:
        shutil.copyfile(EXAMPLE_LAYOUT, tmp_path / name)
    else:
        (tmp_path / name).write_text(text)
    body = _replace('layouts = ["balanced"]', f'layouts = ["balanced", "{name}"]')
    return load_spec(write(tmp_path, body.replace("stop_time = 1.5", f"stop_time = {stop_time}")))


def test_a_layout_file_is_a_study_layout_and_its_content_is_in_the_case_ids(tmp_path):
    from conftest import EXAMPLE_LAYOUT
    from pneumaroll.orchestrator.design.evaluate import Evaluator
    from pneumaroll.orchestrator.inputs.layout_files import read_layout
    spec = _aux_spec(tmp_path)
    assert spec.layouts == ("balanced", "balanced_aux")
    assert spec.layout_files == {"balanced_aux": read_layout(EXAMPLE_LAYOUT)}
    design = Design.of("balanced_aux", {"pneumatics.hose_diameter": 0.008, "truck.r_phi": 1.0})

    def case(spec):
        return Evaluator(spec, tmp_path, {}, None, 0).cases(design)["cornering"]
    first = case(spec)
    assert first.layout == "balanced_aux" and first.id.startswith("balanced_aux-")
    # The same content under another file name is the same case; other content is another
    # case (a stored run of the old file must not serve the new one).
    other = tmp_path / "other"
    other.mkdir()
    assert case(_aux_spec(other, EXAMPLE_LAYOUT.read_text(), "copy.toml")).id == first.id
    longer = EXAMPLE_LAYOUT.read_text().replace('length = "0.5 m"', 'length = "0.7 m"')
    assert case(_aux_spec(other, longer, "longer.toml")).id != first.id


@pytest.mark.parametrize("entry, message", [
    ("missing.toml", "missing.toml"),
    ("balanced_au", "unknown layout 'balanced_au'"),
])
def test_a_study_layout_that_is_not_there_is_refused_in_one_line(tmp_path, entry, message):
    path = write(tmp_path, _replace('layouts = ["balanced"]', f'layouts = ["{entry}"]'))
    with pytest.raises(DesignError) as info:
        load_spec(path)
    assert message in str(info.value) and "\n" not in str(info.value)


def test_a_layout_files_design_runs_as_a_run_of_that_file(tmp_path, client, layout_fmu_dir):
    """A study's evaluation of a layout file at its defaults is the run of that file (to 3 s:
    into the turn, which starts at 2 s)."""
    from conftest import EXAMPLE_LAYOUT
    from pneumaroll.orchestrator import run
    from pneumaroll.orchestrator.design.evaluate import session
    from pneumaroll.orchestrator.report.summary import key_figures
    spec = _aux_spec(tmp_path, stop_time=3.0)
    with session(spec, tmp_path / "study", "optimize", client=client,
                 fmu_dir=str(layout_fmu_dir), progress=False) as ev:
        evaluation, balanced = ev.evaluate([Design.of("balanced_aux", {}),
                                            Design.of("balanced", {})])
    assert evaluation.valid, evaluation.problems
    assert (abs(evaluation.figures["cornering:peak_roll_deg"]
                - balanced.figures["cornering:peak_roll_deg"]) > 1e-3)  # its own plumbing ran
    single = run("cornering", layout=str(EXAMPLE_LAYOUT), stop_time=3.0, step=0.005,
                 fmu_dir=str(layout_fmu_dir))
    assert evaluation.figures["cornering:peak_roll_deg"] == pytest.approx(
        key_figures(single)["peak_roll_deg"], rel=1e-12)


def test_sobol_report_carries_the_intervals_and_flags_noise_at_a_small_n(tmp_path, caplog):
    """N = 8 on Ishigami's function: wide intervals, shown in report.md as "S1 ± CI"; the
    noisy indices are flagged there and in one logged warning."""
    from pneumaroll.orchestrator.design.sensitivity import index_problems
    spec = load_spec(write(tmp_path, SOBOL.replace("samples = 1024", "samples = 8")))
    with caplog.at_level("WARNING", logger="pneumaroll.sensitivity"):
        outcome = run_sensitivity(spec, tmp_path / "out", evaluator=FunctionEvaluator(ishigami),
                                  progress=False, plots=False)
    report = (tmp_path / "out" / "report.md").read_text()
    frame = outcome["frame"].set_index("parameter")
    row = frame.loc["truck.r_phi"]
    assert f"{row['S1']:.4g} ± {row['S1_conf']:.4g}" in report
    assert f"{row['ST']:.4g} ± {row['ST_conf']:.4g}" in report
    indices = {k: frame.loc[spec.names, k].to_numpy() for k in ("S1", "S1_conf", "ST", "ST_conf")}
    problems = index_problems(spec.names, indices)
    warnings = [r.getMessage() for r in caplog.records if r.name == "pneumaroll.sensitivity"]
    assert problems  # seeded: N = 8 gives indices below 0 by more than the slack
    assert "**Unreliable at N = 8: increase N.**" in report and problems[0] in report
    assert len(warnings) == 1 and warnings[0].endswith("increase N")
    assert problems[0] in warnings[0]


@pytest.mark.parametrize("indices, flagged", [
    ({"S1": [1.27, 0.1], "S1_conf": [0.3, 0.05], "ST": [0.8, 0.2], "ST_conf": [0.3, 0.05]},
     ["S1 of a is 1.27, outside [0, 1]", "S1 of a (1.27) exceeds its ST (0.8) by more than its confidence interval (0.3)"]),
    ({"S1": [0.5, 0.1], "S1_conf": [0.05, 0.05], "ST": [0.4, 0.2], "ST_conf": [0.05, 0.05]},
     ["S1 of a (0.5) exceeds its ST (0.4) by more than its confidence interval (0.05)"]),
    ({"S1": [0.45, -0.03], "S1_conf": [0.1, 0.05], "ST": [0.4, 0.01], "ST_conf": [0.05, 0.02]},
     []),  # S1 above ST within its interval, a small negative index of a parameter that does not matter
    ({"S1": [0.3, -0.2], "S1_conf": [0.1, 0.1], "ST": [0.4, 0.01], "ST_conf": [0.05, 0.02]},
     ["S1 of b is -0.2, outside [0, 1]"]),
    ({"mu_star": [1.0, 2.0], "mu_star_conf": [5.0, 5.0]}, []),  # Morris: no bounds to check
])
def test_noisy_sobol_indices_are_flagged(indices, flagged):
    from pneumaroll.orchestrator.design.sensitivity import index_problems
    assert index_problems(["a", "b"], {k: np.asarray(v) for k, v in indices.items()}) == flagged


RIDE_STUDY = """
scenarios = ["ride-short.toml"]
layouts = ["balanced"]
stop_time = 6.0
seed = 2
[parameters]
"pneumatics.dead_band" = {min = "3 mm", max = "9 mm"}
[[objectives]]
figure = "ride_aw_vertical"
[[objectives]]
figure = "dlc_max"
[[objectives]]
figure = "air_per_100km_kg"
[optimize]
population = 4
generations = 1
"""


@pytest.mark.slow
def test_ride_measures_as_objectives_are_those_of_single_runs(tmp_path, client, fmu_dir):
    """A tiny optimisation of the dead band on a short ride (6 s on a class-B road, measured
    from 2 s): each design's ride objectives are the key figures of a single run of its
    parameter set, and they carry their units."""
    from pathlib import Path

    import pandas as pd

    from pneumaroll.orchestrator import run
    from pneumaroll.orchestrator.inputs.scenarios import BUILTIN_DIR
    from pneumaroll.orchestrator.report.summary import key_figures
    text = Path(str(BUILTIN_DIR / "ride.toml")).read_text()
    for old, new in (("stop_time = 65.0", "stop_time = 6.0"), ("settle_from = 5.0", "settle_from = 2.0"),
                     ('name = "ride"', 'name = "ride-short"'), ('class = "C"', 'class = "B"')):
        assert old in text
        text = text.replace(old, new)
    scenario = write(tmp_path, text, "ride-short.toml")
    spec = load_spec(write(tmp_path, RIDE_STUDY))
    assert [o.ref.unit for o in spec.objectives] == ["m/s2", "-", "kg"]
    run_optimize(spec, tmp_path / "out", client=client, fmu_dir=fmu_dir, progress=False, plots=False)
    table = pd.read_csv(tmp_path / "out" / "evaluations.csv")
    assert len(table) == 4
    names = ("ride_aw_vertical", "dlc_max", "air_per_100km_kg")
    for _, row in table.head(2).iterrows():  # two designs run again alone
        case = json.loads((tmp_path / "out" / "cases" / row["case_ids"] / "summary.json").read_text())
        single = key_figures(run(str(scenario), "balanced", fmu_dir=fmu_dir,
                                 overrides=case["case"]["parameters"]), settle_from=2.0)
        for name in names:
            column = next(c for c in table.columns if c.startswith(f"ride-short:{name}"))
            assert row[column] == pytest.approx(single[name], rel=1e-9), name
    assert table["ride-short:air_per_100km_kg [kg]"].nunique() > 1  # the dead band matters
