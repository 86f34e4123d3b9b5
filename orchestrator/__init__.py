"""Co-simulation master, scenarios, results and the ``pneumaroll`` command line.

Unlike :mod:`pneumaroll` (the physics), this package talks FMI: it drives the FMUs with fmpy.

The pythonic entry point is :func:`run` (``from pneumaroll.orchestrator import run``).
"""


from .run import run  # noqa: E402  (binds the name over the submodule of the same name)

__all__ = ["run"]
