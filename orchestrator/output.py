"""What a run leaves on disk: ``result.csv`` (or ``result.partial.csv`` when it failed),
``summary.json`` with the key figures and everything that produced them, and plots."""
from __future__ import annotations

from pathlib import Path

from . import storage
from .plots import run_figures
from .summary import evaluate
from .validity import validity_warnings


def summarise(result, settle_from=0.0):
    """The ``summary.json`` document of a result."""
    meta = dict(result.metadata)
    summary = {"status": "finished" if result.success else "failed", "message": result.message}
    if "truck.roll" in result:
        figures, undetermined = evaluate(result, settle_from)
        summary.update(figures)
        summary["undetermined"] = undetermined
        summary["warnings"] = validity_warnings(result)
    summary["settings"] = {k: meta.get(k) for k in (
        "scenario", "scenario_source", "suspension", "algorithm", "step", "stop_time",
        "output_interval", "extrapolation", "overrides") if k in meta}
    summary["settings"]["settle_from"] = settle_from
    summary["parameters"] = meta.get("parameters", {})
    summary["fmus"] = meta.get("fmus", {})
    summary["versions"] = meta.get("versions", {})
    if not result.success:
        summary["failed_at_s"] = meta.get("failed_at")
    return summary


def write_run(result, out_dir, settle_from=0.0, plots=True):
    """Write a run's files into ``out_dir`` atomically; returns the summary."""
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
    if plots and result.success and len(result):
        run_figures(result, out_dir)
    storage.write_json(out_dir / "summary.json", summary)
    return summary
