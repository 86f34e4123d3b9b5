"""Build the three pneumaroll FMUs with pythonfmu (``pneumaroll build-fmus``, ``make fmus``).

Each FMU carries the exact sources it was built from: the physics package (``src/pneumaroll``)
and the FMI glue (``bundle.py``, ``slave_support.py``, ``units.py`` of this folder) are copied
into ``resources/`` under names unique to a hash of all those sources (see :mod:`.bundle`).

The build runs ``pythonfmu``'s builder in a subprocess: the builder imports the slave script,
and doing that in the caller's process would leave the hashed modules and a temporary folder on
its ``sys.path`` behind.
"""
from __future__ import annotations

import hashlib
import json
import shutil
import string
import subprocess
import sys
import tempfile
from pathlib import Path

from .bundle import BUNDLE_FILE
from .bytecode import add_bytecode
from .native_build import install_native, native_sources

HERE = Path(__file__).resolve().parent
PHYSICS_DIR = HERE.parent / "src" / "pneumaroll"
GLUE_FILES = ("__init__.py", "bundle.py", "slave_support.py", "units.py")

SCRIPT_TEMPLATE = HERE / "slave_script.template"

FMUS = {
    # FMU (model) name: (script kind, slave base class in slave_support, class attributes)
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
}
"""The three FMUs; each slave script is rendered from :data:`SCRIPT_TEMPLATE`, so the loader
stub exists once."""


def slave_script(name):
    """``(file stem, source)`` of the slave script of FMU ``name``."""
    kind, base, attributes = FMUS[name]
    body = "".join(f"    {key} = {value!r}\n" for key, value in attributes.items())
    source = string.Template(SCRIPT_TEMPLATE.read_text()).substitute(
        name=name, kind=kind, base=base, attributes=body)
    return f"pneumaroll_slave_{kind}", source

BUILD_OPTIONS = {"canGetAndSetFMUstate": True, "canSerializeFMUstate": True}
"""Capability flags passed to pythonfmu; they agree with the slaves' own ``to_xml``."""


def physics_sources():
    """The physics package's source files, sorted (``__pycache__`` excluded)."""
    return sorted(p for p in PHYSICS_DIR.rglob("*.py") if "__pycache__" not in p.parts)


def source_files():
    """Every file whose content goes into an FMU: physics, FMI glue and the slave scripts."""
    return (physics_sources() + [HERE / f for f in GLUE_FILES] + [SCRIPT_TEMPLATE, Path(__file__)]
            + native_sources())


def source_hash():
    """First 12 hex digits of the SHA-256 over the relative names and contents of
    :func:`source_files`; it names the bundled modules."""
    digest = hashlib.sha256()
    root = HERE.parent
    for path in source_files():
        digest.update(path.relative_to(root).as_posix().encode())
        digest.update(b"\0")
        digest.update(path.read_bytes())
        digest.update(b"\0")
    return digest.hexdigest()[:12]


def manifest(h):
    """The bundle manifest written as ``resources/pneumaroll_bundle.json``."""
    return {"hash": h, "physics": f"pneumaroll_physics_{h}", "support": f"pneumaroll_fmi_{h}"}


def _stage(stage, name, h):
    """Lay out the FMU's future resources folder; returns (staged script, project files)."""
    m = manifest(h)
    physics = stage / m["physics"]
    shutil.copytree(PHYSICS_DIR, physics, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    glue = stage / m["support"]
    glue.mkdir()
    for glue_file in GLUE_FILES:
        shutil.copy2(HERE / glue_file, glue / glue_file)
    (stage / BUNDLE_FILE).write_text(json.dumps(m, indent=1))
    stem, source = slave_script(name)
    staged = stage / f"{stem}_{h}.py"
    staged.write_text(source)
    return staged, [physics, glue, stage / BUNDLE_FILE]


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
    slave module under the name the FMU will use (TOOLCHAIN: same-named modules collide).
    ``finish(path)``, if given, may amend the built archive before it is moved into place.
    """
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="pneumaroll_build_") as tmp:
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
        from pneumaroll.orchestrator.storage import atomic_path
        with atomic_path(target) as partial:
            shutil.copyfile(built, partial)
    return target


def build_fmu(name, out_dir="build/fmus", h=None):
    """Build one FMU into ``out_dir/<name>.fmu`` (written atomically); returns its path.

    Parameters
    ----------
    name : str
        One of :data:`FMUS`.
    out_dir : path-like
        Destination folder (created if missing).
    h : str, optional
        Source hash (computed when omitted).
    """
    if name not in FMUS:
        raise ValueError(f"unknown FMU {name!r} (known: {', '.join(FMUS)})")
    h = h or source_hash()
    with tempfile.TemporaryDirectory(prefix=f"pneumaroll_stage_{name}_") as tmp:
        stage = Path(tmp) / "stage"
        stage.mkdir()
        staged, files = _stage(stage, name, h)
        return pythonfmu_build(staged, Path(out_dir) / f"{name}.fmu", files, BUILD_OPTIONS,
                               finish=_finish)


def _finish(fmu_file):
    # The project's own FMI binary (and its Python bridge) first, then bytecode for every
    # Python file of resources/, the bridge included.
    install_native(fmu_file)
    add_bytecode(fmu_file)


def build_all(out_dir="build/fmus"):
    """Build the three FMUs into ``out_dir``; returns ``{name: path of the .fmu}``."""
    h = source_hash()
    return {name: build_fmu(name, out_dir, h) for name in FMUS}


def is_stale(out_dir="build/fmus"):
    """True when an FMU in ``out_dir`` is missing or older than any of its sources."""
    newest = max(p.stat().st_mtime for p in source_files())
    for name in FMUS:
        path = Path(out_dir) / f"{name}.fmu"
        if not path.is_file() or path.stat().st_mtime < newest:
            return True
    return False
