"""Compiled sub-step kernels (:mod:`pneumaroll.kernel_c`) as shared libraries, loaded with
:mod:`ctypes`.

A library is found, in this order: in the folders of written kernels (an FMU ships its
layout's, compiled for linux64 and win64 at build time, in the bundled physics'
``generated/`` next to the kernel modules, named by the plan's digest like them), in the
per-user compile cache (by the digest of the C source), else it is compiled now with the C
compiler of the ``ziglang`` package into that cache.  A missing compiler is a one-line
:class:`KernelCompileError`; the Python kernel is then chosen explicitly
(``PNEUMAROLL_KERNEL=python`` or ``PneumaticStepper(..., kernel="python")``), never silently.
"""
from __future__ import annotations

import ctypes
import functools
import logging
import os
import struct
import subprocess
import sys
import tempfile
from pathlib import Path

from . import verified_cache
from .errors import PneumarollError, UserError
from .kernel_c import ABI_VERSION, c_source, compilable, constant_values_from, kernel_digest
from .kernel_modules import _module_folders, module_name

__all__ = ["KERNELS", "KernelCompileError", "NativeKernel", "PLATFORMS", "cache_dir",
           "compile_command", "compile_library", "default_kernel", "host_platform",
           "kernel_choice", "library_bytes", "library_name", "native_kernel"]

log = logging.getLogger("pneumaroll.build.kernels")
"""Under the FMU build's progress logger: a build (or ``pneumaroll build-fmus``) that shows its
progress shows each kernel compilation too."""

KERNELS = ("c", "python")
"""The kernels a stepper can run: the compiled one (default) and the generated Python one
(the reference the compiled one is checked against)."""

KERNEL_ENV = "PNEUMAROLL_KERNEL"
"""Environment variable naming the default kernel (one of :data:`KERNELS`)."""

PLATFORMS = {
    # FMI platform folder: (zig target, file suffix)
    "linux64": ("x86_64-linux-gnu.2.17", ".so"),
    "win64": ("x86_64-windows-gnu", ".dll"),
}

CFLAGS = ["-shared", "-O2", "-g0", "-s", "-std=c11", "-ffp-contract=off", "-fno-fast-math",
          "-Wall", "-Wextra", "-Werror", "-Wno-unused-but-set-variable", "-Wno-unused-variable",
          "-Wno-unused-function", "-Wno-unused-parameter"]
"""``-ffp-contract=off``: no fused multiply-add, so that the kernel rounds as Python does;
``-g0 -s``: no debug information or symbols (the same bytes from every folder); the generated
code keeps values it does not read, as the Python kernel does."""


class KernelCompileError(PneumarollError, RuntimeError):
    """A compiled kernel could not be built or loaded (the message says why, in one line)."""


def default_kernel():
    """The kernel named by ``PNEUMAROLL_KERNEL`` (default ``"c"``)."""
    value = os.environ.get(KERNEL_ENV, "c").strip().lower() or "c"
    if value not in KERNELS:
        raise UserError(f"{KERNEL_ENV}={value!r} is not a kernel; use one of {', '.join(KERNELS)}")
    return value


def kernel_choice(kernel=None):
    """``kernel`` (one of :data:`KERNELS`) checked, or the default (:func:`default_kernel`)."""
    if kernel is None:
        return default_kernel()
    if kernel not in KERNELS:
        raise UserError(f"kernel {kernel!r} is not one of {', '.join(KERNELS)}")
    return kernel


def host_platform():
    """The FMI platform folder of this process (``linux64``, ``win64``) or None elsewhere."""
    if struct.calcsize("P") != 8:
        return None
    if sys.platform.startswith("linux"):
        return "linux64"
    if sys.platform == "win32":
        return "win64"
    return None


def library_name(plan, platform):
    """File name of ``plan``'s compiled kernel for ``platform`` among the written kernels."""
    return f"{module_name(plan)}_{platform}{PLATFORMS[platform][1]}"


def zig_cc(missing):
    """The command that runs zig's ``cc`` from the ``ziglang`` package (also the FMU
    binaries' compiler); ``missing``, an exception, is raised when the package is not there."""
    try:
        import ziglang  # noqa: F401  (only to tell a missing package from a broken one)
    except ImportError:
        raise missing from None
    return [sys.executable, "-m", "ziglang", "cc"]


def compile_command(source, output, platform=None):
    """The compiler command line (zig's ``cc`` from the ``ziglang`` package) for one platform
    (None: this machine's own target)."""
    cc = zig_cc(KernelCompileError("the compiled network kernel needs the 'ziglang' package "
                                   "(pip install ziglang), or set PNEUMAROLL_KERNEL=python"))
    target = ["-target", PLATFORMS[platform][0]] if platform else []
    extra = ["-fPIC"] if platform != "win64" else []
    return (cc + target + CFLAGS + extra
            + ["-o", str(output), str(source)] + (["-lm"] if platform != "win64" else []))


def compile_library(plan, platform=None):
    """The bytes of ``plan``'s compiled kernel for ``platform`` (None: this machine).  Compiled
    in a temporary folder by relative file names, so the bytes do not depend on where."""
    source = c_source(plan)
    suffix = PLATFORMS[platform][1] if platform else (".dll" if sys.platform == "win32" else ".so")
    with tempfile.TemporaryDirectory(prefix="pneumaroll-kernel-") as tmp:
        Path(tmp, "kernel.c").write_text(source)
        command = compile_command("kernel.c", f"kernel{suffix}", platform)
        proc = subprocess.run(command, cwd=tmp, capture_output=True, text=True)
        output = Path(tmp, f"kernel{suffix}")
        if proc.returncode != 0 or not output.is_file():
            first = (proc.stderr or proc.stdout).strip().splitlines()[:1]
            raise KernelCompileError(f"compiling the C kernel of layout {plan.layout!r} failed: "
                                     f"{first[0] if first else 'no output'}")
        return output.read_bytes()


def cache_dir():
    """The per-user folder of kernels compiled on first use."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "pneumaroll" / "kernels"


def _shipped_library(plan, platform):
    if platform is None:
        return None
    name = library_name(plan, platform)
    for folder in _module_folders():
        if (folder / name).is_file():
            return folder / name
    return None


def library_bytes(plan, platform=None):
    """The bytes of ``plan``'s compiled kernel for ``platform`` (None: this machine), from the
    per-user cache (:func:`cache_dir`, by the digest of the C source) or compiled into it now
    (written atomically: a half-written library never has the final name)."""
    return _cached_library(plan, platform).read_bytes()


def _cached_library(plan, platform=None):
    """The cached library of ``plan``, used only when it is the file this project compiled
    there (:mod:`pneumaroll.verified_cache`: its recorded content hash, a folder only the user
    can write); anything else is compiled again, with one warning, before it is ever loaded."""
    if platform is None:
        platform = host_platform()
    suffix = PLATFORMS[platform][1] if platform else (".dll" if sys.platform == "win32" else ".so")
    folder = cache_dir() / (platform or "host")
    path = folder / f"kernel_{kernel_digest(plan)}{suffix}"
    if verified_cache.usable(path, cache_dir().parent, "compiled kernel"):
        return path
    # Said before it starts: the first compile for a target on a machine also builds zig's C
    # library for it (win64: MinGW), minutes without a line otherwise.
    log.info("compiling the network kernel of layout %r for %s (%s), once for this kernel; "
             "the first compile for a target on a machine also builds zig's C library for it, "
             "which takes minutes", plan.layout, platform or "this machine",
             PLATFORMS[platform][0] if platform else "native")
    data = compile_library(plan, platform)
    try:
        verified_cache.write(path, data, cache_dir().parent)
    except OSError as exc:
        raise KernelCompileError(f"cannot keep the compiled kernel in {folder}: "
                                 f"{exc.strerror or exc}; set XDG_CACHE_HOME to a writable "
                                 "folder or PNEUMAROLL_KERNEL=python") from None
    return path


@functools.lru_cache(maxsize=32)
def _library(plan):
    path = _shipped_library(plan, host_platform()) or _cached_library(plan)
    try:
        lib = ctypes.CDLL(str(path))
    except OSError as exc:
        raise KernelCompileError(f"cannot load the compiled kernel {path.name}: {exc}") from None
    if lib.pr_abi_version() != ABI_VERSION or lib.pr_state_size() != plan.n_state:
        raise KernelCompileError(f"the compiled kernel {path.name} was built for another "
                                 "interface; delete it to compile it again")
    D, P, I = ctypes.c_double, ctypes.POINTER(ctypes.c_double), ctypes.c_int
    lib.pr_substep.argtypes = [P, P, P, P, P, D, D, P, P, P, P, P]
    lib.pr_substep.restype = I
    lib.pr_step.argtypes = [P, P, P, P, P, D, I, P, P]
    lib.pr_step.restype = I
    lib.pr_derivatives.argtypes = [P, P, P, P, P, P]
    lib.pr_derivatives.restype = I
    lib.pr_outputs.argtypes = [P, P, P, P, P, D, P]
    lib.pr_outputs.restype = I
    lib.pr_output_count.restype = I
    lib.pr_constants.argtypes = [I]
    lib.pr_constants.restype = ctypes.c_char_p
    return lib


def native_kernel(plan, K):
    """The compiled kernel of ``plan`` bound to the parameter mapping ``K``
    (:meth:`pneumaroll.network.PneumaticNetwork.kernel_constants`).  Raises
    :class:`KernelCompileError` when it cannot be had and :class:`~pneumaroll.kernel_c.
    KernelTranslationError` for a plan that is not :func:`~pneumaroll.kernel_c.compilable`."""
    if not compilable(plan):
        from .kernel_c import KernelTranslationError
        raise KernelTranslationError(
            f"the kernel of layout {plan.layout!r} with a valve on a capacitive node has no "
            "compiled form; use kernel='python'")
    lib = _library(plan)
    # The library names its constants itself: binding a shipped one generates no code.
    return NativeKernel(plan, lib, *(constant_values_from(lib.pr_constants(kernel).decode(), K)
                                     for kernel in range(3)))


class NativeKernel:
    """A compiled kernel bound to one parameter set, with its argument arrays allocated once.

    ``substep`` has the generated Python ``substep``'s signature and results, ``derivatives``
    the derivatives of ``rates`` (the monolithic reference's right-hand side);
    ``step(y, x0, v, acc, H, n, pj, dpj)`` runs ``n`` sub-steps of ``H / n`` (no transport
    delay) in one call, returns the new state and updates ``pj``, ``dpj`` in place;
    ``outputs`` the outputs of :func:`pneumaroll.network.outputs` (``full=True``).
    """

    def __init__(self, plan, lib, constants, derivative_constants, output_constants):
        D = ctypes.c_double
        n, nj = plan.n_state, max(1, len(plan.junctions))
        self.plan = plan
        self._lib = lib
        self._K = (D * max(1, len(constants)))(*constants)
        self._K2 = (D * max(1, len(derivative_constants)))(*derivative_constants)
        self._K3 = (D * max(1, len(output_constants)))(*output_constants)
        self._out = (D * lib.pr_output_count())()
        self._guess = (D * nj)()
        self._x, self._dy = (D * 4)(), (D * n)()
        self._y, self._y_new = (D * n)(), (D * n)()
        self._x0, self._v, self._acc = (D * 4)(), (D * 4)(), (D * 4)()
        self._pj, self._dpj = (D * nj)(), (D * nj)()
        self._arrivals = (D * max(1, plan.n_cap))()
        self._departures = (D * max(2, 2 * len(plan.delayed_hoses)))()
        self._n_state, self._nj = n, len(plan.junctions)
        self._n_delayed = len(plan.delayed_hoses)

    def _load(self, y, x0, v, acc, pj, dpj):
        self._y[:] = y
        self._x0[:] = x0
        self._v[:] = v
        self._acc[:] = acc
        nj = self._nj
        if nj:
            self._pj[:nj] = pj
            self._dpj[:nj] = dpj

    def _store_junctions(self, pj, dpj):
        nj = self._nj
        if nj:
            pj[:] = self._pj[:nj]
            dpj[:] = self._dpj[:nj]

    def step(self, y, x0, v, acc, H, n, pj, dpj):
        self._load(y, x0, v, acc, pj, dpj)
        self._lib.pr_step(self._K, self._y, self._x0, self._v, self._acc, H, n, self._pj,
                          self._dpj)
        self._store_junctions(pj, dpj)
        return self._y[:]

    def derivatives(self, y, x):
        """``dy/dt`` at state ``y`` and compressions ``x`` (no arrivals, cold junction
        solves): :meth:`pneumaroll.network.PneumaticNetwork.derivatives`' first result."""
        self._y[:] = y
        self._x[:] = x
        self._lib.pr_derivatives(self._K2, self._y, self._x, self._dy, None, None)
        return self._dy[:]

    def outputs(self, y, x, v=None, guess=None, mass_in_transit=0.0):
        """The pneumatic outputs at state ``y``, compressions ``x`` and compression rates
        ``v`` (None: at rest), the junction solves started from ``guess`` (None: cold), in
        the order of :func:`pneumaroll.network.output_names`: what
        ``outputs(network, y, x, guess=guess, full=True, v=v, mass_in_transit=...)`` gives."""
        self._y[:] = y
        self._x[:] = x
        if v is not None:
            self._v[:] = v
        if guess is not None:
            self._guess[:self._nj] = guess
        self._lib.pr_outputs(self._K3, self._y, self._x, self._v if v is not None else None,
                             self._guess if guess is not None else None, mass_in_transit,
                             self._out)
        return self._out[:]

    def substep(self, y, x0, v, acc, off, h, arrivals, pj, dpj):
        self._load(y, x0, v, acc, pj, dpj)
        if arrivals is not None:
            self._arrivals[:len(arrivals)] = arrivals
        wrote = self._lib.pr_substep(self._K, self._y, self._x0, self._v, self._acc, off, h,
                                     self._arrivals if arrivals is not None else None,
                                     self._pj, self._dpj, self._y_new, self._departures)
        self._store_junctions(pj, dpj)
        if not wrote:
            return self._y_new[:], None
        d = self._departures
        return self._y_new[:], tuple((d[2 * k], d[2 * k + 1]) for k in range(self._n_delayed))
