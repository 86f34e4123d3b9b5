"""Comparing any layouts: each its own line style, the key figures side by side, the paper's
conclusions judged per layout against OE, the layouts drawn; layout files in scenario files
and sweep specs."""
from __future__ import annotations

import json
import re

import pytest

from pneumaroll.orchestrator.cli import main
from pneumaroll.orchestrator.inputs.layout_files import LayoutFileError
from pneumaroll.orchestrator.inputs.scenarios import ScenarioError, load
from pneumaroll.orchestrator.report import figure_style
from pneumaroll.orchestrator.studies.compare import TABLE_FIGURES, compare
from pneumaroll.orchestrator.studies.contrasts import ordered, resolve_all

from conftest import EXAMPLE_LAYOUT

SHORT_CORNERING = """
name = "cornering"
kind = "vehicle"
stop_time = 4.0
settle_from = 2.5
[inputs.a_y]
type = "trapezoid"
amplitude = "-0.15 g"
t_on = 0.5
t_off = 2.0
ramp = 0.2
"""


@pytest.fixture(scope="module")
def comparison(layout_fmu_dir, tmp_path_factory):
    folder = tmp_path_factory.mktemp("compare")
    scenario = folder / "cornering.toml"
    scenario.write_text(SHORT_CORNERING)
    out = compare([str(scenario)], folder / "out", fmu_dir=str(layout_fmu_dir),
                  layouts=["oe", "balanced", str(EXAMPLE_LAYOUT)], log=lambda line: None)
    return out, folder / "out"


def test_each_layout_is_judged_against_oe(comparison):
    out, folder = comparison
    assert list(out["contrasts"]) == ["balanced", "balanced_aux"]
    assert out["verdicts"] == out["contrasts"]["balanced"]  # verdicts.json as before
    by_layout = json.loads((folder / "verdicts_by_layout.json").read_text())
    assert set(by_layout) == {"balanced", "balanced_aux"}
    aux = by_layout["balanced_aux"]
    assert [v["number"] for v in aux] == [1, 2, 3, 4, 5]
    # The example's evidence names its own numbers: its side-to-side dp, not balanced's.
    ev = " ".join(e for v in aux for s in v["scenarios"].values() for e in s["evidence"])
    assert "balanced_aux" in ev and " balanced " not in f" {ev} "
    report = (folder / "report.md").read_text()
    assert "| conclusion | balanced vs OE | balanced_aux vs OE |" in report
    assert "## balanced_aux vs OE" in report


def test_key_figures_side_by_side_and_drawings_in_the_report(comparison):
    out, folder = comparison
    table = (folder / "key_figures.md").read_text().splitlines()[0]
    assert table == "| key figure | cornering OE | cornering balanced | cornering balanced_aux |"
    summaries = out["summaries"]["cornering"]
    assert list(summaries) == ["oe", "balanced", "balanced_aux"]
    for name in ("oe", "balanced", "balanced_aux"):
        assert (folder / "layouts" / f"{name}.png").stat().st_size > 10_000
        assert f"](layouts/{name}.png)" in (folder / "report.md").read_text()
        assert (folder / "cornering" / name / "result.csv").is_file()
    assert (folder / "cornering" / "fig19_roll_pitch.png").is_file()


def test_every_layout_has_its_own_colour_and_line_style():
    names = ["oe", "balanced", "aux_a", "aux_b", "aux_c"]
    styles = [figure_style.layout_style(n) for n in names]
    keys = {(s["color"], str(s["linestyle"])) for s in styles}
    assert len(keys) == len(names)
    assert figure_style.layout_style("aux_a") == styles[2]  # stable within a process


def test_order_and_names(tmp_path):
    assert ordered(["mine", "balanced", "oe"]) == ["oe", "balanced", "mine"]
    twin = tmp_path / "twin.toml"
    twin.write_text(EXAMPLE_LAYOUT.read_text().replace('length = "0.5 m"', 'length = "0.7 m"'))
    with pytest.raises(LayoutFileError, match="two different layouts named 'balanced_aux'"):
        resolve_all([(None, {"oe": None})], ["oe", str(EXAMPLE_LAYOUT), str(twin)])
    fake = tmp_path / "fake_oe.toml"
    fake.write_text(EXAMPLE_LAYOUT.read_text().replace('name = "balanced_aux"', 'name = "oe"'))
    with pytest.raises(LayoutFileError, match="the name 'oe' is a built-in layout's"):
        resolve_all([(None, {"oe": None})], [str(fake)])


def test_scenario_file_layouts_may_be_files(tmp_path):
    (tmp_path / "layouts").mkdir()
    (tmp_path / "layouts" / "mine.toml").write_text(EXAMPLE_LAYOUT.read_text())
    path = tmp_path / "s.toml"
    path.write_text('layouts = ["oe", "layouts/mine.toml"]\n' + SHORT_CORNERING)
    assert load(path).layouts == ("oe", str(tmp_path / "layouts" / "mine.toml"))
    path.write_text('layouts = ["oe", "layouts/missing.toml"]\n' + SHORT_CORNERING)
    with pytest.raises(ScenarioError, match="missing.toml: cannot read layout file"):
        load(path)
    path.write_text('layouts = ["oe", "balancd"]\n' + SHORT_CORNERING)
    with pytest.raises(ScenarioError, match="did you mean 'balanced'"):
        load(path)


def test_sweep_spec_layout_files_travel_as_documents(tmp_path):
    from pneumaroll.orchestrator.sweep.spec import load_spec
    (tmp_path / "mine.toml").write_text(EXAMPLE_LAYOUT.read_text())
    spec_file = tmp_path / "spec.toml"
    spec_file.write_text('scenario = "cornering"\nlayouts = ["balanced", "mine.toml"]\n'
                         '[parameters]\n"pneumatics.V0" = [0.010, 0.012]\n')
    spec = load_spec(spec_file)
    assert spec.layouts == ("balanced", "balanced_aux")
    assert [c.layout for c in spec.cases].count("balanced_aux") == 2
    assert spec.plumbing("balanced_aux").hoses[2].name == "aux_left-line"
    # The case ids of a file's layout depend on its content, those of built-ins do not move.
    ids = {c.id for c in spec.cases}
    (tmp_path / "mine.toml").write_text(EXAMPLE_LAYOUT.read_text().replace('"10 L"', '"12 L"'))
    changed = {c.id for c in load_spec(spec_file).cases}
    assert {i for i in ids if i.startswith("balanced-")} == {i for i in changed if i.startswith("balanced-")}
    assert {i for i in ids if i.startswith("balanced_aux-")}.isdisjoint(changed)


@pytest.mark.parametrize("argv, message", [
    (["run", "cornering", "--layout", "nowhere.toml"], "nowhere.toml: cannot read layout file"),
    (["run", "cornering", "--layout", "balancd"], "did you mean 'balanced'"),
    (["layout", "nowhere.toml"], "cannot read layout file"),
    (["build-fmus", "--layout", "nowhere.toml"], "cannot read layout file"),
    (["params", "--layout", "nowhere.toml"], "cannot read layout file"),
    (["kernel", "nowhere.toml"], "cannot read layout file"),
])
def test_a_bad_layout_anywhere_is_one_line_and_exit_2(capsys, argv, message):
    code = main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and message in err[0], err


def test_layout_command_says_and_draws(capsys, tmp_path):
    assert main(["layout", str(EXAMPLE_LAYOUT), "--out", str(tmp_path / "x.svg")]) == 0
    out = capsys.readouterr().out
    assert "2 volumes, 2 tees, 6 hoses, 2 valves" in out
    assert "valve valve_left: feeds valve_left.A, senses ml" in out
    svg = (tmp_path / "x.svg").read_text()
    assert "aux_left" in svg and "12.7 mm" in svg


def test_compare_prints_the_key_figures_on_the_terminal(comparison, monkeypatch, capsys):
    """A compact table on stdout: two header lines (scenario, layout), a row per key figure in
    words and display unit with the values of the summaries, rows no scenario has left out."""
    out, _ = comparison
    monkeypatch.setattr("pneumaroll.orchestrator.studies.recording.record_compare",
                        lambda *a, **k: (0, out))
    assert main(["compare", "cornering", "--quiet"]) == 0
    printed = capsys.readouterr().out.splitlines()
    start = printed.index("key figures (display units; the table in key_figures.md):")
    head, layouts = printed[start + 1].split(), printed[start + 2].split()
    assert head == ["cornering"] * 3 and layouts == ["OE", "balanced", "balanced_aux"]
    rows = {cells[0]: cells[1:] for cells in (re.split(r"\s{2,}", line.strip())
                                              for line in printed[start + 3:])
            if not cells[0].startswith("conclusion")}
    summaries = out["summaries"]["cornering"]
    fmt = dict((key, f) for key, _, f in TABLE_FIGURES)["peak_roll_deg"]
    assert rows["peak roll [deg]"] == [format(summaries[n]["peak_roll_deg"], fmt)
                                       for n in ("oe", "balanced", "balanced_aux")]
    assert "peak pitch [deg]" in rows and "peak deflection [in]" in rows
    assert "first lift-off [g]" not in rows  # not a figure of cornering
