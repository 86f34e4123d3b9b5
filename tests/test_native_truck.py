"""The native truck model (fmus/native/lti_model.c over the LTI runtime, its numbers generated
from the Python truck by tracing) against the Python truck stepper, step for step: the same
outputs to the documented bound, the same refusals, the same events."""
import ctypes
import dataclasses
import math
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest

from pneumaroll import truck
from pneumaroll.constants import G
from pneumaroll.fmus.builder import native_truck
from pneumaroll.fmus.builder.native_build import NATIVE_DIR
from pneumaroll.kernel_native import zig_cc
from pneumaroll.parameters import TruckParams
from pneumaroll.truck_stepper import TruckStepper

SHIM = Path(__file__).resolve().parent / "native" / "model_shim.c"
N_PARAMETERS = len(dataclasses.fields(TruckParams))
FIRST_INPUT, FIRST_OUTPUT = N_PARAMETERS, N_PARAMETERS + truck.N_INPUT
BOUND = 1e-8
"""Relative difference (to the output's size, at least 1e-3 of its unit) allowed between the
native and the Python truck over a run.  Without a contact switch they differ by the matrix
exponentials' rounding (Pade [13/13] in C against the Python's own, about 1e-12); across a
lift-off by where each bisection lands within its tolerance (1e-9 of the step)."""

D = ctypes.c_double
DP = ctypes.POINTER(D)


@pytest.fixture(scope="module")
def native(fmus, tmp_path_factory):
    folder = tmp_path_factory.mktemp("native_truck")
    description = zipfile.ZipFile(fmus["TruckMultibody"]).read("modelDescription.xml").decode()
    (folder / native_truck.HEADER_NAME).write_text(native_truck.header_source(description))
    sources = [NATIVE_DIR / name for name in ("lti_model.c", "lti.c", "expm.c")] + [SHIM]
    command = zig_cc(RuntimeError("ziglang missing")) + [
        "-shared", "-fPIC", "-O2", "-std=c11", "-ffp-contract=off", "-I", str(folder), "-I",
        str(NATIVE_DIR), "-o", str(folder / "truck.so")] + [str(s) for s in sources] + ["-lm"]
    subprocess.run(command, check=True)
    lib = ctypes.CDLL(str(folder / "truck.so"))
    lib.shim_new.restype = ctypes.c_void_p
    lib.shim_last.restype = ctypes.c_char_p
    lib.shim_start.restype = D
    lib.shim_next_event.restype = D
    for name, args in (("shim_initialize", [ctypes.c_void_p, DP]),
                       ("shim_outputs", [ctypes.c_void_p, DP]),
                       ("shim_step", [ctypes.c_void_p, DP, DP, D, D]),
                       ("shim_next_event", [ctypes.c_void_p, DP, D]),
                       ("shim_get_state", [ctypes.c_void_p, DP]),
                       ("shim_set_state", [ctypes.c_void_p, DP]),
                       ("shim_output_derivative", [ctypes.c_void_p, DP, DP, ctypes.c_int,
                                                   ctypes.c_int, DP]),
                       ("shim_free", [ctypes.c_void_p])):
        getattr(lib, name).argtypes = args
    return lib


class Native:
    """One native truck instance with its values[]."""

    def __init__(self, lib, params, **raw):
        self.lib = lib
        self.model = lib.shim_new()
        n = lib.shim_n_variables()
        self.values = (D * n)(*[lib.shim_start(k) for k in range(n)])
        for k, f in enumerate(dataclasses.fields(TruckParams)):
            self.values[k] = float(raw.get(f.name, getattr(params, f.name)))
        self.status = lib.shim_initialize(self.model, self.values)

    def step(self, t, H, u, derivatives=None):
        self.values[FIRST_INPUT:FIRST_OUTPUT] = list(u)
        d = None if derivatives is None else (D * len(derivatives))(*derivatives)
        status = self.lib.shim_step(self.model, self.values, d, t, H)
        return status, list(self.values[FIRST_OUTPUT:])

    def __del__(self):
        self.lib.shim_free(self.model)


def _difference(got, want):
    got, want = np.array(got), np.array(want)
    return float(np.max(np.abs(got - want) / np.maximum(np.abs(want), 1e-3)))


def _run(lib, params, inputs, T, H=0.005):
    native, python = Native(lib, params), TruckStepper(params)
    assert native.status == 0, lib.shim_last()
    worst, switches, mode = 0.0, 0, python._airborne
    for k in range(round(T / H)):
        u = inputs(k * H)
        status, got = native.step(k * H, H, u)
        assert status == 0, lib.shim_last()
        worst = max(worst, _difference(got, python.advance(H, u)))
        switches += python._airborne != mode
        mode = python._airborne
    return worst, switches


F0 = TruckParams().F0


def _ay(a):
    return [F0] * 4 + [a] + [0.0] * 6


@pytest.mark.parametrize("params", [TruckParams(), TruckParams(body_fixed=True),
                                    TruckParams(roll_inertia_about_cg=True, k_aux_roll=2e5,
                                                h_rc=0.6, h_unsprung=0.5)], ids=range(3))
def test_the_native_truck_steps_as_the_python_one(native, params):
    worst, _ = _run(native, params, lambda t: _ay(-0.15 * G * math.sin(2.0 * t)), 2.0)
    assert worst <= 1e-10  # no contact switch: the matrix exponentials' rounding alone


def test_across_lift_off_and_landing(native):
    # a_y up to 0.75 g and back: the right wheels lift and land again
    worst, switches = _run(native, TruckParams(),
                           lambda t: _ay(-0.75 * G * math.sin(math.pi * t / 4.0)), 4.0)
    assert switches >= 2
    assert worst <= BOUND


def test_a_road_bump(native):
    bump = lambda t: [F0] * 4 + [0.0] + [0.03 if 0.5 <= t < 0.6 else 0.0] * 6
    worst, _ = _run(native, TruckParams(), bump, 1.5)
    assert worst <= BOUND


def test_input_derivatives_move_the_inputs_as_in_python(native):
    params = TruckParams()
    n, python = Native(native, params), TruckStepper(params)
    H, order = 0.01, native_truck.max_derivative_order()
    worst = 0.0
    for k in range(100):
        t = k * H
        u = _ay(-0.3 * G * math.sin(t))
        rate = -0.3 * G * math.cos(t)
        derivatives = [0.0] * (len(n.values) * order)
        derivatives[(FIRST_INPUT + 4) * order] = rate
        status, got = n.step(t, H, u, derivatives)
        assert status == 0
        worst = max(worst, _difference(got, python.advance(H, u, {(4, 1): rate})))
    assert worst <= 1e-10


def test_a_refused_parameter_is_named(native):
    with pytest.raises(ValueError, match="truck.m_ur must be > 0"):
        TruckParams(m_ur=-5.0)
    bad = Native(native, TruckParams(), m_ur=-5.0)
    assert bad.status == 3
    assert native.shim_last().decode() == "parameters refused: truck.m_ur must be > 0"


def test_an_input_outside_the_domain_discards_and_keeps_the_state(native):
    params = TruckParams()
    n, python = Native(native, params), TruckStepper(params)
    status, _ = n.step(0.0, 0.01, _ay(-11 * G))
    assert status == 2
    assert "truck input a_y = " in native.shim_last().decode()
    assert "outside the model's domain (|a_y| <= 98.0665)" in native.shim_last().decode()
    _, got = n.step(0.0, 0.01, _ay(-2.0))
    assert _difference(got, python.advance(0.01, _ay(-2.0))) <= 1e-12


def test_the_next_event_is_the_pythons(native):
    params = TruckParams()
    n, python = Native(native, params), TruckStepper(params)
    u = _ay(-0.7 * G)
    for k in range(200):  # towards the lift-off under a held 0.7 g
        n.step(k * 0.01, 0.01, u)
        python.advance(0.01, u)
    n.values[FIRST_INPUT:FIRST_OUTPUT] = u
    event = native.shim_next_event(n.model, n.values, 0.5)
    want = python.first_event(0.5, u)
    if want is None:
        assert event >= 0.5
    else:
        assert abs(event - want) <= 1e-9


def test_a_state_round_trip_continues_the_run(native):
    params = TruckParams()
    a, b = Native(native, params), Native(native, params)
    for k in range(50):
        a.step(k * 0.01, 0.01, _ay(-0.8 * G))
    state = (D * native.shim_state_size())()
    native.shim_get_state(a.model, state)
    assert native.shim_set_state(b.model, state) == 0
    assert a.step(0.5, 0.01, _ay(-0.8 * G))[1] == b.step(0.5, 0.01, _ay(-0.8 * G))[1]
    state[3] = math.nan
    assert native.shim_set_state(b.model, state) == 3
