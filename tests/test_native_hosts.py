"""The hosts of docs/hosts.md run the native FMUs (the truck and the OE and balanced pneumatics,
``--runtime native-all``; the bare C hosts the yaw plane and a scenario player too) with no
Python anywhere: each host that is not itself Python runs in
an environment that names no interpreter and has no ``PATH`` (the bare C hosts of FMI 2.0 and
3.0, fmusim, Ecos's command-line tool, an fmucontainer pair in the C host), and the dynamic
loader's own record of every object it maps (``LD_DEBUG=files``) holds the FMU's binary and no
libpython. In the Python hosts (fmpy, libcosimpy) the native binaries need only libc and libm
and put no module into the host's interpreter."""
from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description

from pneumaroll import CORNERS
from pneumaroll.fmus.builder.build import fmu_file_name

from fmu_host import Instance
from fmusim_host import fmusim_binary, run_fmusim
from test_fmi3 import fmus3  # noqa: F401  (a fixture)
from test_native_threads import thread_host  # noqa: F401  (a fixture)
from test_wine import HOST_SOURCE as C_HOST_SOURCE, _host_arguments, _rows, STEPS, H

NAMES = ("TruckMultibody", "PneumaticSuspensionOE", "PneumaticSuspensionBalanced")
BINARY_FOLDERS = {2: "linux64", 3: "x86_64-linux"}
LOADED = re.compile(r"file=(\S+) \[\d+\];\s+(?:needed|dynamically loaded) by")


def _fmu(native_all_fmus, name, version):
    return native_all_fmus[Path(fmu_file_name(name, version)).stem]


def _traced_env(tmp_path, **extra):
    """An environment with nothing but the dynamic loader's record of the objects it maps,
    written to files under ``tmp_path`` (``LD_DEBUG_OUTPUT``: not mixed into the output)."""
    record = tmp_path / "loader"
    record.mkdir(exist_ok=True)
    return {"LD_DEBUG": "files", "LD_DEBUG_OUTPUT": str(record / "run"), **extra}


def _loaded_objects(tmp_path):
    """Every object the traced processes under ``tmp_path`` mapped, by the name they asked for."""
    found = set()
    for path in (tmp_path / "loader").glob("run.*"):
        found.update(LOADED.findall(path.read_text(errors="replace")))
    return found


def _assert_python_free(tmp_path, binaries):
    objects = _loaded_objects(tmp_path)
    names = {Path(o).name for o in objects}
    assert set(binaries) <= names, (binaries, sorted(names))  # the record is the FMUs' run
    assert not [o for o in objects if "python" in o.lower()], sorted(objects)


# ------------------------------------------------------------------ the bare C hosts

@pytest.fixture(scope="module")
def c_host(tmp_path_factory):
    """``tests/native/win_host.c`` (an FMI 2.0 / 3.0 host) compiled for linux64."""
    from pneumaroll.fmus.builder.native_build import NATIVE_DIR, compiler, fmi_headers
    exe = tmp_path_factory.mktemp("c_host") / "host"
    proc = subprocess.run(compiler() + ["-target", "x86_64-linux-gnu", "-O2", "-std=c11", "-Wall",
                                        "-Werror", "-I", str(fmi_headers()), "-I", str(NATIVE_DIR / "fmi3"),
                                        "-o", str(exe), str(C_HOST_SOURCE), "-ldl"],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return exe


def _c_host_rows(c_host, fmu, version, tmp_path):
    folder = tmp_path / f"fmi{version}"
    with zipfile.ZipFile(fmu) as archive:
        archive.extractall(folder)
    (folder / "resources").mkdir(exist_ok=True)
    name = read_model_description(str(fmu)).coSimulation.modelIdentifier
    binary = folder / "binaries" / BINARY_FOLDERS[version] / f"{name}.so"
    where = (folder / "resources").as_uri() if version == 2 else str(folder / "resources") + "/"
    token, inputs, outputs, _ = _host_arguments(fmu, version)
    proc = subprocess.run([str(c_host), str(version), str(binary), where, token, str(STEPS), repr(H),
                           inputs, outputs], capture_output=True, text=True, timeout=300,
                          env=_traced_env(tmp_path))
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    return [[float(x) for x in row] for row in _rows(proc.stdout.splitlines(), "step")], binary.name


def _fmpy_rows(fmu, start):
    inst = Instance(fmu, "fmpy", start=start)
    names = [v.name for v in inst.md.modelVariables if v.causality == "output"]
    if "a_y" in inst.vr and inst.vars["a_y"].causality == "input":  # the truck: the C host's choice
        from test_wine import OUTPUTS
        names = [n for n in OUTPUTS if n in inst.vr]
    rows = []
    for _ in range(STEPS):
        inst.step(H)
        rows.append(inst.get(names))
    inst.free()
    return rows


def _held(name, fmu):
    """The inputs the C host holds (test_wine's choice), as fmpy start values."""
    from test_wine import A_Y, SPEED, STEER, STROKES
    if name == "YawPlane":  # its tire loads held at their starts
        return {"steer": STEER, "speed": SPEED}
    if name == "ScenarioPlayer":  # no inputs
        return {}
    if name == "TruckMultibody":
        md = read_model_description(str(fmu))
        start = {v.name: float(v.start) for v in md.modelVariables if v.name in ("F_ml", "F_mr", "F_rl", "F_rr")}
        return {**start, "a_y": A_Y}
    return {f"x_{c}": x for c, x in zip(CORNERS, STROKES)}


@pytest.mark.parametrize("name", NAMES)
def test_the_bare_c_hosts_run_the_native_fmus_with_no_python(native_all_fmus, c_host, tmp_path, name):
    """FMI 2.0 and 3.0, 1000 steps: every output of every step is fmpy's to the bit (FMI 3.0's
    arrays hold the FMI 2.0 scalars in the same order)."""
    two, binary = _c_host_rows(c_host, _fmu(native_all_fmus, name, 2), 2, tmp_path)
    three, _ = _c_host_rows(c_host, _fmu(native_all_fmus, name, 3), 3, tmp_path)
    fmu2 = _fmu(native_all_fmus, name, 2)
    assert two == _fmpy_rows(fmu2, _held(name, fmu2))
    assert three == two
    _assert_python_free(tmp_path, {binary})


@pytest.mark.parametrize("name", ["YawPlane", "ScenarioPlayer"])
def test_the_bare_c_hosts_run_the_yaw_plane_and_a_scenario_player_with_no_python(
        fmus, fmus3, scenario_player_fmus, c_host, tmp_path, name):  # noqa: F811  (fixtures)
    """The default build's yaw plane under a held step steer, and a scenario player of every
    kind of signal (sine, half-sine bump, tilt table, tables): FMI 2.0 and 3.0, 1000 steps,
    every output of every step fmpy's to the bit."""
    if name == "ScenarioPlayer":
        fmu = scenario_player_fmus
    else:
        fmu = {version: Path(fmus[name]).with_name(fmu_file_name(name, version)) for version in (2, 3)}
    two, binary = _c_host_rows(c_host, fmu[2], 2, tmp_path)
    three, _ = _c_host_rows(c_host, fmu[3], 3, tmp_path)
    assert two == _fmpy_rows(fmu[2], _held(name, fmu[2]))
    assert three == two
    assert np.count_nonzero(np.array(two).any(axis=0)) >= 5  # the outputs move
    _assert_python_free(tmp_path, {binary})


# --------------------------------------------------------------------------- fmusim

@pytest.mark.parametrize("version", [2, 3])
def test_fmusim_runs_the_native_fmus_with_no_python(native_all_fmus, tmp_path, version):
    """Reference-FMUs' fmusim, skipped where its sources are not named (tests/fmusim_host.py):
    the truck at a_y = -1.5 m/s2 and each pneumatic FMU under held strokes, 1 s, equal to fmpy's
    run of the same FMU to the 16 digits fmusim writes."""
    from fmpy import simulate_fmu
    exe, why = fmusim_binary()
    if exe is None:
        pytest.skip(why)
    strokes = [0.02, -0.02, 0.02, -0.02]
    for name in NAMES:
        fmu = _fmu(native_all_fmus, name, version)
        if name == "TruckMultibody":
            start, outputs = {"a_y": -1.5}, ["roll"]
        elif version == 3:
            start, outputs = {"x": strokes}, ["F"]
        else:
            start, outputs = dict(zip((f"x_{c}" for c in CORNERS), strokes)), [f"F_{c}" for c in CORNERS]
        got = run_fmusim(exe, fmu, tmp_path / f"{name}.csv", 1.0, 1e-3, start=start, outputs=outputs,
                         env=_traced_env(tmp_path))
        ref = simulate_fmu(str(fmu), start_values=start, output=outputs, stop_time=1.0, output_interval=1e-3)
        for column in outputs:
            np.testing.assert_allclose(got[column], ref[column], rtol=1e-14, err_msg=f"{name} {column}")
    _assert_python_free(tmp_path, {f"{name}.so" for name in NAMES})


# ---------------------------------------------------------------------------- Ecos

@pytest.mark.parametrize("name", NAMES)
def test_ecos_command_line_tool_runs_the_native_fmus_with_no_python(native_all_fmus, name, tmp_path):
    """Ecos's ``ecos`` (a C++ program) with its own library path only: 100 steps, its last row
    fmpy's outputs to the digits it prints."""
    from test_native_binary import _ecos_cli, ecos_matches_fmpy
    exe, env = _ecos_cli(tmp_path)
    ecos_matches_fmpy(exe, _traced_env(tmp_path, **env), _fmu(native_all_fmus, name, 2), tmp_path)
    _assert_python_free(tmp_path, {f"{name}.so"})


# ------------------------------------------------------------------- fmucontainer

def test_an_fmucontainer_pair_runs_in_the_c_host_with_no_python(native_all_fmus, thread_host,  # noqa: F811
                                                                 tmp_path):
    """fmu-manipulation-toolbox's container of the native truck and balanced pneumatics (its
    runtime is C) stepped by the pthread C host of tests/native/thread_host.c: its roll after
    0.5 s is fmpy's run of the same container to the bit, and the container's runtime and both
    FMUs' binaries were loaded without any libpython."""
    fmucontainer = shutil.which("fmucontainer", path=str(Path(sys.executable).parent))
    if fmucontainer is None:
        pytest.skip("fmu-manipulation-toolbox is not installed")
    from fmpy import simulate_fmu
    from test_native_binary import container_pair_rows
    rows = container_pair_rows()
    for name in ("TruckMultibody", "PneumaticSuspensionBalanced"):
        shutil.copy(native_all_fmus[name], tmp_path)
    (tmp_path / "pair.csv").write_text("\n".join(rows) + "\n")
    proc = subprocess.run([fmucontainer, "-container", "pair.csv:0.001", "-no-auto-input",
                           "-no-auto-output"], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0 and (tmp_path / "pair.fmu").is_file(), proc.stdout + proc.stderr
    expected = simulate_fmu(str(tmp_path / "pair.fmu"), stop_time=0.5, step_size=1e-3,
                            start_values={"a_y": -1.5}, output=["roll"])["roll"]
    folder = tmp_path / "pair"
    with zipfile.ZipFile(tmp_path / "pair.fmu") as archive:
        archive.extractall(folder)
    md = read_model_description(str(tmp_path / "pair.fmu"))
    vrs = {v.name: v.valueReference for v in md.modelVariables}
    binary = folder / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
    jobs = tmp_path / "jobs.txt"
    jobs.write_text("\t".join([str(binary), (folder / "resources").as_uri(), md.guid,
                               f"{vrs['a_y']}=-1.5", str(vrs["roll"])]) + "\n")
    proc = subprocess.run([str(thread_host), str(jobs), "500", "0.001", "sequential"], capture_output=True,
                          text=True, timeout=300, env=_traced_env(tmp_path))
    assert proc.returncode == 0, proc.stdout[-2000:]
    roll = float(next(line for line in proc.stdout.splitlines() if line.startswith("instance 0:")).split()[3])
    assert roll == expected[-1] and roll < -1e-3  # the body rolls: the coupling works
    _assert_python_free(tmp_path, {binary.name, "TruckMultibody.so", "PneumaticSuspensionBalanced.so"})


# ------------------------------------------------------------- the Python hosts

PYTHON_HOST_SCRIPT = """
import json, sys
sys.path.insert(0, sys.argv[1])
before = set(sys.modules)
from fmu_host import Instance, coupled_run
from libcosim_host import libcosim_roll
truck, pneumatics, a_y = sys.argv[2], sys.argv[3], float(sys.argv[4])
hosts_modules = set(sys.modules)
cosim = libcosim_roll(truck, pneumatics, 1e-3, 500, a_y)
t, p = Instance(truck, "truck", start={"a_y": a_y}), Instance(pneumatics, "pneu")
fmpy = coupled_run(t, p, 500, 1e-3)["roll"]
t.free(); p.free()
print(json.dumps({"libcosim": cosim, "fmpy": list(fmpy),
                  "fmu_modules": sorted(set(sys.modules) - hosts_modules)}))
"""


def _python_hosts_run(truck, pneumatics, tmp_path):
    script = tmp_path / "python_hosts.py"
    script.write_text(textwrap.dedent(PYTHON_HOST_SCRIPT))
    proc = subprocess.run([sys.executable, str(script), str(Path(__file__).parent), str(truck),
                           str(pneumatics), "-1.4709975"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    run = json.loads(proc.stdout.strip().splitlines()[-1])
    run["fmu_modules"] = [m for m in run["fmu_modules"] if m.startswith("pneumaroll")]
    return run


def test_libcosim_and_fmpy_run_the_native_pair_and_the_binaries_need_no_python(native_all_fmus,
                                                                              python_fmus,
                                                                              tmp_path):
    """The Python hosts: libcosim (libcosimpy) and fmpy couple the native truck and balanced
    pneumatics to the same roll (within 1e-9 rad); running them imports no module into the host's interpreter
    (the Python-runtime pneumatics import their bridge and physics), and each native binary's
    dynamic section needs libc and libm alone."""
    run = _python_hosts_run(native_all_fmus["TruckMultibody"],
                            native_all_fmus["PneumaticSuspensionBalanced"], tmp_path)
    # libcosim's own exchange rounds otherwise in the last bits (test_fmu_hosts.py: the same bound)
    assert max(abs(a - b) for a, b in zip(run["libcosim"], run["fmpy"])) < 1e-9
    assert len(run["libcosim"]) == 500 and min(run["fmpy"]) < -0.01
    assert run["fmu_modules"] == []
    python_runtime = _python_hosts_run(native_all_fmus["TruckMultibody"],
                                       python_fmus["PneumaticSuspensionBalanced"], tmp_path)
    assert python_runtime["fmu_modules"] and python_runtime["fmpy"] == run["fmpy"]
    for stem, fmu in native_all_fmus.items():
        with zipfile.ZipFile(fmu) as archive:
            for member in archive.namelist():
                if member.endswith(".so"):
                    needed = _needed(archive.read(member), tmp_path / "binary.so")
                    assert needed <= {"libc.so.6", "libm.so.6"}, (stem, member, needed)


def _needed(data, path):
    """The DT_NEEDED entries of an ELF shared object (``readelf -d``)."""
    path.write_bytes(data)
    readelf = shutil.which("readelf")
    if readelf is None:
        pytest.skip("readelf (binutils) is not installed")
    out = subprocess.run([readelf, "-d", str(path)], capture_output=True, text=True, check=True).stdout
    return set(re.findall(r"\(NEEDED\)\s+Shared library: \[([^\]]+)\]", out))


# ---------------------------------------------------------------------- SSP packages

def test_an_ssp_package_of_the_native_fmus_runs_in_ecos_loading_python_only_for_an_fmu_that_needs_it(
        native_all_fmus, tmp_path):
    """``export-ssp`` from the native FMUs (cornering, balanced): the package's truck and
    pneumatics need no execution tool, Ecos's command-line tool runs it with its own library
    path only, its roll is the pneumaroll master's on the package to the 6 decimals of its CSV,
    and a libpython is mapped exactly when an FMU of the package needs one (the scenario
    player, a Python-runtime FMU)."""
    import io
    from pneumaroll.orchestrator.ssp.execute import run_package
    from pneumaroll.orchestrator.ssp.export import export_ssp
    from test_native_binary import _ecos_cli
    stop = 3.0  # past the balanced layout's peak roll (2.64 s)
    path = export_ssp("cornering", "balanced", tmp_path / "cornering_balanced.ssp",
                      fmu_dir=Path(native_all_fmus["TruckMultibody"]).parent)
    needs = {}
    with zipfile.ZipFile(path) as package:
        for member in package.namelist():
            if member.endswith(".fmu"):
                with zipfile.ZipFile(io.BytesIO(package.read(member))) as fmu:
                    needs[Path(member).stem] = 'needsExecutionTool="true"' in fmu.read("modelDescription.xml").decode()
    assert not needs["TruckMultibody"] and not needs["PneumaticSuspensionBalanced"]
    exe, env = _ecos_cli(tmp_path)
    proc = subprocess.run([str(exe), "simulate", "--path", str(path), "--stopTime", repr(stop),
                           "--stepSize", "0.001", "--parameterSet", "pneumaroll", "--logLevel", "warn"],
                          capture_output=True, text=True, timeout=300, cwd=tmp_path,
                          env=_traced_env(tmp_path, **env))
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    lines = (tmp_path / "cornering_balanced.csv").read_text().strip().splitlines()
    header = [h.strip() for h in lines[0].split(",")]
    table = np.array([[float(x) for x in line.split(",")] for line in lines[1:]])
    roll = dict(zip(np.rint(table[:, header.index("time")] / 1e-3).astype(int),
                    table[:, header.index("truck::roll[REAL]")]))
    master = run_package(path, exchange="standard", stop_time=stop)
    assert master.success, master.message
    theirs = np.array([roll[int(round(t / 1e-3))] for t in master["time"]])
    assert np.max(np.abs(theirs - master["truck.roll"])) <= 0.5e-6 + 1e-12
    assert np.max(np.abs(theirs)) > 0.02
    objects = _loaded_objects(tmp_path)
    assert {"TruckMultibody.so", "PneumaticSuspensionBalanced.so"} <= {Path(o).name for o in objects}
    assert any("python" in o.lower() for o in objects) == any(needs.values()), sorted(objects)


@pytest.fixture(scope="module")
def native_layout_fmu(tmp_path_factory):
    """The example layout file's pneumatic FMU (FMI 2.0) built native."""
    from pneumaroll.fmus.builder.layout_fmu import build_layout_fmu
    from pneumaroll.orchestrator.inputs.layout_files import read_layout
    from conftest import EXAMPLE_LAYOUT
    return build_layout_fmu(read_layout(EXAMPLE_LAYOUT), tmp_path_factory.mktemp("layout"),
                            runtime="native-all")


@pytest.mark.slow  # the layout's native FMU is built for it: about 15 s of CPU
def test_the_bare_c_host_runs_a_layout_files_native_fmu_with_no_python(native_layout_fmu, c_host,
                                                                       tmp_path):
    """The example layout file (a balanced layout with an auxiliary volume) built native: the
    C host's outputs are fmpy's to the bit, with no libpython mapped."""
    rows, binary = _c_host_rows(c_host, native_layout_fmu, 2, tmp_path)
    assert rows == _fmpy_rows(native_layout_fmu, _held("layout", native_layout_fmu))
    assert 'needsExecutionTool="false"' in zipfile.ZipFile(native_layout_fmu).read("modelDescription.xml").decode()
    _assert_python_free(tmp_path, {binary})
