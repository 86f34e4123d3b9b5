"""Co-simulation master, scenarios, results and the ``pneumaroll`` command line.

Unlike :mod:`pneumaroll` (the physics), this package talks FMI: it drives the FMUs with fmpy.

The pythonic entry point is :func:`run` (``from pneumaroll.orchestrator import run``).
"""


import sys as _sys

from .engine import single_run as _single_run
from .engine.single_run import run

# Deprecated module name: the module of run() was pneumaroll.orchestrator.run, a name the
# function itself holds; the old module path still imports it.
_sys.modules.setdefault(__name__ + ".run", _single_run)

__all__ = ["run"]
