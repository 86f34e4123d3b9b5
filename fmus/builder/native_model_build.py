"""Build a native FMU: a C model (``fmus/native/model.h``) and the project's Python-free FMI
layer, compiled with zig for linux64 and win64, with every C file it needs in ``sources/``.

The model file (the generated ``model_<digest>.c``, or a hand-written one) defines
``const Model MODEL``; the layer (``fmi2_model.c`` / ``fmi3_model.c`` over
``model_instance.c``, ``model_state.c`` and ``fmi_core.c``) turns it into the FMI functions.
Nothing is loaded at run time but the C library and libm: the modelDescription says
``needsExecutionTool="false"``.  The archive carries the sources too (FMI 2.0: listed in
``<SourceFiles>``; FMI 3.0: ``sources/buildDescription.xml``), so a user compiles the FMU for a
platform it does not ship (``docs/native.md``).

The binaries are compiled from the staged ``sources/`` folder itself, with the flags of
:mod:`.native_build` (``-g0 -s``, the folder mapped to a fixed name, the win64 time stamps
zeroed): the same inputs give the same bytes.  :func:`build_native_fmu` is the entry point.
"""
from __future__ import annotations

import re
import shutil
import subprocess
import tempfile
import zipfile
from pathlib import Path
from xml.etree import ElementTree

from pneumaroll.kernel_native import PLATFORMS

from .archive import canonical_entry
from .atomic import atomic_path
from .native_build import CFLAGS, NATIVE_DIR, NativeBuildError, compiler, fmi_headers
from .pe_stamp import without_timestamps

LAYER = {
    # FMI version: (C files, headers) of the FMI layer, from fmus/native
    "2.0": (("fmi2_model.c", "fmi2_states.c", "fmi2_shared.c", "fmi_core.c", "model_instance.c",
             "model_state.c", "state_machine.c"),
            ("fmi2_shared.h", "fmi_core.h", "model.h", "model_instance.h", "state_machine.h")),
    "3.0": (("fmi3_model.c", "fmi3_states.c", "fmi3_shared.c", "fmi_core.c", "model_instance.c",
             "model_state.c", "state_machine3.c"),
            ("fmi3_shared.h", "fmi_core.h", "model.h", "model_instance.h", "state_machine3.h")),
}
"""What the FMI layer of each version compiles from."""

FMI_HEADERS = {"2.0": ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"),
               "3.0": ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h")}
"""The standard's headers, shipped in ``sources/`` so that it compiles on its own."""

PLATFORM_FOLDERS = {"2.0": {"linux64": "linux64", "win64": "win64"},
                    "3.0": {"linux64": "x86_64-linux", "win64": "x86_64-windows"}}
"""The binaries' folder in ``binaries/`` per FMI version and platform."""

LINK = {"linux64": ["-fPIC", "-lm"], "win64": []}
"""Only the C library and libm: no libdl, no libpthread, no interpreter."""

NATIVE_CFLAGS = CFLAGS + ["-ffp-contract=off", "-fno-fast-math"]
""":mod:`.native_build`'s flags; no fused multiply-add, so the model rounds as the Python
physics does (the flags of the compiled kernels, :mod:`pneumaroll.kernel_native`)."""

_C_NAME = re.compile(r"[A-Za-z0-9_]+\.[ch]")


def _description(text):
    """(root element, FMI version "2.0"/"3.0", modelIdentifier) of a modelDescription text."""
    try:
        root = ElementTree.fromstring(text)
    except ElementTree.ParseError as exc:
        raise NativeBuildError(f"the modelDescription is not XML: {exc}") from None
    version = (root.get("fmiVersion") or "").split(".")[0] + ".0"
    cosim = root.find("CoSimulation")
    if root.tag != "fmiModelDescription" or version not in LAYER or cosim is None \
            or not _C_NAME.fullmatch((cosim.get("modelIdentifier") or "") + ".c"):
        raise NativeBuildError("the modelDescription must be an FMI 2.0 or 3.0 Co-Simulation "
                               "description with a modelIdentifier of letters, digits and '_'")
    return root, version, cosim.get("modelIdentifier")


def _checked_name(name, what):
    """A file name given as data: a plain C file name, never a path."""
    if not isinstance(name, str) or not _C_NAME.fullmatch(name):
        raise NativeBuildError(f"{what} {name!r} is not a plain C file name (letters, digits, '_', "
                               "ending in .c or .h)")
    return name


def _checked_name_any(name):
    """A resource's file name given as data: a plain name, never a path."""
    if not name or "/" in name or "\\" in name or name in (".", ".."):
        raise NativeBuildError(f"resource name {name!r} is not a plain file name")
    return name


def stage_sources(folder, version, model_source, model_file="model.c", runtime=(), generated=None):
    """Write into ``folder`` every file the FMU's C needs: the model, the ``runtime`` files
    named from ``fmus/native`` (e.g. ``lti.c``, ``lti.h``), the FMI layer and the standard's
    headers.  Returns the C files' names in compile order (the model first)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    c_files, headers = LAYER[version]
    (folder / _checked_name(model_file, "the model file")).write_text(model_source)
    for name, text in (generated or {}).items():  # headers written at build time
        (folder / _checked_name(name, "a generated file")).write_text(text)
    own = [_checked_name(name, "the runtime file") for name in runtime]
    for name in own + list(c_files) + list(headers):
        if not (NATIVE_DIR / name).is_file():
            raise NativeBuildError(f"no file {name} in {NATIVE_DIR}")
        shutil.copyfile(NATIVE_DIR / name, folder / name)
    standard = NATIVE_DIR / "fmi3" if version == "3.0" else fmi_headers()
    for name in FMI_HEADERS[version]:
        shutil.copyfile(standard / name, folder / name)
    return [model_file] + [n for n in own if n.endswith(".c")] + list(c_files)


def compile_command(sources, c_files, platform, output):
    """The zig command compiling the staged ``sources`` folder into one platform's binary."""
    target, _ = PLATFORMS[platform]
    return (compiler() + ["-target", target] + NATIVE_CFLAGS
            + [f"-ffile-prefix-map={sources}=sources", "-I", str(sources), "-o", str(output)]
            + [str(Path(sources) / name) for name in c_files] + LINK[platform])


def compile_model(sources, c_files, platforms=tuple(PLATFORMS)):
    """``{platform: binary bytes}``; the platforms compile in parallel."""
    with tempfile.TemporaryDirectory(prefix="pneumaroll-native-model-") as tmp:
        jobs = {}
        for platform in platforms:
            output = Path(tmp) / f"model{PLATFORMS[platform][1]}"
            jobs[platform] = (output, subprocess.Popen(
                compile_command(sources, c_files, platform, output), cwd=tmp,
                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True))
        binaries = {}
        try:
            for platform, (output, proc) in jobs.items():
                out, _ = proc.communicate()
                if proc.returncode != 0 or not output.is_file():
                    raise NativeBuildError(f"compiling the native {platform} binary failed:\n{out.strip()}")
                data = output.read_bytes()
                # zig's PE linker stamps the build time into the DLL: zeroed, so builds repeat.
                binaries[platform] = without_timestamps(data) if platform == "win64" else data
        finally:
            for _, proc in jobs.values():  # an exception (Ctrl-C) leaves no compiler running
                if proc.poll() is None:
                    proc.kill()
                    proc.wait()
    return binaries


def _native_description(root, version, identifier, c_files):
    """The modelDescription text, and for FMI 3.0 the buildDescription text."""
    from ..runtime import model_description, model_description3
    if version == "2.0":
        model_description.mark_native(root, c_files)
        build = None
    else:
        model_description3.mark_native(root)
        build = model_description3.build_description(identifier, c_files)
    text = lambda element: ElementTree.tostring(element, encoding="unicode", xml_declaration=True)  # noqa: E731
    return text(root), build is not None and text(build) or None


def build_native_fmu(description, model_source, output, model_file="model.c", runtime=(),
                     platforms=tuple(PLATFORMS), resources=None, generated=None):
    """Write the native FMU ``output`` (``.fmu``, atomically) and return its path.

    Parameters
    ----------
    description : str
        The modelDescription.xml text (FMI 2.0 or 3.0 Co-Simulation, from the project's
        generators); written with ``needsExecutionTool="false"`` and its sources listed.
    model_source : str
        The C model file (defines ``const Model MODEL``, ``fmus/native/model.h``).
    model_file : str
        Its file name in ``sources/`` (a plain name: ``model_<digest>.c``).
    runtime : sequence of str
        Further files of ``fmus/native`` the model needs (``lti.c``, ``lti.h``, ...).
    platforms : sequence of str
        ``linux64`` and/or ``win64``.
    resources : dict, optional
        Files for ``resources/`` (name -> bytes), e.g. the bundle manifest naming the sources.
    generated : dict, optional
        Further files for ``sources/`` written at build time (name -> text: a header of
        constants from the Python values, ``native_constants``).
    """
    root, version, identifier = _description(description)
    unknown = [p for p in platforms if p not in PLATFORMS]
    if unknown:
        raise NativeBuildError(f"unknown platform {unknown[0]!r} (known: {', '.join(PLATFORMS)})")
    with tempfile.TemporaryDirectory(prefix="pneumaroll-native-fmu-") as tmp:
        sources = Path(tmp) / "sources"
        c_files = stage_sources(sources, version, model_source, model_file, runtime, generated)
        binaries = compile_model(sources, c_files, platforms)
        md, build = _native_description(root, version, identifier, c_files)
        if build:
            (sources / "buildDescription.xml").write_text(build)
        return _write_archive(Path(output), version, identifier, md, sources, binaries,
                              resources)


def _write_archive(output, version, identifier, md, sources, binaries, resources=None):
    """The archive in canonical form (sorted entries, fixed time stamps and modes)."""
    entries = {"modelDescription.xml": (md.encode(), 0o644)}
    entries.update({f"resources/{_checked_name_any(name)}": (data, 0o644)
                    for name, data in (resources or {}).items()})
    entries.update({f"sources/{path.name}": (path.read_bytes(), 0o644) for path in sources.iterdir()})
    for platform, data in binaries.items():
        folder = PLATFORM_FOLDERS[version][platform]
        entries[f"binaries/{folder}/{identifier}{PLATFORMS[platform][1]}"] = (data, 0o755)
    with atomic_path(output) as partial:
        with zipfile.ZipFile(partial, "w") as archive:
            for name in sorted(entries):
                data, mode = entries[name]
                archive.writestr(canonical_entry(name, mode), data, compresslevel=9)
    return output
