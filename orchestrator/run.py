"""Run one scenario for one suspension layout: the pythonic layer over the masters.

>>> from pneumaroll.orchestrator.run import run
>>> result = run("cornering", "balanced")          # doctest: +SKIP
>>> result["truck.roll"].min()                      # doctest: +SKIP
"""
from __future__ import annotations

import logging
import os
import platform
from pathlib import Path

from pneumaroll import __version__ as physics_version
from pneumaroll.layout import get_layout
from pneumaroll.naming import did_you_mean

from . import benches
from .coupling import CoupledFMUs
from .grid import check_step, output_interval_for
from .masters import ALGORITHMS
from .parameters import resolve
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


def _check_parameters(prefix, instance, start):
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


def _with_grid(scenario, algorithm, step, stop_time, output_interval, extrapolation):
    """The scenario with the run's step, stop time and output interval, checked together;
    options the algorithm cannot honour are refused rather than recorded as used."""
    if algorithm == "monolithic" and scenario.kind == "vehicle":
        if step is not None:
            raise RunError("--step does not apply to --algorithm monolithic (an adaptive "
                           "integrator with its own step control); leave it out")
        if extrapolation:
            raise RunError("--extrapolation does not apply to --algorithm monolithic (there is "
                           "no coupling to extrapolate); leave it out")
    if scenario.kind != "vehicle":
        for option, given in (("--step", step is not None), ("--output-interval", output_interval is not None),
                              ("--extrapolation", bool(extrapolation))):
            if given:
                raise RunError(f"{option} does not apply to the {scenario.kind} scenario "
                               f"{scenario.name!r} (no co-simulation); leave it out")
        return scenario.replace(stop_time=stop_time or scenario.stop_time)
    stop_time = stop_time or scenario.stop_time
    step = step or scenario.step
    if algorithm == "monolithic":
        interval = output_interval or scenario.output_interval
        check_step(interval, stop_time, "output interval")
    else:
        interval = output_interval_for(step, stop_time, output_interval or scenario.output_interval,
                                       explicit=output_interval is not None)
    return scenario.replace(step=step, stop_time=stop_time, output_interval=interval)


def run(scenario, suspension="balanced", algorithm="jacobi", step=None, stop_time=None,
        overrides=None, extrapolation=0, fmu_dir=None, truck_fmu=None, pneumatics_fmu=None,
        progress=None, debug_logging=False, system=None, output_interval=None):
    """Run a scenario and return a labelled :class:`~pneumaroll.results.SimulationResult`.

    Parameters
    ----------
    scenario : str or Scenario
        A built-in name, a scenario file path, or a loaded scenario.
    suspension : {"oe", "balanced"}
    algorithm : {"jacobi", "gauss-seidel", "monolithic"}
    step, stop_time : float, optional
        Override the scenario's communication step and stop time [s].
    overrides : dict, optional
        Parameters by dotted name (``{"truck.r_phi": 1.2}``), merged over the scenario's.
    extrapolation : {0, 1}
        Input extrapolation order of the co-simulation masters.
    truck_fmu, pneumatics_fmu : path, optional
        Use these FMUs instead of the built ones (checked for the coupling interface).
    output_interval : float, optional
        Record every this many seconds; must be a whole number of steps dividing the run
        (without it, the scenario's interval, or the nearest finer one the step divides).
    system : CoupledFMUs, optional
        Reuse this already instantiated FMU pair (freshly built or ``reset()`` by the caller)
        instead of instantiating one; it is left alive for the caller to reuse or free.  The
        FMU paths are then taken from it.
    """
    if not isinstance(scenario, Scenario):
        scenario = load(scenario)
    if suspension not in SUSPENSIONS:
        raise RunError(f"unknown suspension {suspension!r} (one of {', '.join(SUSPENSIONS)})")
    if algorithm not in ALGORITHMS:
        hint = did_you_mean(algorithm, list(ALGORITHMS))
        raise RunError(f"unknown algorithm {algorithm!r} (one of {', '.join(ALGORITHMS)}){hint}")
    scenario = _with_grid(scenario, algorithm, step, stop_time, output_interval, extrapolation)
    merged = dict(scenario.parameters)
    merged.update(overrides or {})
    truck_params, pneu_params, truck_start, pneu_start = resolve(
        suspension, merged, own_truck=truck_fmu is None, own_pneumatics=pneumatics_fmu is None)
    meta = {"scenario": scenario.name, "scenario_source": scenario.source,
            "suspension": suspension, "algorithm": algorithm,
            "step": None if algorithm == "monolithic" else scenario.step,
            "output_interval": scenario.output_interval,
            "stop_time": scenario.stop_time, "extrapolation": extrapolation,
            "parameters": {"truck": truck_params.as_dict(), "pneumatics": pneu_params.as_dict()},
            "overrides": merged, "versions": versions(), "p_atm": pneu_params.p_atm}

    if scenario.kind != "vehicle":
        result = benches.run_bench(scenario, suspension, pneu_params)
    elif algorithm == "monolithic":
        from pneumaroll.reference import simulate_reference
        road = {n[4:]: scenario.inputs[n] for n in scenario.inputs if n.startswith("z_r_")}
        result = simulate_reference(get_layout(suspension), pneu_params, truck_params,
                                    a_y=scenario.input_signal("a_y"), road=road,
                                    stop_time=scenario.stop_time,
                                    output_interval=scenario.output_interval)
        result.metadata.pop("state", None)
    else:
        owned = system is None
        if owned:
            truck_path = Path(truck_fmu) if truck_fmu else fmu_path("truck", fmu_dir)
            pneu_path = Path(pneumatics_fmu) if pneumatics_fmu else fmu_path(suspension, fmu_dir)
            system = CoupledFMUs(truck_path, pneu_path, debug_logging=debug_logging)
        if "F0" not in system.truck.variables and "truck.F0" not in merged:
            # A swapped-in truck without our F0 parameter: its static load is its own business;
            # the start-up consistency check then has no number to compare with.
            truck_start.pop("F0", None)
            logging.getLogger("pneumaroll.run").warning(
                "truck FMU %s has no parameter F0: the initial airspring forces are not checked "
                "against its static load", system.truck.path.name)
        try:
            for prefix, instance, start in (("truck", system.truck, truck_start),
                                            ("pneumatics", system.pneumatics, pneu_start)):
                _check_parameters(prefix, instance, start)
            master = ALGORITHMS[algorithm](system, scenario, scenario.step, extrapolation,
                                           truck_start, pneu_start, progress=progress)
            result = master.run()
            meta["fmus"] = system.describe()
        finally:
            if owned:
                system.free()
    result.metadata.update(meta)
    return result
