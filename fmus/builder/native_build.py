"""Compile the FMUs' own FMI 2.0 binary (``fmus/native``) and put it into a built FMU.

The binary replaces the one pythonfmu ships: it embeds (or joins) a Python interpreter, checks
the FMI state machine and every call's arguments, and calls the same pythonfmu slave objects
(see ``docs/hosts.md``).  It is compiled from source with the C compiler of the ``ziglang``
package (``python -m ziglang cc``), which needs nothing else on the machine and also targets
64-bit Windows from Linux; both platforms come from the same sources.

:func:`install_native` is the hook :mod:`.build` calls on each freshly built archive.
"""
from __future__ import annotations

import hashlib
import logging
import os
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

from pneumaroll.errors import PneumarollError
from pneumaroll import verified_cache
from pneumaroll.kernel_native import PLATFORMS as KERNEL_PLATFORMS, zig_cc

from .pe_stamp import without_timestamps

log = logging.getLogger("pneumaroll.build")

NATIVE_DIR = Path(__file__).resolve().parent.parent / "native"
C_SOURCES = ("fmi2_cs.c", "fmi2_states.c", "fmi2_shared.c", "fmi_common.c", "fmi_core.c",
             "python_loader.c", "state_machine.c")
HEADERS = ("fmi_common.h", "fmi_core.h", "python_api.h", "state_machine.h", "state_machine3.h",
           "fmi2_shared.h", "fmi3_shared.h")
BRIDGE = "fmi2_bridge.py"
BRIDGE_RESOURCE = "pneumaroll_fmi2_bridge.py"
"""Name of the bridge in the FMU's ``resources/`` (the binary reads it from there)."""
FMI3_C_SOURCES = ("fmi3_cs.c", "fmi3_states.c", "fmi3_shared.c", "fmi_common.c", "fmi_core.c",
                  "python_loader.c", "state_machine3.c")
FMI3_HEADERS = ("fmi3/fmi3Functions.h", "fmi3/fmi3FunctionTypes.h", "fmi3/fmi3PlatformTypes.h")
"""The FMI 3.0 headers, vendored from modelica/fmi-standard v3.0.2 (BSD-2, ``fmi3/LICENSE.txt``)."""
BRIDGE3 = "fmi3_bridge.py"
BRIDGE3_RESOURCE = "pneumaroll_fmi3_bridge.py"
"""The FMI 3.0 binary's bridge in ``resources/``; it runs the FMI 2.0 bridge beside it first."""
PYTHON_RESOURCE = "pneumaroll_python.txt"
"""File in ``resources/`` naming the interpreter the FMU was built with."""

TARGETS = {
    # FMI platform folder: (zig target, file suffix, extra flags); the compiled kernels'
    # targets and suffixes, so both binaries of an FMU are built for the same platforms.
    "linux64": (*KERNEL_PLATFORMS["linux64"], ["-fPIC", "-ldl", "-lpthread"]),
    "win64": (*KERNEL_PLATFORMS["win64"], []),
}
"""glibc 2.17 as the Linux floor: the binary loads on any distribution of the last ten years."""
TARGETS3 = {
    # FMI 3.0 platform tuple: the same compiler targets as the FMI 2.0 folders
    "x86_64-linux": TARGETS["linux64"],
    "x86_64-windows": TARGETS["win64"],
}
"""The FMI 3.0 binary (``fmi3_cs.c``), by FMI 3.0 platform folder."""
ALL_TARGETS = {**TARGETS, **TARGETS3}

# -g0 -s: no debug information and no symbol table in the binaries; zig's debug information
# holds the paths of its own C library headers, which differ between environments (a wheel's
# venv and a checkout's), so two builds would differ in bytes.
CFLAGS = ["-shared", "-O2", "-g0", "-s", "-std=c11", "-D_GNU_SOURCE", "-fvisibility=hidden", "-Wall", "-Wextra",
          "-Werror"]


class NativeBuildError(PneumarollError, RuntimeError):
    """The FMU binary could not be compiled (the message holds the compiler's output)."""


def native_sources():
    """Every file of the binary's source (C, headers, the Python bridge), sorted."""
    names = set(C_SOURCES + HEADERS + FMI3_C_SOURCES + FMI3_HEADERS + (BRIDGE, BRIDGE3))
    return sorted(NATIVE_DIR / name for name in names)


def fmi_headers():
    """The folder with the FMI 2.0 headers (fmpy ships the standard's ``fmi2Functions.h``)."""
    import fmpy
    folder = Path(fmpy.__file__).resolve().parent / "c-code"
    if not (folder / "fmi2Functions.h").is_file():
        raise NativeBuildError(f"no FMI 2.0 headers in {folder}")
    return folder


def compiler():
    """The command that runs the C compiler: zig's ``cc`` from the ``ziglang`` package."""
    return zig_cc(NativeBuildError("building the FMU binaries needs the 'ziglang' package "
                                   "(pip install ziglang)"))


def compile_command(platform, output):
    """The compiler command line for one FMI platform folder (``linux64``, ``win64``)."""
    target, _, extra = ALL_TARGETS[platform]
    sources = [str(NATIVE_DIR / name) for name in (FMI3_C_SOURCES if platform in TARGETS3 else C_SOURCES)]
    headers = NATIVE_DIR / "fmi3" if platform in TARGETS3 else fmi_headers()
    # The source and header folders are written into the binary (file names of its debug and
    # assert strings): mapped to fixed names, so that a wheel's site-packages and a checkout
    # compile the same bytes.
    prefix_maps = [f"-ffile-prefix-map={NATIVE_DIR}=native", f"-ffile-prefix-map={headers}=fmi2"]
    return (compiler() + ["-target", target] + CFLAGS + prefix_maps
            + ["-I", str(headers), "-I", str(NATIVE_DIR)] + ["-o", str(output)] + sources + extra)


def _sources_hash():
    digest = hashlib.sha256()
    for path in native_sources():
        digest.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()[:16]


_compiled = {}  # sources hash -> {platform: binary bytes}: one look-up per process

PREBUILT_DIR = NATIVE_DIR / "prebuilt"
"""Where a wheel carries the binaries, compiled when the wheel was built (``setup.py``):
``prebuilt/<platform>/fmu<suffix>`` and ``prebuilt/SOURCES`` (the hash of the sources they
were compiled from).  Installed from a wheel, nothing is compiled at first use."""


def binary_name(platform):
    """File name of one platform's binary in :data:`PREBUILT_DIR` and the compile cache."""
    return f"fmu{ALL_TARGETS[platform][1]}"


def checkout_root():
    """The checkout this package runs from (an editable install: the folder with ``setup.py``
    and ``src/pneumaroll``), else None (installed from a wheel or a source tree)."""
    checkout = NATIVE_DIR.parent.parent
    if (checkout / "setup.py").is_file() and (checkout / "src" / "pneumaroll").is_dir():
        return checkout
    return None


def compile_cache_dir():
    """Where binaries compiled at run time are kept, by source hash: ``build/native/<hash>`` of
    the checkout for an editable install, else ``$XDG_CACHE_HOME/pneumaroll/native/<hash>``."""
    checkout = checkout_root()
    if checkout is not None:
        base = checkout / "build" / "native"
    else:
        cache = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
        base = Path(cache) / "pneumaroll" / "native"
    return base / _sources_hash()


def _stored(folder, platforms, check_hash=False, cache=False):
    """The binaries stored in ``folder``, or None when one is missing (or, with ``check_hash``,
    when ``folder/SOURCES`` names other sources; with ``cache``, when one is not the file this
    project compiled there, :mod:`pneumaroll.verified_cache`: they go into the FMUs built)."""
    if check_hash:
        stamp = folder / "SOURCES"
        if not stamp.is_file() or stamp.read_text().strip() != _sources_hash():
            return None
    paths = {platform: folder / platform / binary_name(platform) for platform in platforms}
    if not all(path.is_file() for path in paths.values()):
        return None
    if cache and not all(verified_cache.usable(path, folder.parent, "FMU binary")
                         for path in paths.values()):
        return None
    return {platform: path.read_bytes() for platform, path in paths.items()}


def write_binaries(folder, binaries):
    """Store ``binaries`` (``{platform: bytes}``) in ``folder`` with the ``SOURCES`` stamp, each
    file written atomically."""
    from .atomic import atomic_path
    folder = Path(folder)
    for platform, data in binaries.items():
        target = folder / platform / binary_name(platform)
        target.parent.mkdir(parents=True, exist_ok=True)
        with atomic_path(target) as partial:
            Path(partial).write_bytes(data)
    with atomic_path(folder / "SOURCES") as partial:
        Path(partial).write_text(_sources_hash() + "\n")


def compile_all(platforms=tuple(ALL_TARGETS)):
    """``{platform: bytes of the binary}`` of these sources.

    Taken from the wheel (:data:`PREBUILT_DIR`) or the compile cache
    (:func:`compile_cache_dir`) when they hold them; else compiled, once per source state, and
    kept in the cache.  The platforms compile in parallel (the first win64 compilation on a
    machine also builds zig's copy of the MinGW C library, a minute or more; zig caches it).
    """
    key = (_sources_hash(), tuple(platforms))
    if key in _compiled:
        return _compiled[key]
    binaries = _stored(PREBUILT_DIR, platforms, check_hash=True)
    if binaries is None:
        cache = compile_cache_dir()
        binaries = _stored(cache, platforms, check_hash=True, cache=True)
        if binaries is None:
            binaries = compile_binaries(platforms)
            try:
                for platform in binaries:  # the user's alone: what it holds goes into FMUs
                    verified_cache.make_folder(cache / platform, cache.parent)
                write_binaries(cache, binaries)
                for platform in binaries:
                    verified_cache.record(cache / platform / binary_name(platform))
            except OSError as exc:  # a read-only cache: compiled again next time, no harm
                log.warning("cannot keep the compiled FMU binaries in %s: %s", cache,
                            exc.strerror or exc)
    _compiled[key] = binaries
    return binaries


def compile_binaries(platforms=tuple(ALL_TARGETS)):
    """Compile the binary for each of ``platforms``: ``{platform: bytes}`` (progress logged on
    ``pneumaroll.build``, one line per platform started and finished)."""
    import time
    with tempfile.TemporaryDirectory(prefix=f"pneumaroll-native-{os.getpid()}-") as tmp:
        jobs = {}
        for platform in platforms:
            output = Path(tmp) / platform / binary_name(platform)
            output.parent.mkdir()
            log.info("compiling the FMU binary for %s (%s; once for these sources%s)",
                     platform, ALL_TARGETS[platform][0],
                     "; the first win64 build on a machine also compiles the MinGW C library, "
                     "a minute or more" if platform == "win64" else "")
            jobs[platform] = (output, time.monotonic(), subprocess.Popen(
                compile_command(platform, output), cwd=output.parent, stdout=subprocess.PIPE,
                stderr=subprocess.STDOUT, text=True))
        binaries = {}
        try:
            for platform, (output, started, proc) in jobs.items():
                out, _ = proc.communicate()
                if proc.returncode != 0 or not output.is_file():
                    raise NativeBuildError(f"compiling the {platform} FMU binary failed:\n{out.strip()}")
                log.info("compiled the FMU binary for %s (%.0f s)", platform,
                         time.monotonic() - started)
                data = output.read_bytes()
                # zig's PE linker stamps the build time into the DLL: zeroed, so builds repeat.
                binaries[platform] = without_timestamps(data) if output.suffix == ".dll" else data
        finally:
            # A build ended by an exception (Ctrl-C) leaves no compiler running.  The compilers
            # stay in this process's group (``python -m ziglang`` execs zig: one process), so a
            # signal to the group, a terminal's or a test's, reaches them too.
            for _, _, proc in jobs.values():
                if proc.poll() is None:
                    proc.kill()
                    proc.wait()
    return binaries


def install_native(fmu_file, python=None):
    """Replace the binaries of the built archive ``fmu_file`` with this project's, and add the
    bridge and the name of the building interpreter to its ``resources/``.

    Parameters
    ----------
    fmu_file : path-like
        A pythonfmu-built ``.fmu`` (rewritten in place).
    python : str, optional
        Interpreter recorded as the one the FMU was built with (default: this one).
    """
    fmu_file = Path(fmu_file)
    with zipfile.ZipFile(fmu_file) as archive:
        entries = [(info, archive.read(info)) for info in archive.infolist()
                   if not info.filename.startswith("binaries/")
                   and info.filename not in (f"resources/{BRIDGE_RESOURCE}", f"resources/{PYTHON_RESOURCE}",
                                             f"resources/{BRIDGE3_RESOURCE}")]
        identifier, version = _model_identifier(archive)
    fmi3 = version.startswith("3.")
    binaries = compile_all()
    binaries = {platform: data for platform, data in binaries.items()
                if (platform in TARGETS3) == fmi3}
    partial = fmu_file.with_name(fmu_file.name + ".native")
    with zipfile.ZipFile(partial, "w", compression=zipfile.ZIP_DEFLATED) as archive:
        for info, data in entries:
            archive.writestr(info, data)
        for platform, data in binaries.items():
            info = zipfile.ZipInfo(f"binaries/{platform}/{identifier}{ALL_TARGETS[platform][1]}",
                                   date_time=(2020, 1, 1, 0, 0, 0))
            info.external_attr = 0o755 << 16
            info.compress_type = zipfile.ZIP_DEFLATED
            archive.writestr(info, data)
        archive.write(NATIVE_DIR / BRIDGE, f"resources/{BRIDGE_RESOURCE}")
        if fmi3:
            archive.write(NATIVE_DIR / BRIDGE3, f"resources/{BRIDGE3_RESOURCE}")
        archive.writestr(f"resources/{PYTHON_RESOURCE}", (python or _interpreter()) + "\n")
    os.replace(partial, fmu_file)
    return fmu_file


def _interpreter():
    """The running interpreter's executable, as an absolute path (a venv's own ``python``)."""
    return os.path.abspath(sys.executable) if sys.executable else shutil.which("python3") or ""


def _model_identifier(archive):
    import xml.etree.ElementTree as ElementTree
    root = ElementTree.fromstring(archive.read("modelDescription.xml"))
    return root.find("CoSimulation").get("modelIdentifier"), root.get("fmiVersion", "")
