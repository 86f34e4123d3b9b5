"""Build the pneumaroll FMUs with pythonfmu (``pneumaroll build-fmus``, ``make fmus``).

Each FMU carries the exact sources it was built from: the installed physics package
(``pneumaroll``, found with :mod:`importlib.resources`) and the FMI glue (the runtime package,
``fmus/runtime``: everything that runs inside an FMU) are copied into ``resources/`` under names
unique to a hash of all those sources (see :mod:`pneumaroll.fmus.runtime.bundle`).

The build runs ``pythonfmu``'s builder in a subprocess: the builder imports the slave script,
and doing that in the caller's process would leave the hashed modules and a temporary folder on
its ``sys.path`` behind.
"""
from __future__ import annotations

import hashlib
import importlib
import json
import logging
import os
import shutil
import string
import subprocess
import sys
import tempfile
import time
from importlib import resources
from pathlib import Path

from .archive import normalize_archive
from .atomic import atomic_path
from .bytecode import add_bytecode
from .kernel_build import write_native_kernels
from .native_build import NATIVE_DIR, install_native, native_sources
from ..runtime.bundle import BUNDLE_FILE

log = logging.getLogger("pneumaroll.build")
"""Progress of a build, one line per FMU (and per platform of a binary compiled): INFO."""


def package_folder(package):
    """The folder an installed ``package`` is imported from (:mod:`importlib.resources`): the
    source tree of an editable install or ``site-packages`` of a wheel alike."""
    folder = resources.files(package)
    if not isinstance(folder, Path):  # a zip import: a build copies real files
        raise ImportError(f"{package} is not installed as a folder ({folder}); an FMU build "
                          f"needs its source files")
    return folder


FMU_LAYER_DIR = package_folder("pneumaroll.fmus")
"""The FMU layer's folder: ``runtime/`` (bundled into every FMU), ``builder/`` (this package)
and ``native/`` (the C binary) below it."""
RUNTIME_DIR = FMU_LAYER_DIR / "runtime"
"""The runtime package: bundled whole, as the FMU's support package (:func:`manifest`)."""
PHYSICS_DIR = package_folder("pneumaroll")
"""The physics the FMUs bundle: the installed ``pneumaroll`` package itself."""
FMI_LAYERS = ("fmus", "orchestrator")
"""Subpackages of ``pneumaroll`` that are not physics; installed from a wheel they sit inside
:data:`PHYSICS_DIR`, and are never bundled."""
SCRIPT_TEMPLATE = FMU_LAYER_DIR / "builder" / "slave_script.template"

FMUS = {
    # FMU (model) name: (script kind, slave base class in runtime.slave_support, class attributes)
    "PneumaticSuspensionOE": ("oe", "PneumaticSlave", {
        "layout_name": "oe",
        "model_description": "Drive-axle air suspension, original-equipment plumbing: one leveling "
                             "valve on the middle-left airspring feeding all four airsprings in "
                             "series (6 mm hoses, +-8 mm dead band)"}),
    "PneumaticSuspensionBalanced": ("balanced", "PneumaticSlave", {
        "layout_name": "balanced",
        "model_description": "Drive-axle air suspension, pneumatically balanced plumbing: one "
                             "leveling valve per side feeding its own two airsprings (10.16 mm "
                             "hoses, +-4 mm dead band)"}),
    "TruckMultibody": ("truck", "TruckSlave", {
        "model_description": "9-DOF tri-axle tractor (heave, pitch, roll, six unsprung masses) "
                             "with exact zero-order-hold discretisation per communication step"}),
    "YawPlane": ("yaw", "YawPlaneSlave", {
        "model_description": "Yaw plane of the tractor-semitrailer: linear single-track model "
                             "(lateral velocity, yaw, articulation, each axle's lagged lateral "
                             "force from its load-dependent cornering stiffness), exact "
                             "zero-order hold per communication step"}),
    "Semitrailer": ("semitrailer", "SemitrailerSlave", {
        "model_description": "Semitrailer roll plane: sprung mass heave, pitch and roll on a "
                             "tandem of two axles (tires lift off), coupled to the tractor at "
                             "the fifth wheel (kingpin spring, roll stiffness with lash); exact "
                             "zero-order hold per communication step, piecewise across a "
                             "contact switch"}),
    "ScenarioPlayer": ("scenario", "scenario_slave.ScenarioSlave", {
        "model_description": "Truck inputs of a pneumaroll scenario (a_y, road heights) as "
                             "functions of time"}),
}
"""The FMUs; each slave script is rendered from :data:`SCRIPT_TEMPLATE`, so the loader stub
exists once.  The base class is ``Class`` of ``slave_support`` or ``module.Class`` of another
glue module.  ``ScenarioPlayer`` plays the scenario in its resources (built without one, it
plays no input: all outputs 0; ``pneumaroll export-ssp`` builds one per scenario)."""


NATIVE_MODELS = {
    # the kind of FMU: the builder module whose build_native(...) writes its native FMU
    "truck": "native_truck",
    "pneumatics": "native_network",  # every pneumatic FMU: OE, balanced, a layout file's
    "scenario": "native_scenario",
    "yaw": "native_yaw",
    "semitrailer": "native_semitrailer",
}
"""The FMUs with a native model (C generated from the physics, ``docs/native.md``)."""
NATIVE_WITH_RESOURCES = ("scenario",)
"""The kinds whose native build takes the FMU's resources (the scenario player's scenario,
compiled into its C); any other FMU given resources is built with the Python runtime."""
RUNTIMES = {
    # runtime: the kinds of NATIVE_MODELS built native
    "native": ("truck", "pneumatics", "yaw", "scenario", "semitrailer"),
    "native-all": ("truck", "pneumatics", "yaw", "scenario", "semitrailer"),  # native's earlier name
    "python": (),
}
"""``native`` (the default): every FMU with a native model (the truck, the pneumatics of OE,
balanced and any layout file, the yaw plane, the scenario player, the semitrailer) is C throughout and needs
nothing on the host; the pneumatic FMUs' native model covers fixed and error-controlled
sub-steps and transport delays, in every plan their parameters select (a layout file whose
kernel the C translation does not cover, a valve on a volume, is built with the Python
runtime: docs/native.md); ``native-all`` is the same (the name of the
option when the pneumatics were native on request only); ``python``: every FMU a pythonfmu
slave in the project's binary (the reference)."""
DEFAULT_RUNTIME = "native"

FMI_VERSIONS = (2, 3)
"""The FMI versions every FMU is built in, from the same slave, tables and kernels."""
FMI3_SUFFIX = "_fmi3"
"""What an FMI 3.0 FMU's file stem adds to its model name: ``<model>_fmi3.fmu`` beside
``<model>.fmu``; the model name and ``modelIdentifier`` stay the same, so a master that maps
names to models needs no change."""


def fmu_file_name(model, fmi_version=2):
    """The file name of the built FMU of ``model``: ``<model>.fmu`` (FMI 2.0) or
    ``<model>_fmi3.fmu`` (FMI 3.0)."""
    return f"{model}{FMI3_SUFFIX if int(fmi_version) == 3 else ''}.fmu"


def build_note(fmi_version, what):
    """The parenthesis of a build's progress line: ``what`` and the platforms (FMI 2.0:
    ``1 of 4; linux64 and win64``) or the version (``FMI 3.0; 1 of 4``)."""
    return f"FMI 3.0; {what}" if int(fmi_version) == 3 else f"{what}; linux64 and win64"


def version_row(row, fmi_version=2):
    """The :data:`FMUS` row ``row`` of the FMU of its model in ``fmi_version``: FMI 3.0 has its
    slave class say ``fmi_version = 3`` (the slave then writes the FMI 3.0 modelDescription,
    :mod:`.model_description3`) and a slave script of its own name
    (``pneumaroll_slave_<kind>_fmi3_<hash>``: both versions of one model can run in one
    process); the binary installed follows the description's ``fmiVersion``
    (:func:`.native_build.install_native`)."""
    if int(fmi_version) == 2:
        return row
    kind, base, attributes = row
    return (f"{kind}{FMI3_SUFFIX}", base, {**attributes, "fmi_version": 3})


def slave_script(name, row=None):
    """``(file stem, source)`` of the slave script of FMU ``name`` (its row of :data:`FMUS`,
    or ``row`` for an FMU not in the table: a layout file's, see :mod:`.layout_fmu`)."""
    kind, base, attributes = row or FMUS[name]
    module, _, base = base.rpartition(".")
    body = "".join(f"    {key} = {value!r}\n" for key, value in attributes.items())
    source = string.Template(SCRIPT_TEMPLATE.read_text()).substitute(
        name=name, kind=kind, base=base, module=module or "slave_support", attributes=body)
    return f"pneumaroll_slave_{kind}", source

BUILD_OPTIONS = {"canGetAndSetFMUstate": True, "canSerializeFMUstate": True}
"""Capability flags passed to pythonfmu; they agree with the slaves' own ``to_xml``."""


def _not_bundled(folder, names):
    """``shutil.copytree`` filter of the physics and runtime copies: bytecode, and the FMI
    layers below the physics."""
    top = Path(folder) == PHYSICS_DIR
    return {n for n in names
            if n == "__pycache__" or n.endswith(".pyc") or (top and n in FMI_LAYERS)}


def physics_sources():
    """The physics package's source files and the built-in layout files it reads, sorted
    (``__pycache__`` and FMI layers excluded)."""
    from pneumaroll.layout import BUILTIN_DIR  # its folder's name, below the bundled physics
    layouts = (PHYSICS_DIR / BUILTIN_DIR.name).glob("*.toml")
    return sorted(p for p in [*PHYSICS_DIR.rglob("*.py"), *layouts]
                  if "__pycache__" not in p.parts
                  and p.relative_to(PHYSICS_DIR).parts[0] not in FMI_LAYERS)


def source_files():
    """Every file that decides what an FMU holds: the physics, the modules of the FMU layer
    (the runtime it bundles, and the build, bytecode and archive code of this package that make
    the FMU), the slave template, and the sources of the native binary."""
    # Every C file and header of native/ (the Python binary's and the native FMUs' alike).
    native = [FMU_LAYER_DIR / "native" / path.relative_to(NATIVE_DIR)
              for path in sorted(set(native_sources()) | set(NATIVE_DIR.rglob("*.[ch]")))]
    layer = sorted(path for folder in (FMU_LAYER_DIR, RUNTIME_DIR, FMU_LAYER_DIR / "builder")
                   for path in folder.glob("*.py"))
    return physics_sources() + layer + [SCRIPT_TEMPLATE] + native


def source_hash():
    """First 12 hex digits of the SHA-256 over the relative names and contents of
    :func:`source_files`; it names the bundled modules."""
    digest = hashlib.sha256()
    for path in source_files():
        digest.update(import_path(path).encode())
        digest.update(b"\0")
        digest.update(path.read_bytes())
        digest.update(b"\0")
    return digest.hexdigest()[:12]


def import_path(path):
    """The name of a source file by import path (``pneumaroll/fmus/builder/build.py``), the
    same for an editable install and a wheel, so that both give the same hash."""
    for package, folder in (("pneumaroll/fmus", FMU_LAYER_DIR), ("pneumaroll", PHYSICS_DIR)):
        if path.is_relative_to(folder):  # the FMU layer first: a wheel nests it in pneumaroll
            return f"{package}/{path.relative_to(folder).as_posix()}"
    raise ValueError(f"{path} is not a source of the FMUs")


def manifest(h):
    """The bundle manifest written as ``resources/pneumaroll_bundle.json``."""
    return {"hash": h, "physics": f"pneumaroll_physics_{h}", "support": f"pneumaroll_fmi_{h}"}


def _stage(stage, name, h, resources=None, row=None):
    """Lay out the FMU's future resources folder; returns (staged script, project files).
    ``resources`` maps extra file names to their bytes (the scenario FMU's data); ``row``
    replaces the FMU's row of :data:`FMUS`."""
    m = manifest(h)
    physics = stage / m["physics"]
    shutil.copytree(PHYSICS_DIR, physics, ignore=_not_bundled)
    _write_kernels(physics, _layout_of((row or FMUS[name])[2]))
    glue = stage / m["support"]
    shutil.copytree(RUNTIME_DIR, glue, ignore=_not_bundled)
    (stage / BUNDLE_FILE).write_text(json.dumps(m, indent=1))
    stem, source = slave_script(name, row)
    staged = stage / f"{stem}_{h}.py"
    staged.write_text(source)
    extra = []
    for file_name, content in sorted((resources or {}).items()):
        (stage / file_name).write_bytes(content)
        extra.append(stage / file_name)
    return staged, [physics, glue, stage / BUNDLE_FILE] + extra


def _layout_of(attributes):
    """The layout of a pneumatic FMU's row (its ``layout_document``, else its built-in
    ``layout_name``), or None for another FMU."""
    from pneumaroll.layout import Layout, get_layout

    if attributes.get("layout_document") is not None:
        return Layout.from_dict(attributes["layout_document"])
    name = attributes.get("layout_name")
    return None if name is None else get_layout(name)


def _write_kernels(physics, layout):
    """The generated kernels of a pneumatic FMU's layout, as readable modules in the bundled
    physics package (:func:`pneumaroll.kernel.write_modules`) and compiled for every platform
    (:mod:`.kernel_build`): instances load them instead of generating and compiling them."""
    if layout is None:
        return
    from pneumaroll import kernel

    plans = kernel.shipped_plans(layout)
    kernel.write_modules(plans, physics / kernel.GENERATED_PACKAGE)
    write_native_kernels(plans, physics / kernel.GENERATED_PACKAGE)


_BUILDER = """
import json, sys
from pythonfmu.builder import FmuBuilder
args = json.loads(sys.argv[1])
print(FmuBuilder.build_FMU(args["script"], dest=args["dest"], project_files=args["files"],
                           **args["options"]))
"""


def pythonfmu_build(script, target, files=(), options=None, finish=None):
    """Build ``script`` with pythonfmu and move the FMU to ``target`` atomically.

    The builder imports the script, so it runs in a subprocess: this process never imports the
    slave module under the name the FMU will use (two modules of one name collide in a
    process: the FMU would then get this process's module).
    ``finish(path)``, if given, may amend the built archive before it is moved into place.
    """
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    # Named pneumaroll-<what>-<pid>-*: a later run removes it should this process be killed.
    with tempfile.TemporaryDirectory(prefix=f"pneumaroll-build-{os.getpid()}-") as tmp:
        out = Path(tmp) / "out"
        out.mkdir()
        args = {"script": str(script), "dest": str(out), "files": [str(f) for f in files],
                "options": dict(options or {})}
        proc = subprocess.run([sys.executable, "-c", _BUILDER, json.dumps(args)], cwd=tmp,
                              capture_output=True, text=True)
        built = next(out.glob("*.fmu"), None)  # pythonfmu names it after the class
        if proc.returncode != 0 or built is None:
            lines = (proc.stderr or proc.stdout).strip().splitlines()
            raise RuntimeError(f"pythonfmu failed to build {target.stem}: "
                               f"{lines[-1] if lines else 'no output'}\n{proc.stderr}")
        if finish is not None:
            finish(built)
        normalize_archive(built)  # same sources, same bytes: a sweep's resume survives a rebuild
        with atomic_path(target) as partial:
            shutil.copyfile(built, partial)
    return target


def build_fmu(name, out_dir="build/fmus", h=None, resources=None, target=None, row=None,
              fmi_version=2, runtime=DEFAULT_RUNTIME):
    """Build one FMU into ``out_dir/<name>.fmu`` (``<name>_fmi3.fmu`` for FMI 3.0; written
    atomically); returns its path.

    Parameters
    ----------
    name : str
        One of :data:`FMUS`.
    out_dir : path-like
        Destination folder (created if missing).
    h : str, optional
        Source hash (computed when omitted).
    resources : dict, optional
        Extra files for ``resources/`` (name -> bytes), e.g. the scenario FMU's scenario.
    target : path-like, optional
        Write the FMU here instead of ``out_dir/<name>.fmu``.
    row : tuple, optional
        The FMU's row when it is not one of :data:`FMUS` (:func:`.layout_fmu.build_layout_fmu`).
    fmi_version : {2, 3}
        The FMI version (:func:`version_row`).
    runtime : {"native", "python"}
        :data:`RUNTIMES`: an FMU of :data:`NATIVE_MODELS` is built native unless ``python``.
    """
    if row is None and name not in FMUS:
        raise ValueError(f"unknown FMU {name!r} (known: {', '.join(FMUS)})")
    if int(fmi_version) not in FMI_VERSIONS:
        raise ValueError(f"FMI version {fmi_version!r}: the FMUs are built in FMI 2 or 3")
    if runtime not in RUNTIMES:
        raise ValueError(f"runtime {runtime!r}: one of {', '.join(RUNTIMES)}")
    kind = _native_kind(name, row)
    if kind in RUNTIMES[runtime] and (not resources or kind in NATIVE_WITH_RESOURCES):
        why = native_refusal(name, row)
        if not why:
            return _build_native(name, out_dir, h, target, fmi_version, row, resources)
        log.info("%s: built with the Python runtime: %s", name, why)
    row = version_row(row or FMUS[name], fmi_version)
    h = h or source_hash()
    started = time.monotonic()
    with tempfile.TemporaryDirectory(prefix=f"pneumaroll-stage_{name}-{os.getpid()}-") as tmp:
        stage = Path(tmp) / "stage"
        stage.mkdir()
        staged, files = _stage(stage, name, h, resources, row)
        target = Path(target) if target is not None else Path(out_dir) / fmu_file_name(name, fmi_version)
        # pythonfmu writes its options into the CoSimulation element in FMI 2.0 spelling; an
        # FMI 3.0 slave's description says all of it already.
        options = {} if int(fmi_version) == 3 else BUILD_OPTIONS
        pythonfmu_build(staged, target, files, options, finish=_finish)
    log.info("built %s (%.0f s)", target, time.monotonic() - started)
    return target


def _native_kind(name, row):
    """The key of :data:`NATIVE_MODELS` of FMU ``name`` (its row ``row``), or None."""
    attributes = (row or FMUS.get(name) or (None, None, {}))[2]
    if _layout_of(attributes) is not None:
        return "pneumatics"
    script = (row or FMUS.get(name, (None,)))[0]
    return script if script in NATIVE_MODELS else None


def native_refusal(name, row=None):
    """Why FMU ``name`` (its row ``row``) has no native build, or "": a layout whose plan the
    native pneumatic model does not carry (a valve on a volume) is built with the Python
    runtime, said in one line, rather than refused."""
    layout = _layout_of((row or FMUS.get(name) or (None, None, {}))[2])
    if layout is None:
        return ""
    from .native_network import start_refusal
    return start_refusal(layout)


def _build_native(name, out_dir, h, target, fmi_version, row=None, resources=None):
    """The native FMU of ``name``: its variables from the Python-runtime FMUs' descriptions
    (built into a temporary folder: the slaves' tables write them), its C from the physics."""
    h = h or source_hash()
    target = Path(target) if target is not None else Path(out_dir) / fmu_file_name(name, fmi_version)
    started = time.monotonic()
    kind = _native_kind(name, row)
    builder = importlib.import_module(f"{__package__}.{NATIVE_MODELS[kind]}")
    extra = {"layout": _layout_of((row or FMUS[name])[2])} if kind == "pneumatics" else {}
    with tempfile.TemporaryDirectory(prefix=f"pneumaroll-native_{name}-{os.getpid()}-") as tmp:
        level = log.level
        log.setLevel(logging.WARNING)  # the descriptions' builds are a step of this one
        try:
            python2 = build_fmu(name, tmp, h, resources, row=row, fmi_version=2, runtime="python")
            python3 = (build_fmu(name, tmp, h, resources, row=row, fmi_version=3, runtime="python")
                       if int(fmi_version) == 3 else None)
        finally:
            log.setLevel(level)
        builder.build_native(python2, target, python3, **extra, resources={
            **(resources or {}), BUNDLE_FILE: json.dumps(manifest(h), indent=1).encode()})
    log.info("built %s, native (%.0f s)", target, time.monotonic() - started)
    return target


def _finish(fmu_file):
    # The project's own FMI binary (and its Python bridge) first, then bytecode for every
    # Python file of resources/, the bridge included.
    install_native(fmu_file)
    add_bytecode(fmu_file)


def build_all(out_dir="build/fmus", fmi_version=2, runtime=DEFAULT_RUNTIME):
    """Build every FMU of :data:`FMUS` in ``fmi_version`` into ``out_dir`` (``runtime``: see
    :func:`build_fmu`); returns ``{name: path of the .fmu}``."""
    h = source_hash()
    built = {}
    for number, name in enumerate(FMUS, 1):
        log.info("building %s (%s) into %s", fmu_file_name(name, fmi_version),
                 build_note(fmi_version, f"{number} of {len(FMUS)}"), out_dir)
        built[name] = build_fmu(name, out_dir, h, fmi_version=fmi_version, runtime=runtime)
    return built


def is_stale(out_dir="build/fmus", fmi_version=2):
    """True when an FMU of ``fmi_version`` in ``out_dir`` is missing or older than any of its
    sources."""
    newest = max(p.stat().st_mtime for p in source_files())
    for name in FMUS:
        path = Path(out_dir) / fmu_file_name(name, fmi_version)
        if not path.is_file() or path.stat().st_mtime < newest:
            return True
    return False
