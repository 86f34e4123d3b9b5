"""The per-user caches hold code (compiled kernels, FMUs): a file found there is used only when
it is what the project wrote (its recorded content hash, a folder only the user can write),
anything else is built again with one warning and never loaded (docs/reliability.md)."""
from __future__ import annotations

import logging
import os
import subprocess

import pytest

from pneumaroll import kernel_native, verified_cache
from pneumaroll.layout import get_layout
from pneumaroll.network import PneumaticNetwork
from pneumaroll.parameters import PneumaticParams
from pneumaroll.plan import NetworkPlan
from pneumaroll.stepper import PneumaticStepper

PLANTED = r"""
#include <stdio.h>
__attribute__((constructor)) static void planted(void) {
    FILE *f = fopen("%s", "w");
    if (f) { fputs("ran", f); fclose(f); }
}
int pr_abi_version(void);
int pr_abi_version(void) { return -1; }
"""


@pytest.fixture
def kernel_cache(tmp_path, monkeypatch):
    """An empty per-user cache, no shipped kernels, and the loaded libraries forgotten."""
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    monkeypatch.setattr(kernel_native, "_shipped_library", lambda plan, platform: None)
    kernel_native._library.cache_clear()
    yield tmp_path / "cache" / "pneumaroll"
    kernel_native._library.cache_clear()


def _oe_plan_and_path():
    net = PneumaticNetwork(get_layout("oe"), PneumaticParams.for_layout("oe"))
    plan = net.plan
    platform = kernel_native.host_platform()
    path = (kernel_native.cache_dir() / platform
            / f"kernel_{kernel_native.kernel_digest(plan)}{kernel_native.PLATFORMS[platform][1]}")
    return net, path


def _plant(path, marker, tmp_path):
    """Compile a library whose constructor writes ``marker`` (with the project's zig cc) to
    ``path``."""
    source = tmp_path / "planted.c"
    source.write_text(PLANTED % marker)
    path.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
    command = kernel_native.compile_command(source, path, "linux64")  # zig cc, as the kernels
    subprocess.run(command, check=True, capture_output=True)


def _step(net):
    stepper = PneumaticStepper(net, kernel="c")
    stepper.step(5e-3, [0.01] * 4, [0.0] * 4)
    return stepper


@pytest.mark.skipif(kernel_native.host_platform() != "linux64" or os.name != "posix",
                    reason="a linux64 library, POSIX modes")
def test_a_planted_kernel_library_is_never_loaded(kernel_cache, tmp_path, caplog):
    """A library planted under the cached kernel's name (no record of it, or a record of other
    content) is compiled again, with one warning, and its constructor never runs; the kernel
    then works and is recorded."""
    net, path = _oe_plan_and_path()
    marker = tmp_path / "constructor-ran"
    _plant(path, marker, tmp_path)
    verified_cache.sidecar(path).write_text("0" * 64 + "\n")  # a record of other content
    with caplog.at_level(logging.WARNING, logger="pneumaroll.cache"):
        stepper = _step(net)
    assert not marker.exists()
    warnings = [r for r in caplog.records if r.name == "pneumaroll.cache"]
    assert len(warnings) == 1 and "compiled kernel" in warnings[0].getMessage()
    assert stepper._native is not None
    assert verified_cache.unverified(path, kernel_cache) is None  # recorded: used next time
    reference = PneumaticStepper(net, kernel="python")
    reference.step(5e-3, [0.01] * 4, [0.0] * 4)
    assert stepper.get_state()["y"] == pytest.approx(reference.get_state()["y"], rel=1e-12)
    # A recorded library in a folder others may write is not trusted either: compiled again,
    # the folder closed to others, then trusted.
    kernel_native._library.cache_clear()
    os.chmod(path.parent, 0o777)
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="pneumaroll.cache"):
        _step(net)
    messages = [r.getMessage() for r in caplog.records if r.name == "pneumaroll.cache"]
    assert len(messages) == 1 and "writable by others" in messages[0]
    assert os.stat(path.parent).st_mode & 0o022 == 0
    kernel_native._library.cache_clear()
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="pneumaroll.cache"):
        _step(net)
    assert not [r for r in caplog.records if r.name == "pneumaroll.cache"]


def test_a_cached_file_is_checked_against_its_record(tmp_path):
    """The record is the content's hash: a changed byte, a link or a missing record each
    say why the file is not used."""
    root = tmp_path / "cache"
    path = root / "fmus" / "h" / "X.fmu"
    verified_cache.write(path, b"content", root)
    assert verified_cache.unverified(path, root) is None
    path.write_bytes(b"contend")
    assert "content hash differs" in verified_cache.unverified(path, root)
    verified_cache.write(path, b"content", root)
    link = path.with_name("Y.fmu")
    link.symlink_to(path)
    verified_cache.record(path)
    assert "not a regular file" in verified_cache.unverified(link, root)
    verified_cache.sidecar(path).unlink()
    assert "no record" in verified_cache.unverified(path, root)
    assert verified_cache.unverified(path.with_name("Z.fmu"), root) == "missing"


def test_a_planted_fmu_in_the_cache_is_built_again(tmp_path, monkeypatch, caplog):
    """An FMU in the per-user cache that the project did not record is not used: the cache
    is built again (the build replaced by a stand-in here), with one warning."""
    from pneumaroll.orchestrator.inputs import fmu_files
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    monkeypatch.delenv("PNEUMAROLL_FMU_DIR", raising=False)
    monkeypatch.setattr(fmu_files, "checkout_fmu_dir", lambda: None)  # an installed package
    folder = fmu_files.fmu_cache_dir()
    folder.mkdir(parents=True)
    name = fmu_files.fmu_file_name(fmu_files.FMU_NAMES["truck"])
    (folder / name).write_bytes(b"planted")
    built = []

    def build(into, fmi_version):
        (into / name).write_bytes(b"built by the project")
        built.append(into)
        return {"truck": into / name}

    monkeypatch.setattr(fmu_files, "_build_into", build)
    with caplog.at_level(logging.WARNING):
        path = fmu_files.fmu_path("truck")
    assert built == [folder] and path.read_bytes() == b"built by the project"
    assert [r.name for r in caplog.records].count("pneumaroll.cache") == 1
    caplog.clear()
    assert fmu_files.fmu_path("truck") == path and len(built) == 1  # recorded: used as is
    assert not [r for r in caplog.records if r.name == "pneumaroll.cache"]


def test_build_fmus_into_the_cache_records_what_it_built(tmp_path, monkeypatch):
    """``pneumaroll build-fmus`` without ``--out`` builds into the cache: what it built is
    recorded there (a run then uses it without a warning); elsewhere nothing is added."""
    from pneumaroll.orchestrator.inputs import fmu_files
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    folder = fmu_files.fmu_cache_dir()
    folder.mkdir(parents=True)
    built = folder / "X.fmu"
    built.write_bytes(b"fmu")
    assert fmu_files.recorded_in_cache(built) == built
    assert verified_cache.unverified(built, folder.parent.parent) is None
    elsewhere = tmp_path / "X.fmu"
    elsewhere.write_bytes(b"fmu")
    fmu_files.recorded_in_cache(elsewhere)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["X.fmu", "cache"]


def test_a_changed_fmu_binary_in_the_compile_cache_is_compiled_again(tmp_path, monkeypatch, caplog):
    """The FMU binaries compiled at run time go into every FMU built: one changed in their
    cache since it was compiled is compiled again (one warning), not bundled."""
    from pneumaroll.fmus.builder import native_build
    monkeypatch.setattr(native_build, "compile_cache_dir", lambda: tmp_path / "native" / "h")
    monkeypatch.setattr(native_build, "PREBUILT_DIR", tmp_path / "none")
    compiled = []

    def compile_binaries(platforms):
        compiled.append(platforms)
        return {p: b"binary of " + p.encode() for p in platforms}

    monkeypatch.setattr(native_build, "compile_binaries", compile_binaries)
    monkeypatch.setattr(native_build, "_compiled", {})
    assert native_build.compile_all(("linux64",)) == {"linux64": b"binary of linux64"}
    native_build._compiled.clear()
    assert native_build.compile_all(("linux64",)) and len(compiled) == 1  # recorded: reused
    native_build._compiled.clear()
    (tmp_path / "native" / "h" / "linux64" / native_build.binary_name("linux64")).write_bytes(b"planted")
    with caplog.at_level(logging.WARNING, logger="pneumaroll.cache"):
        assert native_build.compile_all(("linux64",)) == {"linux64": b"binary of linux64"}
    assert len(compiled) == 2
    assert [r.name for r in caplog.records].count("pneumaroll.cache") == 1
