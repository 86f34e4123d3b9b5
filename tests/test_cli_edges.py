"""Steps, output grid and options: every user error is one line and exit 2, options that exist."""
from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from fmpy.util import read_csv

from pneumaroll.orchestrator.cli import main
from pneumaroll.orchestrator.inputs.grid import GridError, check_step, output_interval_for
from pneumaroll.orchestrator import run
from pneumaroll.orchestrator.inputs.scenarios import ScenarioError, from_dict, load


@pytest.fixture(scope="module")
def fmu_dir(fmus):
    return str(next(iter(fmus.values())).parent)


def one_line_error(capsys, argv):
    code = main(argv)
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert code == 2, captured.err
    assert len(lines) == 1, lines
    assert "Traceback" not in captured.err
    return lines[0]


def test_output_grid_follows_the_step():
    assert output_interval_for(0.001, 15.0, 0.01) == 0.01
    assert output_interval_for(0.004, 15.0, 0.01) == pytest.approx(0.008)   # 2 steps
    assert output_interval_for(0.003, 15.0, 0.01) == pytest.approx(0.006)   # 3 steps do not divide 5000
    assert output_interval_for(0.02, 15.0, 0.01) == pytest.approx(0.02)     # never finer than a step
    assert output_interval_for(0.004, 15.0, 0.02) == 0.02
    with pytest.raises(GridError, match="not a whole number of steps"):
        output_interval_for(0.004, 15.0, 0.01, explicit=True)
    with pytest.raises(GridError, match="does not divide the stop time 15 s"):
        check_step(0.0007, 15.0)


@pytest.mark.parametrize("step, interval, spacing", [
    ("0.004", None, 0.008), ("0.004", "0.02", 0.02), ("0.0025", None, 0.01)])
def test_any_dividing_step_runs(tmp_path, fmu_dir, step, interval, spacing):
    argv = ["run", "cornering", "--layout", "oe", "--stop-time", "1", "--step", step,
            "--quiet", "--fmu-dir", fmu_dir, "--out", str(tmp_path)]
    if interval:
        argv += ["--output-interval", interval]
    assert main(argv) == 0
    data = read_csv(str(tmp_path / "result.csv"))
    assert np.allclose(np.diff(data["time"]), spacing)
    assert data["time"][-1] == pytest.approx(1.0)


@pytest.mark.parametrize("argv, message", [
    (["--step", "0.0007"], "--step 0.0007 s does not divide the stop time 60 s"),
    (["--step", "0.004", "--output-interval", "0.01"], "--output-interval 0.01 s is not a whole number of steps"),
    (["--algorithm", "monolithic", "--step", "0.002"], "--step does not apply to --algorithm monolithic"),
    (["--algorithm", "monolithic", "--extrapolation", "1"], "--extrapolation does not apply to --algorithm monolithic"),
    (["--stop-time", "abc"], "expected a number"),
])
def test_options_that_cannot_be_honoured_are_refused(capsys, argv, message):
    assert message in one_line_error(capsys, ["run", "cornering", "--layout", "oe"] + argv)


@pytest.mark.parametrize("argv, message", [
    (["bench", "--repeat", "0"], "--repeat: must be >= 1, got '0'"),
    (["convergence", "cornering", "--layout", "oe", "--repeat", "-2"], "--repeat: must be >= 1"),
    (["bench", "--repeat", "1.5"], "--repeat: expected a whole number, got '1.5'"),
])
def test_a_repeat_count_below_one_is_refused(capsys, argv, message):
    """Not quietly taken as 1: the timing would not be what was asked for."""
    assert message in one_line_error(capsys, argv)


def test_monolithic_records_no_step(tmp_path):
    result = run("cornering", "oe", algorithm="monolithic", stop_time=0.5)
    assert result.metadata["step"] is None


def test_sweep_spec_grid_is_checked_before_any_case_runs(tmp_path):
    from pneumaroll.orchestrator.sweep import SweepError
    from pneumaroll.orchestrator.sweep.spec import load_spec
    path = tmp_path / "spec.toml"
    path.write_text('scenario = "cornering"\nstop_time = 15.0\nstep = 0.0007\n'
                    '[parameters]\n"truck.r_phi" = [1.0, 1.1, 1.2]\n')
    with pytest.raises(SweepError, match="step 0.0007 s does not divide the stop time 15 s"):
        load_spec(path)
    path.write_text('scenario = "cornering"\nalgorithm = "monolithic"\nstep = 0.002\n')
    with pytest.raises(SweepError, match="step: does not apply to algorithm 'monolithic'"):
        load_spec(path)


def test_debug_works_after_the_subcommand(capsys):
    assert main(["scenarios", "--debug"]) == 0
    with pytest.raises(Exception, match="does not divide"):
        main(["run", "cornering", "--layout", "oe", "--step", "0.0007", "--debug"])


def test_a_closed_pipe_ends_quietly():
    # The reader closes the pipe before the CLI writes: the write raises BrokenPipeError.
    proc = subprocess.Popen([sys.executable, "-m", "pneumaroll.orchestrator.cli", "params"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.close()
    err = proc.stderr.read().decode()
    proc.wait(timeout=60)
    assert "Traceback" not in err and "BrokenPipe" not in err, err
    assert proc.returncode == 1  # the handler ran: a failed write, reported by the exit code only


@pytest.mark.parametrize("signal, message", [
    ({"type": "trapezoid", "amplitude": "-0.15 g", "t_on": 2.0},
     "inputs.a_y: a trapezoid signal needs 't_off' (fields: amplitude, ramp, t_off, t_on)"),
    ({"type": "ramp", "amplitude": 1.0},
     "inputs.a_y: unknown signal type 'ramp' (valid types: constant, trapezoid, sine, half-sine, table, sum)"),
    ({"type": "trapezoid", "amplitude": 1.0, "t_on": 2.0, "t_off": 1.0},
     "t_off (1.0 s) must not be before t_on (2.0 s)"),
    ({"type": "sine", "amplitude": 1.0, "frequency": 0.0}, "frequency and periods must be > 0"),
    ({"type": "table", "time": [0, 1], "value": [1.0]}, "as many 'time' as 'value'"),
    ({"type": "sum"}, "a sum needs 'terms'"),
    ({"amplitude": 1.0}, "a signal needs a 'type' (one of constant, trapezoid"),
])
def test_signal_errors_name_the_field_and_what_is_valid(signal, message):
    with pytest.raises(ScenarioError) as info:
        from_dict({"inputs": {"a_y": signal}})
    assert message in str(info.value)
    assert "__init__" not in str(info.value) and "positional" not in str(info.value)


def test_scenario_file_error_is_one_cli_line(tmp_path, capsys):
    path = tmp_path / "turn.toml"
    path.write_text('[inputs.a_y]\ntype = "trapezoid"\namplitude = "-0.15 g"\nt_on = 2.0\n')
    line = one_line_error(capsys, ["run", str(path), "--layout", "oe"])
    assert "needs 't_off'" in line and str(path) in line


@pytest.mark.parametrize("overrides, a_y", [
    ({"pneumatics.hose_diameter": 0.5, "truck.r_phi": 3.0}, -0.15),
    # 1 ms sub-steps: with one sub-step per 5 ms exchange a 0.1 L spring is already unstable
    # at rest (a discard at 0.34 s, named the same way); here the manoeuvre must break it.
    ({"pneumatics.V0": 1e-4, "pneumatics.max_substep": 1e-3}, -0.9),
])
def test_physics_failure_is_a_named_discard_not_a_type_error(fmu_dir, overrides, a_y):
    # A 0.5 m hose with a 3 m roll arm, or a tiny spring volume at 0.9 g: the explicit sub-steps
    # drive air masses or volumes negative and the polytropic law's power gives complex
    # numbers; the step must be refused with a reason.
    from pneumaroll.orchestrator.sweep.spec import apply_scenario_changes
    scenario = apply_scenario_changes(load("cornering"), {"scenario.a_y.amplitude": a_y * 9.80665})
    result = run(scenario, "oe", stop_time=3.0, fmu_dir=fmu_dir, overrides=overrides)
    assert not result.success
    # A named reason: the state's air mass or volume went negative, or the compression left
    # the spring's geometry (a 0.1 L spring has no volume left at 6 mm of compression).
    assert "discard" in result.message and ("air mass or volume negative" in result.message
                                            or "outside the airspring's stroke" in result.message)
    assert "TypeError" not in result.message and "complex'" not in result.message
    assert 2.0 <= result.metadata["failed_at"] < 3.0  # during the manoeuvre (it starts at 2 s)


def test_a_bench_refuses_coupling_options(capsys):
    line = one_line_error(capsys, ["run", "airspring-bench", "--layout", "oe", "--step", "0.01"])
    assert "--step does not apply to the airspring-bench scenario" in line


def test_the_terminal_prints_the_key_figures_the_docs_list(capsys):
    """docs/cli.md's table of key figures is what a run prints, in that order."""
    import re
    from pathlib import Path

    from pneumaroll.orchestrator.cli.run import print_summary
    text = (Path(__file__).resolve().parent.parent / "docs" / "cli.md").read_text()
    table = text.split("## Key figures", 1)[1].split("###", 1)[0]
    documented = [name for row in table.splitlines() if row.startswith("| `")
                  for name in re.findall(r"`(\w+)`", row.split("|")[1])]
    from pneumaroll.orchestrator.report.summary import KEY_FIGURES
    assert [f.name for f in KEY_FIGURES if f.printed] == documented
    summary = {name: 1.0 for name in documented}
    summary["warnings"] = [{"message": "x_ml: stroke exceeded"}] * 2
    print_summary(summary)
    out, err = capsys.readouterr()
    assert [line.split()[0] for line in out.splitlines()] == documented
    assert err.splitlines() == ["warning: x_ml: stroke exceeded"]  # each warning once


def test_log_messages_name_the_case_they_are_about(caplog):
    import logging
    import threading

    from pneumaroll.orchestrator.engine.log_context import labelled
    log = logging.getLogger("pneumaroll.run")
    with caplog.at_level(logging.WARNING, logger="pneumaroll"):
        with labelled("case 3f2a (oe)"):
            log.warning("reset failed (%s)", "x")
            other = threading.Thread(target=lambda: log.warning("another thread"))
            other.start()
            other.join()
        log.warning("after")
    assert [r.getMessage() for r in caplog.records] == ["case 3f2a (oe): reset failed (x)",
                                                         "another thread", "after"]
