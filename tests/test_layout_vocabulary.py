"""``layout`` names the pneumatic plumbing; ``suspension`` stays accepted as its alias.

The alias must give the same results as the word it stands for, both at once must be refused
in one line, files users wrote with the old keys must still load, files pneumaroll writes must
carry both keys, and a sweep recorded with the old key must resume without re-running a case.
"""
from __future__ import annotations

import hashlib
import json

import pytest

from pneumaroll.orchestrator.cli import main
from pneumaroll.orchestrator import run
from pneumaroll.orchestrator.inputs.scenarios import ScenarioError, from_dict as scenario_from_dict
from pneumaroll.orchestrator.sweep import SweepError, run_sweep
from pneumaroll.orchestrator.sweep.spec import case_id, from_dict as spec_from_dict
from pneumaroll.orchestrator.sweep.store import read_table


def one_line_error(capsys, argv):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    return err


# ------------------------------------------------------------------ CLI
@pytest.mark.parametrize("option", ["--layout", "--suspension"])
def test_cli_layout_and_its_alias_give_the_same_run(tmp_path, option):
    """A monolithic run (no FMUs) through either spelling: same samples, both settings keys."""
    out = tmp_path / option.strip("-")
    assert main(["run", "cornering", option, "oe", "--algorithm", "monolithic", "--stop-time", "3",
                 "--quiet", "--no-plots", "--out", str(out)]) == 0
    reference = tmp_path / "reference"
    if not reference.exists():
        assert main(["run", "cornering", "--layout", "oe", "--algorithm", "monolithic",
                     "--stop-time", "3", "--quiet", "--no-plots", "--out", str(reference)]) == 0
    assert (out / "result.csv").read_bytes() == (reference / "result.csv").read_bytes()
    settings = json.loads((out / "summary.json").read_text())["settings"]
    assert settings["layout"] == settings["suspension"] == "oe"


def test_cli_params_alias_lists_the_same_defaults(capsys):
    assert main(["params", "--layout", "oe", "--json"]) == 0
    with_layout = json.loads(capsys.readouterr().out)
    assert main(["params", "--suspension", "oe", "--json"]) == 0
    assert json.loads(capsys.readouterr().out) == with_layout
    dead_band = next(r for r in with_layout if r["name"] == "pneumatics.dead_band")
    assert dead_band["default"] == pytest.approx(0.008)  # OE's own default, not balanced's


@pytest.mark.parametrize("argv, message", [
    (["run", "cornering", "--layout", "oe", "--suspension", "oe"], "not allowed with argument --layout"),
    (["run", "cornering"], "--layout is required"),
    (["export-ssp", "cornering", "--out", "x.ssp"], "required: --layout"),
    (["convergence", "cornering"], "required: --layout"),
    (["params", "--layout", "middle"], "unknown layout 'middle'"),
    (["params", "--suspension", "middle"], "unknown layout 'middle'"),
])
def test_cli_layout_errors_are_one_line_naming_layout(capsys, argv, message):
    assert message in one_line_error(capsys, argv)


def test_help_documents_layout_and_hides_the_alias(capsys):
    with pytest.raises(SystemExit):
        main(["run", "--help"])
    text = capsys.readouterr().out
    assert "--layout oe|balanced|FILE" in text
    assert "--suspension {" not in text and "deprecated alias" in text


# ------------------------------------------------------------------ Python API
def test_run_keyword_alias_and_both_given():
    by_layout = run("airspring-bench", layout="oe")
    by_alias = run("airspring-bench", suspension="oe")
    assert by_alias.metadata["layout"] == by_layout.metadata["layout"] == "oe"
    assert by_alias.metadata["suspension"] == "oe"
    assert (by_alias["bench.F"] == by_layout["bench.F"]).all()
    assert run("airspring-bench").metadata["layout"] == "balanced"  # the default
    with pytest.raises(TypeError) as info:
        run("airspring-bench", layout="oe", suspension="oe")
    assert len(str(info.value).splitlines()) == 1 and "layout" in str(info.value)


def test_run_unknown_layout_names_the_word_layout():
    from pneumaroll.orchestrator.inputs.fmu_files import RunError
    with pytest.raises(RunError, match="unknown layout 'ballanced'.*did you mean 'balanced'"):
        run("airspring-bench", layout="ballanced")


# ------------------------------------------------------------------ files users write
def test_scenario_key_and_its_alias():
    assert scenario_from_dict({"stop_time": 1.0, "layouts": ["oe"]}).layouts == ("oe",)
    assert scenario_from_dict({"stop_time": 1.0, "suspensions": ["balanced"]}).layouts == ("balanced",)
    assert scenario_from_dict({"stop_time": 1.0}).layouts == ("oe", "balanced")
    with pytest.raises(ScenarioError, match="'layouts' and its alias 'suspensions'"):
        scenario_from_dict({"stop_time": 1.0, "layouts": ["oe"], "suspensions": ["oe"]})
    with pytest.raises(ScenarioError, match="suspensions: unknown layout 'middle'"):
        scenario_from_dict({"stop_time": 1.0, "suspensions": ["middle"]})


def test_scenario_file_with_both_keys_is_one_line_exit_2(tmp_path, capsys):
    path = tmp_path / "both.toml"
    path.write_text('layouts = ["oe"]\nsuspensions = ["oe"]\nstop_time = 1.0\n')
    err = one_line_error(capsys, ["run", str(path), "--layout", "oe"])
    assert str(path) in err and "'layouts' and its alias 'suspensions'" in err


SWEEP = {"scenario": "static", "algorithm": "monolithic", "stop_time": 1.0,
         "parameters": {"pneumatics.dead_band": [0.004]}}
OLD_IDS = ["oe-717ec0620e76", "balanced-cee15e89e1fb"]
"""The case ids of :data:`SWEEP` for both layouts, as the previous release computed them."""


def test_sweep_key_and_its_alias_make_the_same_cases():
    new = spec_from_dict({**SWEEP, "layouts": ["oe", "balanced"]})
    old = spec_from_dict({**SWEEP, "suspensions": ["oe", "balanced"]})
    assert [c.id for c in new.cases] == [c.id for c in old.cases] == OLD_IDS
    assert [c.layout for c in old.cases] == ["oe", "balanced"]
    assert spec_from_dict({**SWEEP, "suspensions": "oe"}).layouts == ("oe",)
    described = old.describe()
    assert described["layouts"] == described["suspensions"] == ["oe", "balanced"]
    with pytest.raises(SweepError, match="'layouts' and its alias 'suspensions' are both given"):
        spec_from_dict({**SWEEP, "layouts": ["oe"], "suspensions": ["oe"]})
    with pytest.raises(SweepError, match="suspensions: unknown layout 'middle'"):
        spec_from_dict({**SWEEP, "suspensions": ["middle"]})


def test_sweep_spec_with_both_keys_is_one_line_exit_2(tmp_path, capsys):
    path = tmp_path / "both.toml"
    path.write_text('scenario = "static"\nlayouts = ["oe"]\nsuspensions = ["oe"]\n')
    err = one_line_error(capsys, ["sweep", str(path), "--out", str(tmp_path / "out")])
    assert str(path) in err and "both given" in err
    assert not (tmp_path / "out").exists()


def test_case_id_is_the_documented_hash():
    """Recomputed from the documented identity: the scenario's dataclass repr without its
    source and with the layouts field named ``suspensions``, the layout under ``suspension``."""
    spec = spec_from_dict({**SWEEP, "layouts": ["oe"]})
    (case,) = spec.cases
    scenario_text = repr(spec.scenario.replace(source="")).replace("layouts=", "suspensions=")
    settings = {"algorithm": "monolithic", "step": spec.step, "stop_time": 1.0, "extrapolation": 0}
    identity = {"scenario": scenario_text, "suspension": "oe", "settings": settings,
                "parameters": sorted(case.parameters.items())}
    digest = hashlib.sha256(json.dumps(identity, sort_keys=True, default=repr).encode()).hexdigest()
    assert case.id == case_id("oe", spec.scenario, settings, case.parameters) == f"oe-{digest[:12]}"
    assert case.id == OLD_IDS[0]


def test_sweep_recorded_with_the_old_key_resumes_without_rerunning(tmp_path):
    """Case records in the old form (``case.suspension``, ``settings.suspension``) count as
    done: nothing is submitted, and the table has both the ``layout`` and ``suspension``
    columns with the recorded key figures."""
    out = tmp_path / "sweep"
    recorded = {"oe-717ec0620e76": ("oe", 0.011), "balanced-cee15e89e1fb": ("balanced", 0.007)}
    for cid, (layout, roll) in recorded.items():
        folder = out / "cases" / cid
        folder.mkdir(parents=True)
        (folder / "summary.json").write_text(json.dumps({
            "status": "finished", "message": "", "peak_roll_deg": roll, "roll_settling_time_s": 0.5,
            "settings": {"scenario": "static", "suspension": layout, "algorithm": "monolithic"},
            "fmus": {}, "case": {"id": cid, "suspension": layout,
                                 "parameters": {"pneumatics.dead_band": 0.004},
                                 "values": {"pneumatics.dead_band": 0.004}},
            "wall_time_s": 1.0, "worker": "elsewhere:1", "invocation": 0,
            "finished_at": "2026-01-01T00:00:00Z"}))
    # The folder a sweep wrote holds its marker (an older folder without one is refused).
    from pneumaroll.orchestrator.records.outdir import write_manifest
    write_manifest(out, "sweep")
    spec = spec_from_dict({**SWEEP, "suspensions": ["oe", "balanced"]})
    result = run_sweep(spec, out, progress=False, plots=False)
    assert result["submitted"] == [] and len(result["skipped"]) == 2
    table = read_table(result["table"]).set_index("case_id")
    assert list(table["layout"]) == list(table["suspension"]) == ["oe", "balanced"]
    assert table.loc["oe-717ec0620e76", "peak_roll_deg"] == 0.011
    assert set(table["status"]) == {"finished"} and set(table["invocation"]) == {0}


def test_compare_runs_the_layouts_a_scenario_file_names(tmp_path):
    """A scenario file with ``layouts = ["oe"]``: compare runs the OE layout only, its key
    figures have that one column, and no conclusion is judged (they need both)."""
    path = tmp_path / "cornering.toml"
    path.write_text('name = "cornering"\nlayouts = ["oe"]\nstop_time = 20.0\nsettle_from = 7.2\n'
                    '[inputs.a_y]\ntype = "trapezoid"\namplitude = "-0.15 g"\nt_on = 2.0\n'
                    't_off = 7.0\nramp = 0.2\n')
    out = tmp_path / "compare"
    assert main(["compare", str(path), "--algorithm", "monolithic", "--no-plots", "--quiet",
                 "--out", str(out)]) == 0
    assert sorted(p.name for p in (out / "cornering").iterdir()) == ["oe"]
    head = (out / "key_figures.md").read_text().splitlines()[0]
    assert "cornering OE" in head and "balanced" not in head
    assert json.loads((out / "verdicts.json").read_text()) == []
    assert "No paper conclusion was checked" in (out / "report.md").read_text()
