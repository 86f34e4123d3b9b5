"""The FMUs' own FMI 2.0 binary (fmus/native): no host crash, call errors, the state machine,
a C host without Python, threads, and the win64 DLL's exports."""
from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
import time
import zipfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
from fmpy.fmi1 import FMICallException

from pneumaroll import CORNERS

from fmu_host import Instance, unpacked
from test_wine import wine  # noqa: F401  (a fixture)

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
ALL = ["TruckMultibody", "PneumaticSuspensionOE", "PneumaticSuspensionBalanced"]
FMI2_CS_FUNCTIONS = """fmi2GetTypesPlatform fmi2GetVersion fmi2SetDebugLogging fmi2Instantiate
    fmi2FreeInstance fmi2SetupExperiment fmi2EnterInitializationMode fmi2ExitInitializationMode
    fmi2Terminate fmi2Reset fmi2GetReal fmi2GetInteger fmi2GetBoolean fmi2GetString fmi2SetReal
    fmi2SetInteger fmi2SetBoolean fmi2SetString fmi2GetFMUstate fmi2SetFMUstate fmi2FreeFMUstate
    fmi2SerializedFMUstateSize fmi2SerializeFMUstate fmi2DeSerializeFMUstate
    fmi2GetDirectionalDerivative fmi2SetRealInputDerivatives fmi2GetRealOutputDerivatives
    fmi2DoStep fmi2CancelStep fmi2GetStatus fmi2GetRealStatus fmi2GetIntegerStatus
    fmi2GetBooleanStatus fmi2GetStringStatus""".split()
"""The functions FMI 2.0 requires of a Co-Simulation FMU."""

EXIT_RUNS = int(os.environ.get("PNEUMAROLL_EXIT_RUNS", "4"))
"""Runs of the plain script per FMU (set PNEUMAROLL_EXIT_RUNS=100 for the full measurement)."""


def status(call, *args, **kwargs):
    """The FMI status name of an fmpy call ("ok" when it did not raise)."""
    try:
        call(*args, **kwargs)
    except FMICallException as exc:
        return str(exc).rsplit("(", 1)[1].rstrip(").")
    return "ok"


def errors(inst):
    """Messages the instance logged with status error, emptied."""
    found = [msg for level, msg in inst.messages if level == 3]
    inst.messages.clear()
    return found


# ------------------------------------------------------------------ no crash at exit

@pytest.mark.parametrize("name", ALL)
def test_plain_fmpy_script_never_aborts(fmus, name):
    """The sequence after which pythonfmu 0.7.0's binary was seen to abort at process exit
    (a use-after-free in its interpreter finalisation): every run exits with status 0."""
    def one(_):
        return subprocess.run([sys.executable, str(HERE / "native_probe.py"), str(fmus[name])],
                              capture_output=True, text=True, timeout=120)
    with ThreadPoolExecutor(max_workers=2) as pool:
        runs = list(pool.map(one, range(EXIT_RUNS)))
    failed = [(p.returncode, p.stderr[-300:]) for p in runs if p.returncode != 0]
    assert not failed, f"{len(failed)} of {EXIT_RUNS} runs failed: {failed[0]}"
    assert len({p.stdout for p in runs}) == 1  # and all gave the same outputs


# ------------------------------------------------------------------------ call errors

def test_call_errors_return_error_with_reason_and_free_cleanly(fmus):
    inst = Instance(fmus["PneumaticSuspensionOE"], "calls")
    vr = inst.vr
    inst.step(1e-3)
    before = inst.get(["F_ml", "m_total"])
    cases = [
        (lambda: inst.fmu.setReal([vr["F_ml"]], [1.0]), ["fmi2SetReal", "F_ml", "output"]),
        (lambda: inst.fmu.getReal([99999]), ["fmi2GetReal", "99999"]),
        (lambda: inst.fmu.getReal([vr["transport_delay"]]), ["fmi2GetReal", "transport_delay", "Boolean"]),
        (lambda: inst.fmu.getBoolean([vr["V0"]]), ["fmi2GetBoolean", "V0", "Real"]),
        (lambda: inst.fmu.setReal([vr["V0"]], [0.02]), ["fmi2SetReal", "V0", "fixed"]),
        (lambda: inst.fmu.getInteger([vr["x_ml"]]), ["fmi2GetInteger", "x_ml"]),
    ]
    for call, words in cases:
        assert status(call) == "error"
        logged = errors(inst)
        assert len(logged) == 1 and all(w in logged[0] for w in words), logged
    # Nothing changed: the instance steps on exactly like an untouched one.
    reference = Instance(fmus["PneumaticSuspensionOE"], "reference")
    reference.step(1e-3)
    assert reference.get(["F_ml", "m_total"]) == before
    for k in range(5):
        inst.step(1e-3)
        reference.step(1e-3)
    assert inst.get(["F_ml", "m_total"]) == reference.get(["F_ml", "m_total"])
    inst.free()
    reference.free()


def test_wrong_guid_or_resource_location_fails_instantiation_with_reason(fmus):
    from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, defaultCallbacks
    md, folder = unpacked(fmus["TruckMultibody"])
    messages = []
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(lambda env, name, st, cat, msg: messages.append(msg.decode()))
    callbacks.allocateMemory = defaultCallbacks.allocateMemory
    callbacks.freeMemory = defaultCallbacks.freeMemory
    fmu = FMU2Slave(guid="{00000000-0000-0000-0000-000000000000}", unzipDirectory=folder,
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="wrong")
    with pytest.raises(Exception, match="instantiate"):
        fmu.instantiate(callbacks=callbacks)
    assert any("GUID" in m and md.guid in m for m in messages), messages


def test_python_exception_is_an_error_not_fatal_and_free_is_safe(python_fmus):
    inst = Instance(python_fmus["PneumaticSuspensionOE"], "raising", initialise=False)
    inst.fmu.setupExperiment(startTime=0.0)
    inst.fmu.enterInitializationMode()
    inst.fmu.setReal([inst.vr["V0"]], [-1.0])
    assert status(inst.fmu.exitInitializationMode) == "error"
    logged = errors(inst)
    assert "V0 must be > 0" in logged[0]  # the slave's own reason comes first
    assert any("fmi2ExitInitializationMode failed" in m and "Traceback" in m for m in logged)
    # In the error state only reset, FMU-state restore and free are allowed.
    assert status(inst.fmu.doStep, currentCommunicationPoint=0.0, communicationStepSize=1e-3) == "error"
    assert "state error" in errors(inst)[0]
    inst.fmu.reset()  # back to instantiated with the default parameters
    inst.initialise()
    inst.step(1e-3)
    inst.free()
    broken = Instance(python_fmus["TruckMultibody"], "freed-after-error", initialise=False)
    broken.fmu.setupExperiment(startTime=0.0)
    broken.fmu.enterInitializationMode()
    broken.fmu.setReal([broken.vr["m"]], [-1.0])
    assert status(broken.fmu.exitInitializationMode) == "error"
    broken.fmu.freeInstance()  # freeing right after the error: no crash


# ---------------------------------------------------------------------- state machine

def _fresh(fmus, name="machine"):
    inst = Instance(fmus["TruckMultibody"], name, initialise=False)
    return inst, [inst.vr["a_y"]], [inst.vr["roll"], inst.vr["x_ml"]]


def _steps(inst, n, a_y, t0=0.0):
    for k in range(n):
        inst.fmu.setReal([inst.vr["a_y"]], [a_y])
        inst.fmu.doStep(currentCommunicationPoint=t0 + k * 1e-3, communicationStepSize=1e-3)


def test_calls_out_of_state_are_refused_and_change_nothing(fmus):
    inst, ay, out = _fresh(fmus)
    do_step = dict(currentCommunicationPoint=0.0, communicationStepSize=1e-3)
    assert status(inst.fmu.doStep, **do_step) == "error"  # before initialisation
    assert "fmi2DoStep: not allowed in state instantiated" in errors(inst)[0]
    assert status(inst.fmu.getReal, out) == "error"
    assert "state instantiated" in errors(inst)[0]
    assert status(inst.fmu.exitInitializationMode) == "error"
    assert "fmi2ExitInitializationMode: not allowed in state instantiated" in errors(inst)[0]
    inst.fmu.setupExperiment(startTime=0.0)
    inst.fmu.enterInitializationMode()
    assert status(inst.fmu.doStep, **do_step) == "error"  # in initialisation mode
    assert "state initializationMode" in errors(inst)[0]
    assert status(inst.fmu.setupExperiment, startTime=0.0) == "error"
    assert status(inst.fmu.terminate) == "error"
    errors(inst)
    inst.fmu.exitInitializationMode()
    _steps(inst, 50, -1.5)
    got = inst.fmu.getReal(out)
    inst.fmu.terminate()
    assert status(inst.fmu.doStep, currentCommunicationPoint=0.05, communicationStepSize=1e-3) == "error"
    assert "state terminated" in errors(inst)[0]
    assert status(inst.fmu.setReal, ay, [0.0]) == "error"
    assert inst.fmu.getReal(out) == got  # outputs may still be read after fmi2Terminate
    inst.fmu.freeInstance()
    reference, _, _ = _fresh(fmus, "reference")
    reference.initialise()
    _steps(reference, 50, -1.5)
    assert reference.fmu.getReal(out) == got  # the refused calls left no trace
    reference.free()


@pytest.mark.parametrize("t, h", [(0.0, -1e-3), (0.0, 0.0), (0.0, math.nan), (0.0, math.inf),
                                  (math.nan, 1e-3), (math.inf, 1e-3), (-math.inf, 1e-3)])
def test_bad_step_or_communication_point_is_refused(fmus, t, h):
    inst, _, out = _fresh(fmus)
    inst.initialise()
    _steps(inst, 10, -1.5)
    before = inst.fmu.getReal(out)
    assert status(inst.fmu.doStep, currentCommunicationPoint=t, communicationStepSize=h) == "error"
    assert "fmi2DoStep" in errors(inst)[0]
    assert inst.fmu.getReal(out) == before
    assert inst.fmu.getRealStatus(2) == pytest.approx(0.01)  # fmi2LastSuccessfulTime
    _steps(inst, 1, -1.5, t0=0.01)  # still usable
    inst.free()


def discards(inst):
    """Messages the instance logged with status discard, emptied."""
    found = [msg for level, msg in inst.messages if level == 2]
    inst.messages.clear()
    return found


def test_status_queries_answer_two_kinds_and_discard_the_rest_with_reason(fmus):
    from ctypes import byref, c_double
    inst = Instance(fmus["TruckMultibody"], "status")
    inst.step(1e-3)
    inst.step(1e-3)
    fmu = inst.fmu
    assert fmu.getRealStatus(2) == pytest.approx(2e-3)  # fmi2LastSuccessfulTime
    assert fmu.getBooleanStatus(3) is False  # fmi2Terminated: the slave never asks to end
    inst.messages.clear()
    refused = [(fmu.getStatus, 0, "fmi2GetStatus", "never run asynchronously"),
               (fmu.getIntegerStatus, 2, "fmi2GetIntegerStatus", ""),
               (fmu.getStringStatus, 1, "fmi2GetStringStatus", ""),
               (fmu.getRealStatus, 3, "fmi2GetRealStatus", ""),
               (fmu.getBooleanStatus, 2, "fmi2GetBooleanStatus", "")]
    for call, kind, function, why in refused:
        assert status(call, kind) == "discard", function
        logged = discards(inst)
        assert logged == [f"{function}: status kind {kind} is not provided"
                          + (f" (steps {why})" if why else "")], logged
    # A NULL value pointer is a call error, named as such; a good call still answers after it.
    assert status(fmu.fmi2GetRealStatus, fmu.component, 2, None) == "error"
    assert errors(inst) == ["fmi2GetRealStatus: NULL value pointer"]
    value = c_double(0.0)
    fmu.fmi2GetRealStatus(fmu.component, 2, byref(value))
    assert value.value == pytest.approx(2e-3)
    inst.free()


def test_serializing_a_state_into_a_short_buffer_is_refused_with_reason(fmus):
    from ctypes import byref, c_size_t, create_string_buffer
    inst = Instance(fmus["PneumaticSuspensionOE"], "serialize")
    inst.step(1e-3)
    fmu = inst.fmu
    state = fmu.getFMUstate()
    size = c_size_t()
    fmu.fmi2SerializedFMUstateSize(fmu.component, state, byref(size))
    n = size.value
    short = create_string_buffer(n - 1)
    assert status(fmu.fmi2SerializeFMUstate, fmu.component, state, short, n - 1) == "error"
    assert errors(inst) == [f"fmi2SerializeFMUstate: buffer of {n - 1} bytes, {n} needed"]
    assert status(fmu.fmi2SerializedFMUstateSize, fmu.component, state, None) == "error"
    assert status(fmu.fmi2SerializeFMUstate, fmu.component, state, None, n) == "error"
    exact = create_string_buffer(n)
    fmu.fmi2SerializeFMUstate(fmu.component, state, exact, n)
    # The bytes are the state: deserialised and restored, the instance steps on identically.
    outputs = [v.name for v in inst.md.modelVariables if v.causality == "output"]
    inst.step(1e-3)
    after = inst.get(outputs)
    restored = fmu.deSerializeFMUstate(exact.raw)
    fmu.setFMUstate(restored)
    inst.t = 1e-3
    inst.step(1e-3)
    assert inst.get(outputs) == after
    fmu.freeFMUstate(state)
    fmu.freeFMUstate(restored)
    inst.free()


@pytest.mark.parametrize("name", ["TruckMultibody", "PneumaticSuspensionOE"])
def test_fmu_state_with_nan_inside_is_refused(python_fmus, name):
    inst = Instance(python_fmus[name], "nan-state")
    inst.step(1e-3)
    state = inst.fmu.getFMUstate()
    blob = json.loads(bytes(inst.fmu.serializeFMUstate(state)))
    core = blob["core"]
    if isinstance(core, list):
        core[0] = math.nan
    else:
        first = next(k for k, v in core.items() if isinstance(v, list) and v and isinstance(v[0], float))
        core[first][0] = math.nan
    outputs = [v.name for v in inst.md.modelVariables if v.causality == "output"][:4]
    before = inst.get(outputs)
    # Refused as it is deserialised (before any fmi2SetFMUstate), with the reason logged.
    assert status(inst.fmu.deSerializeFMUstate, json.dumps(blob).encode()) == "error"
    assert "non-finite" in " ".join(errors(inst))
    assert inst.get(outputs) == before
    inst.step(1e-3)  # unchanged and still running
    inst.fmu.setFMUstate(state)  # a good state still restores
    inst.fmu.freeFMUstate(state)
    inst.free()


# --------------------------------------------------------------------------- C host

def _compile_c_host(tmp_path):
    from pneumaroll.fmus.builder.native_build import compiler, fmi_headers
    exe = tmp_path / "c_host"
    proc = subprocess.run(compiler() + ["-O1", "-I", str(fmi_headers()), "-o", str(exe),
                                        str(REPO / "fmus" / "examples" / "c_host.c"), "-ldl", "-lpthread"],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return exe


def _fmpy_roll(path, a_y):
    inst = Instance(path, "fmpy-truck", start={"a_y": a_y})
    for _ in range(1000):
        inst.step(1e-3)
    roll = inst.get(["roll"])[0]
    inst.free()
    return roll


@pytest.mark.slow
def _c_host_args(exe, fmu, folder, a_y):
    md, _ = unpacked(fmu)
    with zipfile.ZipFile(fmu) as archive:
        archive.extractall(folder)
    vrs = {v.name: v.valueReference for v in md.modelVariables}
    (folder / "resources").mkdir(exist_ok=True)  # a native FMU has none: an empty folder's URI
    return [str(exe), str(folder / "binaries" / "linux64" / "TruckMultibody.so"),
            (folder / "resources").as_uri(), md.guid, str(vrs["a_y"]), str(vrs["roll"]), repr(a_y)]


def test_c_host_without_python_in_its_environment(fmus, python_fmus, tmp_path):
    """A C program with an empty environment (no LD_PRELOAD, no PYTHONPATH, no PATH) loads the
    native truck FMU, from its main thread, from a second thread, and as two instances on two
    threads, with no Python anywhere; the roll equals fmpy's to the bit.  The Python-runtime
    truck in the same host finds its interpreter in the documented order, and without one
    fails cleanly with the reason."""
    exe = _compile_c_host(tmp_path)
    a_y = -1.5
    args = _c_host_args(exe, fmus["TruckMultibody"], tmp_path / "native", a_y)
    expected = _fmpy_roll(fmus["TruckMultibody"], a_y)
    for mode, n in (("main", 1), ("thread", 1), ("two", 2)):
        proc = subprocess.run(args + [mode], capture_output=True, text=True, timeout=300, env={})
        assert proc.returncode == 0, (mode, proc.stdout[-2000:], proc.stderr[-2000:])
        rolls = [float(line.split("=")[1].split()[0]) for line in proc.stdout.splitlines() if "roll(1 s)" in line]
        assert rolls == [expected] * n, (mode, proc.stdout)
    folder = tmp_path / "truck"
    args = _c_host_args(exe, python_fmus["TruckMultibody"], folder, a_y)
    expected = _fmpy_roll(python_fmus["TruckMultibody"], a_y)
    # Third in the search order: python3 on the PATH.
    (folder / "resources" / "pneumaroll_python.txt").write_text("/nonexistent/python3\n")
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    (bin_dir / "python3").write_text(f'#!/bin/sh\nexec "{sys.executable}" "$@"\n')
    (bin_dir / "python3").chmod(0o755)
    proc = subprocess.run(args, capture_output=True, text=True, timeout=300, env={"PATH": str(bin_dir)})
    assert proc.returncode == 0 and f"{expected!r}"[:12] in proc.stdout, proc.stdout
    # No interpreter anywhere: a logged, readable reason and a clean failure, not a crash.
    proc = subprocess.run(args, capture_output=True, text=True, timeout=300,
                          env={"PNEUMAROLL_PYTHON": str(tmp_path / "none"), "PATH": str(tmp_path)})
    assert proc.returncode == 1
    assert "no usable Python 3.10+ interpreter found" in proc.stdout and "instantiate failed" in proc.stdout
    # PNEUMAROLL_PYTHON names the interpreter explicitly.
    proc = subprocess.run(args, capture_output=True, text=True, timeout=300,
                          env={"PNEUMAROLL_PYTHON": sys.executable})
    assert proc.returncode == 0 and f"{expected!r}"[:12] in proc.stdout, proc.stdout


def _probing_host(fmus, tmp_path):
    """The C host's command line for the (Python-runtime) truck FMU unpacked with no interpreter it was built
    with: the probe then tries ``PNEUMAROLL_PYTHON`` and the ``PATH``."""
    exe = _compile_c_host(tmp_path)
    md, _ = unpacked(fmus["TruckMultibody"])
    folder = tmp_path / "truck"
    with zipfile.ZipFile(fmus["TruckMultibody"]) as archive:
        archive.extractall(folder)
    (folder / "resources" / "pneumaroll_python.txt").write_text("/nonexistent/python3\n")
    vrs = {v.name: v.valueReference for v in md.modelVariables}
    return [str(exe), str(folder / "binaries" / "linux64" / "TruckMultibody.so"),
            (folder / "resources").as_uri(), md.guid, str(vrs["a_y"]), str(vrs["roll"]), "-1.5"]


def test_the_interpreter_probe_has_a_timeout_and_an_output_cap(python_fmus, tmp_path):
    """A ``python3`` that never answers is killed after the probe's timeout, one that floods
    its output after 1 MiB; the host neither hangs nor grows, and says why in one message."""
    args = _probing_host(python_fmus, tmp_path)
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    hanging, flooding = tmp_path / "hanging-python", bin_dir / "python3"
    hanging.write_text("#!/bin/sh\nexec sleep 1000\n")
    flooding.write_text("#!/bin/sh\nexec yes PNEUMAROLL-PYTHON\n")
    for script in (hanging, flooding):
        script.chmod(0o755)
    start = time.monotonic()
    proc = subprocess.run(["/bin/sh", "-c", 'ulimit -v 1000000; exec "$@"', "host", *args],
                          capture_output=True, text=True, timeout=120,
                          env={"PNEUMAROLL_PYTHON": str(hanging), "PATH": f"{bin_dir}:/bin:/usr/bin"})
    took = time.monotonic() - start
    assert proc.returncode == 1, proc.stdout[-2000:]
    assert "did not answer within 20 s (killed)" in proc.stdout, proc.stdout[-2000:]
    assert "printed more than 1048576 bytes" in proc.stdout, proc.stdout[-2000:]
    assert took < 60  # the probe's 20 s, not the script's 1000 s
    # After the killed probe, a working python3 on the PATH is still found and used.
    ok_dir = tmp_path / "ok"
    ok_dir.mkdir()
    (ok_dir / "python3").write_text(f'#!/bin/sh\nexec "{sys.executable}" "$@"\n')
    (ok_dir / "python3").chmod(0o755)
    proc = subprocess.run(args, capture_output=True, text=True, timeout=120,
                          env={"PNEUMAROLL_PYTHON": str(hanging), "PATH": f"{ok_dir}:/bin:/usr/bin"})
    assert proc.returncode == 0 and "roll(1 s)" in proc.stdout, proc.stdout[-2000:]


def test_the_interpreter_probe_ends_its_candidates_whole_process_group(python_fmus, tmp_path):
    """A fake ``python`` that leaves a sleeping child behind (its output elsewhere, so the probe
    sees its answer end at once): the probe kills the candidate's whole process group, so the
    child does not outlive it (before: it kept running after the host had given up)."""
    args = _probing_host(python_fmus, tmp_path)
    pid_file = tmp_path / "grandchild.pid"
    fake = tmp_path / "fake-python"
    fake.write_text(f"#!/bin/sh\n{shutil.which('sleep')} 1000 >/dev/null 2>&1 &\n"
                    f"echo $! > {pid_file}\necho 3.12\n")
    fake.chmod(0o755)
    proc = subprocess.run(args, capture_output=True, text=True, timeout=120,
                          env={"PNEUMAROLL_PYTHON": str(fake), "PATH": str(tmp_path / "none")})
    assert proc.returncode == 1 and "no usable Python 3.10+ interpreter found" in proc.stdout
    grandchild = int(pid_file.read_text())
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and _running(grandchild):
        time.sleep(0.05)
    assert not _running(grandchild), "the fake interpreter's child outlived the probe"


def _running(pid):
    """Whether ``pid`` runs (a zombie waiting for its parent does not count)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def test_two_instances_in_two_python_threads(fmus):
    """In a Python host the binary takes the GIL per call: two instances stepped from two
    threads at once give the same results as one after the other."""
    def run(name):
        return _fmpy_roll(fmus["TruckMultibody"], -1.5 if name else -1.0)
    sequential = [run(0), run(1)]
    with ThreadPoolExecutor(max_workers=2) as pool:
        assert list(pool.map(run, [0, 1])) == sequential


# ------------------------------------------------------------------------- binaries

def test_win64_dll_links_and_exports_the_fmi_functions(fmus):
    pefile = pytest.importorskip("pefile")
    with zipfile.ZipFile(fmus["TruckMultibody"]) as archive:
        data = archive.read("binaries/win64/TruckMultibody.dll")
    pe = pefile.PE(data=data)
    assert pe.FILE_HEADER.Machine == pefile.MACHINE_TYPE["IMAGE_FILE_MACHINE_AMD64"]
    assert pe.is_dll()
    exported = {e.name.decode() for e in pe.DIRECTORY_ENTRY_EXPORT.symbols if e.name}
    assert set(FMI2_CS_FUNCTIONS) <= exported
    assert all(name.startswith("fmi2") for name in exported)  # nothing else leaks out
    imported = {entry.dll.decode().lower() for entry in pe.DIRECTORY_ENTRY_IMPORT}
    assert not any(dll.startswith("python") for dll in imported)  # Python is loaded at run time


def test_linux_binary_exports_exactly_the_fmi_functions_and_needs_no_libpython(fmus, tmp_path):
    import ctypes
    with zipfile.ZipFile(fmus["PneumaticSuspensionOE"]) as archive:
        data = archive.read("binaries/linux64/PneumaticSuspensionOE.so")
    assert b"libpython" not in data.split(b"fmi2GetTypesPlatform")[0]  # no DT_NEEDED on it
    lib = ctypes.CDLL(str(_write(tmp_path / "fmu.so", data)))
    for name in FMI2_CS_FUNCTIONS:
        getattr(lib, name)  # resolves
    lib.fmi2GetVersion.restype = ctypes.c_char_p
    assert lib.fmi2GetVersion() == b"2.0"


def _write(path, data):
    path.write_bytes(data)
    return path


def test_fmutool_check_reports_no_problem(fmus):
    fmutool = shutil.which("fmutool", path=str(Path(sys.executable).parent))
    if fmutool is None:
        pytest.skip("fmu-manipulation-toolbox is not installed")

    def check(name):
        return subprocess.run([fmutool, "-input", str(fmus[name]), "-check"], capture_output=True,
                              text=True, timeout=300)
    with ThreadPoolExecutor(max_workers=3) as pool:
        for proc in pool.map(check, ALL):
            text = proc.stdout + proc.stderr
            assert proc.returncode == 0, text
            assert "compliant with FMI-2.0" in text and "No semantic error" in text, text
            assert "ERROR" not in text and "WARNING" not in text, text


def _ecos_cli(tmp_path):
    """Ecos's command-line tool (a C++ program, no Python in it) from the ecospy wheel."""
    from ecos_host import tbb_lib_dir
    try:
        import importlib.util
        spec = importlib.util.find_spec("ecospy")
    except ImportError:
        spec = None
    if spec is None or spec.origin is None:
        pytest.skip("ecospy is not installed")
    shipped = Path(spec.origin).parent / "binaries" / "ecos"
    tbb = tbb_lib_dir()
    if not shipped.is_file() or tbb is None:
        pytest.skip("ecospy's ecos tool or libtbb.so.12 (pip install tbb) is missing")
    exe = tmp_path / "ecos"
    shutil.copy(shipped, exe)
    exe.chmod(0o755)  # the wheel installs it without the execute bit
    return exe, {"LD_LIBRARY_PATH": str(tbb)}


def ecos_matches_fmpy(exe, env, fmu, folder):
    """Ecos's tool runs ``fmu`` alone for 100 steps in ``folder`` with environment ``env``: its
    last row equals fmpy's outputs to the printed digits."""
    name = Path(fmu).stem
    proc = subprocess.run([str(exe), "simulate", "--path", str(fmu), "--stopTime", "0.1",
                           "--stepSize", "0.001"], capture_output=True, text=True, timeout=300,
                          cwd=folder, env=env)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    lines = (folder / f"{name}.csv").read_text().strip().splitlines()
    header = [h.strip() for h in lines[0].split(",")]
    last = [float(x) for x in lines[-1].split(",")]
    steps = round(last[1] / 1e-3)
    assert steps >= 99 and len(lines) == steps + 2  # header, t = 0, one row per step
    inst = Instance(fmu, "fmpy")
    for _ in range(steps):
        inst.step(1e-3)
    for column, value in zip(header[2:], last[2:]):
        variable = column.split("::")[1].split("[")[0]
        if inst.vars[variable].type == "Real":
            assert value == pytest.approx(inst.get([variable])[0], rel=1e-6, abs=1e-6), variable
    inst.free()


@pytest.mark.parametrize("name", ["TruckMultibody", "PneumaticSuspensionBalanced"])
def test_ecos_command_line_tool_runs_the_fmu(fmus, name, tmp_path):
    """A non-Python FMI host (the issue saw it segfault) with only the library path of its own
    dependency set: 100 steps, and its last row equals fmpy's outputs to the printed digits."""
    exe, env = _ecos_cli(tmp_path)
    ecos_matches_fmpy(exe, env, fmus[name], tmp_path)


def test_win64_dll_loads_under_wine(python_fmus, tmp_path, wine):  # noqa: F811  (the fixture)
    """Where Wine is installed (``make wine``): a Python-runtime FMU's DLL loads, answers
    fmi2GetVersion and, with no Windows Python on the machine, fails fmi2Instantiate with the
    readable reason (the native truck's win64 binary steps: tests/test_wine.py)."""
    from pneumaroll.fmus.builder.native_build import compiler, fmi_headers
    name = "PneumaticSuspensionOE"
    exe = tmp_path / "win_host.exe"
    proc = subprocess.run(compiler() + ["-target", "x86_64-windows-gnu", "-I", str(fmi_headers()),
                                        "-o", str(exe), str(HERE / "data" / "win_host.c")],
                          capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    md, _ = unpacked(python_fmus[name])
    folder = tmp_path / "fmu"
    with zipfile.ZipFile(python_fmus[name]) as archive:
        archive.extractall(folder)
    dos = "Z:" + str(folder).replace("/", "\\")
    proc = subprocess.run([wine[0], str(exe), dos + rf"\binaries\win64\{name}.dll",
                           "file:///Z:" + (folder / "resources").as_posix(), md.guid],
                          capture_output=True, text=True, timeout=300, env=wine[1])
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "fmi2GetVersion: 2.0" in proc.stdout
    assert "no usable Python 3.10+ interpreter found" in proc.stdout and "instance: none" in proc.stdout


def container_pair_rows():
    """fmucontainer's connection rows of the truck and the balanced pneumatics: ``a_y`` in,
    ``roll`` out, each corner's x, v and F linked."""
    rows = ["rule;from_fmu;from_port;to_fmu;to_port", "FMU;TruckMultibody.fmu;;;",
            "FMU;PneumaticSuspensionBalanced.fmu;;;", "INPUT;;a_y;TruckMultibody.fmu;a_y",
            "OUTPUT;TruckMultibody.fmu;roll;;roll"]
    for c in CORNERS:
        rows += [f"LINK;TruckMultibody.fmu;{q}_{c};PneumaticSuspensionBalanced.fmu;{q}_{c}" for q in "xv"]
        rows.append(f"LINK;PneumaticSuspensionBalanced.fmu;F_{c};TruckMultibody.fmu;F_{c}")
    return rows


def test_fmu_container_runs_the_pair_on_threads_like_on_one(fmus, tmp_path):
    """fmu-manipulation-toolbox's container (a C runtime) steps the truck and the balanced
    pneumatics, in multi-threaded mode on two threads: the roll history equals the
    single-threaded container's to the bit."""
    fmucontainer = shutil.which("fmucontainer", path=str(Path(sys.executable).parent))
    if fmucontainer is None:
        pytest.skip("fmu-manipulation-toolbox is not installed")
    from fmpy import simulate_fmu
    rows = container_pair_rows()
    rolls = {}
    for mode, flags in (("mono", []), ("mt", ["-mt"])):
        folder = tmp_path / mode
        folder.mkdir()
        for name in ("TruckMultibody", "PneumaticSuspensionBalanced"):
            shutil.copy(fmus[name], folder)
        (folder / "pair.csv").write_text("\n".join(rows) + "\n")
        proc = subprocess.run([fmucontainer, "-container", "pair.csv:0.001", "-no-auto-input",
                               "-no-auto-output"] + flags, cwd=folder, capture_output=True,
                              text=True, timeout=300)
        assert proc.returncode == 0 and (folder / "pair.fmu").is_file(), proc.stdout + proc.stderr
        result = simulate_fmu(str(folder / "pair.fmu"), stop_time=0.5, step_size=1e-3,
                              start_values={"a_y": -1.5}, output=["roll"])
        rolls[mode] = list(result["roll"])
    assert rolls["mt"] == rolls["mono"]
    assert len(rolls["mt"]) == 501 and all(math.isfinite(r) for r in rolls["mt"])
    assert min(rolls["mt"]) < -1e-3  # the body rolls: the coupling works


def test_a_python_host_uses_its_own_interpreter_without_asking_another(fmus, tmp_path):
    """In a Python host the binary finds the running interpreter and never runs the search
    for another one (a subprocess per FMU binary, about 80 ms each, and in a host of another
    Python version the wrong libpython): every interpreter the search could try is a script
    that leaves a mark when it runs."""
    marks = tmp_path / "marks"
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    spy = bin_dir / "python3"
    spy.write_text(f'#!/bin/sh\necho "$0" >> "{marks}"\nexec "{sys.executable}" "$@"\n')
    spy.chmod(0o755)
    script = (
        "import sys\n"
        "sys.path.insert(0, sys.argv[1])\n"
        "from fmu_host import Instance\n"
        "for path in sys.argv[2:]:\n"
        "    inst = Instance(path, 'python-host')\n"
        "    inst.step(1e-3)\n"
        "    inst.free()\n"
        "print('ok')\n")
    env = dict(os.environ, PNEUMAROLL_PYTHON=str(spy), PATH=f"{bin_dir}{os.pathsep}{os.environ['PATH']}")
    proc = subprocess.run([sys.executable, "-c", script, str(Path(__file__).parent),
                           *(str(p) for p in fmus.values())],
                          capture_output=True, text=True, timeout=300, env=env)
    assert proc.returncode == 0 and proc.stdout.strip().endswith("ok"), proc.stderr[-2000:]
    assert not marks.exists(), marks.read_text()
