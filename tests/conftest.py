"""Shared fixtures: the FMUs, built once per session when missing or stale, and the test FMUs
of ``tests/data`` that stand in for third-party pneumatic FMUs."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
TEST_FMU_SOURCES = Path(__file__).resolve().parent / "data"
TEST_FMU_BASE = TEST_FMU_SOURCES / "pneumaroll_test_linear_pneumatics.py"
"""The base every test FMU script subclasses, bundled into each test FMU."""


@pytest.fixture(scope="session")
def fmus():
    """``{name: path}`` of the FMUs in ``build/fmus`` (rebuilt if older than the
    sources); set ``PNEUMAROLL_FMU_DIR`` to use another folder."""
    from pneumaroll.fmus.builder.build import FMUS, build_all, is_stale

    out = Path(os.environ.get("PNEUMAROLL_FMU_DIR", REPO / "build" / "fmus"))
    if is_stale(out):
        return {name: Path(p) for name, p in build_all(out).items()}
    return {name: out / f"{name}.fmu" for name in FMUS}


@pytest.fixture(scope="session")
def python_fmus(tmp_path_factory):
    """``{name: path}`` of the Python-runtime FMUs (FMI 2.0; ``build-fmus --runtime python``):
    for the tests of what only they hold (the bundled physics, the binary's Python bridge,
    pythonfmu's own binary in place of ours)."""
    from pneumaroll.fmus.builder.build import build_all

    out = tmp_path_factory.mktemp("python_fmus")
    return {name: Path(p) for name, p in build_all(out, runtime="python").items()}


@pytest.fixture(scope="session")
def python_fmus3(tmp_path_factory):
    """``{name: path}`` of the Python-runtime FMI 3.0 FMUs (``build-fmus --runtime python
    --fmi-version 3``), for the FMI 3.0 tests of what only they hold (the Python slave's state
    document, its calls' words)."""
    from pneumaroll.fmus.builder.build import build_all

    out = tmp_path_factory.mktemp("python_fmus3")
    return {name: Path(p) for name, p in build_all(out, fmi_version=3, runtime="python").items()}


@pytest.fixture(scope="session")
def third_party_fmu(tmp_path_factory):
    """``third_party_fmu(kind)``: the path of the test FMU built from
    ``tests/data/pneumaroll_test_<kind>_pneumatics.py`` (``"failing"``, ``"hanging"``) and its
    base, built once per session."""
    built = {}

    def fmu(kind):
        if kind not in built:
            script = TEST_FMU_SOURCES / f"pneumaroll_test_{kind}_pneumatics.py"
            out = tmp_path_factory.mktemp(script.stem)
            proc = subprocess.run([sys.executable, "-m", "pythonfmu", "build", "-f", str(script),
                                   str(TEST_FMU_BASE), "-d", str(out)],
                                  capture_output=True, text=True, timeout=300)
            assert proc.returncode == 0, proc.stderr
            built[kind] = next(out.glob("*.fmu"))
        return built[kind]

    return fmu


@pytest.fixture(autouse=True)
def no_process_outlives_its_test(monkeypatch):
    """Every process a test starts (``subprocess``, directly or through the code it calls) runs
    in a process group of its own, and that group is killed when the test ends, passed, failed
    or timed out: a compiler, a dask worker or a CLI run never keeps running after its test.
    A process that asked for a group or session of its own gets one still (and is ended too)."""
    started = []
    original = subprocess.Popen.__init__

    def start(self, *args, **kwargs):
        if not kwargs.get("start_new_session") and kwargs.get("process_group") is None:
            kwargs["start_new_session"] = True
        original(self, *args, **kwargs)
        started.append(self)

    monkeypatch.setattr(subprocess.Popen, "__init__", start)
    yield
    monkeypatch.undo()
    for proc in started:
        group = proc.pid  # the group of a session or group leader has its pid
        try:
            os.killpg(group, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
        if proc.returncode is None:
            proc.wait()


EXAMPLE_LAYOUT = Path(__file__).resolve().parent.parent / "examples" / "layouts" / "balanced_aux.toml"
"""The layout file shipped as an example (docs/cli.md, "Layout files")."""


@pytest.fixture(scope="session")
def layout_fmu_dir(fmus, tmp_path_factory):
    """A folder with the built FMUs and the example layout file's pneumatic FMU (a run's
    ``fmu_dir``)."""
    import shutil
    from pneumaroll.fmus.builder.layout_fmu import build_layout_fmu
    from pneumaroll.orchestrator.inputs.layout_files import read_layout
    folder = tmp_path_factory.mktemp("layout-fmus")
    for path in fmus.values():
        shutil.copyfile(path, folder / Path(path).name)
    build_layout_fmu(read_layout(EXAMPLE_LAYOUT), folder)
    return folder


NATIVE_ALL = ("TruckMultibody", "PneumaticSuspensionOE", "PneumaticSuspensionBalanced")
"""The FMUs whose native model the host, thread and Wine tests run: the truck and the pneumatics."""


@pytest.fixture(scope="session")
def native_all_fmus(fmus):
    """``{file stem: path}`` of the truck and the OE and balanced pneumatics of the built set
    (native by default), FMI 2.0 (``PneumaticSuspensionOE``) and FMI 3.0
    (``PneumaticSuspensionOE_fmi3``): the FMUs that need no Python anywhere."""
    from pneumaroll.fmus.builder.build import build_all, fmu_file_name, is_stale
    folder = Path(fmus["TruckMultibody"]).parent
    if is_stale(folder, fmi_version=3):
        build_all(folder, fmi_version=3)
    return {Path(fmu_file_name(name, version)).stem: folder / fmu_file_name(name, version)
            for version in (2, 3) for name in NATIVE_ALL}


@pytest.fixture(scope="session")
def scenario_player_fmus():
    """``{FMI version: path}`` of the native ScenarioPlayer playing test_native_scenario's
    scenario of every kind of signal (sine, half-sine bump, tilt table, tables, sums), in
    ``build/fmus-scenario-player`` (rebuilt when older than the sources)."""
    import json
    from pneumaroll.fmus.builder.build import build_fmu, fmu_file_name, source_files
    from pneumaroll.fmus.runtime.scenario_slave import SCENARIO_FILE
    import test_native_scenario
    from test_native_scenario import SIGNALS, scenario_document
    out = REPO / "build" / "fmus-scenario-player"
    newest = max(p.stat().st_mtime for p in [*source_files(), Path(test_native_scenario.__file__)])
    resources = {SCENARIO_FILE: json.dumps(scenario_document(SIGNALS)).encode()}
    built = {}
    for version in (2, 3):
        path = out / fmu_file_name("ScenarioPlayer", version)
        if not path.is_file() or path.stat().st_mtime < newest:
            build_fmu("ScenarioPlayer", out, resources=resources, fmi_version=version)
        built[version] = path
    return built
