"""Loading the code an FMU carries in its ``resources/`` folder (used at FMU run time).

A build (:mod:`pneumaroll.fmus.builder.build`) writes into ``resources/``::

    pneumaroll_bundle.json            {"hash": H, "physics": "pneumaroll_physics_H",
                                       "support": "pneumaroll_fmi_H"}
    pneumaroll_physics_H/             copy of src/pneumaroll (relative imports only)
    pneumaroll_fmi_H/                 copy of this FMI glue (bundle, slave_support, units)
    pneumaroll_slave_<kind>_H.py      the slave script

Everything is loaded by file location under names unique to the hash of the sources, so an FMU
runs the code it was built with even when a different ``pneumaroll`` is importable in the host,
and two FMUs built from different sources can share one host process.  Two FMUs built from the
same sources share the modules: same hash, same code.
"""
from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

BUNDLE_FILE = "pneumaroll_bundle.json"


def read_manifest(resources):
    """The bundle manifest of an FMU's resources folder (a dict)."""
    return json.loads((Path(resources) / BUNDLE_FILE).read_text())


def load_package(name, folder):
    """Import the package in ``folder`` as module ``name`` (cached in ``sys.modules``).

    Parameters
    ----------
    name : str
        Module name, unique to the sources' hash.
    folder : path-like
        Folder holding the package's ``__init__.py``.
    """
    folder = Path(folder)
    module = sys.modules.get(name)
    if module is not None:
        # Loaded before, maybe from another unzip folder of the same build that the host has
        # deleted since: point later (lazy) submodule imports at the folder that exists.
        if not all(Path(p).is_dir() for p in module.__path__):
            module.__path__ = [str(folder)]
        return module
    spec = importlib.util.spec_from_file_location(
        name, folder / "__init__.py", submodule_search_locations=[str(folder)])
    if spec is None:
        raise ImportError(f"cannot load bundled package {name!r} from {folder}")
    module = importlib.util.module_from_spec(spec)
    # Registered before execution: the package's relative imports look it up by name.
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[name]
        raise
    return module


def load_bundled(resources, key):
    """The bundled package ``key`` (``"physics"`` or ``"support"``) of an FMU's resources."""
    manifest = read_manifest(resources)
    name = manifest[key]
    return load_package(name, Path(resources) / name)
