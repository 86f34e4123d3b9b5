"""A run (or a comparison) from start to a consistent record on disk, whatever ends it.

:func:`record_run` is what ``pneumaroll run`` does: take the output folder (lock, staging,
writability check: :class:`~.outdir.OutputFolder`), run under a :class:`~.guard.RunGuard`
(Ctrl-C, ``--time-limit``, hang watchdog), write the files into the staging folder and swap
it into place.  A write that fails (a full disk) discards the staging folder, so the folder
keeps the previous run, and raises :class:`~.outdir.OutputError` (one line, exit 2).

Exit codes by status: :data:`EXIT_CODES`.
"""
from __future__ import annotations

import sys
import threading

from ..engine.guard import RunGuard, StopRequested
from ..records.temp_folders import clean_dead
from ..records.outdir import OutputError, OutputFolder
from ..report.output import empty_result, write_run

EXIT_CODES = {"finished": 0, "failed": 1, "timeout": 2, "interrupted": 130}
"""Exit code of ``pneumaroll run`` / ``compare`` by the status of the run (the worst one)."""


def worst(statuses):
    """The status whose exit code is the most severe (interrupted > timeout > failed)."""
    order = ("finished", "failed", "timeout", "interrupted")
    return max(statuses, key=order.index, default="finished")


def write_failure(folder, exc):
    """The one-line error for a write into ``folder.staging`` that failed."""
    folder.discard()
    kept = "the previous run there is unchanged" if folder.target.exists() else "nothing was written"
    reason = exc.strerror or type(exc).__name__
    return OutputError(f"cannot write results to {str(folder.target)!r}: {reason}; {kept}")


def outcome_lines(prog, summary, target):
    """What the terminal is told about a run that did not finish."""
    lines = [f"{prog}: {summary.get('message') or summary['status']}"]
    lines.append(f"partial result: {target / 'result.partial.csv'} (status {summary['status']})")
    return lines


def _park():
    """The watchdog has taken over (it writes and ends the process): wait for it."""
    threading.Event().wait()


def run_guarded(guard, call):
    """``call()`` under ``guard``; a :class:`StopRequested` outside FMU code becomes an empty
    result with its status."""
    try:
        result = call()
    except StopRequested as exc:
        result = empty_result(exc.status, str(exc))
    if not guard.finish():
        _park()
    return result


def record_run(scenario, out, run_kwargs, time_limit=None, prog="pneumaroll run", say=None,
               runner=None, plots=True):
    """Run ``scenario`` and record it in ``out``; returns ``(exit code, summary)``.

    Parameters
    ----------
    scenario : Scenario
    out : path-like
        The output folder (``--out``).
    run_kwargs : dict
        Passed to :func:`~.run.run` (layout, algorithm, step ...).
    time_limit : float, optional
        Wall-clock limit [s].
    say : callable, optional
        Prints a line to the terminal (stderr); default ``print(..., file=sys.stderr)``.
    runner : callable, optional
        ``runner(scenario, guard=..., **run_kwargs)`` makes the result; default
        :func:`~.run.run` (an SSP package passes :func:`~.ssp.runner.run_package`).
    plots : bool or FigureOptions
        The figures to draw (:func:`~.output.write_run`).
    """
    from ..engine.single_run import run
    runner = runner or run
    say = say or (lambda line: print(line, file=sys.stderr))
    clean_dead()
    with OutputFolder(out, "run") as folder:
        def save(result):
            try:
                summary = write_run(result, folder.staging, scenario.settle_from, plots=plots,
                                    scenario=scenario)
                folder.commit()
            except OSError as exc:
                raise write_failure(folder, exc) from None
            return summary

        def on_abandon(result, status, message):
            try:
                summary = save(result if result is not None else empty_result(status, message))
            except OutputError as exc:
                say(str(exc))
                return 2
            finally:
                folder.release()  # os._exit follows: release the lock and remove its file
            for line in outcome_lines(prog, summary, folder.target):
                say(line)
            return EXIT_CODES[summary["status"]]

        with RunGuard(time_limit, on_abandon) as guard:
            result = run_guarded(guard, lambda: runner(scenario, guard=guard, **run_kwargs))
        summary = save(result)
    if summary["status"] != "finished":
        for line in outcome_lines(prog, summary, folder.target):
            say(line)
    return EXIT_CODES[summary["status"]], summary


def record_compare(scenarios, out, compare_kwargs, time_limit=None, say=None):
    """``pneumaroll compare`` into ``out``, recorded as one folder; returns ``(exit code,
    outcome)`` with ``outcome`` as :func:`~.compare.compare` returns it (``report`` is the
    path in ``out``).  The exit code is that of the worst run (:data:`EXIT_CODES`)."""
    from .compare import Comparison
    say = say or (lambda line: print(line, file=sys.stderr))
    clean_dead()
    with OutputFolder(out, "compare") as folder:
        comparison = Comparison(scenarios, folder.staging, log=say, **compare_kwargs)

        def finish(outcome):
            try:
                outcome = outcome or comparison.write_report()
                folder.commit()
            except OSError as exc:
                raise write_failure(folder, exc) from None
            outcome["report"] = folder.target / outcome["report"].name
            return outcome

        def on_abandon(result, status, message):
            try:
                if comparison.current is not None:
                    scenario, layout = comparison.current
                    comparison.record(scenario, layout, result if result is not None
                                      else empty_result(status, message))
                else:
                    comparison.stopped = (status, message)
                outcome = finish(None)
            except OutputError as exc:
                say(str(exc))
                return 2
            finally:
                folder.release()
            say(f"pneumaroll compare: {comparison.stopped[1]}")
            say(f"report: {outcome['report']}")
            return EXIT_CODES[status]

        with RunGuard(time_limit, on_abandon) as guard:
            comparison.guard = guard
            try:
                outcome = comparison.run_all()  # writes each run as it ends
            except OSError as exc:
                guard.finish()
                raise write_failure(folder, exc) from None
            if not guard.finish():
                _park()
        outcome = finish(outcome)
    statuses = [v["status"] for d in outcome["summaries"].values() for v in d.values()]
    if outcome["status"] != "finished":
        say(f"pneumaroll compare: {comparison.stopped[1]}")
    return EXIT_CODES[worst(statuses + [outcome["status"]])], outcome
