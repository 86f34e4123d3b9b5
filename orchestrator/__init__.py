"""Co-simulation master, scenarios, results and the ``pneumaroll`` command line.

Unlike :mod:`pneumaroll` (the physics), this package talks FMI: it drives the FMUs with fmpy.
"""
