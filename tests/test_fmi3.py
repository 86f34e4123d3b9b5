"""The FMI 3.0 FMUs: schema-valid descriptions written from the same table as the FMI 2.0 ones,
arrays, the state machine and call errors of their binary, states, a C host, and runs that
equal the FMI 2.0 FMUs' to the bit."""
from __future__ import annotations

import ctypes
import os
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
SCHEMA = HERE / "data" / "fmi3_schema" / "fmi3ModelDescription.xsd"
NAMES = ["PneumaticSuspensionOE", "PneumaticSuspensionBalanced", "TruckMultibody", "ScenarioPlayer"]
ERROR = 3


@pytest.fixture(scope="session")
def fmus3(fmus):
    """``{name: path}`` of the FMI 3.0 FMUs beside the FMI 2.0 ones (built if stale)."""
    from pneumaroll.fmus.builder.build import build_all, fmu_file_name, is_stale
    out = Path(next(iter(fmus.values()))).parent
    if is_stale(out, fmi_version=3):
        return {name: Path(p) for name, p in build_all(out, fmi_version=3).items()}
    return {name: out / fmu_file_name(name, 3) for name in NAMES}


def _description(path):
    with zipfile.ZipFile(path) as archive:
        return archive.read("modelDescription.xml")


class Host:
    """An fmpy FMI 3.0 instance that records the FMU's log (``messages``: (status, text))."""

    def __init__(self, path, name="host", messages=None, **instantiate):
        from fmpy import extract, read_model_description
        from fmpy.fmi3 import FMU3Slave
        self.md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.messages = [] if messages is None else messages
        self.fmu = FMU3Slave(guid=instantiate.pop("token", self.md.instantiationToken),
                             unzipDirectory=extract(str(path)),
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate(loggingOn=True, logMessage=self._log, **instantiate)
        self.raw = self.fmu.dll

    def _log(self, env, status, category, message):
        self.messages.append((status, message.decode()))

    def errors(self):
        found = [m for s, m in self.messages if s == ERROR]
        self.messages.clear()
        return found

    def call(self, function, *args):
        """The status of a raw FMI call (fmpy's own argument types)."""
        return getattr(self.raw, function)(self.fmu.component, *args)

    def get(self, names, n_values):
        vrs = (ctypes.c_uint32 * len(names))(*[self.vr[n] for n in names])
        values = (ctypes.c_double * n_values)()
        status = self.call("fmi3GetFloat64", vrs, len(names), values, n_values)
        return status, list(values)

    def set(self, names, values):
        vrs = (ctypes.c_uint32 * len(names))(*[self.vr[n] for n in names])
        buf = (ctypes.c_double * len(values))(*values)
        return self.call("fmi3SetFloat64", vrs, len(names), buf, len(values))


# ------------------------------------------------------------------- the description

@pytest.mark.parametrize("name", NAMES)
def test_description_is_valid_against_the_fmi3_schema_and_for_fmpy(fmus3, name):
    from lxml import etree
    from fmpy.validation import validate_fmu
    schema = etree.XMLSchema(etree.parse(str(SCHEMA)))
    document = etree.fromstring(_description(fmus3[name]))
    assert schema.validate(document), schema.error_log
    assert validate_fmu(str(fmus3[name])) == []


def test_the_interface_tables_say_which_scalars_are_array_elements():
    """Each drive-axle per-corner row of the interface tables is the element of its array at
    its corner's position (the FMI 3.0 arrays are grouped from that, never from names); the
    front axle and everything else are scalars."""
    from pneumaroll import CORNERS
    from pneumaroll.interface import pneumatic_interface, truck_interface
    from pneumaroll.layout import BALANCED
    for table in (pneumatic_interface(BALANCED), truck_interface()):
        arrays = {}
        for v in table.variables:
            if v.element is None:
                assert not any(v.name.endswith(f"_{c}") for c in CORNERS), v.name
                continue
            assert v.element.labels == CORNERS
            assert v.name == f"{v.element.array}_{CORNERS[v.element.index]}"
            arrays.setdefault(v.element.array, []).append(v.element.index)
        assert all(sorted(i) == [0, 1, 2, 3] for i in arrays.values()), arrays
        assert {"x", "v", "F"} <= set(arrays)


@pytest.mark.parametrize("name", ["PneumaticSuspensionOE", "TruckMultibody"])
def test_arrays_carry_the_fmi2_elements_units_causalities_and_dependencies(fmus, fmus3, name):
    """Every FMI 2.0 input or output is an FMI 3.0 scalar or an element of an array named by
    its stem, with the same unit, display unit and causality; an array's output dependencies
    are its elements' dependencies, read from the FMI 2.0 description."""
    from pneumaroll import CORNERS
    from pneumaroll.fmus.runtime.fmi3_arrays import ELEMENTS_ANNOTATION
    two = ET.fromstring(_description(fmus[name]))
    three = ET.fromstring(_description(fmus3[name]))
    scalars = two.find("ModelVariables").findall("ScalarVariable")
    by_name3 = {v.get("name"): v for v in three.find("ModelVariables")}
    owner = {}
    for v in by_name3.values():
        dim = v.find("Dimension")
        if dim is None:
            owner[v.get("name")] = v
            continue
        size = int(dim.get("start"))
        (note,) = v.find("Annotations").findall("Annotation")
        corners = note.text.split()
        assert note.get("type") == ELEMENTS_ANNOTATION and tuple(corners) == CORNERS == CORNERS[:size]
        owner.update({f"{v.get('name')}_{c}": v for c in corners})
    arrays = {v.get("name") for v in by_name3.values() if v.find("Dimension") is not None}
    assert {"x", "v"} <= arrays and ({"F", "p", "m"} <= arrays if "Pneumatic" in name else
                                     {"F", "z_r", "F_tire"} <= arrays and "x_fl" in by_name3)
    for s in scalars:
        v = owner[s.get("name")]
        real = s.find("Real")
        assert v.get("causality") == s.get("causality") and v.get("variability") == s.get("variability")
        if real is not None:
            assert (v.get("unit"), v.get("displayUnit")) == (real.get("unit"), real.get("displayUnit"))
    index2 = {str(i + 1): s.get("name") for i, s in enumerate(scalars)}
    deps2 = {}
    for u in two.find("ModelStructure/Outputs"):
        deps2[index2[u.get("index")]] = {index2[i] for i in u.get("dependencies", "").split()}
    vr_name3 = {v.get("valueReference"): v.get("name") for v in by_name3.values()}
    for out in three.find("ModelStructure").findall("Output"):
        var = by_name3[vr_name3[out.get("valueReference")]]
        elements = [n for n, o in owner.items() if o is var]
        expected = {owner[i].get("name") for e in elements for i in deps2[e]}
        assert {vr_name3[d] for d in out.get("dependencies").split()} == expected


# ------------------------------------------------------------------- runs equal FMI 2.0

@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel", "adaptive"])
def test_cornering_in_our_master_equals_the_fmi2_run_to_the_bit(fmus, fmus3, algorithm):
    """The same master and step: FMI 3.0 has no input derivatives, so both versions get step
    means (the FMI 2.0 run told not to give derivatives; an FMI 3.0 run gets none whatever it
    is told)."""
    from pneumaroll.orchestrator.engine.single_run import run
    two, three = (run("cornering", layout="balanced", algorithm=algorithm, stop_time=2.5,
                      fmu_dir=str(fmus["TruckMultibody"].parent), fmi_version=version,
                      input_derivatives=given)
                  for version, given in ((2, False), (3, None)))
    assert two.success and three.success
    assert abs(two["truck.roll"]).max() > 1e-3  # into the turn (from 2 s)
    assert three.metadata["fmus"]["truck"]["fmiVersion"] == "3.0"
    assert two.names == three.names and len(two["time"]) == len(three["time"]) > 100
    for name in two.names:
        assert np.array_equal(two[name], three[name]), name


def test_fmpy_simulates_the_fmi3_truck_like_the_fmi2_one(fmus, fmus3):
    """fmpy's own FMI 3.0 driver (``simulate_fmu``): the roll and the compression array equal
    the FMI 2.0 FMU's roll and scalar compressions to the bit."""
    from fmpy import simulate_fmu
    from pneumaroll import CORNERS
    kwargs = dict(stop_time=0.5, output_interval=0.01, start_values={"a_y": -1.5})
    three = simulate_fmu(str(fmus3["TruckMultibody"]), output=["roll", "x"], **kwargs)
    two = simulate_fmu(str(fmus["TruckMultibody"]), output=["roll"] + [f"x_{c}" for c in CORNERS],
                       **kwargs)
    assert np.array_equal(two["roll"], three["roll"]) and abs(three["roll"][-1]) > 0.01
    for i, c in enumerate(CORNERS):
        assert np.array_equal(two[f"x_{c}"], three["x"][:, i]), c


# ------------------------------------------------------------- the binary's checks

def _expect_errors(host, cases):
    for call, words in cases:
        assert call() == ERROR, words
        logged = host.errors()
        assert len(logged) == 1 and all(w in logged[0] for w in words), (words, logged)


def test_calls_out_of_state_and_bad_arguments_are_errors_with_a_reason(python_fmus3):
    """Each wrong call answers fmi3Error with one logged line naming the call and the problem,
    and changes nothing: the instance then runs exactly like an untouched one."""
    host = Host(python_fmus3["PneumaticSuspensionOE"], "calls")
    step = lambda t, h=1e-3: host.call(  # noqa: E731
        "fmi3DoStep", t, h, True, *[ctypes.byref(ctypes.c_bool()) for _ in range(3)],
        ctypes.byref(ctypes.c_double()))
    cases = [
        (lambda: step(0.0), ["fmi3DoStep", "not allowed in state Instantiated", "Step Mode"]),
        (lambda: host.get(["F"], 4)[0], ["fmi3GetFloat64", "not allowed in state Instantiated"]),
        (lambda: host.call("fmi3ExitInitializationMode"), ["fmi3ExitInitializationMode", "Instantiated"]),
        (lambda: host.call("fmi3EnterEventMode"), ["fmi3EnterEventMode", "hasEventMode"]),
    ]
    _expect_errors(host, cases)
    host.fmu.enterInitializationMode(startTime=0.0)
    host.fmu.exitInitializationMode()
    assert step(0.0) == 0
    before = host.get(["F", "m_total"], 5)
    cases = [
        (lambda: host.set(["F"], [1.0] * 4), ["fmi3SetFloat64", "variable F", "output"]),
        (lambda: host.get(["F"], 3)[0], ["fmi3GetFloat64", "4 values", "nValues = 3"]),
        (lambda: host.set(["x"], [0.0] * 3), ["fmi3SetFloat64", "nValues = 3"]),
        (lambda: host.set(["V0"], [0.02]), ["fmi3SetFloat64", "V0", "fixed parameter"]),
        (lambda: host.call("fmi3GetFloat64", (ctypes.c_uint32 * 1)(99999), 1, (ctypes.c_double * 1)(), 1),
         ["fmi3GetFloat64", "99999"]),
        (lambda: host.call("fmi3GetBoolean", (ctypes.c_uint32 * 1)(host.vr["V0"]), 1, (ctypes.c_bool * 1)(), 1),
         ["fmi3GetBoolean", "V0", "Float64"]),
        (lambda: host.call("fmi3GetInt32", (ctypes.c_uint32 * 1)(host.vr["x"]), 1, (ctypes.c_int32 * 1)(), 1),
         ["fmi3GetInt32", "no variable of this type"]),
        (lambda: step(1e-3, float("nan")), ["fmi3DoStep", "communicationStepSize"]),
        (lambda: step(1e-3, -1e-3), ["fmi3DoStep", "communicationStepSize"]),
        (lambda: host.call("fmi3EnterInitializationMode", False, 0.0, 0.0, False, 0.0),
         ["fmi3EnterInitializationMode", "Step Mode"]),
    ]
    _expect_errors(host, cases)
    assert host.get(["F", "m_total"], 5) == before
    reference = Host(python_fmus3["PneumaticSuspensionOE"], "reference")
    reference.fmu.enterInitializationMode(startTime=0.0)
    reference.fmu.exitInitializationMode()
    reference.fmu.doStep(0.0, 1e-3)
    for k in range(1, 6):
        assert step(k * 1e-3) == 0
        reference.fmu.doStep(k * 1e-3, 1e-3)
    assert host.get(["F", "m_total"], 5) == reference.get(["F", "m_total"], 5)
    host.fmu.terminate()
    assert host.call("fmi3Terminate") == ERROR and "Terminated" in host.errors()[0]
    host.fmu.freeInstance()
    reference.fmu.terminate()
    reference.fmu.freeInstance()


@pytest.mark.parametrize("wrong, words", [
    ({"token": "{00000000-0000-0000-0000-000000000000}"}, ["instantiationToken"]),
    ({"eventModeUsed": True}, ["eventModeUsed", "hasEventMode"]),
    ({"requiredIntermediateVariables": [1]}, ["intermediate"]),
])
def test_instantiation_the_fmu_cannot_serve_fails_with_a_reason(fmus3, wrong, words):
    messages = []
    with pytest.raises(Exception, match="instantiate"):
        Host(fmus3["TruckMultibody"], messages=messages, **wrong)
    assert any(all(w in m for w in words) for _, m in messages), messages


def test_fmu_state_get_set_and_serialise_restore_the_run(fmus3):
    """A state taken mid-run, serialised and read back, restores the run: the steps after it
    repeat to the bit, also in a second instance."""
    host = Host(fmus3["TruckMultibody"], "state")
    host.fmu.enterInitializationMode(startTime=0.0)
    host.set(["a_y"], [-2.0])
    host.fmu.exitInitializationMode()
    for k in range(100):
        host.fmu.doStep(k * 1e-3, 1e-3)
    state = host.fmu.getFMUState()
    data = host.fmu.serializeFMUState(state)
    for k in range(100, 200):
        host.fmu.doStep(k * 1e-3, 1e-3)
    after = host.get(["roll", "x"], 5)
    host.fmu.setFMUState(host.fmu.deserializeFMUState(data))
    for k in range(100, 200):
        host.fmu.doStep(k * 1e-3, 1e-3)
    assert host.get(["roll", "x"], 5) == after
    other = Host(fmus3["TruckMultibody"], "other")
    other.fmu.setFMUState(other.fmu.deserializeFMUState(data))
    for k in range(100, 200):
        other.fmu.doStep(k * 1e-3, 1e-3)
    assert other.get(["roll", "x"], 5) == after
    host.fmu.freeFMUState(state)
    for h in (host, other):
        h.fmu.terminate()
        h.fmu.freeInstance()


def test_the_fmi3_binary_exports_every_fmi3_function_and_needs_no_libpython(fmus3, tmp_path):
    with zipfile.ZipFile(fmus3["TruckMultibody"]) as archive:
        names = archive.namelist()
        (tmp_path / "t.so").write_bytes(archive.read("binaries/x86_64-linux/TruckMultibody.so"))
    assert "binaries/x86_64-windows/TruckMultibody.dll" in names
    assert not any(n.startswith("binaries/linux64") for n in names)
    header = (REPO / "fmus" / "native" / "fmi3" / "fmi3FunctionTypes.h").read_text()
    import re
    wanted = set(re.findall(r"\b(fmi3\w+)TYPE\b", header))
    lib = ctypes.CDLL(str(tmp_path / "t.so"))
    assert all(hasattr(lib, f) for f in wanted), sorted(f for f in wanted if not hasattr(lib, f))
    needed = subprocess.run(["readelf", "-d", str(tmp_path / "t.so")], capture_output=True, text=True).stdout
    assert "libpython" not in needed


def test_the_fmi3_win64_dll_exports_every_fmi3_function_and_imports_no_python(fmus3):
    pefile = pytest.importorskip("pefile")
    import re
    with zipfile.ZipFile(fmus3["PneumaticSuspensionOE"]) as archive:
        pe = pefile.PE(data=archive.read("binaries/x86_64-windows/PneumaticSuspensionOE.dll"))
    assert pe.FILE_HEADER.Machine == pefile.MACHINE_TYPE["IMAGE_FILE_MACHINE_AMD64"] and pe.is_dll()
    exported = {e.name.decode() for e in pe.DIRECTORY_ENTRY_EXPORT.symbols if e.name}
    header = (REPO / "fmus" / "native" / "fmi3" / "fmi3FunctionTypes.h").read_text()
    assert exported == set(re.findall(r"\b(fmi3\w+)TYPE\b", header))
    imported = {entry.dll.decode().lower() for entry in pe.DIRECTORY_ENTRY_IMPORT}
    assert not any(dll.startswith("python") for dll in imported)


def test_c_host_with_an_empty_environment_runs_the_fmi3_truck(fmus3, tmp_path):
    """A C program with no environment (no PATH, no PYTHONPATH) loads the FMI 3.0 truck, is
    refused a step before initialisation with a logged reason, runs 1000 steps and reads the
    drive-axle compression array in one call: roll and x equal fmpy's to the bit."""
    from pneumaroll.fmus.builder.native_build import NATIVE_DIR, compiler
    exe = tmp_path / "c_host3"
    proc = subprocess.run(compiler() + ["-O1", "-I", str(NATIVE_DIR / "fmi3"), "-o", str(exe),
                                        str(REPO / "fmus" / "examples" / "c_host3.c"), "-ldl"],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    folder = tmp_path / "truck"
    with zipfile.ZipFile(fmus3["TruckMultibody"]) as archive:
        archive.extractall(folder)
    host = Host(fmus3["TruckMultibody"], "expected")
    host.fmu.enterInitializationMode(startTime=0.0)
    host.set(["a_y"], [-1.5])
    host.fmu.exitInitializationMode()
    for k in range(1000):
        host.fmu.doStep(k * 1e-3, 1e-3)
    _, expected = host.get(["roll", "x"], 5)
    vr = host.vr
    blas = {k: v for k, v in os.environ.items() if k.startswith("OPENBLAS_")}
    proc = subprocess.run([str(exe), str(folder / "binaries" / "x86_64-linux" / "TruckMultibody.so"),
                           str(folder / "resources") + "/", host.md.instantiationToken, str(vr["a_y"]),
                           str(vr["roll"]), str(vr["x"]), "-1.5"],
                          capture_output=True, text=True, timeout=300, env=blas)
    assert proc.returncode == 0, proc.stdout[-2000:]
    assert "not allowed in state Instantiated" in proc.stdout
    line = next(ln for ln in proc.stdout.splitlines() if "roll(1 s)" in ln)
    numbers = [float(w) for w in line.replace(",", " ").split() if w[0] in "-0123456789"]
    assert numbers[-5:] == expected  # roll, then the four drive-axle compressions


EXIT_RUNS = int(os.environ.get("PNEUMAROLL_EXIT_RUNS", "4"))


@pytest.mark.parametrize("name", NAMES[:3])
def test_plain_fmpy_script_never_aborts_fmi3(fmus3, name):
    """Instantiate, free, instantiate, initialise, 200 steps, terminate, free, exit, in a fresh
    process: every run exits 0 with the same outputs (PNEUMAROLL_EXIT_RUNS=100 for the full
    measurement)."""
    from concurrent.futures import ThreadPoolExecutor
    def one(_):
        return subprocess.run([sys.executable, str(HERE / "native_probe3.py"), str(fmus3[name])],
                              capture_output=True, text=True, timeout=120)
    with ThreadPoolExecutor(max_workers=2) as pool:
        runs = list(pool.map(one, range(EXIT_RUNS)))
    failed = [(p.returncode, p.stderr[-300:]) for p in runs if p.returncode != 0]
    assert not failed, f"{len(failed)} of {EXIT_RUNS} runs failed: {failed[0]}"
    assert len({p.stdout for p in runs}) == 1


def test_export_ssp_of_the_fmi3_fmus_connects_arrays_and_runs_like_the_fmi2_package(fmus, fmus3, tmp_path):
    """The FMI 3.0 package connects truck and pneumatics array to array (x, v, F; z_r from
    the scenario), and pneumaroll runs it to the same numbers as the FMI 2.0 package."""
    from pneumaroll.orchestrator.ssp.execute import run_package
    from pneumaroll.orchestrator.ssp.export import export_ssp
    fmu_dir = str(fmus["TruckMultibody"].parent)
    results = {}
    for version in (2, 3):
        out = export_ssp("cornering", "oe", tmp_path / f"c{version}.ssp", fmu_dir=fmu_dir,
                         fmi_version=version)
        with zipfile.ZipFile(out) as archive:
            ssd = ET.fromstring(archive.read("SystemStructure.ssd"))
        links = {(c.get("startElement"), c.get("startConnector"), c.get("endConnector"))
                 for c in ssd.iter("{http://ssp-standard.org/SSP1/SystemStructureDescription}Connection")}
        arrays = {("truck", "x", "x"), ("truck", "v", "v"), ("pneumatics", "F", "F"), ("scenario", "z_r", "z_r")}
        assert (arrays <= links) == (version == 3) and len(links) == (7 if version == 3 else 19)
        results[version] = run_package(out, stop_time=1.0)
    for name in results[2].names:
        assert np.array_equal(results[2][name], results[3][name]), name


# ------------------------------------------------- early return and intermediate update

def _drive(host, t, rate, x0=0.0):
    """Set every airspring to compression ``x0 + rate t`` and rate ``rate``."""
    host.set(["x", "v"], [x0 + rate * t] * 4 + [rate] * 4)


def _step(host, t, h):
    flags = [ctypes.c_bool() for _ in range(3)]
    last = ctypes.c_double()
    status = host.call("fmi3DoStep", t, h, True, *[ctypes.byref(f) for f in flags], ctypes.byref(last))
    return status, flags[2].value, last.value


def test_early_return_stops_the_step_at_the_valve_opening_and_closing(fmus3):
    """The OE valve senses ml; its compression rises at 30 mm/s through the +8 mm dead-band
    edge at t = 0.8/3 s, then falls back through it: with earlyReturnAllowed each step that
    holds a crossing ends there (within 1e-12 s), the valve flow is zero at the edge and not
    after it; without, the steps run to their ends."""
    from pneumaroll.layout import OE
    band, rate, H = OE.defaults["dead_band"], 0.03, 0.05
    host = Host(fmus3["PneumaticSuspensionOE"], "early", earlyReturnAllowed=True)
    plain = Host(fmus3["PneumaticSuspensionOE"], "plain")
    for h in (host, plain):
        h.fmu.enterInitializationMode(startTime=0.0)
        _drive(h, 0.0, rate)
        h.fmu.exitInitializationMode()
    t, events = 0.0, []
    while t < 0.3 - 1e-12:
        _drive(host, t, rate)
        status, early, last = _step(host, t, min(H, 0.3 - t))
        assert status == 0
        if early:
            events.append(last)
            assert host.get(["mdot_valve"], 1)[1] == [0.0]  # at the edge: still closed
        t = last
    assert events == [pytest.approx(band / rate, abs=1e-12)]
    _drive(host, t, rate)
    assert host.get(["mdot_valve"], 1)[1][0] > 0.0  # beyond the edge: supplying
    # Back down from x = 9 mm at 30 mm/s: the valve closes at the edge again.
    x_top, t_top, t = 0.009, t, t
    while t < t_top + 0.1 - 1e-12:
        _drive(host, t - t_top, -rate, x_top)
        status, early, last = _step(host, t, min(H, t_top + 0.1 - t))
        if early:
            events.append(last)
        t = last
    assert events[1] == pytest.approx(t_top + (x_top - band) / rate, abs=1e-12)
    # The host that does not allow it: whole steps, no early return.
    t = 0.0
    while t < 0.3 - 1e-12:
        _drive(plain, t, rate)
        status, early, last = _step(plain, t, H)
        assert status == 0 and not early and last == pytest.approx(t + H, abs=1e-15)
        t += H
    for h in (host, plain):
        h.fmu.terminate()
        h.fmu.freeInstance()


def test_intermediate_update_lets_the_host_set_the_spring_motion_inside_a_step(fmus3):
    """With an intermediate-update callback the pneumatic FMU stops at each of its 1 ms
    sub-steps inside a 20 ms step: a host that sets the exact sinusoidal motion there gets the
    1 ms run's forces (to round-off), one that sets nothing gets the plain 20 ms run's; the
    first is far closer to the 1 ms run than the second."""
    import math
    A, w, H, T = 0.02, 2 * math.pi * 3.0, 0.02, 0.2
    motion = lambda t: [A * math.sin(w * t)] * 4 + [A * w * math.cos(w * t)] * 4  # noqa: E731

    def run(step, update=None):
        box = {}
        def on_update(env, t, set_requested, get_allowed, finished, can_return, early, when):
            box.setdefault("times", []).append(t)
            if update == "exact" and set_requested:
                box["host"].set(["x", "v"], motion(t))
        host = Host(fmus3["PneumaticSuspensionOE"], "update", intermediateUpdate=on_update if update else None)
        box["host"] = host
        host.fmu.enterInitializationMode(startTime=0.0)
        host.set(["x", "v"], motion(0.0))
        host.fmu.exitInitializationMode()
        n = round(T / step)
        for k in range(n):
            host.set(["x", "v"], motion(k * step))
            assert _step(host, k * step, step)[0] == 0
        forces = host.get(["F"], 4)[1]
        host.fmu.terminate()
        host.fmu.freeInstance()
        return np.array(forces), box.get("times", [])

    fine, _ = run(1e-3)
    coarse, _ = run(H)
    silent, times = run(H, "silent")
    exact, _ = run(H, "exact")
    assert times[:19] == pytest.approx([i * 1e-3 for i in range(1, 20)], abs=1e-15)
    assert len(times) == 19 * round(T / H)
    assert np.allclose(silent, coarse, rtol=1e-12, atol=0)
    assert np.allclose(exact, fine, rtol=1e-11, atol=0)
    assert np.max(np.abs(coarse - fine)) > 1e3 * np.max(np.abs(exact - fine))


def test_early_return_stops_the_truck_step_at_a_wheel_lift_off(fmus3):
    """The truck alone at a_y = -4 m/s2 (its airspring forces held) lifts its front right
    wheel about 0.5 s in: the step of 0.01 s that holds the lift-off ends at it, the wheel's
    load 0 there; a step from the same state to 1e-7 s before that instant leaves every wheel
    on the ground, and one to 1e-7 s after it ends at the same instant again."""
    host = Host(fmus3["TruckMultibody"], "lift", earlyReturnAllowed=True)
    host.fmu.enterInitializationMode(startTime=0.0)
    host.set(["a_y"], [-4.0])
    host.fmu.exitInitializationMode()
    t, H, event = 0.0, 0.01, None
    while t < 1.0 and event is None:
        state = host.fmu.getFMUState()
        status, early, last = _step(host, t, H)
        assert status == 0
        if early:
            event = (t, last, state)
        else:
            host.fmu.freeFMUState(state)
        t = last
    assert event is not None, "no lift-off"
    start, instant, state = event
    assert start < instant < start + H and 0.3 < instant < 0.8
    assert min(host.get(["F_tire_fl", "F_tire_fr"], 2)[1]) == 0.0
    host.fmu.setFMUState(state)
    status, early, last = _step(host, start, instant - 1e-7 - start)
    assert status == 0 and not early and min(host.get(["F_tire_fl", "F_tire_fr"], 2)[1]) > 0.0
    host.fmu.setFMUState(state)  # a step past the instant ends at it again
    status, early, last = _step(host, start, instant + 1e-7 - start)
    assert status == 0 and early and abs(last - instant) < 1e-9
    host.fmu.freeFMUState(state)
    host.fmu.terminate()
    host.fmu.freeInstance()


def test_early_return_at_the_valves_own_dead_band_of_a_pair_sensing_layout(fmus3, tmp_path):
    """examples/layouts/cross_member.toml: one valve on a cross-member senses the mean of ml
    and mr and has a dead band of its own (5 mm; the layout's is 6 mm).  With ml rising at
    40 mm/s and mr at 20 mm/s the mean crosses 5 mm at t = 1/6 s: the step that holds that
    instant ends there, not at the layout's 6 mm (0.2 s)."""
    from pneumaroll.fmus.builder.layout_fmu import build_layout_fmu
    from pneumaroll.orchestrator.inputs.layout_files import read_layout
    layout = read_layout(REPO / "examples" / "layouts" / "cross_member.toml")
    (valve,) = layout.valves
    assert (valve.dead_band, layout.defaults["dead_band"]) == (0.005, 0.006)
    path = build_layout_fmu(layout, tmp_path, fmi_version=3)
    host = Host(path, "cross", earlyReturnAllowed=True)
    rates = [0.04, 0.02, 0.03, 0.03]

    def drive(t):
        host.set(["x", "v"], [r * t for r in rates] + rates)

    host.fmu.enterInitializationMode(startTime=0.0)
    drive(0.0)
    host.fmu.exitInitializationMode()
    t, events = 0.0, []
    while t < 0.25 - 1e-12:
        drive(t)
        status, early, last = _step(host, t, min(0.05, 0.25 - t))
        assert status == 0, host.errors()
        if early:
            events.append(last)
        t = last
    assert events == [pytest.approx(0.005 / 0.03, abs=1e-12)]
    host.fmu.terminate()
    host.fmu.freeInstance()


# ------------------------------------------------- states without sense, freeing in a callback
def _pneumatic_host(fmus3, name="sense", **instantiate):
    host = Host(fmus3["PneumaticSuspensionOE"], name, **instantiate)
    host.fmu.enterInitializationMode(startTime=0.0)
    host.fmu.exitInitializationMode()
    return host


@pytest.mark.parametrize("edit, words", [
    (lambda doc: doc["core"]["y"].__setitem__(0, 0.0), ["air mass m_ml = 0.0 kg is not in (0,"]),
    (lambda doc: doc["core"]["y"].__setitem__(1, 1e6), ["air mass m_mr = 1000000.0 kg"]),
    (lambda doc: doc["__fmi2_machine__"].__setitem__(0, 12345), ["state-machine state 12345"]),
    (lambda doc: doc["__fmi2_machine__"].__setitem__(0, 64), ["state-machine state 64"]),
])
def test_an_edited_state_without_sense_is_refused_and_the_instance_goes_on(python_fmus3, edit, words):
    """A serialised FMI 3.0 state of the right form but without physical sense (an air mass 0
    or 1e6 kg) or with a state-machine code no state is saved in (12345; 64, the intermediate
    update's, outside a step) is refused when read, fmi3Error with the reason logged; the
    instance steps on as before."""
    import json
    host = _pneumatic_host(python_fmus3)
    for k in range(5):
        assert _step(host, k * 1e-3, 1e-3)[0] == 0
    state = host.fmu.getFMUState()
    doc = json.loads(bytes(host.fmu.serializeFMUState(state)))
    edit(doc)
    data = json.dumps(doc).encode()
    buffer = (ctypes.c_uint8 * len(data)).from_buffer_copy(data)
    out = ctypes.c_void_p()
    assert host.call("fmi3DeserializeFMUState", buffer, len(data), ctypes.byref(out)) == ERROR
    errors = host.errors()
    assert any(all(w in m for w in words) for m in errors), errors
    assert _step(host, 5e-3, 1e-3)[0] == 0 and host.get(["F"], 4)[0] == 0
    host.fmu.freeFMUState(state)
    host.fmu.terminate()
    host.fmu.freeInstance()


def test_a_compression_past_the_stroke_is_logged_once_per_airspring_and_end(fmus3):
    """x = 0.1 m > stroke_jounce (0.0889 m) on ml and mr for two steps: one warning each,
    naming the corner, the end and the travel; the steps succeed."""
    host = Host(fmus3["PneumaticSuspensionOE"], "stroke")
    host.fmu.enterInitializationMode(startTime=0.0)
    host.fmu.exitInitializationMode()
    for k in range(2):
        host.set(["x", "v"], [0.1, 0.1, 0.0, 0.0] + [0.0] * 4)
        assert _step(host, k * 0.01, 0.01)[0] == 0
    warnings = [m for s, m in host.messages if "beyond the airspring" in m]
    assert len(warnings) == 2 and all("jounce stroke of 0.0889 m" in m for m in warnings)
    assert [m.split()[0] for m in warnings] == ["x_ml", "x_mr"]
    host.fmu.terminate()
    host.fmu.freeInstance()


def test_freeing_the_instance_from_the_intermediate_update_callback_is_deferred(fmus3):
    """fmi3FreeInstance called from inside the intermediate-update callback does not free the
    instance under the step's feet: the free waits until fmi3DoStep returns (fmi3Error, the
    reason logged, no further callback of that step); the process goes on."""
    calls = []

    def on_update(env, t, set_requested, get_allowed, finished, can_return, early, when):
        calls.append(t)
        if len(calls) == 1:
            box["host"].raw.fmi3FreeInstance(box["host"].fmu.component)

    box = {}
    box["host"] = host = _pneumatic_host(fmus3, "freed", intermediateUpdate=on_update)
    status, _, _ = _step(host, 0.0, 0.02)
    assert status == ERROR and len(calls) == 1
    assert any("fmi3FreeInstance: called from the intermediate-update callback" in m
               for m in host.errors())
    other = _pneumatic_host(fmus3, "after")  # the process and the binary go on
    assert _step(other, 0.0, 1e-3)[0] == 0
    other.fmu.terminate()
    other.fmu.freeInstance()
