"""What a run leaves on disk: ``result.csv`` (or ``result.partial.csv`` when it failed),
``summary.json`` with the key figures and everything that produced them, and plots."""
from __future__ import annotations

from pathlib import Path

from . import storage
from .figure_style import options_from
from .plots import run_figures
from .summary import key_figures


def summarise(result, settle_from=0.0):
    """The ``summary.json`` document of a result."""
    meta = dict(result.metadata)
    summary = {"status": "finished" if result.success else "failed", "message": result.message}
    summary.update(key_figures(result, settle_from) if "truck.roll" in result else {})
    summary["settings"] = {k: meta.get(k) for k in (
        "scenario", "scenario_source", "suspension", "algorithm", "step", "stop_time",
        "extrapolation", "overrides") if k in meta}
    summary["settings"]["settle_from"] = settle_from
    summary["parameters"] = meta.get("parameters", {})
    summary["fmus"] = meta.get("fmus", {})
    summary["versions"] = meta.get("versions", {})
    if not result.success:
        summary["failed_at_s"] = meta.get("failed_at")
    return summary


def write_run(result, out_dir, settle_from=0.0, plots=True, scenario=None):
    """Write a run's files into ``out_dir`` atomically; returns the summary.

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
