"""Kernel modules written to files: an FMU carries its layout's, written at build time and
imported by file location, so that it runs the kernels it was built with.

A module's name holds a digest of its plan and the module holds the plan itself (``PLAN``): a
module serves only the plan it was written for.
"""
from __future__ import annotations

import hashlib
import importlib.util
import sys
from importlib import resources
from pathlib import Path

from .kernel_source import kernel_source, law_namespace
from . import plan as plan_module
from .plan import NetworkPlan

GENERATED_PACKAGE = "generated"
"""Subpackage of the physics package that holds kernels written at build time (FMUs only)."""

FOLDERS_KEPT = 32
"""Folders of written kernel modules one process looks in (see :func:`add_module_folder`)."""


def kernel_namespace():
    """What a kernel module's code may use: :func:`law_namespace` and, for its ``PLAN``, the
    plan classes."""
    namespace = law_namespace()
    namespace.update({name: getattr(plan_module, name) for name in _PLAN_NAMES})
    return namespace


_PLAN_NAMES = ("End", "HoseLink", "JunctionHose", "JunctionPlan", "NetworkPlan", "NodeKind",
               "Source", "ValvePort")


def module_name(plan):
    """File stem of the written kernel module of ``plan``: the layout and a digest of the
    plan (a module is used only for the plan it was written for)."""
    digest = hashlib.sha256(repr(plan).encode()).hexdigest()[:12]
    safe = "".join(c if c.isalnum() else "_" for c in plan.layout)
    return f"kernel_{safe}_{digest}"


def module_text(plan):
    """The written module of ``plan``: its source with the imports the source needs."""
    imports = ("from ..kernel_source import law_namespace\n"
               f"from ..plan import {', '.join(_PLAN_NAMES)}\n\n"
               "globals().update(law_namespace())  # what the inlined laws use (math)\n")
    source = kernel_source(plan)
    doc, rest = source.split("\n", 1)
    return f"{doc}\n{imports}{rest}"


def shipped_plans(layout):
    """The plans an FMU of ``layout`` carries kernels for: with and without a valve lag and a
    transport delay (plain airsprings, check valve), and the airsprings' heat model alone.
    Other plans (a radial compliance, the heat model with a lag or a delay) are generated on
    first use."""
    return [NetworkPlan.from_layout(layout, has_lag=lag, transport_delay=delay)
            for lag in (False, True) for delay in (False, True)] + [
        NetworkPlan.from_layout(layout, has_heat=True)]


def write_modules(plans, folder):
    """Write the kernel modules of ``plans`` as the package ``folder`` (an FMU build puts it
    into the bundled physics package as :data:`GENERATED_PACKAGE`); returns the file paths."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "__init__.py").write_text('"""Kernel modules written at build time (see '
                                        'pneumaroll.kernel)."""\n')
    paths = []
    for plan in plans:
        path = folder / f"{module_name(plan)}.py"
        path.write_text(module_text(plan))
        paths.append(path)
    return paths


_MODULE_FOLDERS = []
"""Folders of written kernel modules besides this package's own (see :func:`add_module_folder`)."""


def add_module_folder(folder):
    """Look for written kernel modules in ``folder`` first (an FMU registers its own: FMUs of
    one build share this package, each carries the kernels of its own layout).  The most
    recent :data:`FOLDERS_KEPT` folders that still exist are kept (a host may unzip each
    instance into a temporary folder of its own)."""
    folder = Path(folder)
    if not folder.is_dir():
        return
    kept = [f for f in _MODULE_FOLDERS if f != folder and f.is_dir()]
    _MODULE_FOLDERS[:] = [folder] + kept[:FOLDERS_KEPT - 1]


def _module_folders():
    own = resources.files(__package__) / GENERATED_PACKAGE
    folders = [Path(str(own))] if own.is_dir() else []
    return folders + _MODULE_FOLDERS


def shipped_module(plan):
    """The written module of ``plan`` (loaded by file location, with its bytecode), or None."""
    name = module_name(plan)
    for folder in _module_folders():
        path = folder / f"{name}.py"
        if not path.is_file():
            continue
        # Named as a submodule of this package, so that its relative imports find the
        # physics it was written for.
        full_name = f"{__package__}.{GENERATED_PACKAGE}.{name}"
        module = sys.modules.get(full_name)
        if module is None:
            spec = importlib.util.spec_from_file_location(full_name, path)
            module = importlib.util.module_from_spec(spec)
            spec.loader.exec_module(module)
            sys.modules[full_name] = module
        if module.PLAN == plan:
            return module
    return None
