"""Run one scenario for one suspension layout: the pythonic layer over the masters.

>>> from pneumaroll.orchestrator.run import run
>>> result = run("cornering", "balanced")          # doctest: +SKIP
>>> result["truck.roll"].min()                      # doctest: +SKIP
"""
from __future__ import annotations

import dataclasses
import os
import platform
from pathlib import Path

from pneumaroll import __version__ as physics_version
from pneumaroll.naming import did_you_mean

from .parameters import resolve
from .runners import (ALGORITHMS, DEFAULT_ALGORITHM, DEFAULT_EXTRAPOLATION, SCENARIO_KINDS,
                      RunRequest)
from .scenarios import Scenario, load
from pneumaroll.errors import UserError

FMU_NAMES = {"truck": "TruckMultibody", "oe": "PneumaticSuspensionOE",
             "balanced": "PneumaticSuspensionBalanced"}
SUSPENSIONS = ("oe", "balanced")


class RunError(UserError):
    """A run cannot be set up (bad argument, missing FMU ...); one line, names the problem."""


def default_fmu_dir():
    return Path(os.environ.get("PNEUMAROLL_FMU_DIR", "build/fmus"))


def fmu_path(kind, fmu_dir=None, build_missing=True):
    """The FMU file for ``"truck"``, ``"oe"`` or ``"balanced"``; built on first use."""
    folder = Path(fmu_dir) if fmu_dir is not None else default_fmu_dir()
    path = folder / f"{FMU_NAMES[kind]}.fmu"
    if not path.is_file() and build_missing:
        from pneumaroll.fmus.build import build_all
        build_all(folder)
    if not path.is_file():
        raise RunError(f"FMU {str(path)!r} not found (run 'make fmus' or 'pneumaroll build-fmus')")
    return path


def check_parameters(prefix, instance, start):
    """Every start value must name a parameter of that FMU (a swapped-in FMU has its own)."""
    params = [v.name for v in instance.md.modelVariables if v.causality == "parameter"]
    for name in start:
        if name not in params:
            hint = did_you_mean(name, params, f"'{prefix}.{{}}'")
            raise RunError(f"{instance.path.name} has no parameter {name!r}{hint}")


def versions():
    import fmpy
    import numpy
    out = {"pneumaroll": physics_version, "fmpy": fmpy.__version__, "numpy": numpy.__version__,
           "python": platform.python_version()}
    try:
        import pythonfmu
        out["pythonfmu"] = pythonfmu.__version__
    except ImportError:
        pass
    return out


LARGEST_SUBSTEP = 0.01
"""Largest pneumatic sub-step the masters choose by themselves [s] (see
:func:`substep_per_exchange`)."""


def substep_per_exchange(step, pneumatic_params, pneumatic_start):
    """One RK4 sub-step of the pneumatic network per communication step, up to 10 ms, unless
    ``pneumatics.max_substep`` is set: measured with ``pneumaroll convergence`` not to change
    the roll error (the coupling error dominates, docs/performance.md) at up to half the cost
    of the FMU's own default of 1 ms.  Returns the parameters and start values to use."""
    if "max_substep" in pneumatic_start:
        return pneumatic_params, pneumatic_start
    substep = min(float(step), LARGEST_SUBSTEP)
    if substep == pneumatic_params.max_substep:
        return pneumatic_params, pneumatic_start
    return (dataclasses.replace(pneumatic_params, max_substep=substep),
            dict(pneumatic_start, max_substep=substep))


def run(scenario, suspension="balanced", algorithm=DEFAULT_ALGORITHM, step=None, stop_time=None,
        overrides=None, extrapolation=DEFAULT_EXTRAPOLATION, fmu_dir=None, truck_fmu=None,
        pneumatics_fmu=None, progress=None, debug_logging=False, system=None, master_options=None):
    """Run a scenario and return a labelled :class:`~pneumaroll.results.SimulationResult`.

    Parameters
    ----------
    scenario : str or Scenario
        A built-in name, a scenario file path, or a loaded scenario.
    suspension : {"oe", "balanced"}
    algorithm : str
        A key of :data:`.runners.ALGORITHMS`: ``"jacobi"``, ``"gauss-seidel"``, ``"adaptive"``
        or ``"monolithic"``.
    step, stop_time : float, optional
        Override the scenario's communication step and stop time [s].
    overrides : dict, optional
        Parameters by dotted name (``{"truck.r_phi": 1.2}``), merged over the scenario's.
    extrapolation : {0, 1, 2}
        Input extrapolation order of the co-simulation masters (0 hold, 1 linear, 2
        quadratic).
    truck_fmu, pneumatics_fmu : path, optional
        Use these FMUs instead of the built ones (checked for the coupling interface).
    system : CoupledFMUs, optional
        Reuse this already instantiated FMU pair (freshly built or ``reset()`` by the caller)
        instead of instantiating one; it is left alive for the caller to reuse or free.  The
        FMU paths are then taken from it.
    master_options : dict, optional
        Further keyword arguments of the master (``{"tolerance": 1e-5}`` for ``adaptive``).
    """
    if not isinstance(scenario, Scenario):
        scenario = load(scenario)
    if suspension not in SUSPENSIONS:
        raise RunError(f"unknown suspension {suspension!r} (one of {', '.join(SUSPENSIONS)})")
    if algorithm not in ALGORITHMS:
        hint = did_you_mean(algorithm, list(ALGORITHMS))
        raise RunError(f"unknown algorithm {algorithm!r} (one of {', '.join(ALGORITHMS)}){hint}")
    if step is not None or stop_time is not None:
        scenario = scenario.replace(step=step or scenario.step,
                                    stop_time=stop_time or scenario.stop_time)
    merged = dict(scenario.parameters)
    merged.update(overrides or {})
    truck_params, pneu_params, truck_start, pneu_start = resolve(
        suspension, merged, own_truck=truck_fmu is None, own_pneumatics=pneumatics_fmu is None)
    if pneumatics_fmu is None and ALGORITHMS[algorithm].uses_fmus:
        pneu_params, pneu_start = substep_per_exchange(scenario.step, pneu_params, pneu_start)
    meta = {"scenario": scenario.name, "scenario_kind": scenario.kind,
            "scenario_source": scenario.source,
            "suspension": suspension, "algorithm": algorithm, "step": scenario.step,
            "stop_time": scenario.stop_time, "extrapolation": extrapolation,
            "parameters": {"truck": truck_params.as_dict(), "pneumatics": pneu_params.as_dict()},
            "overrides": merged, "versions": versions(), "p_atm": pneu_params.p_atm}

    request = RunRequest(scenario, suspension, algorithm, truck_params, pneu_params, truck_start,
                         pneu_start, merged, extrapolation, dict(master_options or {}),
                         truck_fmu, pneumatics_fmu, fmu_dir, progress, debug_logging, system)
    result = SCENARIO_KINDS[scenario.kind].run(request)
    result.metadata.update(meta)
    return result
