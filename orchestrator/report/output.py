"""What a run leaves on disk: ``result.csv`` (or ``result.partial.csv`` when it did not reach
its stop time), ``summary.json`` with the status, the key figures and everything that
produced them, and plots.

``status`` is ``finished``, ``failed`` (an FMU or the master refused to go on), ``interrupted``
(Ctrl-C) or ``timeout`` (the wall-clock limit); every status but ``finished`` comes with
``failed_at_s``, the simulated time of the last recorded sample."""
from __future__ import annotations

from pathlib import Path

from ..records import storage
from .figure_style import options_from
from .plots import run_figures
from .summary import evaluate
from .validity import validity_warnings


def summarise(result, settle_from=0.0):
    """The ``summary.json`` document of a result."""
    meta = dict(result.metadata)
    status = "finished" if result.success else (meta.get("status") or "failed")
    summary = {"status": status, "message": result.message}
    if "truck.roll" in result:
        figures, undetermined = evaluate(result, settle_from)
        summary.update(figures)
        summary["undetermined"] = undetermined
        summary["warnings"] = validity_warnings(result)
    summary["settings"] = {k: meta.get(k) for k in (
        "scenario", "scenario_source", "layout", "suspension", "algorithm", "step", "stop_time",
        "output_interval", "extrapolation", "exchange", "overrides", "package") if k in meta}
    summary["settings"]["settle_from"] = settle_from
    summary["parameters"] = meta.get("parameters", {})
    summary["fmus"] = meta.get("fmus", {})
    summary["versions"] = meta.get("versions", {})
    if not result.success:
        summary["failed_at_s"] = meta.get("failed_at")
    return summary


def empty_result(status, message):
    """A result without samples (a run stopped before its first recorded sample)."""
    import numpy as np

    from pneumaroll.results import SimulationResult
    return SimulationResult.from_columns(np.array([]), {}, success=False, message=message,
                                         metadata={"status": status, "failed_at": None})


def write_run(result, out_dir, settle_from=0.0, plots=True, scenario=None):
    """Write a run's files into ``out_dir`` (each file atomically); returns the summary.

    ``pneumaroll run`` and ``compare`` give a fresh staging folder
    (:class:`~.outdir.OutputFolder`), so the folder ends up with this run's files only.
    ``plots`` is a bool or a :class:`~.figure_style.FigureOptions` (format, dpi); ``scenario``
    (optional) gives the inputs that the figures' manoeuvre window is derived from."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    complete, partial = out_dir / "result.csv", out_dir / "result.partial.csv"
    if result.success:
        storage.write_csv(complete, result)
        partial.unlink(missing_ok=True)
    else:
        storage.write_csv(partial, result)
        complete.unlink(missing_ok=True)  # a stale complete result must not survive a failure
    summary = summarise(result, settle_from)
    options = options_from(plots)
    if options and result.success and len(result):
        run_figures(result, out_dir, options, scenario)
    storage.write_json(out_dir / "summary.json", summary)
    return summary
