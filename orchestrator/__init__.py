"""Co-simulation master, scenarios, results and the ``pneumaroll`` command line.

Unlike :mod:`pneumaroll` (the physics), this package talks FMI: it drives the FMUs with fmpy.

The pythonic entry point is :func:`run` (``from pneumaroll.orchestrator import run``).  The
sub-packages are layers, each importing only those below it (``docs/architecture.md``):
:mod:`.inputs` and :mod:`.records` at the bottom, :mod:`.engine` and :mod:`.report` on them,
:mod:`.ssp`, :mod:`.sweep` and :mod:`.studies` above, :mod:`.cli` last.
"""
from .engine.single_run import run

__all__ = ["run"]
