"""Shared fixtures: the FMUs, built once per session when missing or stale."""
from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="session")
def fmus():
    """``{name: path}`` of the FMUs in ``build/fmus`` (rebuilt if older than the
    sources); set ``PNEUMAROLL_FMU_DIR`` to use another folder."""
    from pneumaroll.fmus.build import FMUS, build_all, is_stale

    out = Path(os.environ.get("PNEUMAROLL_FMU_DIR", REPO / "build" / "fmus"))
    if is_stale(out):
        return {name: Path(p) for name, p in build_all(out).items()}
    return {name: out / f"{name}.fmu" for name in FMUS}
