"""A run (or a comparison) from start to a consistent record on disk, whatever ends it.

:func:`record_run` is what ``pneumaroll run`` does: take the output folder (lock, staging,
writability check: :class:`~.outdir.OutputFolder`), run under a :class:`~.guard.RunGuard`
(Ctrl-C, ``--time-limit``, hang watchdog), write the files into the staging folder and swap
it into place.  A write that fails (a full disk) discards the staging folder, so the folder
keeps the previous run, and raises :class:`~.outdir.OutputError` (one line, exit 2).

Exit codes by status: :data:`EXIT_CODES`.
"""
from __future__ import annotations

import signal
import sys
import threading

from ..records import storage
from ..engine.deadline import EXIT_SIGTERM, interrupt_at
from ..report.figure_style import options_from
from ..engine.guard import RunGuard, StopRequested
from ..records.temp_folders import clean_dead
from ..records.outdir import OutputError, OutputFolder
from ..report.output import empty_result, write_run
from ..engine.status import EXIT_CODES, RunStatus, worst


def exit_code(status, guard):
    """The exit code of a run that ended with ``status`` under ``guard`` (SIGTERM: 143)."""
    if status == RunStatus.INTERRUPTED and guard is not None and guard.exit_signal == signal.SIGTERM:
        return EXIT_SIGTERM
    return EXIT_CODES[status]


def _figures_within(guard, result, folder, plots, scenario, summary, say):
    """Draw a finished run's figures into the staging folder unless the time limit passes
    first; then the figures not yet drawn are left out, the summary says so, and the exit
    code is that of a timeout.  Returns the exit code the figures impose, or None."""
    from ..report.plots import run_figures
    options = options_from(plots)
    if not (options and result.success and len(result)):
        return None
    deadline = guard.deadline if guard is not None else None
    with interrupt_at(deadline) as expired:
        try:
            run_figures(result, folder, options, scenario)
            return None
        except KeyboardInterrupt:
            if not expired.fired:
                raise  # a real Ctrl-C or SIGTERM while writing
    message = (f"exceeded the time limit of {guard.time_limit:g} s while drawing the figures; "
               "the result is complete, the figures not drawn by then are left out")
    summary["figures_left_out"] = message
    storage.write_json(folder / "summary.json", summary)
    say(f"pneumaroll run: {message}")
    return EXIT_CODES[RunStatus.TIMEOUT]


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


def record_run(settings, runner=None, progress=None, prog="pneumaroll run", say=None):
    """Run ``settings.scenario`` and record it in ``settings.out``; returns ``(exit code,
    summary)``.

    Parameters
    ----------
    settings : RunSettings
        The run (:class:`~..engine.settings.RunSettings`, its scenario loaded), with its
        output folder ``out``, wall-clock ``time_limit`` [s] and the figures to draw,
        ``plots`` (:func:`~.output.write_run`).
    runner : callable, optional
        ``runner(settings, progress=..., guard=...)`` makes the result; default
        :func:`~..engine.single_run.run_with` (an SSP package passes
        :func:`~..ssp.execute.run_package_with`).
    progress : callable, optional
        Called with the simulated time as the run goes.
    say : callable, optional
        Prints a line to the terminal (stderr); default ``print(..., file=sys.stderr)``.
    """
    from ..engine.single_run import run_with
    runner = runner or run_with
    scenario, plots = settings.scenario, settings.plots
    say = say or (lambda line: print(line, file=sys.stderr))
    clean_dead()
    late = []  # the exit code of figures cut short by the time limit

    with OutputFolder(settings.out, "run") as folder:
        def save(result, guard=None):
            try:
                summary = write_run(result, folder.staging, scenario.settle_from, plots=False,
                                    scenario=scenario)
                if guard is not None:
                    code = _figures_within(guard, result, folder.staging, plots, scenario,
                                           summary, say)
                    if code is not None:
                        late.append(code)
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
            return exit_code(summary["status"], guard)

        with RunGuard(settings.time_limit, on_abandon) as guard:
            result = run_guarded(guard, lambda: runner(settings, progress=progress, guard=guard))
        summary = save(result, guard)
    if summary["status"] != RunStatus.FINISHED:
        for line in outcome_lines(prog, summary, folder.target):
            say(line)
    code = exit_code(summary["status"], guard)
    return (late[0] if late and code == 0 else code), summary


def record_compare(scenarios, settings, progress_factory=None, say=None, layouts=None):
    """``pneumaroll compare`` of ``scenarios`` with ``settings`` (a
    :class:`~..engine.settings.RunSettings`: every run's options, the output folder ``out``
    and the ``time_limit``), recorded as one folder; returns ``(exit code, outcome)`` with
    ``outcome`` as :func:`~.compare.compare` returns it (``report`` is the path in ``out``).
    The exit code is that of the worst run (:data:`EXIT_CODES`)."""
    from .compare import Comparison
    say = say or (lambda line: print(line, file=sys.stderr))
    clean_dead()
    # The scenarios are loaded (and bad ones refused) before the output folder is touched.
    comparison = Comparison(scenarios, None, settings, progress_factory=progress_factory,
                            log=say, layouts=layouts)
    with OutputFolder(settings.out, "compare") as folder:
        comparison.out_dir = folder.staging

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
            return exit_code(status, guard)

        with RunGuard(settings.time_limit, on_abandon) as guard:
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
    if outcome["status"] != RunStatus.FINISHED:
        say(f"pneumaroll compare: {comparison.stopped[1]}")
    return exit_code(worst(statuses + [outcome["status"]]), guard), outcome
