"""``--time-limit`` bounds the whole invocation: it counts from the process start and cuts
the figures drawn after the run (docs/reliability.md)."""
from __future__ import annotations

import json
import subprocess
import sys
import threading
import time

import numpy as np

from pneumaroll.orchestrator.studies import recording
from pneumaroll.orchestrator.engine.deadline import interrupt_at, process_start
from pneumaroll.results import SimulationResult


def test_the_clock_starts_with_the_process():
    code = ("import time; time.sleep(1.0); "
            "from pneumaroll.orchestrator.engine.deadline import process_start; "
            "print(time.monotonic() - process_start())")
    age = float(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                               check=True).stdout)
    assert age >= 1.0  # the sleep before the import counts
    assert process_start() <= time.monotonic()


def test_interrupt_at_leaves_a_block_that_ends_in_time_alone():
    with interrupt_at(time.monotonic() + 30) as expired:
        pass
    assert not expired.fired
    assert threading.active_count() == 1 or all(t.name != "pneumaroll-deadline"
                                                 for t in threading.enumerate())


class _Guard:
    time_limit = 0.5

    def __init__(self):
        self.deadline = time.monotonic() + 0.3


def test_figures_past_the_limit_are_left_out_and_the_exit_is_a_timeout(tmp_path, monkeypatch):
    from pneumaroll.orchestrator.report import plots
    drawn = []

    def slow_figures(result, folder, options, scenario):
        time.sleep(20)  # cut by the deadline long before
        drawn.append(True)
    monkeypatch.setattr(plots, "run_figures", slow_figures)
    result = SimulationResult.from_columns(np.array([0.0, 1.0]), {"truck.roll": np.zeros(2)})
    said = []
    summary = {"status": "finished"}
    code = recording._figures_within(_Guard(), result, tmp_path, True, None, summary, said.append)
    assert code == 2 and drawn == []
    assert "while drawing the figures" in summary["figures_left_out"]
    assert json.loads((tmp_path / "summary.json").read_text()) == summary
    assert len(said) == 1


def test_compare_figures_past_the_limit_end_as_a_timeout(fmus, tmp_path, monkeypatch, capsys):
    from pathlib import Path

    from pneumaroll.orchestrator.studies import compare
    from pneumaroll.orchestrator.cli import main

    def endless_figures(*args, **kwargs):
        stop = time.monotonic() + 120  # a safety net: the limit below ends it long before
        while time.monotonic() < stop:
            pass
    monkeypatch.setattr(compare, "_figures", endless_figures)
    scenario = tmp_path / "short.toml"
    scenario.write_text('name = "short"\nstop_time = 0.2\n')
    out = tmp_path / "cmp"
    start = time.monotonic()
    code = main(["compare", str(scenario), "--quiet", "--fmu-dir",
                 str(Path(fmus["TruckMultibody"]).parent), "--out", str(out), "--time-limit", "5"])
    assert code == 2 and time.monotonic() - start < 60
    assert "while drawing the figures" in capsys.readouterr().err
    assert "Incomplete (timeout)" in (out / "report.md").read_text()
    assert json.loads((out / "short" / "oe" / "summary.json").read_text())["status"] == "finished"


def test_one_time_limit_for_the_guard_and_the_sweep_cases():
    """The guard of a command-line run and a sweep case stop at the same kind of limit and
    say the same thing (the case tables with 4 digits of the simulated time)."""
    import time as _time

    import pytest

    from pneumaroll.orchestrator.engine.deadline import TimeLimit
    from pneumaroll.orchestrator.engine.guard import RunGuard
    from pneumaroll.orchestrator.engine.masters import RunStopped
    from pneumaroll.orchestrator.engine.status import RunStatus

    assert TimeLimit(5.0, start=_time.monotonic() - 6.0).passed()
    assert not TimeLimit(5.0).passed()
    assert TimeLimit(2.5).message(1.23456789) == "exceeded the time limit of 2.5 s at t = 1.23457 s"
    assert TimeLimit(2.5).message(1.23456789, digits=4) == "exceeded the time limit of 2.5 s at t = 1.235 s"
    with RunGuard(time_limit=1e-6) as guard:
        _time.sleep(0.01)
        with pytest.raises(RunStopped) as stopped:
            guard.check(0.5)
        guard.finish()
    assert stopped.value.status == RunStatus.TIMEOUT
    assert str(stopped.value) == TimeLimit(1e-6).message(0.5) == "exceeded the time limit of 1e-06 s at t = 0.5 s"
