"""The native FMI layer (``fmus/native/fmi2_model.c``, ``fmi3_model.c`` over ``model.h``) and
its build (``fmus/builder/native_model_build.py``), on the hand-written test model
``tests/native/model_test.c``: a damped oscillator x'' = u - 2 zeta omega x' - omega^2 x whose
exact motion is known, so every step is checked against the closed form.

The FMUs are built once per session (linux64 and win64, FMI 2.0 and 3.0, four zig compiles in
parallel) and stepped with fmpy, with the project's bare C hosts in an empty environment (no
Python anywhere) and, where it can be had, with fmusim.
"""
from __future__ import annotations

import ctypes
import math
import shutil
import struct
import subprocess
import zipfile
from pathlib import Path
from xml.etree import ElementTree

import pytest

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
MODEL = HERE / "native" / "model_test.c"
TOKEN = "{8c4e2a4e-7a35-4f3e-9d7c-2b1f0c4d5e6f}"
NAME = "NativeOscillator"
OMEGA, ZETA, X0, X_LIMIT, U, X, V, A, E = range(9)
Y, TIME = 5, 6  # FMI 3.0: the output array [x, v, a, E] and time
OK, WARNING, DISCARD, ERROR = 0, 1, 2, 3
ME_ONLY2 = {f"fmi2{f}" for f in ("EnterEventMode", "NewDiscreteStates", "EnterContinuousTimeMode",
                                  "CompletedIntegratorStep", "SetTime", "SetContinuousStates", "GetDerivatives",
                                  "GetEventIndicators", "GetContinuousStates", "GetNominalsOfContinuousStates")}
"""FMI 2.0's Model Exchange functions, which a Co-Simulation FMU does not export."""
PARAMETERS = [("omega", 2.0), ("zeta", 0.1), ("x0", 0.0), ("x_limit", 1.0)]


def _description2():
    root = ElementTree.Element("fmiModelDescription", fmiVersion="2.0", modelName=NAME, guid=TOKEN,
                               variableNamingConvention="flat", numberOfEventIndicators="0")
    ElementTree.SubElement(root, "CoSimulation", modelIdentifier=NAME, needsExecutionTool="true",
                           canHandleVariableCommunicationStepSize="true", canInterpolateInputs="true",
                           maxOutputDerivativeOrder="1", canGetAndSetFMUstate="true",
                           canSerializeFMUstate="true", canNotUseMemoryManagementFunctions="true")
    variables = ElementTree.SubElement(root, "ModelVariables")
    rows = [(n, "parameter", "fixed", s) for n, s in PARAMETERS] + [("u", "input", "continuous", 0.0)]
    rows += [(n, "output", "continuous", None) for n in ("x", "v", "a", "E")]
    for vr, (name, causality, variability, start) in enumerate(rows):
        attrib = {"name": name, "valueReference": str(vr), "causality": causality, "variability": variability}
        if causality == "output":
            attrib["initial"] = "calculated"
        var = ElementTree.SubElement(variables, "ScalarVariable", attrib)
        ElementTree.SubElement(var, "Real", {} if start is None else {"start": repr(start)})
    structure = ElementTree.SubElement(root, "ModelStructure")
    for group in ("Outputs", "InitialUnknowns"):
        node = ElementTree.SubElement(structure, group)
        for index in range(X + 1, E + 2):
            ElementTree.SubElement(node, "Unknown", index=str(index))
    return ElementTree.tostring(root, encoding="unicode")


def _description3():
    root = ElementTree.Element("fmiModelDescription", fmiVersion="3.0", modelName=NAME,
                               instantiationToken=TOKEN)
    ElementTree.SubElement(root, "CoSimulation", modelIdentifier=NAME, needsExecutionTool="true",
                           canHandleVariableCommunicationStepSize="true", canGetAndSetFMUState="true",
                           canSerializeFMUState="true", maxOutputDerivativeOrder="1",
                           mightReturnEarlyFromDoStep="true", hasEventMode="false")
    variables = ElementTree.SubElement(root, "ModelVariables")
    ElementTree.SubElement(variables, "Float64", name="time", valueReference=str(TIME),
                           causality="independent", variability="continuous")
    for vr, (name, start) in enumerate(PARAMETERS):
        ElementTree.SubElement(variables, "Float64", name=name, valueReference=str(vr),
                               causality="parameter", variability="fixed", start=repr(start))
    ElementTree.SubElement(variables, "Float64", name="u", valueReference=str(U), causality="input", start="0.0")
    y = ElementTree.SubElement(variables, "Float64", name="y", valueReference=str(Y), causality="output")
    ElementTree.SubElement(y, "Dimension", start="4")
    structure = ElementTree.SubElement(root, "ModelStructure")
    ElementTree.SubElement(structure, "Output", valueReference=str(Y))
    ElementTree.SubElement(structure, "InitialUnknown", valueReference=str(Y))
    return ElementTree.tostring(root, encoding="unicode")


@pytest.fixture(scope="session")
def native_fmus(tmp_path_factory):
    """``{"2.0": path, "3.0": path}``: the test model's FMUs, linux64 and win64."""
    pytest.importorskip("ziglang")
    from concurrent.futures import ThreadPoolExecutor
    from pneumaroll.fmus.builder.native_model_build import build_native_fmu
    out = tmp_path_factory.mktemp("native")
    jobs = {"2.0": _description2(), "3.0": _description3()}
    with ThreadPoolExecutor(2) as pool:
        futures = {v: pool.submit(build_native_fmu, md, MODEL.read_text(), out / f"{NAME}_{v[0]}.fmu",
                                  "model_test.c") for v, md in jobs.items()}
        return {v: f.result() for v, f in futures.items()}


# ------------------------------------------------------------------- the closed form

def exact(t, x0=0.0, v0=0.0, u0=0.0, u1=0.0, omega=2.0, zeta=0.1):
    """(x, v) of the oscillator after t from (x0, v0) under u0 + u1 t."""
    sigma, wd = zeta * omega, omega * math.sqrt(1 - zeta * zeta)
    q = u1 / omega ** 2
    p = (u0 - 2 * sigma * q) / omega ** 2
    e, de = x0 - p, v0 - q
    decay = math.exp(-sigma * t)
    x = p + q * t + decay * (e * math.cos(wd * t) + (de + sigma * e) / wd * math.sin(wd * t))
    v = q + decay * (de * math.cos(wd * t) - (sigma * de + omega ** 2 * e) / wd * math.sin(wd * t))
    return x, v


# ------------------------------------------------------------------- FMI 2.0 through fmpy

class Host2:
    """An fmpy FMI 2.0 instance of the test FMU; raw calls return the status, the log is kept."""

    def __init__(self, path, name="native"):
        from fmpy import extract
        from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, defaultCallbacks
        self.messages = []
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = fmi2CallbackLoggerTYPE(self._log)
        self.callbacks.allocateMemory = defaultCallbacks.allocateMemory
        self.callbacks.freeMemory = defaultCallbacks.freeMemory
        self.fmu = FMU2Slave(guid=TOKEN, unzipDirectory=extract(str(path)), modelIdentifier=NAME,
                             instanceName=name)
        self.fmu.instantiate(callbacks=self.callbacks, loggingOn=True)

    def _log(self, env, instance, status, category, message):
        self.messages.append((status, message.decode()))

    def call(self, function, *args):
        return getattr(self.fmu.dll, function)(self.fmu.component, *args)

    def last(self):
        return self.messages[-1][1] if self.messages else ""

    def set(self, vrs, values):
        n = len(vrs)
        return self.call("fmi2SetReal", (ctypes.c_uint * n)(*vrs), n, (ctypes.c_double * n)(*values))

    def get(self, vrs):
        n = len(vrs)
        out = (ctypes.c_double * n)()
        status = self.call("fmi2GetReal", (ctypes.c_uint * n)(*vrs), n, out)
        return status, list(out)

    def start(self, **parameters):
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        names = [n for n, _ in PARAMETERS]
        for name, value in parameters.items():
            assert self.set([names.index(name)], [value]) == OK
        return self.call("fmi2ExitInitializationMode")

    def step(self, t, h):
        return self.call("fmi2DoStep", ctypes.c_double(t), ctypes.c_double(h), 1)


def test_the_archive_needs_nothing_but_itself_and_lists_its_sources(native_fmus):
    """fmpy's validation finds nothing; needsExecutionTool="false"; FMI 2.0 <SourceFiles> and
    the FMI 3.0 buildDescription (valid against the standard's schema) name exactly the C files
    in sources/; the linux64 binary needs only libc and libm, the win64 DLL imports no Python and
    exports every function of its FMI version."""
    import re
    from fmpy.validation import validate_fmu
    from lxml import etree
    from pneumaroll.fmus.builder.native_build import NATIVE_DIR, fmi_headers
    pefile = pytest.importorskip("pefile")
    headers = {"2.0": fmi_headers() / "fmi2FunctionTypes.h", "3.0": NATIVE_DIR / "fmi3" / "fmi3FunctionTypes.h"}
    for version, path in native_fmus.items():
        assert validate_fmu(str(path)) == []
        with zipfile.ZipFile(path) as archive:
            names = archive.namelist()
            md = ElementTree.fromstring(archive.read("modelDescription.xml"))
            c_files = sorted(n[len("sources/"):] for n in names if n.startswith("sources/") and n.endswith(".c"))
            assert md.find("CoSimulation").get("needsExecutionTool") == "false"
            if version == "2.0":
                listed = [f.get("name") for f in md.find("CoSimulation/SourceFiles")]
                linux, win = "binaries/linux64/", "binaries/win64/"
            else:
                schema = etree.XMLSchema(etree.parse(str(HERE / "data" / "fmi3_schema" / "fmi3BuildDescription.xsd")))
                build = etree.fromstring(archive.read("sources/buildDescription.xml"))
                assert schema.validate(build), schema.error_log
                listed = [f.get("name") for f in build.iter("SourceFile")]
                linux, win = "binaries/x86_64-linux/", "binaries/x86_64-windows/"
            assert sorted(listed) == c_files and listed[0] == "model_test.c"
            dll = pefile.PE(data=archive.read(f"{win}{NAME}.dll"))
            elf = archive.read(f"{linux}{NAME}.so")
        imported = {entry.dll.decode().lower() for entry in dll.DIRECTORY_ENTRY_IMPORT}
        assert not any("python" in name for name in imported), imported
        exported = {e.name.decode() for e in dll.DIRECTORY_ENTRY_EXPORT.symbols if e.name}
        assert exported == set(re.findall(r"\b(fmi[23]\w+)TYPE\b", headers[version].read_text())) - ME_ONLY2
        assert b"libpython" not in elf and b"libdl" not in elf and b"libm.so.6" in elf


def test_the_fmi2_steps_follow_the_closed_form_and_the_outputs_feed_through(native_fmus):
    """1000 steps of 1 ms from x0 = 0.5: x and v equal the exact motion to 1e-13; a, the
    direct-feedthrough output, moves with an input set after the step."""
    host = Host2(native_fmus["2.0"])
    assert host.start(x0=0.5) == OK
    for k in range(1000):
        assert host.step(k * 1e-3, 1e-3) == OK
    status, (x, v) = host.get([X, V])
    want = exact(1.0, x0=0.5)
    assert status == OK and abs(x - want[0]) < 1e-13 and abs(v - want[1]) < 1e-13
    assert host.set([U], [3.0]) == OK
    _, (a,) = host.get([A])
    assert a == pytest.approx(3.0 - 2 * 0.1 * 2.0 * v - 4.0 * x, abs=1e-15)


def test_the_fmi2_layer_refuses_call_errors_with_one_line_and_changes_nothing(native_fmus):
    host = Host2(native_fmus["2.0"])
    assert host.step(0.0, 1e-3) == ERROR and "not allowed in state instantiated" in host.last()
    assert host.set([99], [1.0]) == ERROR and "no variable has value reference 99" in host.last()
    assert host.set([OMEGA], [-1.0]) == ERROR and "outside its range" in host.last()
    assert host.set([OMEGA], [math.nan]) == ERROR
    host.fmu.setupExperiment(startTime=0.0)
    host.fmu.enterInitializationMode()
    assert host.set([X0], [2.0]) == OK  # beyond x_limit: refused by the model at exit
    assert host.call("fmi2ExitInitializationMode") == ERROR
    assert any("x0 = 2 m is beyond x_limit = 1 m" in m for _, m in host.messages)
    assert host.set([X0], [0.25]) == OK and host.call("fmi2ExitInitializationMode") == OK
    assert host.set([X], [1.0]) == ERROR and "is an output" in host.last()
    assert host.set([OMEGA], [3.0]) == ERROR and "is fixed" in host.last()
    status, values = host.get([OMEGA, X])
    assert status == OK and values == [2.0, 0.25]
    assert host.step(0.0, -1.0) == ERROR and "finite and > 0" in host.last()
    n = ctypes.c_int(0)
    assert host.call("fmi2GetInteger", (ctypes.c_uint * 1)(X), 1, ctypes.byref(n)) == ERROR
    assert "is a Real, not a Integer" in host.last()
    assert host.call("fmi2SetDebugLogging", 0, 0, None) == OK  # errors are logged all the same
    assert host.set([X], [1.0]) == ERROR and "is an output" in host.last()
    assert host.step(0.0, 0.5) == OK and host.call("fmi2Reset") == OK
    assert host.step(0.5, 0.5) == ERROR and "not allowed in state instantiated" in host.last()
    assert host.start() == OK and host.get([X0, X]) == (OK, [0.0, 0.0])  # the start values again


def test_a_discarded_step_keeps_the_state_and_a_shorter_one_is_taken(native_fmus):
    """A step that would end beyond x_limit returns fmi2Discard with the model's reason; the
    outputs and the last successful time stay; the same step with a smaller input is taken."""
    host = Host2(native_fmus["2.0"])
    assert host.start() == OK
    assert host.step(0.0, 0.1) == OK
    before = host.get([X, V, A])
    assert host.set([U], [1e4]) == OK
    assert host.step(0.1, 0.1) == DISCARD and "beyond x_limit" in host.last()
    assert host.set([U], [0.0]) == OK and host.get([X, V]) == (OK, before[1][:2])
    last = ctypes.c_double()
    assert host.call("fmi2GetRealStatus", 2, ctypes.byref(last)) == OK and last.value == 0.1
    assert host.step(0.1, 0.1) == OK


def test_input_and_output_derivatives(native_fmus):
    """A ramp u = 2 t given as fmi2SetRealInputDerivatives: the step follows the exact ramp
    response and u moves on with it; dx/dt = v, dv/dt = a; an order the model does not use is
    ignored with a warning."""
    host = Host2(native_fmus["2.0"])
    assert host.start() == OK
    def derivative(order, value):
        return host.call("fmi2SetRealInputDerivatives", (ctypes.c_uint * 1)(U), 1, (ctypes.c_int * 1)(order),
                         (ctypes.c_double * 1)(value))
    assert derivative(1, 2.0) == OK
    assert derivative(2, 5.0) == WARNING and "order 2 ignored" in host.last()
    assert host.step(0.0, 0.5) == OK
    _, (u, x, v, a) = host.get([U, X, V, A])
    assert u == 1.0 and (x, v) == pytest.approx(exact(0.5, u1=2.0), abs=1e-14)
    out = (ctypes.c_double * 2)()
    assert host.call("fmi2GetRealOutputDerivatives", (ctypes.c_uint * 2)(X, V), 2, (ctypes.c_int * 2)(1, 1), out) == OK
    assert list(out) == [v, a]
    assert host.call("fmi2GetRealOutputDerivatives", (ctypes.c_uint * 1)(X), 1, (ctypes.c_int * 1)(2), out) == ERROR
    assert "outside 1 ... 1 (maxOutputDerivativeOrder)" in host.last()


def _serialized(host):
    state = ctypes.c_void_p()
    assert host.call("fmi2GetFMUstate", ctypes.byref(state)) == OK
    size = ctypes.c_size_t()
    assert host.call("fmi2SerializedFMUstateSize", state, ctypes.byref(size)) == OK
    data = (ctypes.c_char * size.value)()
    assert host.call("fmi2SerializeFMUstate", state, data, size) == OK
    assert host.call("fmi2FreeFMUstate", ctypes.byref(state)) == OK
    return bytes(data)


def _deserialize(host, data):
    state = ctypes.c_void_p()
    status = host.call("fmi2DeSerializeFMUstate", ctypes.create_string_buffer(data, len(data)), len(data),
                       ctypes.byref(state))
    return status, state


def test_an_fmu_state_serialised_in_one_instance_continues_in_another(native_fmus):
    """Instance A (omega 3, x0 0.4) steps 0.3 s; its state, serialised and deserialised into a
    fresh instance B of other parameters, continues to the same bits as A; a truncated, foreign
    or damaged blob is refused with its reason and B is unchanged."""
    a, b = Host2(native_fmus["2.0"], "a"), Host2(native_fmus["2.0"], "b")
    assert a.start(omega=3.0, x0=0.4) == OK and b.start(x0=-0.1) == OK
    for k in range(300):
        a.step(k * 1e-3, 1e-3)
    data = _serialized(a)
    b_before = b.get([OMEGA, X, V])
    damaged = [data[:-8], b"XXXXXXXX" + data[8:], data[:16] + bytes(8) + data[24:],
               data[:-16] + struct.pack("<d", 99.0) + data[-8:]]  # x beyond x_limit
    reasons = ["truncated", "not a serialised state", "another FMU", "the model refused the state"]
    for blob, reason in zip(damaged, reasons):
        status, state = _deserialize(b, blob)
        if status == OK:
            status = b.call("fmi2SetFMUstate", state)
        assert status == ERROR and reason in b.last(), (reason, b.last())
    assert b.get([OMEGA, X, V]) == b_before
    status, state = _deserialize(b, data)
    assert status == OK and b.call("fmi2SetFMUstate", state) == OK
    for k in range(300, 600):
        assert a.step(k * 1e-3, 1e-3) == OK and b.step(k * 1e-3, 1e-3) == OK
    assert a.get([OMEGA, X, V, A, E]) == b.get([OMEGA, X, V, A, E])


# ------------------------------------------------------------------- FMI 3.0 through fmpy

def _host3(path, **instantiate):
    from fmpy import extract
    from fmpy.fmi3 import FMU3Slave
    messages = []
    fmu = FMU3Slave(guid=TOKEN, unzipDirectory=extract(str(path)), modelIdentifier=NAME, instanceName="n3")
    fmu.instantiate(loggingOn=True, logMessage=lambda env, s, c, m: messages.append(m.decode()), **instantiate)
    return fmu, messages


def test_fmi3_arrays_and_an_early_return_at_the_model_event(native_fmus):
    """The output array y = [x, v, a, E] in one fmi3GetFloat64; a wrong nValues is refused; a
    step of 10 s from x0 = -0.5 returns early at the first upward zero crossing of x, at the
    closed form's time (pi - atan(wd / sigma)) / wd."""
    fmu, messages = _host3(native_fmus["3.0"], earlyReturnAllowed=True)
    fmu.enterInitializationMode(startTime=0.0)
    fmu.setFloat64([X0], [-0.5])
    fmu.exitInitializationMode()
    assert fmu.getFloat64([Y, TIME], nValues=5) == [-0.5, 0.0, -4.0 * -0.5, 0.5 * 4.0 * 0.25, 0.0]
    raw = fmu.dll.fmi3GetFloat64
    assert raw(fmu.component, (ctypes.c_uint32 * 1)(Y), 1, (ctypes.c_double * 4)(), 3) == ERROR
    assert "hold 4 values, not nValues = 3" in messages[-1]
    _, _, early, last = fmu.doStep(0.0, 10.0)
    sigma, wd = 0.2, 2.0 * math.sqrt(1 - 0.01)
    assert early and last == pytest.approx((math.pi - math.atan(wd / sigma)) / wd, abs=1e-12)
    x = fmu.getFloat64([Y], nValues=4)[0]
    assert 0.0 <= x < 1e-12 and fmu.getFloat64([TIME])[0] == last
    _, _, early, _ = fmu.doStep(last, 0.1)  # the event is behind it: a whole step
    assert not early
    fmu.terminate()
    fmu.freeInstance()


def test_fmi3_state_machine_refusals_and_state_round_trip(native_fmus):
    fmu, messages = _host3(native_fmus["3.0"])
    step = fmu.dll.fmi3DoStep
    flags = [ctypes.c_bool() for _ in range(3)]
    last = ctypes.c_double()
    assert step(fmu.component, 0.0, 1e-3, True, *map(ctypes.byref, flags), ctypes.byref(last)) == ERROR
    assert "not allowed in state Instantiated" in messages[-1]
    fmu.enterInitializationMode(startTime=0.0)
    fmu.setFloat64([X0], [0.3])
    fmu.exitInitializationMode()
    set_ = fmu.dll.fmi3SetFloat64
    assert set_(fmu.component, (ctypes.c_uint32 * 1)(TIME), 1, (ctypes.c_double * 1)(1.0), 1) == ERROR
    assert "independent variable" in messages[-1]
    assert set_(fmu.component, (ctypes.c_uint32 * 1)(Y), 1, (ctypes.c_double * 4)(), 4) == ERROR
    fmu.doStep(0.0, 0.2)
    state = fmu.getFMUState()
    data = fmu.serializeFMUState(state)
    after = [fmu.doStep(0.2, 0.2), fmu.getFloat64([Y], nValues=4)][1]
    other, _ = _host3(native_fmus["3.0"])
    other.enterInitializationMode(startTime=0.0)
    other.exitInitializationMode()
    other.setFMUState(other.deserializeFMUState(data))
    other.doStep(0.2, 0.2)
    assert other.getFloat64([Y], nValues=4) == after
    out = (ctypes.c_double * 4)()
    assert fmu.dll.fmi3GetOutputDerivatives(fmu.component, (ctypes.c_uint32 * 1)(Y), 1,
                                           (ctypes.c_int32 * 1)(1), out, 4) == OK
    assert out[0] == after[1] and out[1] == after[2]


# ------------------------------------------------------------------- other hosts

def _unpacked(path, folder):
    with zipfile.ZipFile(path) as archive:
        archive.extractall(folder)
    return folder


def _fmpy_trace(path, steps=1000, u=-1.5):
    host = Host2(path)
    host.start()
    host.set([U], [u])
    for k in range(steps):
        host.step(k * 1e-3, 1e-3)
    return host.get([X])[1][0]


def test_the_bare_c_hosts_run_the_native_fmus_with_no_python_anywhere(native_fmus, tmp_path):
    """fmus/examples/c_host.c (two instances on two threads) and c_host3.c, compiled with zig,
    run in an empty environment (no PATH, so no interpreter could be found); x after 1 s equals
    fmpy's to the bit, in both threads."""
    from pneumaroll.fmus.builder.native_build import NATIVE_DIR, compiler, fmi_headers
    expected = _fmpy_trace(native_fmus["2.0"])
    exes = {}
    for host, include in (("c_host", fmi_headers()), ("c_host3", NATIVE_DIR / "fmi3")):
        exes[host] = tmp_path / host
        proc = subprocess.run(compiler() + ["-O1", "-I", str(include), "-o", str(exes[host]),
                                            str(REPO / "fmus" / "examples" / f"{host}.c"), "-ldl", "-lpthread"],
                              capture_output=True, text=True, timeout=300)
        assert proc.returncode == 0, proc.stdout + proc.stderr
    two = _unpacked(native_fmus["2.0"], tmp_path / "fmi2")
    proc = subprocess.run([str(exes["c_host"]), str(two / "binaries" / "linux64" / f"{NAME}.so"),
                           (two / "resources").as_uri(), TOKEN, str(U), str(X), "-1.5", "two"],
                          capture_output=True, text=True, timeout=60, env={})
    assert proc.returncode == 0, proc.stdout
    rolls = [float(line.split("=")[1].split()[0]) for line in proc.stdout.splitlines() if "roll(1 s)" in line]
    assert rolls == [expected, expected]
    three = _unpacked(native_fmus["3.0"], tmp_path / "fmi3")
    proc = subprocess.run([str(exes["c_host3"]), str(three / "binaries" / "x86_64-linux" / f"{NAME}.so"),
                           str(three / "resources") + "/", TOKEN, str(U), str(U), str(Y), "-1.5"],
                          capture_output=True, text=True, timeout=60, env={})
    assert proc.returncode == 0, proc.stdout
    assert "not allowed in state Instantiated" in proc.stdout
    line = next(ln for ln in proc.stdout.splitlines() if "roll(1 s)" in ln)
    assert float(line.split("x = ")[1].split()[0]) == expected


def test_instances_in_python_threads_give_the_sequential_results(native_fmus):
    """Four instances of other inputs stepped in four threads at once (fmpy's ctypes calls
    release the GIL, so the steps overlap) end where each ends stepped alone."""
    from concurrent.futures import ThreadPoolExecutor
    inputs = [-1.5, -0.5, 0.5, 1.5]
    alone = [_fmpy_trace(native_fmus["2.0"], 2000, u) for u in inputs]
    with ThreadPoolExecutor(4) as pool:
        together = list(pool.map(lambda u: _fmpy_trace(native_fmus["2.0"], 2000, u), inputs))
    assert together == alone and len(set(alone)) == 4


def test_the_sources_compile_with_the_machines_cc_to_the_same_results(native_fmus, tmp_path):
    """binaries/ removed, sources/*.c compiled with the machine's cc (as a user would on a
    platform that is not shipped, docs/native.md): the same x after 1 s as zig's binary."""
    cc = shutil.which("cc") or shutil.which("gcc")
    if not cc:
        pytest.skip("no C compiler (cc) on this machine")
    folder = _unpacked(native_fmus["2.0"], tmp_path / "fmu")
    shutil.rmtree(folder / "binaries")
    sources = folder / "sources"
    md = ElementTree.parse(folder / "modelDescription.xml").getroot()
    c_files = [sources / f.get("name") for f in md.find("CoSimulation/SourceFiles")]
    binary = folder / "binaries" / "linux64" / f"{NAME}.so"
    binary.parent.mkdir(parents=True)
    proc = subprocess.run([cc, "-shared", "-fPIC", "-O2", "-std=c11", "-ffp-contract=off", "-I", str(sources),
                           "-o", str(binary), *map(str, c_files), "-lm"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    rebuilt = Path(shutil.make_archive(str(tmp_path / "rebuilt"), "zip", folder)).rename(tmp_path / "rebuilt.fmu")
    assert _fmpy_trace(rebuilt) == _fmpy_trace(native_fmus["2.0"])


def test_fmusim_runs_the_native_fmus(native_fmus, tmp_path):
    from fmusim_host import fmusim_binary, run_fmusim
    exe, why = fmusim_binary()
    if exe is None:
        pytest.skip(why)
    for version, path in native_fmus.items():
        out = run_fmusim(exe, path, tmp_path / f"out{version[0]}.csv", 1.0, 0.5, start={"x0": 0.5})
        x = out["x"][-1] if version == "2.0" else out["y"][-1][0]
        assert x == pytest.approx(exact(1.0, x0=0.5)[0], abs=1e-12)


def test_the_build_repeats_to_the_byte(native_fmus, tmp_path):
    from pneumaroll.fmus.builder.native_model_build import build_native_fmu
    again = build_native_fmu(_description2(), MODEL.read_text(), tmp_path / "again.fmu", "model_test.c")
    assert again.read_bytes() == native_fmus["2.0"].read_bytes()


def test_the_builder_refuses_a_path_as_a_file_name_in_one_line(tmp_path):
    from pneumaroll.fmus.builder.native_build import NativeBuildError
    from pneumaroll.fmus.builder.native_model_build import build_native_fmu
    with pytest.raises(NativeBuildError, match="not a plain C file name"):
        build_native_fmu(_description2(), "", tmp_path / "x.fmu", "../evil.c")
    with pytest.raises(NativeBuildError, match="not XML"):
        build_native_fmu("<fmi", "", tmp_path / "x.fmu")
    with pytest.raises(NativeBuildError, match="no file lti_gone.c in"):
        build_native_fmu(_description2(), "", tmp_path / "x.fmu", runtime=["lti_gone.c"])
    assert not (tmp_path / "x.fmu").exists()
