"""Co-simulation master, scenarios, results and the ``pneumaroll`` command line.

Unlike :mod:`pneumaroll` (the physics), this package talks FMI: it drives the FMUs with fmpy.

The pythonic entry point is :func:`run` (``from pneumaroll.orchestrator import run``).  The
sub-packages are layers, each importing only those below it (``docs/architecture.md``):
:mod:`.inputs` and :mod:`.records` at the bottom, :mod:`.engine` and :mod:`.report` on them,
:mod:`.ssp`, :mod:`.sweep` and :mod:`.studies` above, :mod:`.cli` last.
"""
import importlib
import importlib.abc
import importlib.util
import sys
import warnings

from .engine import single_run as _single_run
from .engine.single_run import run

__all__ = ["run"]

MOVED_MODULES = {
    "accuracy_goals": "studies.accuracy_goals", "adaptive": "engine.adaptive",
    "argtypes": "cli.argtypes", "bench": "studies.bench",
    "component_benches": "engine.component_benches", "compare": "studies.compare",
    "conclusions": "report.conclusions", "convergence": "studies.convergence",
    "coupling": "engine.coupling", "extrapolation": "engine.extrapolation",
    "figure_style": "report.figure_style", "floor": "studies.bench_floor",
    "fmu": "engine.fmu", "fmu_files": "inputs.fmu_files", "grid": "inputs.grid",
    "guard": "engine.guard", "kernel_cmd": "cli.kernel", "layout_names": "inputs.layout_names",
    "leftovers": "records.temp_folders", "masters": "engine.masters", "outdir": "records.outdir",
    "output": "report.output", "parameters": "inputs.overrides", "params_listing": "cli.params",
    "plots": "report.plots", "quantities": "inputs.quantities", "recording": "studies.recording",
    "runners": "engine.registry", "scenarios": "inputs.scenarios", "settling": "report.settling",
    "storage": "records.storage", "summary": "report.summary", "tomlfile": "inputs.tomlfile",
    "validity": "report.validity", "ssp.runner": "ssp.execute", "sweep.runner": "sweep.client",
    "sweep.command": "cli.sweep",
}
"""Deprecated module paths (relative to this package) and the modules now at their place;
importing an old path warns (``DeprecationWarning``) and gives the module itself."""

# The module of run() was pneumaroll.orchestrator.run, a name the function holds: the old path
# is the module in sys.modules (so the package's attribute stays the function).
sys.modules.setdefault(__name__ + ".run", _single_run)


class _MovedModules(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Imports a deprecated path of :data:`MOVED_MODULES` as the module at its new place."""

    def __init__(self):
        self._real_specs = {}

    def find_spec(self, fullname, path=None, target=None):
        prefix = __name__ + "."
        if fullname.startswith(prefix) and fullname[len(prefix):] in MOVED_MODULES:
            return importlib.util.spec_from_loader(fullname, self)
        return None

    def create_module(self, spec):
        new = f"{__name__}.{MOVED_MODULES[spec.name[len(__name__) + 1:]]}"
        warnings.warn(f"{spec.name} is deprecated: it is now {new}", DeprecationWarning,
                      stacklevel=2)
        module = importlib.import_module(new)
        self._real_specs[spec.name] = module.__spec__  # the import system sets the alias's
        return module

    def exec_module(self, module):
        module.__spec__ = self._real_specs.pop(module.__spec__.name)


if not any(isinstance(finder, _MovedModules) for finder in sys.meta_path):
    sys.meta_path.append(_MovedModules())
