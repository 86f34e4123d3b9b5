"""Writing results (text, JSON, CSV, figures) atomically, with :func:`~pneumaroll.fmus.builder.atomic.atomic_path`.

A reader therefore sees either the previous complete file or the new complete file, never a
half-written one, even if the writer is killed mid-write.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from pneumaroll.fmus.builder.atomic import atomic_path


def write_text(path, text):
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def _jsonable(obj):
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        return None if not math.isfinite(float(obj)) else float(obj)
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, Path):
        return str(obj)
    return obj


def write_json(path, data):
    write_text(path, json.dumps(_jsonable(data), indent=2, sort_keys=False) + "\n")


def write_csv(path, result):
    """fmpy's CSV format (``time`` first, quoted dotted names), written atomically."""
    from fmpy.util import write_csv as fmpy_write_csv
    with atomic_path(path) as tmp:
        fmpy_write_csv(str(tmp), result.data)


def write_figure(path, fig, dpi=200, creator=None):
    """Save a matplotlib figure; the format follows the suffix (png, svg, pdf); ``creator``
    goes into the file's metadata (the stamp of a ``--out`` file)."""
    metadata = {"Creator": creator} if creator else None
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format=Path(path).suffix.lstrip(".") or "png", dpi=dpi, metadata=metadata)
