"""The native pneumatic FMUs' error-controlled sub-steps, radially compliant airsprings and
transport delay against the Python-runtime FMUs (docs/native.md): step for step and in whole
co-simulations, bit for bit, FMU states with packets of air in transit, and what stays
refused, in its words."""
import math
import re
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, defaultCallbacks, fmi2CallbackFunctions,
                       fmi2CallbackLoggerTYPE)

from pneumaroll.fmus.builder import native_network
from pneumaroll.fmus.builder.build import FMUS, _layout_of
from pneumaroll.fmus.builder.layout_fmu import build_layout_fmu
from pneumaroll.orchestrator import run
from pneumaroll.orchestrator.inputs.layout_files import read_layout

REPO = Path(__file__).resolve().parents[1]
CROSS_MEMBER = REPO / "examples" / "layouts" / "cross_member.toml"
CORNERS = ("ml", "mr", "rl", "rr")
CAPACITY = int(re.search(r"#define PR_TRANSIT_CAPACITY (\d+)",
                         (REPO / "fmus" / "native" / "transit.h").read_text()).group(1))


def _native(python_fmu, folder, layout):
    """The native twin of a Python-runtime pneumatic FMU (linux64, the file's own name)."""
    folder.mkdir(exist_ok=True)
    return native_network.build_native(python_fmu, folder / Path(python_fmu).name, None,
                                       platforms=("linux64",), layout=layout)


@pytest.fixture(scope="module")
def oe(fmus, tmp_path_factory):
    """(native, Python-runtime) OE FMUs."""
    python = fmus["PneumaticSuspensionOE"]
    layout = _layout_of(FMUS["PneumaticSuspensionOE"][2])
    return _native(python, tmp_path_factory.mktemp("native_oe"), layout), python


@pytest.fixture(scope="module")
def cross_member(tmp_path_factory):
    """(native, Python-runtime) FMUs of the layout file whose side hoses have a delay."""
    python = build_layout_fmu(read_layout(CROSS_MEMBER), tmp_path_factory.mktemp("python_cm"),
                              runtime="python")
    return _native(python, tmp_path_factory.mktemp("native_cm"), read_layout(CROSS_MEMBER)), python


class Slave:
    """One FMI 2.0 instance, driven by sinusoidal compressions (and their derivatives); the
    FMU's messages in ``messages``."""

    def __init__(self, path, params=(), booleans=(), initialise=True):
        md = read_model_description(str(path))
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)),
                             modelIdentifier=md.coSimulation.modelIdentifier, instanceName="s")
        self.messages = []
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(
            lambda env, name, status, category, text: self.messages.append(text.decode()))
        callbacks.allocateMemory = defaultCallbacks.allocateMemory
        callbacks.freeMemory = defaultCallbacks.freeMemory
        self._callbacks = callbacks  # kept alive as long as the instance
        self.fmu.instantiate(loggingOn=True, callbacks=callbacks)
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.outputs = [self.vr[v.name] for v in md.modelVariables if v.causality == "output"]
        if initialise:
            self.initialise(params, booleans)

    def initialise(self, params=(), booleans=()):
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        for name, value in dict(params).items():
            self.fmu.setReal([self.vr[name]], [value])
        for name, value in dict(booleans).items():
            self.fmu.setBoolean([self.vr[name]], [value])
        self.fmu.exitInitializationMode()

    def step(self, t, H, derivatives=False):
        w = 2 * math.pi * 1.5
        x = [0.03 * math.sin(w * t + j) + 0.01 * j for j in range(4)]
        v = [0.03 * w * math.cos(w * t + j) for j in range(4)]
        self.fmu.setReal([self.vr["x_" + c] for c in CORNERS] + [self.vr["v_" + c] for c in CORNERS], x + v)
        if derivatives:
            vrs = [self.vr["x_" + c] for c in CORNERS]
            self.fmu.setRealInputDerivatives(vrs, [2] * 4, [-w * w * (xi - 0.01 * j) for j, xi in enumerate(x)])
        try:
            self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=H)
            status = 0
        except FMICallException as exc:  # a discard or an error
            status = exc.status
        return status, self.fmu.getReal(self.outputs)

    def run(self, n, H, first=0, derivatives=False):
        return np.array([self.step((first + i) * H, H, derivatives)[1] for i in range(n)])

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


def _both(pair, n, H, params=(), booleans=(), state_at=None, derivatives=False):
    """Each FMU's outputs over n steps; with state_at, the steps after a state serialised
    there, restored at the end and replayed."""
    runs = []
    for path in pair:
        slave = Slave(path, params, booleans)
        first = slave.run(state_at or n, H, derivatives=derivatives)
        if state_at is None:
            runs.append((first, None))
        else:
            blob = slave.fmu.serializeFMUstate(slave.fmu.getFMUstate())
            rest = slave.run(n - state_at, H, state_at, derivatives)
            slave.fmu.setFMUstate(slave.fmu.deSerializeFMUstate(blob))
            replay = slave.run(n - state_at, H, state_at, derivatives)
            assert np.array_equal(replay, rest), path
            runs.append((np.vstack([first, rest]), blob))
        slave.close()
    return runs


# ------------------------------------------------------------- error-controlled sub-steps

@pytest.mark.parametrize("params, H, derivatives", [
    ({"substep_tolerance": 1e-6}, 1e-3, False),
    ({"substep_tolerance": 1e-9, "max_substep": 5e-3}, 4e-3, True),  # several trials a step
])
def test_controlled_substeps_step_for_step_as_the_python_fmu(oe, params, H, derivatives):
    (native, _), (python, _) = _both(oe, 120, H, params, state_at=60, derivatives=derivatives)
    assert np.array_equal(native, python)
    fixed = Slave(oe[0]).run(120, H, derivatives=derivatives)
    assert not np.array_equal(native, fixed)  # the tolerance chose other sub-steps


def _refusal(path, params=(), booleans=()):
    """The messages of an instance whose parameters fmi2ExitInitializationMode refuses."""
    slave = Slave(path, initialise=False)
    with pytest.raises(Exception, match="fmi2ExitInitializationMode failed with status 3"):
        slave.initialise(params, booleans)
    slave.fmu.freeInstance()
    return "\n".join(slave.messages)


def test_a_tolerance_the_python_checks_refuse_is_refused_in_their_words(oe):
    words = "substep_tolerance must be 0 (fixed sub-steps) or at least"
    for path in oe:
        assert words in _refusal(path, {"substep_tolerance": 1e-13})


def _folder_of(pneumatics):
    """A folder with the default FMU set and the pneumatic FMU ``pneumatics`` in place of its
    twin (a master's ``fmu_dir``)."""
    folder = Path(pneumatics).parent / "set"
    if not folder.exists():
        folder.mkdir()
        for path in Path(REPO / "build" / "fmus").glob("*.fmu"):
            shutil.copy(path, folder / path.name)
        shutil.copy(pneumatics, folder / Path(pneumatics).name)
    return folder


def test_a_cosimulation_with_controlled_substeps_is_the_pythons_bit_for_bit(fmus, oe):
    python_dir = Path(fmus["PneumaticSuspensionOE"]).parent
    overrides = {"pneumatics.substep_tolerance": 1e-7}
    native = run("bump", layout="oe", fmu_dir=_folder_of(oe[0]), overrides=overrides)
    python = run("bump", layout="oe", fmu_dir=python_dir, overrides=overrides)
    assert native.success and native.names == python.names
    for name in native.names:
        assert np.array_equal(native[name], python[name]), name


# ----------------------------------------------------------- radially compliant airsprings

def test_radially_compliant_airsprings_step_for_step_as_the_python_fmu(oe):
    """Their plan is a variant like the others (the airsprings' own iteration translated with
    the kernel), here with a valve lag and input derivatives (without both:
    ``test_runtimes_agree``), a state serialised mid-run restored to the same bits."""
    params = {"radial_compliance": 5e-9, "tau_valve": 0.03}
    (native, _), (python, _) = _both(oe, 100, 1e-3, params, state_at=60, derivatives=True)
    assert np.array_equal(native, python)
    rigid = Slave(oe[0], {"tau_valve": 0.03})
    assert not np.array_equal(native, rigid.run(100, 1e-3, derivatives=True))
    rigid.close()


def test_the_heat_model_with_compliant_airsprings_stays_refused_in_the_pythons_words(oe):
    for path in oe:
        said = _refusal(path, {"radial_compliance": 1e-9, "heat_transfer_coefficient": 10.0})
        assert "heat_transfer_coefficient > 0 needs radial_compliance 0" in said, said


# ------------------------------------------------------------------- transport delay

def test_transport_delay_step_for_step_with_packets_in_the_fmu_state(cross_member):
    (native, blob), (python, _) = _both(cross_member, 160, 2.5e-4, state_at=90)
    assert np.array_equal(native, python)
    counts = _packet_counts(blob)
    assert all(c > 0 for c in counts), counts  # the state restored held packets in transit


def _packet_counts(blob):
    """Each delayed hose's packet count in a native FMU state (the model state ends the blob:
    per hose its count and CAPACITY packets)."""
    doubles = np.frombuffer(bytes(blob)[-8 * 2 * (1 + 3 * CAPACITY):], dtype=float)
    return [doubles[k * (1 + 3 * CAPACITY)] for k in range(2)]


def test_a_state_with_a_damaged_packet_count_is_refused_and_the_instance_unchanged(cross_member):
    slave = Slave(cross_member[0])
    before = slave.run(40, 1e-3)
    blob = bytearray(slave.fmu.serializeFMUstate(slave.fmu.getFMUstate()))
    at = len(blob) - 8 * 2 * (1 + 3 * CAPACITY)
    blob[at:at + 8] = np.array([CAPACITY + 1.0]).tobytes()
    with pytest.raises(Exception, match="status 3"):
        slave.fmu.setFMUstate(slave.fmu.deSerializeFMUstate(bytes(blob)))
    after = slave.run(1, 1e-3, 40)
    fresh = Slave(cross_member[0])
    assert np.array_equal(fresh.run(41, 1e-3)[40:], after) and len(before) == 40
    slave.close(), fresh.close()


def test_more_packets_than_a_queue_holds_discard_the_step_naming_the_hose(cross_member):
    """Steps of 3 us under a delay of 4.1 ms (1.4 m of hose) put about 1360 packets in transit:
    the step that would hold more than the queue's capacity (256) is discarded, the state
    kept."""
    slave = Slave(cross_member[0])
    H, status, k = 3e-6, 0, 0
    while status == 0 and k < 2 * CAPACITY:
        status, out = slave.step(k * H, H)
        k += 1
    assert status == 2 and CAPACITY - 2 <= k <= CAPACITY + 2
    assert f"hose ml-rl would hold more than {CAPACITY} packets of air in transit" in slave.messages[-1]
    kept = slave.fmu.getReal(slave.outputs)
    status, again = slave.step((k - 1) * H, H)
    assert status == 2 and again == kept  # the state before the step, refused again
    slave.close()


def test_a_cosimulation_with_a_transport_delay_is_the_pythons_bit_for_bit(fmus, cross_member):
    native_dir, python_dir = _folder_of(cross_member[0]), _folder_of(cross_member[1])
    with zipfile.ZipFile(native_dir / Path(cross_member[0]).name) as archive:
        assert 'needsExecutionTool="false"' in archive.read("modelDescription.xml").decode()
    native = run("bump", layout=str(CROSS_MEMBER), fmu_dir=native_dir)
    python = run("bump", layout=str(CROSS_MEMBER), fmu_dir=python_dir)
    assert native.success and native.names == python.names
    for name in native.names:
        assert np.array_equal(native[name], python[name]), name


def test_transport_delay_on_oe_is_a_variant_stepped_as_the_python_fmu(oe):
    """OE's three hoses between airsprings are delayed with transport_delay true: another
    plan, which the native FMU carries as a variant (with the valve lag too)."""
    for params in ({}, {"tau_valve": 0.05}):
        (native, blob), (python, _) = _both(oe, 120, 1e-3, params,
                                            booleans={"transport_delay": True}, state_at=70)
        assert np.array_equal(native, python)
        fixed = Slave(oe[0], params).run(120, 1e-3)
        assert not np.array_equal(native, fixed)  # the delay acted


def test_what_the_python_refuses_stays_refused_in_its_words(oe, cross_member):
    """A positive tolerance with a transport delay: the parameter (OE) or a layout's own
    delayed hoses (cross_member.toml)."""
    for path in oe:
        said = _refusal(path, {"substep_tolerance": 1e-6}, {"transport_delay": True})
        assert "substep_tolerance > 0 needs transport_delay off" in said, said
    words = ("substep_tolerance > 0 needs fixed sub-steps: the hoses ml-rl, mr-rr have a "
             "transport delay")
    for path in cross_member:
        assert words in _refusal(path, {"substep_tolerance": 1e-6})


@pytest.mark.slow
def test_balanced_takes_a_transport_delay_its_hoses_do_not_have(fmus, tmp_path):
    """The balanced layout's hoses all end at a valve's junction: transport_delay true changes
    nothing of its network, and the native FMU takes it as the Python one does."""
    python = fmus["PneumaticSuspensionBalanced"]
    native = _native(python, tmp_path / "n", _layout_of(FMUS["PneumaticSuspensionBalanced"][2]))
    (a, _), (b, _) = _both((native, python), 80, 1e-3, booleans={"transport_delay": True},
                           params={"substep_tolerance": 0.0})
    assert np.array_equal(a, b)
    (a, _), (b, _) = _both((native, python), 80, 2e-3, params={"substep_tolerance": 1e-8},
                           state_at=40, derivatives=True)
    assert np.array_equal(a, b)


# ------------------------------------------------------------------ the generated parts

def test_a_traced_fsum_compiles_to_pythons_correctly_rounded_sum(tmp_path):
    """math.fsum on traced numbers becomes the C of kernel_c.fsum_c: the same bits where a
    plain sum would round (the total air mass of the error scales is one)."""
    import ctypes
    import subprocess

    from pneumaroll import kernel_c, tracing
    from pneumaroll.kernel_native import compile_command
    values = [1e16, 1.0, -1e16, 3.0e-17, 0.1, 0.2, 0.3]
    trace = tracing.Trace()
    P = [trace.parameter(f"p{k}", v) for k, v in enumerate(values)]
    total = tracing.fsum(P + [0.7])
    assert total.value == math.fsum(values + [0.7]) != sum(values + [0.7])
    source = "\n".join(["#include <math.h>", kernel_c.fsum_c(tracing.FSUM_C_NAME),
                        tracing.c_function(trace, "f", [total]).replace("static int f", "int f")])
    (tmp_path / "f.c").write_text(source)
    subprocess.run(compile_command("f.c", "f.so"), cwd=tmp_path, check=True)
    lib = ctypes.CDLL(str(tmp_path / "f.so"))
    out = (ctypes.c_double * 1)()
    for scale in (1.0, -3.0):
        given = [scale * v for v in values]
        assert lib.f((ctypes.c_double * len(given))(*given), out) == 0
        assert out[0] == math.fsum(given + [0.7])


def test_numbers_that_would_depend_on_the_tolerance_are_refused_at_build_time():
    from types import SimpleNamespace

    from pneumaroll import stepping_c, tracing
    trace = tracing.Trace()
    tol, other = trace.parameter("substep_tolerance", 0.0), trace.parameter("V0", 0.02)
    stepping_c.check_numbers_free_of_tolerance(SimpleNamespace(trace=trace, numbers=[other * 2.0]))
    with pytest.raises(ValueError, match="depends on substep_tolerance"):
        stepping_c.check_numbers_free_of_tolerance(
            SimpleNamespace(trace=trace, numbers=[other * 2.0, other + tol]))


@pytest.fixture(scope="module")
def oe3(fmus, tmp_path_factory):
    """The native FMI 3.0 OE FMU, in a folder with the default set (linux64)."""
    python2 = fmus["PneumaticSuspensionOE"]
    python3 = Path(python2).parent / "PneumaticSuspensionOE_fmi3.fmu"
    native = native_network.build_native(python2, tmp_path_factory.mktemp("oe3") / python3.name,
                                         python3, platforms=("linux64",),
                                         layout=_layout_of(FMUS["PneumaticSuspensionOE"][2]))
    return _folder_of(native)


@pytest.mark.slow
@pytest.mark.parametrize("overrides", [{"pneumatics.transport_delay": True},
                                       {"pneumatics.substep_tolerance": 1e-7}])
def test_fmi3_cosimulations_with_early_returns_are_the_pythons_bit_for_bit(fmus, oe3, overrides):
    """FMI 3.0, the adaptive master (steps of several sizes, FMU states every step, early
    returns at the valves' crossings): the time grid and the controller's next sub-step."""
    kwargs = dict(layout="oe", fmi_version=3, algorithm="adaptive", stop_time=6.0,
                  overrides=overrides)
    ours = run("cornering", fmu_dir=oe3, **kwargs)
    theirs = run("cornering", fmu_dir=Path(fmus["PneumaticSuspensionOE"]).parent, **kwargs)
    assert ours.success and ours.names == theirs.names
    for name in ours.names:
        assert np.array_equal(ours[name], theirs[name]), name
