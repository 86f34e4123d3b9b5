"""The native runtime's sub-step choice (fmus/native/eigen.c, substep.c) against its Python
reference: the spectral radius against numpy.linalg.eigvals, and, compiled with a plan's C
kernel into one library as a native FMU links them, the fastest time constant, the stable
sub-step, the capped max_substep and the sub-step counts against pneumaroll.time_constants and
the PneumaticStepper (docs/native_runtime.md)."""
from __future__ import annotations

import ctypes
import math
import os
import random
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pneumaroll import kernel_c, kernel_native
from pneumaroll.fmus.builder.native_constants import (
    SUBSTEP_CONSTANTS, SUBSTEP_HEADER, substep_header, write_substep_header)
from pneumaroll.layout import get_layout
from pneumaroll.network import PneumaticNetwork
from pneumaroll.orchestrator.inputs.layout_files import read_layout
from pneumaroll.parameters import PneumaticParams
from pneumaroll.stepper import PneumaticStepper
from pneumaroll.time_constants import fastest_time_constant, jacobian_states, stable_substep

NATIVE = Path(__file__).resolve().parent.parent / "fmus" / "native"
LAYOUT_FILES = sorted((Path(__file__).resolve().parent.parent / "examples" / "layouts")
                      .glob("*.toml"))
RADIUS_RTOL = 1e-12
"""The documented bound on the spectral radius and the time constant (docs/native_runtime.md):
the same Jacobian bits, eigenvalues by another arrangement of the same backward-stable QR."""

D, P, I = ctypes.c_double, ctypes.POINTER(ctypes.c_double), ctypes.c_int


def _compile(tmp, sources, name, defines=()):
    """A shared library of ``sources`` with the kernels' flags (no fused multiply-add) and the
    header of the Python constants, as a native FMU's build compiles them."""
    write_substep_header(tmp)
    command = (kernel_native.zig_cc(RuntimeError("ziglang is missing")) + kernel_native.CFLAGS
               + ["-fPIC", f"-I{tmp}", f"-I{NATIVE}", *defines, "-o", str(tmp / name),
                  *map(str, sources), "-lm"])
    proc = subprocess.run(command, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    lib = ctypes.CDLL(str(tmp / name))
    lib.pr_spectral_radius.argtypes = [I, P, P]
    lib.pr_eigenvalues.argtypes = [I, P, P, P]
    lib.pr_eigen_status_message.restype = ctypes.c_char_p
    return lib


@pytest.fixture(scope="module")
def eigen(tmp_path_factory):
    return _compile(tmp_path_factory.mktemp("eigen"), [NATIVE / "eigen.c"], "eigen.so")


def _radius(lib, a):
    a = np.ascontiguousarray(a, dtype=float)
    radius = D(-1.0)
    status = lib.pr_spectral_radius(a.shape[0], a.ctypes.data_as(P), ctypes.byref(radius))
    return status, radius.value


def _eigenvalues(lib, a):
    a = np.ascontiguousarray(a, dtype=float)
    n = a.shape[0]
    wr, wi = np.zeros(n), np.zeros(n)
    assert lib.pr_eigenvalues(n, a.ctypes.data_as(P), wr.ctypes.data_as(P),
                              wi.ctypes.data_as(P)) == 0
    return wr + 1j * wi


def _matrices():
    """Random nonsymmetric matrices of every order to 32 over twelve decades (complex pairs
    among their eigenvalues), badly scaled ones (a diagonal similarity over 12 decades, as
    masses beside temperatures), and nonnormal ones with repeated eigenvalues."""
    rng = np.random.default_rng(20261224)
    for n in range(1, 33):
        for _ in range(4):
            yield rng.standard_normal((n, n)) * 10.0 ** rng.uniform(-6.0, 6.0)
        d = np.diag(10.0 ** rng.uniform(-6.0, 6.0, n))
        yield d @ rng.standard_normal((n, n)) @ np.linalg.inv(d)
        if n >= 2:
            s = np.eye(n) + 0.3 * rng.standard_normal((n, n))
            repeated = np.repeat(rng.uniform(-5.0, 5.0, (n + 1) // 2), 2)[:n]
            yield s @ np.diag(repeated) @ np.linalg.inv(s)


def test_spectral_radius_equals_numpy_on_random_matrices(eigen):
    """Relative difference <= 1e-12 (measured: at most 2.1e-13, on a badly scaled one); the
    whole spectrum matches numpy's eigenvalue for eigenvalue (a pairing of nearest
    neighbours) within 1e-12 of the matrix's norm (measured: 4.7e-15)."""
    complex_pairs = 0
    for a in _matrices():
        reference = np.linalg.eigvals(a)
        status, radius = _radius(eigen, a)
        assert status == 0
        assert radius == pytest.approx(np.max(np.abs(reference)), rel=RADIUS_RTOL, abs=0.0)
        ours = _eigenvalues(eigen, a)
        complex_pairs += int(np.count_nonzero(ours.imag > 0.0))
        scale = np.linalg.norm(a, 1)
        for value in reference:
            nearest = np.argmin(np.abs(ours - value))
            assert abs(ours[nearest] - value) <= 1e-12 * scale
            ours = np.delete(ours, nearest)
    assert complex_pairs > 100


def test_special_matrices(eigen):
    """The zero matrix and the empty one (radius 0, as Python takes an empty Jacobian), a
    cyclic permutation (every eigenvalue on the unit circle), a rotation (a pure complex
    pair), and a defective eigenvalue (a Jordan block of -3 in a similarity: its computed
    value is only sqrt(eps) accurate, in numpy as here, so the bound there is 1e-7)."""
    assert _radius(eigen, np.zeros((6, 6))) == (0, 0.0)
    assert _radius(eigen, np.zeros((0, 0))) == (0, 0.0)
    assert _radius(eigen, np.roll(np.eye(7), 1, axis=1))[1] == pytest.approx(1.0, rel=1e-14)
    assert _radius(eigen, [[0.0, 2.0], [-2.0, 0.0]]) == (0, 2.0)
    s = np.array([[1.0, 2.0, 0.5], [0.0, 1.0, -1.0], [0.3, 0.0, 1.0]])
    jordan = s @ np.array([[-3.0, 1.0, 0.0], [0.0, -3.0, 0.0], [0.0, 0.0, 1.0]]) @ np.linalg.inv(s)
    assert _radius(eigen, jordan)[1] == pytest.approx(3.0, rel=1e-7)


@pytest.mark.parametrize("scale", [1e300, 1e-300, 1e-310])
def test_the_whole_range_of_doubles(eigen, scale):
    """Near the ends of the double range (the QR step's squares would overflow or underflow
    unscaled): the same radius as numpy's to 1e-12."""
    a = np.random.default_rng(7).standard_normal((6, 6)) * scale
    status, radius = _radius(eigen, a)
    assert status == 0
    assert radius == pytest.approx(np.max(np.abs(np.linalg.eigvals(a))), rel=RADIUS_RTOL)


def test_refusals_name_their_reason(eigen, tmp_path):
    """A NaN, an order beyond 32 and a QR iteration out of iterations (a build with no
    iterations allowed) are statuses with a one-line message, never a radius."""
    status, radius = _radius(eigen, [[1.0, math.nan], [0.0, 1.0]])
    assert (status, radius) == (2, -1.0)
    assert b"NaN" in eigen.pr_eigen_status_message(status)
    assert _radius(eigen, np.eye(33)) == (1, -1.0)
    stuck = _compile(tmp_path, [NATIVE / "eigen.c"], "stuck.so",
                     ["-DPR_EIGEN_ITERATIONS_PER_ORDER=0"])
    status, radius = _radius(stuck, np.random.default_rng(1).standard_normal((5, 5)))
    assert (status, radius) == (3, -1.0)
    assert stuck.pr_eigen_status_message(status) == (
        b"the QR iteration did not converge (30 iterations per eigenvalue)")


def test_the_constants_header_holds_the_python_values_exactly():
    """Each #define reads back as the Python double it was written from."""
    text = substep_header()
    for c_name, module, name in SUBSTEP_CONSTANTS:
        line = next(line for line in text.splitlines() if line.startswith(f"#define {c_name} "))
        assert float(line.split()[2]) == getattr(module, name)


# --------------------------------------------------------------------- the pneumatic networks
def _layouts():
    """OE, balanced and every compilable shipped layout file, each without and with the heat
    model where the layout allows it (valves feeding junctions)."""
    layouts = [get_layout("oe"), get_layout("balanced")] + [read_layout(p) for p in LAYOUT_FILES]
    return [(layout, heat) for layout in layouts for heat in (False, True)]


def _parameter_sets(layout, heat, rng):
    """The layout's defaults and two random sets around them: hoses, volumes, load, gas
    exponent, heat transfer, max_substep and, once, error-controlled sub-steps (where no hose
    has a transport delay, whose packets need fixed sub-steps)."""
    base = PneumaticParams.for_layout(layout, heat_transfer_coefficient=20.0 if heat else 0.0)
    yield base
    delayed = PneumaticNetwork(layout, base).plan.delayed_hoses
    for k in range(2):
        yield base.replace(
            hose_diameter=base.hose_diameter * rng.uniform(0.6, 1.5),
            V0=base.V0 * rng.uniform(0.7, 1.4), p0_gauge=base.p0_gauge * rng.uniform(0.7, 1.3),
            n=rng.uniform(1.1, 1.4), max_substep=rng.choice([0.0005, 0.002, 0.01]),
            heat_transfer_coefficient=rng.uniform(5.0, 2000.0) if heat else 0.0,
            substep_tolerance=1e-6 if k and not delayed else 0.0)


class Runtime:
    """A plan's C kernel compiled with eigen.c and substep.c into one library: the
    derivatives function pointer passed to pr_fastest_time_constant is the kernel's own."""

    def __init__(self, plan, folder):
        folder.mkdir()
        (folder / "kernel.c").write_text(kernel_c.c_source(plan))
        self.lib = lib = _compile(folder, [folder / "kernel.c", NATIVE / "eigen.c",
                                           NATIVE / "substep.c"], "runtime.so")
        lib.pr_fastest_time_constant.argtypes = [ctypes.c_void_p, P, P, I,
                                                 ctypes.POINTER(I), I, P, P]
        lib.pr_stable_substep.argtypes = [D]
        lib.pr_stable_substep.restype = D
        lib.pr_capped_max_substep.argtypes = [D, D, D]
        lib.pr_capped_max_substep.restype = D
        lib.pr_substep_count.argtypes = [D, D, ctypes.POINTER(I)]
        self.derivatives = ctypes.cast(lib.pr_derivatives, ctypes.c_void_p)

    def time_constant(self, network, states=None):
        plan = network.plan
        K = kernel_c.constant_values(plan, network.kernel_constants(), "derivatives")
        states = jacobian_states(plan) if states is None else states
        y0 = network.initial_state()
        tau = D(-1.0)
        status = self.lib.pr_fastest_time_constant(
            self.derivatives, (D * max(1, len(K)))(*K), (D * len(y0))(*y0), len(y0),
            (I * max(1, len(states)))(*states), len(states), (D * (2 * len(y0)))(),
            ctypes.byref(tau))
        return status, tau.value

    def substep_count(self, H, max_substep):
        count = I(-1)
        status = self.lib.pr_substep_count(H, max_substep, ctypes.byref(count))
        return status, count.value


@pytest.fixture(scope="module")
def runtimes(tmp_path_factory):
    """One compiled runtime per plan (by the digest of its C source), built on first use."""
    built = {}
    root = tmp_path_factory.mktemp("runtime")

    def runtime(plan):
        digest = kernel_c.kernel_digest(plan)
        if digest not in built:
            built[digest] = Runtime(plan, root / digest)
        return built[digest]

    return runtime


def _steps(max_substep):
    """Step sizes across four decades, and around whole multiples of max_substep (where the
    count's slack and the division's rounding decide)."""
    steps = [1e-5, 1e-4, 3.3e-4, 1e-3, 2e-3, 5e-3, 0.01, 0.0123, 0.02]
    for k in (1, 2, 3, 7):
        whole = k * max_substep
        steps += [whole, math.nextafter(whole, 0.0), math.nextafter(whole, math.inf),
                  whole * (1.0 + 2e-9), whole * (1.0 - 2e-9)]
    return steps


def _count_taken(stepper, H):
    before = stepper.substeps_taken
    stepper.step(H, [0.0] * 4, [0.0] * 4)
    return stepper.substeps_taken - before


@pytest.mark.parametrize("layout,heat", [
    pytest.param(layout, heat, id=f"{layout.name}-{'heat' if heat else 'polytropic'}")
    for layout, heat in _layouts()])
def test_native_substep_equals_the_python_stepper(layout, heat, runtimes):
    """Per parameter set: the time constant to 1e-12 (measured: at most 1.5e-15, the
    eigenvalues' rounding; the C derivatives are the Python kernel's bits), the stable sub-step and the capped max_substep to the same relative
    bound, and the stepper's own fixed sub-step counts identical for every step size."""
    kinds = {node.name: node.kind for node in layout.nodes}
    if heat and any(kinds[valve.port] == "airspring" for valve in layout.valves):
        pytest.skip(f"layout {layout.name!r}: the heat model needs valves feeding junctions")
    rng = random.Random(f"{layout.name}{heat}")
    for params in _parameter_sets(layout, heat, rng):
        network = PneumaticNetwork(layout, params)
        if not kernel_c.compilable(network.plan):
            pytest.skip(f"layout {layout.name!r} has no compiled kernel")
        native = runtimes(network.plan)
        status, tau = native.time_constant(network)
        assert status == 0
        assert tau == pytest.approx(fastest_time_constant(network), rel=RADIUS_RTOL, abs=0.0)
        stable = native.lib.pr_stable_substep(tau)
        assert stable == pytest.approx(stable_substep(network), rel=RADIUS_RTOL, abs=0.0)
        stepper = PneumaticStepper(network, kernel="python")
        capped = native.lib.pr_capped_max_substep(params.max_substep, stable,
                                                  params.substep_tolerance)
        assert capped == pytest.approx(stepper.max_substep, rel=RADIUS_RTOL, abs=0.0)
        if params.substep_tolerance:
            continue  # error-controlled sub-steps: their count is the controller's
        for H in _steps(stepper.max_substep):
            assert native.substep_count(H, capped) == (0, _count_taken(stepper, H))


def test_substep_refusals_name_their_reason(runtimes):
    """A state index outside the state, more than 32 states, a derivatives function that fails
    (a callback returning 1), a step or max_substep not positive and finite, and a count beyond
    an int are statuses with a message, the outputs untouched; no state moves: inf, as Python's
    empty Jacobian."""
    network = PneumaticNetwork(get_layout("oe"), PneumaticParams.for_layout("oe"))
    native = runtimes(network.plan)
    n_state = network.n_state
    assert native.time_constant(network, [0, n_state]) == (10, -1.0)
    assert native.time_constant(network, [-1]) == (10, -1.0)
    assert native.time_constant(network, [0] * 33) == (1, -1.0)
    assert native.time_constant(network, []) == (0, math.inf)
    failing = ctypes.CFUNCTYPE(I, P, P, P, P, P, P)(lambda *args: 1)
    saved, native.derivatives = native.derivatives, ctypes.cast(failing, ctypes.c_void_p)
    try:
        assert native.time_constant(network) == (11, -1.0)
    finally:
        native.derivatives = saved
    for H, max_substep in [(0.0, 1e-3), (-1e-3, 1e-3), (math.inf, 1e-3), (1e-3, 0.0),
                           (1e-3, math.nan)]:
        assert native.substep_count(H, max_substep) == (12, -1)
    assert native.substep_count(1e300, 1e-300) == (13, -1)
    native.lib.pr_substep_status_message.restype = ctypes.c_char_p
    assert native.lib.pr_substep_status_message(11) == (
        b"the network's derivatives failed at its static state")
    assert native.lib.pr_substep_status_message(3).startswith(b"the QR iteration")


def test_the_hand_compile_recipe_runs_as_written(tmp_path):
    """docs/native_runtime.md's recipe, run as printed from a folder laid out like the
    checkout: every object compiled, against a header of the Python values."""
    from test_docs import _block

    recipe = _block("docs/native_runtime.md", "write_substep_header")
    (tmp_path / "fmus").symlink_to(NATIVE.parent, target_is_directory=True)
    (tmp_path / "tmp").mkdir()
    env = {**os.environ, "TMPDIR": str(tmp_path / "tmp"),
           "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"}
    proc = subprocess.run(["bash", "-euo", "pipefail", "-c", recipe], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    (built,) = (tmp_path / "tmp").iterdir()
    assert sorted(p.name for p in built.iterdir()) == ["controlled.o", "eigen.o", "substep.o",
                                                       SUBSTEP_HEADER, "transit.o"]
    assert (built / SUBSTEP_HEADER).read_text() == substep_header()
