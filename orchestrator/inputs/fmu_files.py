"""Where a run's FMUs come from: a checkout's ``build/fmus``, the per-user cache, an explicit
folder, and the check that the start values a run sets name parameters of the FMU it sets them
in."""
from __future__ import annotations

import json
import logging
import os
import zipfile
from pathlib import Path

from pneumaroll import verified_cache
from pneumaroll.errors import UserError
from pneumaroll.fmus.builder.build import FMUS, fmu_file_name
from pneumaroll.naming import did_you_mean

from .layout_names import LAYOUTS

_MODEL_OF_KIND = {kind: name for name, (kind, _, _) in FMUS.items()}
FMU_NAMES = {kind: _MODEL_OF_KIND[kind] for kind in ("truck", *LAYOUTS, "yaw", "semitrailer")}
"""The FMU (model) name of the truck, of each layout's pneumatics and of the yaw plane
(``"yaw"``, a steered vehicle's; ``"semitrailer"``, its roll plane), from the build's table
:data:`pneumaroll.fmus.builder.build.FMUS` (the one place the FMUs are named)."""

LAYOUT_OF_MODEL = {FMU_NAMES[layout]: layout for layout in LAYOUTS}
"""The layout of each pneumatic FMU pneumaroll builds, by model name."""


class RunError(UserError):
    """A run cannot be set up (bad argument, missing FMU ...); one line, names the problem."""


def fmu_cache_dir():
    """The per-user FMU cache of these sources:
    ``$XDG_CACHE_HOME/pneumaroll/fmus/<source hash>`` (``~/.cache`` without XDG_CACHE_HOME);
    the hash is the one :func:`pneumaroll.fmus.builder.build.source_hash` names the bundled modules by,
    so editing a source selects (and builds) a new set."""
    from pneumaroll.fmus.builder.build import source_hash
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "pneumaroll" / "fmus" / source_hash()


def checkout_fmu_dir():
    """``build/fmus`` of the checkout this package runs from (an editable install, wherever the
    command is run from: ``make fmus`` builds there), else None (an installed package)."""
    from pneumaroll.fmus.builder.native_build import checkout_root
    root = checkout_root()
    return None if root is None else root / "build" / "fmus"


def implicit_fmu_dir():
    """The FMU folder of a run given none: the checkout's ``build/fmus`` (:func:`checkout_fmu_dir`)
    in a checkout, else the per-user cache (:func:`fmu_cache_dir`)."""
    return checkout_fmu_dir() or fmu_cache_dir()


def _cache_root():
    """The per-user cache of pneumaroll (the folder above :func:`fmu_cache_dir`'s)."""
    return fmu_cache_dir().parent.parent


def _cached(path):
    """True when the cached FMU ``path`` is the file this project built there
    (:mod:`pneumaroll.verified_cache`); a missing one is built, anything else built again with
    one warning."""
    return verified_cache.usable(path, _cache_root(), f"FMU {path.name}")


def recorded_in_cache(path):
    """``path``, an FMU just built; its content hash recorded when it is in the per-user cache
    (so that runs use it, :func:`_cached`)."""
    path = Path(path)
    if path.parent.resolve() == fmu_cache_dir().resolve():
        verified_cache.record(path)
    return path


def default_fmu_dir():
    """``$PNEUMAROLL_FMU_DIR`` if set (then it must hold the FMUs), else :func:`implicit_fmu_dir`."""
    explicit = os.environ.get("PNEUMAROLL_FMU_DIR")
    return Path(explicit) if explicit else implicit_fmu_dir()


def built_from_these_sources(path):
    """True when the FMU file ``path`` was built from the installed sources: its bundle
    manifest (``resources/pneumaroll_bundle.json``) names their hash
    (:func:`pneumaroll.fmus.builder.build.source_hash`).  The per-user cache is keyed by that hash; the
    checkout's ``build/fmus`` is not, so its FMUs are checked."""
    from pneumaroll.fmus.builder.build import source_hash
    from pneumaroll.fmus.runtime.bundle import BUNDLE_FILE
    try:
        with zipfile.ZipFile(path) as archive:
            built = json.loads(archive.read(f"resources/{BUNDLE_FILE}")).get("hash")
    except (OSError, KeyError, ValueError, zipfile.BadZipFile):
        return False
    return built == source_hash()


def _current(path):
    """An FMU of the implicit folder that a run may use as it is: in a checkout's
    ``build/fmus`` one built from these sources (:func:`built_from_these_sources`); in the
    per-user cache the very file this project built there (:func:`_cached`)."""
    if path.parent == checkout_fmu_dir():
        return path.is_file() and built_from_these_sources(path)
    return _cached(path)


def _prepared(folder):
    """``folder`` ready for a build: the per-user cache made a folder only the user can write
    (:func:`pneumaroll.verified_cache.make_folder`); a checkout's ``build/fmus`` as it is."""
    if folder != checkout_fmu_dir():
        verified_cache.make_folder(folder, _cache_root())
    return folder


def show_build_progress():
    """Let the FMU build's progress lines (logger ``pneumaroll.build``, INFO: one per FMU and
    per compiled platform) through to stderr, unless a level was set for it already."""
    build_log = logging.getLogger("pneumaroll.build")
    if build_log.level == logging.NOTSET:
        build_log.setLevel(logging.INFO)


def _build_into(folder, fmi_version):
    from pneumaroll.fmus.builder.build import build_all
    return build_all(folder, fmi_version=fmi_version)


def fmu_path(kind, fmu_dir=None, build_missing=True, fmi_version=2):
    """The FMU file for ``"truck"``, ``"oe"``, ``"balanced"`` or ``"yaw"`` (FMI 2.0, or 3.0 with
    ``fmi_version=3``).

    An explicit folder (``fmu_dir``, ``--fmu-dir`` or ``$PNEUMAROLL_FMU_DIR``) must hold the
    FMU: it is never created or built into.  Without one, the FMUs come from
    :func:`implicit_fmu_dir` (a checkout's ``build/fmus``, else the per-user cache) and are
    built there on first use, or when the checkout's were built from other sources, with one
    line on stderr.
    """
    explicit = fmu_dir if fmu_dir is not None else os.environ.get("PNEUMAROLL_FMU_DIR")
    name = fmu_file_name(FMU_NAMES[kind], fmi_version)
    if explicit:
        path = Path(explicit) / name
        if not path.is_file():
            where = "does not exist" if not Path(explicit).is_dir() else f"has no {name}"
            version = " --fmi-version 3" if int(fmi_version) == 3 else ""
            raise RunError(f"FMU folder {str(explicit)!r} {where} (build the FMUs there with "
                           f"'pneumaroll build-fmus{version} --out {explicit}', or leave out --fmu-dir "
                           "to use the per-user cache)")
        return path
    folder = implicit_fmu_dir()
    path = folder / name
    if not _current(path) and build_missing:
        where = "the per-user cache" if folder == fmu_cache_dir() else "the checkout's"
        logging.getLogger("pneumaroll.run").warning(
            "building the FMUs into %s %s (once for these sources)", where, folder)
        show_build_progress()
        try:
            for fmu in _build_into(_prepared(folder), fmi_version).values():
                recorded_in_cache(fmu)
        except OSError as exc:
            raise RunError(f"cannot build the FMUs into {str(folder)!r}: {exc.strerror or exc}") from None
    if not path.is_file():
        raise RunError(f"FMU {str(path)!r} not found (run 'pneumaroll build-fmus')")
    return path


def check_parameters(prefix, instance, start):
    """Every start value must name a parameter of that FMU (a swapped-in FMU has its own)."""
    params = [v.name for v in instance.md.modelVariables if v.causality == "parameter"]
    for name in start:
        if name not in params:
            hint = did_you_mean(name, params, f"'{prefix}.{{}}'")
            raise RunError(f"{instance.path.name} has no parameter {name!r}{hint}")


def pneumatics_fmu_path(layout, fmu_dir=None, build_missing=True, fmi_version=2):
    """The pneumatic FMU of ``layout`` (a :class:`~pneumaroll.layout.Layout`): a built-in
    layout's as :func:`fmu_path`; another layout's is ``<model name>.fmu``
    (:func:`pneumaroll.fmus.builder.layout_fmu.model_name`, a digest of its content) in the explicit
    folder where it holds one, else in :func:`implicit_fmu_dir` (a checkout's ``build/fmus``,
    else the per-user cache), built there on first use.  A layout file's FMU is built on first
    use whatever the explicit folder says, and never into it: the explicit folder is the
    user's, only read."""
    from pneumaroll.fmus.builder.layout_fmu import build_layout_fmu, is_builtin, model_name
    if is_builtin(layout):
        return fmu_path(layout.name, fmu_dir, build_missing, fmi_version)
    explicit = fmu_dir if fmu_dir is not None else os.environ.get("PNEUMAROLL_FMU_DIR")
    name = fmu_file_name(model_name(layout), fmi_version)
    if explicit and (Path(explicit) / name).is_file():
        return Path(explicit) / name
    folder = implicit_fmu_dir()
    path = folder / name
    if not _current(path) and build_missing:
        where = f"FMU folder {str(explicit)!r} has no {name}: " if explicit else ""
        logging.getLogger("pneumaroll.run").warning(
            "%sbuilding the FMU of layout %r into %s (once for this layout and these sources)",
            where, layout.name, folder)
        try:
            recorded_in_cache(build_layout_fmu(layout, _prepared(folder), fmi_version=fmi_version))
        except OSError as exc:
            raise RunError(f"cannot build the FMU of layout {layout.name!r} into "
                           f"{str(folder)!r}: {exc.strerror or exc}") from None
    if not path.is_file():
        raise RunError(f"FMU {str(path)!r} not found (run 'pneumaroll build-fmus --layout FILE')")
    return path
