"""One FMU set: a checkout's runs use its ``build/fmus`` (what ``make fmus`` builds) from any
directory, FMUs of other sources there are rebuilt in place, an installed package keeps the
per-user cache."""
from __future__ import annotations

import json
import logging
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from pneumaroll.fmus.builder.build import source_hash
from pneumaroll.orchestrator.inputs import fmu_files

REPO = Path(__file__).resolve().parent.parent
CHECKOUT_FMUS = REPO / "build" / "fmus"


@pytest.fixture
def checkout_fmus(fmus):
    """The checkout's build/fmus, skipped unless it holds FMUs of these sources (the suite may
    run with PNEUMAROLL_FMU_DIR elsewhere)."""
    if not all(fmu_files.built_from_these_sources(CHECKOUT_FMUS / fmu_files.fmu_file_name(name, v))
               for name in fmu_files.FMU_NAMES.values() for v in (2, 3)):
        pytest.skip("build/fmus does not hold FMUs of these sources (make fmus)")
    return CHECKOUT_FMUS


def _no_build(folder, fmi_version):
    raise AssertionError(f"built FMUs into {folder}")


def test_a_checkout_runs_its_build_fmus_from_a_subdirectory(checkout_fmus, monkeypatch):
    monkeypatch.delenv("PNEUMAROLL_FMU_DIR", raising=False)
    monkeypatch.chdir(REPO / "docs")
    monkeypatch.setattr(fmu_files, "_build_into", _no_build)
    assert fmu_files.checkout_fmu_dir() == CHECKOUT_FMUS
    assert fmu_files.fmu_path("truck") == CHECKOUT_FMUS / "TruckMultibody.fmu"
    assert fmu_files.fmu_path("balanced", fmi_version=3) == \
        CHECKOUT_FMUS / "PneumaticSuspensionBalanced_fmi3.fmu"
    assert fmu_files.default_fmu_dir() == CHECKOUT_FMUS  # where build-fmus writes


def test_the_cli_in_a_subdirectory_uses_build_fmus_without_building(checkout_fmus, tmp_path):
    """The command line as a user runs it after ``make demo``: no FMU folder named, started in a
    subdirectory; nothing is built, the run records build/fmus, the per-user cache stays empty."""
    env = {k: v for k, v in os.environ.items() if k != "PNEUMAROLL_FMU_DIR"}
    env["XDG_CACHE_HOME"] = str(tmp_path / "cache")
    before = {p.name: p.stat().st_mtime_ns for p in checkout_fmus.glob("*.fmu")}
    proc = subprocess.run([sys.executable, "-m", "pneumaroll.orchestrator.cli", "run", "static",
                           "--layout", "oe", "--stop-time", "0.5", "--out", str(tmp_path / "o"),
                           "--quiet", "--no-plots"], cwd=REPO / "examples" / "layouts", env=env,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "building" not in proc.stderr, proc.stderr
    used = json.loads((tmp_path / "o" / "summary.json").read_text())["fmus"]
    assert {Path(f["path"]).parent for f in used.values()} == {checkout_fmus}
    assert not (tmp_path / "cache" / "pneumaroll" / "fmus").exists()
    assert {p.name: p.stat().st_mtime_ns for p in checkout_fmus.glob("*.fmu")} == before


def _fake_fmu(path, h):
    path.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("resources/pneumaroll_bundle.json", json.dumps({"hash": h}))


def test_checkout_fmus_of_other_sources_are_rebuilt_there(tmp_path, monkeypatch, caplog):
    folder = tmp_path / "build" / "fmus"
    _fake_fmu(folder / "TruckMultibody.fmu", "0123456789ab")  # an FMU of older sources
    built = []

    def build(where, fmi_version):
        built.append(Path(where))
        _fake_fmu(Path(where) / "TruckMultibody.fmu", source_hash())
        return {"TruckMultibody": Path(where) / "TruckMultibody.fmu"}  # as build_all does
    monkeypatch.delenv("PNEUMAROLL_FMU_DIR", raising=False)
    monkeypatch.setattr(fmu_files, "checkout_fmu_dir", lambda: folder)
    monkeypatch.setattr(fmu_files, "_build_into", build)
    with caplog.at_level(logging.WARNING, logger="pneumaroll.run"):
        assert fmu_files.fmu_path("truck") == folder / "TruckMultibody.fmu"
    assert built == [folder]
    assert f"building the FMUs into the checkout's {folder}" in caplog.text
    assert fmu_files.fmu_path("truck") == folder / "TruckMultibody.fmu" and built == [folder]


def test_an_installed_package_keeps_the_per_user_cache(tmp_path, monkeypatch):
    built = []
    monkeypatch.delenv("PNEUMAROLL_FMU_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.setattr(fmu_files, "checkout_fmu_dir", lambda: None)
    monkeypatch.setattr(fmu_files, "_build_into", lambda where, v: built.append(Path(where)) or {})
    cache = tmp_path / "pneumaroll" / "fmus" / source_hash()
    assert fmu_files.default_fmu_dir() == cache
    with pytest.raises(fmu_files.RunError, match="not found"):  # the stand-in built nothing
        fmu_files.fmu_path("truck")
    assert built == [cache]


def test_a_layout_files_fmu_is_built_on_first_use_whatever_the_fmu_folder_says(tmp_path, monkeypatch, caplog):
    """PNEUMAROLL_FMU_DIR (or --fmu-dir) naming a folder without a layout file's FMU: the FMU
    is built into the implicit folder on first use, with one line naming both, and the given
    folder is not written into; an FMU the given folder holds is used as it is."""
    from pneumaroll.fmus.builder import layout_fmu
    from pneumaroll.orchestrator.inputs.layout_files import read_layout
    layout = read_layout(Path(__file__).resolve().parents[1] / "examples" / "layouts" / "cross_member.toml")
    given, implicit = tmp_path / "given", tmp_path / "build" / "fmus"
    given.mkdir()
    built = []

    def build(lay, where, fmi_version=2):
        path = Path(where) / fmu_files.fmu_file_name(layout_fmu.model_name(lay), fmi_version)
        _fake_fmu(path, source_hash())
        built.append(path)
        return path
    monkeypatch.setenv("PNEUMAROLL_FMU_DIR", str(given))
    monkeypatch.setattr(fmu_files, "checkout_fmu_dir", lambda: implicit)
    monkeypatch.setattr(layout_fmu, "build_layout_fmu", build)
    with caplog.at_level(logging.WARNING, logger="pneumaroll.run"):
        path = fmu_files.pneumatics_fmu_path(layout)
    assert built == [path] and path.parent == implicit and list(given.iterdir()) == []
    assert f"FMU folder {str(given)!r} has no {path.name}: building" in caplog.text
    assert fmu_files.pneumatics_fmu_path(layout) == path and len(built) == 1  # built once
    own = given / path.name
    _fake_fmu(own, "anything")  # the given folder's own FMU wins
    assert fmu_files.pneumatics_fmu_path(layout) == own and len(built) == 1
