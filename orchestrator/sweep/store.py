"""A sweep's folder: per-case files, the summary table and the manifest.

Layout::

    DIR/manifest.json              spec, versions, FMU checksums, every invocation
    DIR/summary.parquet            one row per case (summary.csv when pyarrow is absent)
    DIR/cases/<id>/summary.json    the case's key figures, settings, status (written last)
    DIR/cases/<id>/result.csv      its time series (result.partial.csv if it failed)
    DIR/plots/<figure>.png         key figures against each swept parameter

Only the client writes, every file atomically (:mod:`..storage`).  A case's ``summary.json``
is written after its result file, so its presence marks the case as recorded; the summary
table is derived from those files and can always be rebuilt from them, which is what makes a
sweep resumable after any interruption.
"""
from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np

from ..records import storage
from ..inputs.layout_names import with_alias
from ..report.output import summarise
from ..engine.status import RunStatus
from pneumaroll.errors import UserError

ROW_FIRST = ("case_id", "layout", "suspension")
"""The first columns of the summary table (``suspension``: the deprecated alias of ``layout``)."""
ROW_LAST = ("status", "message", "wall_time_s", "worker", "invocation", "finished_at")


def parquet_available():
    """Whether pandas can write parquet here (pyarrow or fastparquet installed)."""
    return any(importlib.util.find_spec(m) is not None for m in ("pyarrow", "fastparquet"))


def table_path(out_dir):
    out_dir = Path(out_dir)
    return out_dir / ("summary.parquet" if parquet_available() else "summary.csv")


def case_dir(out_dir, case_id):
    return Path(out_dir) / "cases" / case_id


STORE_FORMAT = 1
"""The version of a store's layout, recorded in its manifest; a store of another is refused."""


class StoreError(UserError):
    """A file of a sweep's or study's store is not what pneumaroll wrote there; one line."""


def _refuse(path, why):
    return StoreError(f"{path}: {why}; the store was changed since pneumaroll wrote it (move the "
                      "folder away or give another --out)")


def _read_json(path):
    """The JSON document at ``path``, None if there is none; a file that is not JSON is
    refused (every store file is written atomically: a half-written one never has its name)."""
    try:
        text = Path(path).read_bytes().decode("utf-8")
    except FileNotFoundError:
        return None
    except OSError as exc:
        raise _refuse(path, f"cannot be read ({exc.strerror or exc})") from None
    except UnicodeDecodeError:
        raise _refuse(path, "is not UTF-8 text") from None
    try:
        return json.loads(text, parse_constant=lambda name: float("nan"))
    except (ValueError, RecursionError):
        raise _refuse(path, "is not a complete JSON document") from None


def _check_summary(path, summary, case_id):
    """Refuse a case summary of the wrong form: the fields a resumed store reads, typed."""
    from .spec import key_figure_names
    if not isinstance(summary, dict):
        raise _refuse(path, f"holds a {type(summary).__name__}, not a case summary")
    statuses = [s.value for s in RunStatus]
    if summary.get("status") not in statuses:
        raise _refuse(path, f"status {summary.get('status')!r:.40} is not one of {', '.join(statuses)}")
    case = summary.get("case")
    if not (isinstance(case, dict) and case.get("id") == case_id):
        raise _refuse(path, f"does not describe case {case_id!r}")
    fmus = summary.get("fmus", {})
    if not (isinstance(fmus, dict) and all(isinstance(v, dict) for v in fmus.values())):
        raise _refuse(path, "fmus is not a table of FMU records")
    if not isinstance(summary.get("warnings", []), list) or not all(
            isinstance(w, dict) for w in summary.get("warnings", [])):
        raise _refuse(path, "warnings is not a list of warnings")
    for name in key_figure_names():
        value = summary.get(name)
        if value is not None and (isinstance(value, bool) or not isinstance(value, (int, float))):
            raise _refuse(path, f"key figure {name} is {value!r:.40}, not a number")


def read_case(out_dir, case_id):
    """The recorded ``summary.json`` of a case, or None when there is none (not run yet);
    :class:`StoreError` for one that is not a summary pneumaroll wrote."""
    path = case_dir(out_dir, case_id) / "summary.json"
    summary = _read_json(path)
    if summary is not None:
        _check_summary(path, summary, case_id)
    return summary


def is_done(summary, fmu_checksums):
    """A recorded case counts as done if it finished with the same FMUs (a rebuilt FMU makes
    earlier results stale)."""
    if not summary or summary.get("status") != RunStatus.FINISHED or "case" not in summary:
        return False
    used = {k: v.get("sha256") for k, v in summary.get("fmus", {}).items()}
    return not fmu_checksums or not used or used == fmu_checksums


def write_result_csv(path, result):
    """``result.csv`` byte-identical to fmpy's ``write_csv`` (which ``pneumaroll run`` uses),
    about ten times faster: fmpy formats value by value in Python, which on the client of a
    sweep (the only writer) took CPU from the workers of the same machine."""
    data = result.data
    names = data.dtype.names
    if any(data.dtype[n] != np.float64 or data.dtype[n].shape for n in names):
        storage.write_csv(path, result)  # anything unusual: the reference writer
        return
    table = np.column_stack([data[n] for n in names]).tolist() if len(data) else []
    header = ",".join(f'"{n}"' for n in names)
    # repr of a Python float is the shortest round-trip form, as str() of a numpy float64
    lines = [header] + [",".join(map(repr, row)) for row in table]
    storage.write_text(path, "\n".join(lines) + "\n")


def write_case(out_dir, case, outcome, settle_from, invocation, finished_at):
    """Write a case's result and summary; returns the summary document."""
    # No mkdir here: the first atomic write records its path in the folder's journal before it
    # creates the case's folder, so a kill in between leaves nothing unrecorded.
    folder = case_dir(out_dir, case.id)
    result = outcome.get("result")
    complete, partial = folder / "result.csv", folder / "result.partial.csv"
    if result is not None:
        summary = summarise(result, settle_from)
        if len(result):
            write_result_csv(complete if result.success else partial, result)
        (partial if result.success else complete).unlink(missing_ok=True)
    else:
        summary = {"settings": {}}
        complete.unlink(missing_ok=True)
    summary["status"] = outcome["status"]
    summary["message"] = outcome.get("message", "")
    summary["case"] = {**with_alias({"id": case.id}, case.layout),
                       "parameters": case.parameters, "values": case.values}
    summary["wall_time_s"] = outcome.get("wall_time_s")
    summary["worker"] = outcome.get("worker")
    summary["invocation"] = invocation
    summary["finished_at"] = finished_at
    storage.write_json(folder / "summary.json", summary)  # last: marks the case recorded
    return summary


def rows(spec, out_dir, figures):
    """One row per case of the spec, from the recorded summaries (``pending`` if none)."""
    out = []
    for case in spec.cases:
        summary = read_case(out_dir, case.id) or {}
        row = with_alias({"case_id": case.id}, case.layout)
        row.update(case.values)
        for name in figures:
            row[name] = summary.get(name)
        # Validity warnings (:mod:`..validity`): how many, and what and where, in one cell.
        found = summary.get("warnings", [])
        row["n_warnings"] = len(found) if summary else None
        row["warnings"] = "; ".join(f"{w['where']}: {w['what']}" for w in found)
        # Why a key figure of the table is empty (a settling time the run leaves undetermined).
        row["undetermined"] = "; ".join(f"{name}: {why}" for name, why in
                                        summary.get("undetermined", {}).items() if name in figures)
        for name in ROW_LAST:
            row[name] = summary.get(name)
        row["status"] = summary.get("status", "pending")
        row["message"] = summary.get("message", "")
        out.append(row)
    return out


def write_table(spec, out_dir, figures):
    """Rebuild the summary table atomically; returns ``(path, DataFrame)``."""
    import pandas as pd
    df = pd.DataFrame(rows(spec, out_dir, figures))
    for name in figures:  # None (e.g. "never settled") -> NaN, so the column stays numeric
        df[name] = pd.to_numeric(df[name], errors="coerce")
    path = table_path(out_dir)
    with storage.atomic_path(path) as tmp:
        if path.suffix == ".parquet":
            df.to_parquet(tmp, index=False)
        else:
            df.to_csv(tmp, index=False)
    return path, df


def read_table(path):
    import pandas as pd
    path = Path(path)
    return pd.read_parquet(path) if path.suffix == ".parquet" else pd.read_csv(path)


def read_manifest(out_dir):
    """The store's manifest, or None when there is none (a new store); :class:`StoreError`
    for one of the wrong form or of another :data:`STORE_FORMAT`."""
    path = Path(out_dir) / "manifest.json"
    doc = _read_json(path)
    if doc is None:
        return None
    if not isinstance(doc, dict):
        raise _refuse(path, f"holds a {type(doc).__name__}, not a store manifest")
    if doc.get("store_format", STORE_FORMAT) != STORE_FORMAT:
        raise _refuse(path, f"is of store format {doc.get('store_format')!r:.20}, this version "
                      f"reads format {STORE_FORMAT}")
    invocations = doc.get("invocations", [])
    if not (isinstance(invocations, list) and all(isinstance(i, dict) for i in invocations)):
        raise _refuse(path, "invocations is not a list of invocation records")
    for key in ("versions", "fmus", "spec"):
        if not isinstance(doc.get(key, {}), dict):
            raise _refuse(path, f"{key} is not a table")
    return {**doc, "invocations": invocations, "versions": dict(doc.get("versions", {}))}


def write_manifest(out_dir, manifest):
    storage.write_json(Path(out_dir) / "manifest.json", {**manifest, "store_format": STORE_FORMAT})
