"""pythonfmu slave script of the PneumaticSuspensionBalanced FMU.

The build (pneumaroll.fmus.build) copies this script into the FMU as
``pneumaroll_slave_balanced_<hash>.py`` beside the bundled physics and FMI glue; everything below
is loaded from that resources folder by file location, never from an installed ``pneumaroll``.
"""
import importlib
import importlib.util
import sys
from pathlib import Path


def _load_support():
    """The FMI glue bundled beside this script, under its hash-unique module name."""
    # The name comes from this module's own hash-suffixed name, not from a file next to
    # __file__: when a host instantiates the FMU again from another unzip folder, pythonfmu
    # re-runs this code in the globals of the module imported first, whose __file__ may point
    # to a folder deleted since.  Same hash, same code, so the loaded glue is the right one.
    name = "pneumaroll_fmi_" + __name__.rsplit("_", 1)[-1]
    if name not in sys.modules:
        folder = Path(__file__).resolve().parent / name
        spec = importlib.util.spec_from_file_location(
            name, folder / "__init__.py", submodule_search_locations=[str(folder)])
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)
    return importlib.import_module(f"{name}.slave_support")


_support = _load_support()


class PneumaticSuspensionBalanced(_support.PneumaticSlave):
    """See the module docstring and pneumaroll.fmus.slave_support.PneumaticSlave."""

    layout_name = "balanced"
    model_description = ("Drive-axle air suspension, pneumatically balanced plumbing: one leveling "
                         "valve per side feeding its own two airsprings (10.16 mm hoses, "
                         "+-4 mm dead band)")
