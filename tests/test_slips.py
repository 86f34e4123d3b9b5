"""A user's slips caught before they become results: mistyped names and options, numbers in
the wrong unit, missing scenario fields; each one line (exit 2) with the likely fix."""
from __future__ import annotations

from pathlib import Path

import pytest

from pneumaroll.naming import did_you_mean
from pneumaroll.orchestrator.cli import main

from test_cli_edges import one_line_error


@pytest.mark.parametrize("name, valid, hint", [
    ("ML", ["ml", "mr", "rl"], "; did you mean 'ml'?"),        # case ignored
    ("eo", ["oe", "balanced"], "; did you mean 'oe'?"),        # two letters swapped
    ("r_phii", ["r_phi", "r_theta"], "; did you mean 'r_phi'?"),
    ("xyz", ["oe", "balanced"], ""),
])
def test_name_hints_ignore_case_and_catch_swapped_letters(name, valid, hint):
    assert did_you_mean(name, valid) == hint


@pytest.mark.parametrize("argv, message", [
    (["run", "static", "--layuot", "oe"], "unrecognized arguments: --layuot oe; did you mean '--layout'?"),
    (["run", "static", "--stpe=0.1"], "did you mean '--step'?"),
    (["params", "--jsno"], "did you mean '--json'?"),
    (["rnu", "static"], "invalid choice: 'rnu'"),
    (["run", "static", "--layout", "eo"], "unknown layout 'eo' (built in: oe, balanced, or a layout file); did you mean 'oe'?"),
])
def test_mistyped_options_and_names_get_a_suggestion(capsys, argv, message):
    line = one_line_error(capsys, argv)
    assert message in line
    if argv[0] == "rnu":
        assert line.endswith("did you mean 'run'?")


def test_a_node_in_capitals_suggests_the_layouts_own(tmp_path):
    from pneumaroll.layout import BUILTIN_DIR
    from pneumaroll.orchestrator.inputs.layout_files import LayoutFileError, read_layout
    path = tmp_path / "mine.toml"
    text = BUILTIN_DIR.joinpath("balanced.toml").read_text().replace('name = "balanced"', 'name = "mine"')
    path.write_text(text.replace('b = "rl"', 'b = "RL"', 1))
    with pytest.raises(LayoutFileError, match="unknown node 'RL'; did you mean 'rl'"):
        read_layout(path)


# ------------------------------------------------------------------ plausible values
@pytest.mark.parametrize("setting, message", [
    ("pneumatics.dead_band=4", "pneumatics.dead_band = 4 m is outside 0-200 mm; did you mean 4 mm?"),
    ("pneumatics.hose_diameter=8", "pneumatics.hose_diameter = 8 m is outside 1-500 mm; did you mean 8 mm?"),
    ("pneumatics.p0_gauge=70", "pneumatics.p0_gauge = 70 Pa is outside 10-1500 kPa; did you mean 70 psi?"),
    ("pneumatics.V0=12.29", "did you mean 12.29 L?"),
    ("pneumatics.T0=20", "did you mean 20 degC?"),
    ("truck.m=16.7", "truck.m = 16.7 kg is outside 1000-60000 kg; did you mean 16.7 t?"),
    ("truck.c=2032", "did you mean 2032 mm?"),
    # With a unit the range holds too (it is physical plausibility), with its reason.
    ("pneumatics.dead_band=4 m", "pneumatics.dead_band = '4 m' (4 m) is outside 0-200 mm (leveling valves'"),
    # Validity comes first, in its own words.
    ("pneumatics.dead_band=-1", "dead_band must be >= 0"),
])
def test_an_implausible_value_is_refused_before_the_run_with_the_likely_unit(capsys, setting, message):
    assert message in one_line_error(capsys, ["run", "cornering", "--layout", "oe", "--set", setting])


def test_every_default_and_every_shipped_value_is_plausible():
    """The layouts' defaults, the built-in scenarios' parameters and the examples' sweep and
    design specs lie inside the plausible ranges (a range that refused them would be wrong)."""
    from pathlib import Path
    from pneumaroll.layout import LAYOUTS
    from pneumaroll.parameters import PneumaticParams, TruckParams
    from pneumaroll.orchestrator.inputs.overrides import resolve
    from pneumaroll.orchestrator.inputs.scenarios import builtin_names, load
    from pneumaroll.orchestrator.sweep.spec import load_spec
    from pneumaroll.orchestrator.design.spec import load_spec as load_design_spec
    from pneumaroll.yaw_parameters import YawPlaneParams
    for params in (TruckParams(), YawPlaneParams(),
                   *(PneumaticParams.for_layout(name) for name in LAYOUTS)):
        for name, plausible in type(params).plausible_ranges().items():
            assert plausible.low <= getattr(params, name) <= plausible.high, name
    for name in builtin_names():
        scenario = load(name)
        for layout in scenario.layouts:
            resolve(layout, dict(scenario.parameters))
    examples = Path(__file__).resolve().parent.parent / "examples"
    for path in examples.glob("*.toml"):
        text = path.read_text()
        if "[sensitivity]" in text or "[optimize]" in text:
            load_design_spec(path)
        elif "scenario" in text:
            load_spec(path)


def test_a_bare_number_in_a_sweep_spec_is_refused_naming_the_file(tmp_path):
    from pneumaroll.orchestrator.sweep import SweepError
    from pneumaroll.orchestrator.sweep.spec import load_spec
    path = tmp_path / "spec.toml"
    path.write_text('scenario = "cornering"\nstop_time = 2.0\n[parameters]\n'
                    '"pneumatics.hose_diameter" = [0.006, 8]\n')
    with pytest.raises(SweepError, match=r"spec.toml.*hose_diameter = 8 m is outside 1-500 mm; "
                                         r"did you mean 8 mm\?"):
        load_spec(path)


# ------------------------------------------------------------------ scenario files
def _scenario(tmp_path, text):
    path = tmp_path / "mine.toml"
    path.write_text(text)
    return path


def test_a_y_beyond_2_g_is_refused_and_a_bare_table_below_2_gets_a_note(tmp_path, caplog):
    from pneumaroll.orchestrator.inputs.scenarios import ScenarioError, load
    path = _scenario(tmp_path, 'stop_time = 5.0\n[inputs.a_y]\ntype = "trapezoid"\n'
                                'amplitude = "-2.5 g"\nt_on = 1\nt_off = 2\n')
    with pytest.raises(ScenarioError, match=r"mine.toml: inputs.a_y.amplitude = '-2.5 g' "
                                            r"\(-24.5 m/s2\) is outside -2 to 2 g"):
        load(path)
    path = _scenario(tmp_path, 'stop_time = 5.0\n[inputs.a_y]\ntype = "table"\n'
                                'time = [0.0, 1.0, 5.0]\nvalue = [0.0, 0.3, -0.3]\n')
    with caplog.at_level("WARNING", logger="pneumaroll.scenarios"):
        scenario = load(path)
    assert scenario.input_signal("a_y")(5.0) == pytest.approx(-0.3)  # SI, as documented
    notes = [r.getMessage() for r in caplog.records if r.name == "pneumaroll.scenarios"]
    assert len(notes) == 1 and "inputs.a_y is in m/s^2, not g" in notes[0]
    assert "0.3 m/s^2, is 0.0306 g" in notes[0]
    caplog.clear()
    _scenario(tmp_path, 'stop_time = 5.0\n[inputs.a_y]\ntype = "table"\n'
                        'time = [0.0, 5.0]\nvalue = ["0 g", "-0.3 g"]\n')
    with caplog.at_level("WARNING", logger="pneumaroll.scenarios"):
        load(path)
    assert not caplog.records  # with units: nothing to note


def test_a_bare_road_height_in_metres_is_refused_with_the_likely_unit(tmp_path):
    from pneumaroll.orchestrator.inputs.scenarios import ScenarioError, load
    path = _scenario(tmp_path, 'stop_time = 3.0\n[inputs.z_r_ml]\ntype = "half-sine"\n'
                                'height = 3\nt_start = 0.5\nduration = 0.06\n')
    with pytest.raises(ScenarioError, match=r"inputs.z_r_ml.height = 3 m is outside -500 to 500 "
                                            r"mm; did you mean 3 in\?"):
        load(path)


def test_a_missing_stop_time_is_refused_and_the_file_s_step_named_as_written(tmp_path, capsys):
    path = _scenario(tmp_path, '[inputs.a_y]\ntype = "constant"\nvalue = "-0.1 g"\n')
    text = path.read_text()
    line = one_line_error(capsys, ["run", str(path), "--layout", "oe"])
    assert line == f"{path}: stop_time is required: the run's length (e.g. stop_time = 20.0, in s, or \"20 s\")"
    assert path.read_text() == text
    path.write_text("stop_time = 5.0\nstep = 0.003\n" + text)
    line = one_line_error(capsys, ["run", str(path), "--layout", "oe"])
    assert line.startswith(f"{path}: step 0.003 s does not divide the stop time 5 s")
    assert "--step" not in line
    line = one_line_error(capsys, ["run", str(path), "--layout", "oe", "--step", "0.0007"])
    assert line.startswith("--step 0.0007 s does not divide the stop time 5 s")


def test_every_builtin_scenario_states_its_stop_time():
    from pneumaroll.orchestrator.inputs.scenarios import BUILTIN_DIR, builtin_names
    import tomllib
    for name in builtin_names():
        assert "stop_time" in tomllib.loads(BUILTIN_DIR.joinpath(f"{name}.toml").read_text()), name


def test_a_bare_number_in_a_layout_file_is_checked_too(tmp_path):
    from pneumaroll.layout import BUILTIN_DIR
    from pneumaroll.orchestrator.inputs.layout_files import LayoutFileError, read_layout
    path = tmp_path / "mine.toml"
    text = BUILTIN_DIR.joinpath("balanced.toml").read_text().replace('name = "balanced"', 'name = "mine"')
    path.write_text(text.replace('length = 1.5', "length = 1500", 1))
    with pytest.raises(LayoutFileError, match=r"mine.toml: hose '.*': length = 1500 m is outside "
                                              r"0.01-100 m; did you mean 1500 mm\?"):
        read_layout(path)
    for example in (Path(__file__).resolve().parent.parent / "examples" / "layouts").glob("*.toml"):
        read_layout(example)  # the shipped ones are plausible


# ------------------------------------------------------------------ --quiet
@pytest.mark.slow
def test_a_quiet_sweep_prints_no_case_log_lines(tmp_path, capfd, fmus):
    """Two cases that pass the rebound stroke (a warning logged by each case's FMU on its
    worker): with --quiet the terminal shows the result lines only; the warnings are in the
    table."""
    import csv
    fmu_dir = str(next(iter(fmus.values())).parent)
    spec = tmp_path / "spec.toml"
    spec.write_text('scenario = "cornering"\nlayouts = ["oe"]\nstop_time = 3.0\n'
                    'figures = ["peak_roll_deg"]\n[parameters]\n'
                    '"scenario.a_y.amplitude" = ["-0.5 g", "-0.6 g"]\n')
    out = tmp_path / "out"
    assert main(["sweep", str(spec), "--out", str(out), "--quiet", "--workers", "1",
                 "--fmu-dir", fmu_dir, "--no-plots"]) == 0
    captured = capfd.readouterr()
    assert captured.err == ""
    assert captured.out.startswith("sweep spec.toml: 2 cases (2 finished)")
    rows = list(csv.DictReader((out / "summary.csv").open()))
    assert all("stroke exceeded (rebound" in row["warnings"] for row in rows)


def test_a_bare_number_in_a_scenario_s_parameters_is_refused_naming_the_file(tmp_path, capsys):
    path = _scenario(tmp_path, 'stop_time = 2.0\n[parameters]\n"pneumatics.dead_band" = 4\n')
    line = one_line_error(capsys, ["run", str(path), "--layout", "oe"])
    assert line == (f"{path}: parameters.pneumatics.dead_band = 4 m is outside 0-200 mm; "
                    "did you mean 4 mm?")
