"""The native FMUs' physics-free C runtime (fmus/native/expm.c, fmus/native/lti.c;
docs/native_runtime.md): the matrix exponential against scipy's and the project's, and the
linear model with unilateral contacts, filled with the truck's numbers, against TruckStepper
step for step (a lateral acceleration ramp, a road bump, wheels lifting off and landing; inputs
held and moving along their derivatives)."""
from __future__ import annotations

import ctypes
import math
import subprocess
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg

from pneumaroll import truck
from pneumaroll.constants import G
from pneumaroll.kernel_native import CFLAGS, PLATFORMS, host_platform, zig_cc
from pneumaroll.linalg import expm as numpy_expm
from pneumaroll.parameters import TruckParams
from pneumaroll.truck_stepper import MAX_STATE_MAGNITUDE, TruckStepper

REPO = Path(__file__).resolve().parent.parent
NATIVE = REPO / "fmus" / "native"
SHIM = Path(__file__).resolve().parent / "data" / "lti_shim.c"
N, M = truck.N_STATE, truck.N_INPUT

EXPM_BOUND = 1e-13
"""Relative (Frobenius) difference of expm.c from scipy.linalg.expm and pneumaroll.linalg.expm
on the truck's step matrices (steps up to 0.02 s; measured at most 3.9e-14) and on random
matrices of 1-norm up to 140 (2.4e-14): the implementations differ by their rounding only (at
h = 0.1 s scipy's and linalg.py's differ by 3.5e-13 from each other, the matrix's
conditioning)."""
STEP_BOUND = 1e-11
"""Largest relative difference (normwise, per step) of the C runtime's states and outputs from
TruckStepper's over the scenarios below (the contact modes equal at every step): measured at
most 9.4e-13, from the matrix exponentials' rounding (about 1e-15 relative for one step matrix)
carried through hundreds of steps and the bisections' pieces."""
EVENT_BOUND = 1e-9
"""lti_first_event against TruckStepper.first_event [s] (both bisect to 1e-10 s)."""

D = ctypes.c_double
P = ctypes.POINTER(D)


@pytest.fixture(scope="module")
def lib(tmp_path_factory):
    folder = tmp_path_factory.mktemp("lti")
    output = folder / "lti.so"
    sources = [NATIVE / "expm.c", NATIVE / "lti.c", SHIM]
    # The linux64 FMUs' target (baseline x86-64, as shipped) where this is that platform.
    target = ["-target", PLATFORMS["linux64"][0]] if host_platform() == "linux64" else []
    command = (zig_cc(RuntimeError("the runtime's test needs the 'ziglang' package"))
               + target + CFLAGS + ["-fPIC", "-I", str(NATIVE), "-o", str(output)]
               + [str(s) for s in sources] + ["-lm"])
    proc = subprocess.run(command, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    lib = ctypes.CDLL(str(output))
    lib.expm_work_doubles.restype = ctypes.c_size_t
    lib.shim_new.restype = ctypes.c_void_p
    lib.shim_instance.restype = ctypes.c_void_p
    lib.shim_instance.argtypes = lib.shim_free.argtypes = [ctypes.c_void_p]
    lib.shim_problem.restype = ctypes.c_char_p
    lib.shim_problem.argtypes = [ctypes.c_void_p]
    lib.lti_step.argtypes = [ctypes.c_void_p, P, P, D]
    lib.lti_outputs.argtypes = [ctypes.c_void_p, P, P]
    lib.lti_output_derivatives.argtypes = [ctypes.c_void_p, P, P, P, P]
    lib.lti_first_event.argtypes = [ctypes.c_void_p, P, D]
    lib.lti_first_event.restype = D
    lib.lti_get_state.argtypes = [ctypes.c_void_p, P]
    lib.lti_set_state.argtypes = [ctypes.c_void_p, P, P]
    lib.lti_restore.argtypes = [ctypes.c_void_p, P, ctypes.c_uint32]
    lib.lti_mode.argtypes = [ctypes.c_void_p]
    lib.lti_mode.restype = ctypes.c_uint32
    lib.lti_reason.argtypes = [ctypes.c_void_p]
    lib.lti_reason.restype = ctypes.c_char_p
    return lib


def _ptr(a):
    return None if a is None else a.ctypes.data_as(P)


def _c_expm(lib, A):
    A = np.ascontiguousarray(A, dtype=float)
    n = A.shape[0]
    E, work, pivots = np.empty_like(A), np.empty(lib.expm_work_doubles(n)), (ctypes.c_int * n)()
    status = lib.expm(n, _ptr(A), _ptr(E), _ptr(work), pivots)
    return status, E


def _relative(a, b):
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))


def _exponents(model, h, airborne):
    """The truck's two exponents of a step: the zero-order hold's [s, u, 1] (30) and the input
    derivatives' (18 + 33), as truck.mode_step_matrix and input_derivative_matrix form them."""
    A, B, c = truck.mode_matrices(model, airborne)
    step = np.zeros((N + M + 1,) * 2)
    step[:N, :N], step[:N, N:N + M], step[:N, -1] = A * h, B * h, c * h
    hold = np.zeros((N + 3 * M,) * 2)
    hold[:N, :N], hold[:N, N:N + M] = A * h, B * h
    hold[N:N + 2 * M, N + M:] = np.eye(2 * M) * h
    return step, hold


ONE_WHEEL_OFF = [truck.ALL_ON_GROUND] + [tuple(i == k for i in range(6)) for k in range(6)]


def test_expm_matches_scipy_and_the_numpy_expm_on_the_truck_matrices(lib):
    model = truck.TruckModel(TruckParams(h_rc=0.7, h_unsprung=0.5))
    worst = 0.0
    for h in (1e-4, 1e-3, 0.005, 0.02):
        for airborne in ONE_WHEEL_OFF:
            for aug in _exponents(model, h, airborne):
                status, E = _c_expm(lib, aug)
                assert status == 0
                worst = max(worst, _relative(E, scipy.linalg.expm(aug)),
                            _relative(E, numpy_expm(aug)))
    assert worst <= EXPM_BOUND


def test_expm_matches_scipy_on_random_matrices_of_every_pade_degree(lib):
    """1-norms from 1e-3 (degree 3) past theta_13 = 5.37 (scaled and squared) to ~150."""
    rng = np.random.default_rng(34)
    norms = []
    for n in (3, 8, 20, 51):
        for scale in (1e-3, 0.1, 0.5, 1.2, 2.5, 20.0):
            A = rng.standard_normal((n, n)) * scale / math.sqrt(n)
            status, E = _c_expm(lib, A)
            assert status == 0
            assert _relative(E, scipy.linalg.expm(A)) <= EXPM_BOUND, (n, scale)
            norms.append(np.linalg.norm(A, 1))
    thetas = (1.495585217958292e-2, 2.539398330063230e-1, 9.504178996162932e-1,
              2.097847961257068, 5.371920351148152)
    assert len(set(np.searchsorted(thetas, norms))) == 6  # each degree, and the scaling


def test_expm_refuses_a_matrix_that_is_not_finite(lib):
    A = np.eye(4)
    A[1, 2] = math.nan
    assert _c_expm(lib, A)[0] == 1  # EXPM_NOT_FINITE
    A[1, 2] = math.inf
    assert _c_expm(lib, A)[0] == 1


# ------------------------------------------------------------------ the truck on the runtime
def _assignments(model):
    """Per wheel the entries its lift-off changes (value while airborne), from the Python's
    own mode matrices: which (0 A, 1 B, 2 c, 3 C), row, col, value."""
    A0, B0, _ = truck.mode_matrices(model, truck.ALL_ON_GROUND)
    C0 = truck.augmented_output_matrix(model)
    per_wheel = []
    for airborne in ONE_WHEEL_OFF[1:]:
        A, B, c = truck.mode_matrices(model, airborne)
        C = truck.mode_output_matrix(model, airborne)
        entries = []
        for which, (new, old) in enumerate(((A, A0), (B, B0), (c[:, None], np.zeros((N, 1))),
                                            (C, C0))):
            for row, col in zip(*np.nonzero(new != old)):
                entries.append((which, int(row), int(col), float(new[row, col])))
        per_wheel.append(entries)
    return per_wheel


class NativeTruck:
    """The truck's numbers in an LtiModel (through the tests' shim) and its instance."""

    def __init__(self, lib, params):
        self.lib, self.model = lib, truck.TruckModel(params)
        self.F0 = params.F0
        per_wheel = _assignments(self.model)
        flat = [e for entries in per_wheel for e in entries]
        ints = lambda values: (ctypes.c_int * len(values))(*values)  # noqa: E731
        arrays = [np.ascontiguousarray(a, dtype=float) for a in
                  (self.model.A, self.model.B, truck.augmented_output_matrix(self.model))]
        self.shim = lib.shim_new(
            N, M, truck.N_LINEAR_OUTPUTS, 6, _ptr(arrays[0]), _ptr(arrays[1]), None,
            _ptr(arrays[2]),
            ints(list(range(15, 21))), ints([len(e) for e in per_wheel]),
            ints([e[0] for e in flat]), ints([e[1] for e in flat]), ints([e[2] for e in flat]),
            (D * len(flat))(*[e[3] for e in flat]), D(MAX_STATE_MAGNITUDE))
        self.inst = ctypes.c_void_p(lib.shim_instance(self.shim))
        assert self.inst.value, lib.shim_problem(ctypes.c_void_p(self.shim))
        assert lib.shim_refuses_short_memory(ctypes.c_void_p(self.shim)) == 1

    def close(self):
        self.lib.shim_free(ctypes.c_void_p(self.shim))

    def inputs(self, u):
        """The model's input vector from TruckStepper's (absolute airspring forces)."""
        return np.array([u[0] - self.F0, u[1] - self.F0, u[2] - self.F0, u[3] - self.F0,
                         *u[4:11]], dtype=float)

    @staticmethod
    def derivative_vector(derivatives):
        d = np.zeros(2 * M)
        for (k, order), value in (derivatives or {}).items():
            d[(order - 1) * M + k] = value
        return d if derivatives else None

    def step(self, H, u, derivatives=None):
        return self.lib.lti_step(self.inst, _ptr(self.inputs(u)),
                                 _ptr(self.derivative_vector(derivatives)), D(H))

    def outputs(self, u):
        out = np.empty(truck.N_LINEAR_OUTPUTS)
        self.lib.lti_outputs(self.inst, _ptr(self.inputs(u)), _ptr(out))
        return out

    def state(self):
        s = np.empty(N)
        self.lib.lti_get_state(self.inst, _ptr(s))
        return s

    def mode(self):
        bits = self.lib.lti_mode(self.inst)
        return tuple(bool(bits >> k & 1) for k in range(6))

    def first_event(self, H, u):
        return self.lib.lti_first_event(self.inst, _ptr(self.inputs(u)), D(H))

    def reason(self):
        return self.lib.lti_reason(self.inst).decode()


@pytest.fixture
def native(lib):
    made = []

    def make(params):
        made.append(NativeTruck(lib, params))
        return made[-1]
    yield make
    for truck_ in made:
        truck_.close()


def _half_sine(t, start, duration, height):
    """A half-sine bump and its first two time derivatives at t."""
    s = t - start
    if not 0.0 < s < duration:
        return 0.0, 0.0, 0.0
    w = math.pi / duration
    return height * math.sin(w * s), height * w * math.cos(w * s), -height * w * w * math.sin(w * s)


def _ramp_inputs(F0):
    """a_y ramping to -0.2 g over 1.5 s, the middle-left airspring's force swinging by 500 N."""
    def at(t):
        F = F0 + 500.0 * math.sin(3.0 * t)
        u = [F, F0, F0, F0, -0.2 * G * t / 1.5] + [0.0] * 6
        return u, {(0, 1): 1500.0 * math.cos(3.0 * t), (0, 2): -4500.0 * math.sin(3.0 * t),
                   (4, 1): -0.2 * G / 1.5}
    return at


def _bump_inputs(F0):
    """A 3 in half-sine bump of 0.06 s under the middle-left wheel, then the rear-left."""
    def at(t):
        ml, rl = _half_sine(t, 0.02, 0.06, 0.0762), _half_sine(t, 0.1, 0.06, 0.0762)
        u = [F0] * 4 + [0.0, 0.0, 0.0, ml[0], 0.0, rl[0], 0.0]
        return u, {(7, 1): ml[1], (7, 2): ml[2], (9, 1): rl[1], (9, 2): rl[2]}
    return at


def _lift_off_inputs(F0):
    """a_y to -0.8 g in 0.05 s from t = 0.1 s, held 0.15 s, back to 0 in 0.05 s: on the
    rollover-threshold scenario's truck (which rolls over at a quasi-static -0.47 g) the right
    wheels lift off one after another and land again."""
    def at(t):
        rate = 0.8 * G / 0.05
        if t < 0.1 or t >= 0.35:
            return [F0] * 4 + [0.0] + [0.0] * 6, {}
        if t < 0.15:
            a, da = -rate * (t - 0.1), -rate
        elif t < 0.3:
            a, da = -0.8 * G, 0.0
        else:
            a, da = -0.8 * G + rate * (t - 0.3), rate
        return [F0] * 4 + [a] + [0.0] * 6, {(4, 1): da}
    return at


ROLLOVER = TruckParams(h_rc=0.7, h_unsprung=0.5)  # the rollover-threshold scenario's truck
SCENARIOS = {
    "a_y ramp": (TruckParams(), _ramp_inputs, 0.005, 300),
    "road bump": (TruckParams(body_fixed=True), _bump_inputs, 0.001, 250),
    "lift-off and landing": (ROLLOVER, _lift_off_inputs, 0.005, 200),
}


def _normwise(a, b):
    return float(np.max(np.abs(np.asarray(a) - b)) / max(np.max(np.abs(b)), 1e-300))


def _compare(native_truck, params, inputs_of, H, steps, with_derivatives):
    """Both steppers over the scenario: the largest normwise relative difference of states and
    outputs, and the contact modes (Python's) per step."""
    python = TruckStepper(params)
    inputs = inputs_of(params.F0)
    worst, modes = 0.0, []
    for k in range(steps):
        u, derivatives = inputs(k * H)
        derivatives = derivatives if with_derivatives else None
        out = python.advance(H, u, derivatives)[:truck.N_LINEAR_OUTPUTS]
        assert native_truck.step(H, u, derivatives) == 0, native_truck.reason()
        assert native_truck.mode() == python._airborne, k
        end = python.inputs_after(H, u, derivatives) if derivatives else u
        worst = max(worst, _normwise(native_truck.state(), python.state),
                    _normwise(native_truck.outputs(end), out))
        modes.append(python._airborne)
    return worst, modes


@pytest.mark.parametrize("with_derivatives", [False, True], ids=["held", "derivatives"])
@pytest.mark.parametrize("scenario", list(SCENARIOS))
def test_the_runtime_steps_the_truck_as_the_python_stepper(native, scenario, with_derivatives):
    params, inputs_of, H, steps = SCENARIOS[scenario]
    worst, modes = _compare(native(params), params, inputs_of, H, steps, with_derivatives)
    print(f"{scenario}, {'derivatives' if with_derivatives else 'held'}: {worst:.2e}")
    assert worst <= STEP_BOUND
    if scenario == "lift-off and landing":  # the test saw switches both ways
        assert any(any(m) for m in modes) and not any(modes[-1]) and not any(modes[0])
        assert len({m for m in modes}) >= 3


def test_first_event_agrees_with_the_python_stepper(native):
    """Before the first lift-off of the ramp, and where none is coming (H returned)."""
    params = ROLLOVER
    python, c = TruckStepper(params), native(params)
    inputs, H = _lift_off_inputs(params.F0), 0.005
    found = 0
    for k in range(100):
        u, _ = inputs(k * H)
        expected = python.first_event(H, u)  # cheap while none is coming: one trial step
        got = c.first_event(H, u)
        if expected is None:
            assert got == H
        else:
            assert abs(got - expected) <= EVENT_BOUND
            found += 1
            if found == 2:
                break
        python.advance(H, u)
        assert c.step(H, u) == 0
    assert found == 2


def _lifted(native):
    """Both steppers 45 steps into the lift-off pulse (wheels airborne), and the last inputs."""
    params = ROLLOVER
    python, c = TruckStepper(params), native(params)
    inputs, H = _lift_off_inputs(params.F0), 0.005
    for k in range(45):
        u, _ = inputs(k * H)
        python.advance(H, u)
        assert c.step(H, u) == 0
    assert any(python._airborne)
    return python, c, u


def test_set_state_derives_the_contact_mode_as_the_python_stepper(native):
    python, _, _ = _lifted(native)
    params = ROLLOVER
    c = native(params)
    lifted = python.get_state()
    fresh = TruckStepper(params)
    fresh.set_state(lifted)
    state = np.array(lifted)
    assert c.lib.lti_set_state(c.inst, _ptr(state), None) == 0
    assert c.mode() == fresh._airborne and any(c.mode())
    assert np.array_equal(c.state(), state)


def test_output_derivatives_agree_with_the_python_stepper(native, lib):
    python, c, u = _lifted(native)
    derivatives = {(4, 1): -2.0, (4, 2): 3.0, (7, 1): 0.1, (7, 2): -5.0}
    first, second = python.output_derivatives(u, derivatives)
    got1, got2 = np.empty(truck.N_LINEAR_OUTPUTS), np.empty(truck.N_LINEAR_OUTPUTS)
    lib.lti_output_derivatives(c.inst, _ptr(c.inputs(u)),
                               _ptr(c.derivative_vector(derivatives)), _ptr(got1), _ptr(got2))
    assert _normwise(got1, first[:truck.N_LINEAR_OUTPUTS]) <= STEP_BOUND
    assert _normwise(got2, second[:truck.N_LINEAR_OUTPUTS]) <= STEP_BOUND


def test_a_step_that_leaves_the_domain_is_discarded_with_the_state_unchanged(native):
    c = native(TruckParams())
    F0 = TruckParams().F0
    u = [F0] * 4 + [-1.0] + [0.0] * 6
    assert c.step(0.005, u) == 0
    before, mode = c.state(), c.mode()
    assert c.step(0.005, [F0] * 4 + [math.inf] + [0.0] * 6) == 2
    assert c.reason() == "an input is not finite"
    assert c.step(0.005, u, {(4, 1): math.nan}) == 2
    assert c.reason() == "an input derivative is not finite"
    assert c.step(math.nan, u) == 3
    huge = np.full(N, 1e307)
    assert c.lib.lti_set_state(c.inst, _ptr(huge), None) == 3  # beyond MAX_STATE_MAGNITUDE
    assert c.reason() == "a state value is not finite or beyond the model's bound"
    assert np.array_equal(c.state(), before) and c.mode() == mode
    # A restored state (unchecked magnitude) whose step overflows: refused, kept as it was.
    assert c.lib.lti_restore(c.inst, _ptr(huge), 0) == 0
    assert c.step(0.005, u) == 2
    assert c.reason() == "the state is no longer finite"
    assert np.array_equal(c.state(), huge) and c.mode() == truck.ALL_ON_GROUND


def test_a_malformed_model_is_refused_with_its_reason(lib):
    model = truck.TruckModel(TruckParams())
    arrays = [np.ascontiguousarray(a, dtype=float) for a in
              (model.A, model.B, truck.augmented_output_matrix(model))]
    ints = lambda values: (ctypes.c_int * len(values))(*values)  # noqa: E731
    shim = lib.shim_new(N, M, truck.N_LINEAR_OUTPUTS, 1, _ptr(arrays[0]), _ptr(arrays[1]), None,
                        _ptr(arrays[2]), ints([21]),
                        ints([0]), ints([0]), ints([0]), ints([0]), (D * 1)(0.0), D(0.0))
    try:
        assert lib.shim_problem(ctypes.c_void_p(shim)) == b"a contact row is not a row of C"
        assert not lib.shim_instance(ctypes.c_void_p(shim))
    finally:
        lib.shim_free(ctypes.c_void_p(shim))


def test_step_sizes_beyond_the_cache_slots_take_their_own_matrices(native):
    """Five step sizes in turn (more than the cache's four slots per kind), in the ground mode
    and airborne: each step takes the matrices of its own size, as the Python's."""
    params = ROLLOVER
    python, c = TruckStepper(params), native(params)
    inputs, sizes = _lift_off_inputs(params.F0), (0.004, 0.005, 0.003, 0.0045, 0.0035)
    t, worst, airborne = 0.0, 0.0, 0
    for k in range(120):
        H = sizes[k % len(sizes)]
        u, derivatives = inputs(t)
        python.advance(H, u, derivatives)
        assert c.step(H, u, derivatives) == 0
        assert c.mode() == python._airborne
        worst = max(worst, _normwise(c.state(), python.state))
        airborne += any(python._airborne)
        t += H
    assert worst <= STEP_BOUND and airborne >= 10


def test_a_restored_state_steps_as_it_did(native):
    """lti_get_state and lti_mode, then lti_restore: the same step again gives the same bits."""
    params = ROLLOVER
    c = native(params)
    inputs, H = _lift_off_inputs(params.F0), 0.005
    for k in range(40):
        c.step(H, inputs(k * H)[0])
    saved, mode = c.state(), c.lib.lti_mode(c.inst)
    u, derivatives = inputs(40 * H)
    assert c.step(H, u, derivatives) == 0
    first = c.state()
    assert c.lib.lti_restore(c.inst, _ptr(saved), mode) == 0
    assert c.step(H, u, derivatives) == 0
    assert np.array_equal(c.state(), first)
    assert c.lib.lti_restore(c.inst, _ptr(saved), 1 << 6) == 3  # a seventh wheel
    assert c.reason() == "the contact mode names contacts the model does not have"


def test_an_infinite_force_does_not_reach_the_outputs(native):
    """The forces' and a_y's columns of the output matrix are zero: their values are not read
    (TruckStepper.outputs keeps them out the same way)."""
    params = TruckParams()
    python, c = TruckStepper(params), native(params)
    u = [params.F0 + 1000.0] * 4 + [-2.0] + [0.01] * 6
    python.advance(0.005, u)
    c.step(0.005, u)
    bad = [math.inf] * 4 + [math.nan] + [0.01] * 6
    got = c.outputs(bad)
    assert np.all(np.isfinite(got))
    assert _normwise(got, python.outputs(bad, truck.N_LINEAR_OUTPUTS)) <= STEP_BOUND


def test_a_contact_chattering_past_max_events_ends_the_step_in_its_mode(lib):
    """One state s, its own would-be load: closed, ds/dt = -1; open (s < 0), ds/dt = +1, so
    from s = 1e-12 the contact switches at every instant it is located.  After LTI_MAX_EVENTS
    switches (each within 1e-9 of the step) the rest of the step runs in the mode the state
    has (closed: s falls by the rest) and the step ends in the mode its end state gives."""
    one = np.ones((1, 1))
    shim = lib.shim_new(1, 0, 1, 1, _ptr(np.zeros((1, 1))), None, _ptr(-one[0]),
                        _ptr(np.array([[1.0, 0.0]])), (ctypes.c_int * 1)(0),
                        (ctypes.c_int * 1)(1), (ctypes.c_int * 1)(2), (ctypes.c_int * 1)(0),
                        (ctypes.c_int * 1)(0), (D * 1)(1.0), D(0.0))
    try:
        inst = ctypes.c_void_p(lib.shim_instance(ctypes.c_void_p(shim)))
        assert lib.lti_restore(inst, _ptr(np.array([1e-12])), 0) == 0
        assert lib.lti_step(inst, None, None, D(1.0)) == 0
        s = np.empty(1)
        lib.lti_get_state(inst, _ptr(s))
        # Each switch is located at the first bisection point past it: 2^-30 of the rest.
        assert s[0] + 1.0 == pytest.approx(64 * 2.0**-30, rel=1e-6)
        assert lib.lti_mode(inst) == 1
    finally:
        lib.shim_free(ctypes.c_void_p(shim))


def test_instances_in_threads_step_as_one_alone(native):
    """No global is written: two instances stepped at once in two threads (ctypes releases the
    GIL) end with the bits of one stepped alone."""
    from concurrent.futures import ThreadPoolExecutor
    params = ROLLOVER
    inputs, H = _lift_off_inputs(params.F0), 0.005

    def run(c):
        for k in range(120):
            u, derivatives = inputs(k * H)
            assert c.step(H, u, derivatives) == 0
        return c.state()
    alone = run(native(params))
    with ThreadPoolExecutor(max_workers=2) as pool:
        results = list(pool.map(run, [native(params), native(params)]))
    assert all(np.array_equal(r, alone) for r in results)
