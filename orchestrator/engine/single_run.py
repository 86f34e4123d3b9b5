"""Run one scenario for one pneumatic layout: the pythonic layer over the masters.

>>> from pneumaroll.orchestrator.engine.single_run import run
>>> result = run("cornering", "balanced")          # doctest: +SKIP
>>> result["truck.roll"].min()                      # doctest: +SKIP
"""
from __future__ import annotations

import dataclasses
import platform

from pneumaroll import __version__ as physics_version
from pneumaroll.naming import did_you_mean

from ..inputs.grid import GridError, check_step, output_interval_for
from ..inputs.layout_names import LAYOUTS, layout_keyword, with_alias  # LAYOUTS: also run.LAYOUTS
from .masters import EXCHANGE_ORDERS
from ..inputs.fmu_files import RunError
from ..inputs.layout_files import LayoutFileError, resolve_layout
from ..inputs.overrides import resolve
from .registry import (ALGORITHMS, DEFAULT_ALGORITHM, DEFAULT_EXTRAPOLATION, SCENARIO_RUNNERS,
                      RunRequest)
from ..inputs.scenarios import Scenario, load
from .settings import RunSettings
from ..inputs.vehicles import VehicleError, load_vehicle, split_overrides
from pneumaroll.yaw_parameters import YawPlaneParams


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


def _with_grid(scenario, algorithm, step, stop_time, output_interval, extrapolation):
    """The scenario with the run's step, stop time and output interval, checked together;
    options the algorithm cannot honour are refused rather than recorded as used."""
    if not ALGORITHMS[algorithm].coupled and scenario.co_simulated:
        if step is not None:
            raise RunError("--step does not apply to --algorithm monolithic (an adaptive "
                           "integrator with its own step control); leave it out")
        if extrapolation is not None:
            raise RunError("--extrapolation does not apply to --algorithm monolithic (there is "
                           "no coupling to extrapolate); leave it out")
    if not scenario.co_simulated:
        for option, given in (("--step", step is not None), ("--output-interval", output_interval is not None),
                              ("--extrapolation", bool(extrapolation))):
            if given:
                raise RunError(f"{option} does not apply to the {scenario.kind} scenario "
                               f"{scenario.name!r} (no co-simulation); leave it out")
        return scenario.replace(stop_time=stop_time or scenario.stop_time)
    # The scenario's own step is named as its file writes it, not as the option.
    step_name = "--step" if step is not None else "step"
    stop_time = stop_time or scenario.stop_time
    step = step or scenario.step
    if ALGORITHMS[algorithm].controls_step:
        # The monolithic reference and the adaptive master choose their own steps: the output
        # grid is the requested one (the adaptive master checks that its largest step fits it).
        interval = output_interval or scenario.output_interval
        check_step(interval, stop_time, "output interval")
    else:
        try:
            interval = output_interval_for(step, stop_time,
                                           output_interval or scenario.output_interval,
                                           explicit=output_interval is not None,
                                           step_name=step_name)
        except GridError as exc:
            if step_name == "--step":
                raise
            raise GridError(f"{scenario.source or scenario.name}: {exc}") from None
    return scenario.replace(step=step, stop_time=stop_time, output_interval=interval)


def _vehicle_for(spec, scenario):
    """The run's :class:`~..inputs.vehicles.Vehicle`, refused (one line) where it and the
    scenario do not fit: a steered scenario needs a yaw plane, a steered vehicle a steered
    scenario or a tilt table (on which its roll planes stand, its yaw plane idle)."""
    try:
        vehicle = load_vehicle(spec)
    except VehicleError as exc:
        raise RunError(str(exc)) from None
    if scenario.steered and not vehicle.yaw_plane:
        raise RunError(f"scenario {scenario.name!r} steers: it needs a vehicle with a yaw plane "
                       f"(--vehicle tractor-semitrailer), not {vehicle.name!r}")
    if vehicle.yaw_plane and not (scenario.steered or scenario.tilted):
        raise RunError(f"vehicle {vehicle.name!r} is steered (its yaw plane gives the truck its "
                       f"a_y): run it on a steered scenario (steady-circle, lane-change, "
                       f"ramp-steer, j-turn) or a tilt table (tilt-table), not "
                       f"{scenario.name!r}")
    return vehicle


vehicle_for = _vehicle_for
"""The public name of the check (sweeps and design studies refuse a misfit at their spec)."""


def run(scenario, layout=None, algorithm=DEFAULT_ALGORITHM, step=None, stop_time=None,
        overrides=None, extrapolation=None, fmu_dir=None, truck_fmu=None, pneumatics_fmu=None,
        progress=None, debug_logging=False, system=None, master_options=None,
        output_interval=None, guard=None, exchange="consistent", suspension=None,
        input_derivatives=None, fmi_version=2, vehicle=None):
    """Run a scenario and return a labelled :class:`~pneumaroll.results.SimulationResult`.

    Parameters
    ----------
    scenario : str or Scenario
        A built-in name, a scenario file path, or a loaded scenario.
    layout : str, path or Layout, optional
        The pneumatic layout: ``"oe"``, ``"balanced"`` (default), a layout file
        (docs/cli.md, "Layout files") or a :class:`~pneumaroll.layout.Layout`.
    algorithm : str
        A key of :data:`.registry.ALGORITHMS`: ``"jacobi"``, ``"gauss-seidel"``, ``"adaptive"``
        or ``"monolithic"``.
    step, stop_time : float, optional
        Override the scenario's communication step and stop time [s].
    overrides : dict, optional
        Parameters by dotted name (``{"truck.r_phi": 1.2}``), merged over the scenario's.
    extrapolation : {0, 1, 2}, optional
        Input extrapolation order of the co-simulation masters (0 hold, 1 linear, 2
        quadratic; default :data:`~.registry.DEFAULT_EXTRAPOLATION`).
    exchange : {"consistent", "standard"}
        Exchange order of the masters (:data:`~.masters.EXCHANGE_ORDERS`).
    truck_fmu, pneumatics_fmu : path, optional
        Use these FMUs instead of the built ones (checked for the coupling interface).
    output_interval : float, optional
        Record every this many seconds; must be a whole number of steps dividing the run
        (without it, the scenario's interval, or the nearest finer one the step divides).
    system : CoupledFMUs, optional
        Reuse this already instantiated FMU pair (freshly built or ``reset()`` by the caller)
        instead of instantiating one; it is left alive for the caller to reuse or free.  The
        FMU paths are then taken from it.
    guard : RunGuard, optional
        Ends the co-simulation on Ctrl-C or at its time limit with the samples so far
        (status ``interrupted`` / ``timeout``); see :mod:`.guard`.
    master_options : dict, optional
        Further keyword arguments of the master (``{"tolerance": 1e-5}`` for ``adaptive``).
    suspension : {"oe", "balanced"}, optional
        Deprecated alias of ``layout`` (a :class:`TypeError` if both are given).
    input_derivatives : bool, optional
        Whether the co-simulation masters give FMUs that take them input derivatives
        (``fmi2SetRealInputDerivatives``; None: :data:`~.masters.DEFAULT_INPUT_DERIVATIVES`).
    fmi_version : {2, 3}
        Run the built FMI 2.0 FMUs (default) or the FMI 3.0 ones (``<model>_fmi3.fmu``).
    vehicle : str, path or Vehicle, optional
        The vehicle (docs/cli.md, "Vehicle files"): ``"tractor"`` (the default: the paper's,
        driven by the scenario's ``a_y``), ``"tractor-semitrailer"`` (steered: its yaw plane
        gives the truck its ``a_y``; needs a steered scenario) or a vehicle file.

    The keywords but ``progress``, ``guard`` and ``system`` are the run's settings: this
    builds a :class:`~.settings.RunSettings` of them and runs it with :func:`run_with`.
    """
    settings = RunSettings(
        scenario=scenario, layout=layout_keyword(layout, suspension, "run()"),
        algorithm=algorithm, master_options=master_options, step=step, stop_time=stop_time,
        output_interval=output_interval, extrapolation=extrapolation, exchange=exchange,
        input_derivatives=input_derivatives, overrides=overrides, fmu_dir=fmu_dir,
        truck_fmu=truck_fmu, pneumatics_fmu=pneumatics_fmu, fmi_version=fmi_version,
        debug_logging=debug_logging, vehicle=vehicle)
    return run_with(settings, progress=progress, guard=guard, system=system)


def run_with(settings, progress=None, guard=None, system=None):
    """Run ``settings`` (a :class:`~.settings.RunSettings`); what :func:`run` does with its
    keywords.  ``progress``, ``guard`` and ``system`` are the live objects of this run (see
    :func:`run`)."""
    scenario = settings.scenario
    if not isinstance(scenario, Scenario):
        scenario = load(scenario)
    algorithm, exchange = settings.algorithm, settings.exchange
    vehicle = _vehicle_for(settings.vehicle, scenario)
    if settings.layout is None and vehicle.tractor.layout is not None:
        settings = settings.replace(layout=vehicle.tractor.layout)
    try:
        plumbing = resolve_layout(settings.layout)
    except LayoutFileError as exc:
        raise RunError(str(exc)) from None
    layout = plumbing.name  # runs, results and folders are named after the layout
    settings = settings.replace(layout=layout)
    if algorithm not in ALGORITHMS:
        hint = did_you_mean(algorithm, list(ALGORITHMS))
        raise RunError(f"unknown algorithm {algorithm!r} (one of {', '.join(ALGORITHMS)}){hint}")
    if exchange not in EXCHANGE_ORDERS:
        raise RunError(f"unknown exchange order {exchange!r} (one of {', '.join(EXCHANGE_ORDERS)})")
    extrapolation = settings.extrapolation
    scenario = _with_grid(scenario, algorithm, settings.step, settings.stop_time,
                          settings.output_interval, extrapolation)
    if extrapolation is None:
        extrapolation = DEFAULT_EXTRAPOLATION if ALGORITHMS[algorithm].coupled else 0
    try:  # the vehicle's parameters below the scenario's and the run's
        vehicle, merged, yaw = split_overrides(vehicle, scenario.parameters, settings.overrides)
    except VehicleError as exc:
        raise RunError(str(exc)) from None
    own_pneumatics = settings.pneumatics_fmu is None
    truck_params, pneu_params, truck_start, pneu_start = resolve(
        layout, merged, own_truck=settings.truck_fmu is None, own_pneumatics=own_pneumatics,
        layout=plumbing)
    if own_pneumatics and ALGORITHMS[algorithm].uses_fmus:
        pneu_params, pneu_start = substep_per_exchange(scenario.step, pneu_params, pneu_start)
    meta = with_alias({
        "scenario": scenario.name, "scenario_kind": scenario.kind,
        "scenario_source": scenario.source, "algorithm": algorithm,
        "step": scenario.step if ALGORITHMS[algorithm].coupled else None,
        "output_interval": scenario.output_interval,
        "stop_time": scenario.stop_time, "extrapolation": extrapolation,
        "stop_at_rollover": scenario.stop_at_rollover,
        **({"tilt_table": True} if scenario.tilted else {}),
        # the ride figures apply to a run over a road (report/ride.py)
        "road_driven": any(name.startswith("z_r_") for name in scenario.inputs),
        "road": dict(scenario.road),
        # the EU 96/53 figures apply to a step of the drive axles' road (report/road_friendliness.py)
        "drive_road_step": scenario.drive_road_step() if scenario.co_simulated else 0.0,
        "exchange": exchange, "parameters": {"truck": truck_params.as_dict(), "pneumatics": pneu_params.as_dict()},
        "overrides": {**merged, **{f"yaw.{k}": v for k, v in yaw.items()}},
        "versions": versions(), "p_atm": pneu_params.p_atm}, layout)
    if settings.vehicle is not None:  # a run without --vehicle records what it always did
        meta["vehicle"] = vehicle.name
        if vehicle.yaw_plane:
            meta["parameters"]["yaw"] = YawPlaneParams(**vehicle.yaw_start(truck_params)).as_dict()

    request = RunRequest(settings=settings, scenario=scenario, truck_params=truck_params,
                         pneumatic_params=pneu_params, truck_start=truck_start,
                         pneumatic_start=pneu_start, overrides=merged,
                         extrapolation=extrapolation, progress=progress, system=system,
                         guard=guard, layout_def=plumbing,
                         vehicle=vehicle if vehicle.yaw_plane and (
                             scenario.steered or scenario.tilted) else None)
    result = SCENARIO_RUNNERS[scenario.kind].run(request)
    result.metadata.update(meta)
    return result
