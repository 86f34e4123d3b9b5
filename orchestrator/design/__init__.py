"""Design studies on Dask: ``pneumaroll optimize`` (a Pareto front, pymoo's NSGA-II) and
``pneumaroll sensitivity`` (Sobol indices or Morris screening, SALib).

Modules: :mod:`.spec` (TOML specs), :mod:`.evaluate` (designs as sweep cases: run, stored,
served from the store), :mod:`.optimize`, :mod:`.sensitivity`, :mod:`.display` (display
units), :mod:`.plots`, :mod:`.report`; the CLI sub-commands are in :mod:`..cli.design`.
"""
from .spec import DesignError, DesignSpec, load_spec

__all__ = ["DesignError", "DesignSpec", "load_spec"]
