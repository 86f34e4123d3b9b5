"""Every way of producing a result, behind one contract: the runner registries.

A *runner* turns a resolved :class:`RunRequest` into a
:class:`~pneumaroll.results.SimulationResult` (failures as data: ``success``/``message``) and
says whether it drives FMUs (``uses_fmus``: a sweep worker then checks out an FMU pair for it).
An algorithm's capabilities are attributes of its runner, never tests of its name: ``coupled``
(a communication step and an extrapolation order apply), ``controls_step`` (it chooses its own
steps), ``options`` (keywords beyond the common ones).

* :data:`ALGORITHMS`: the runners of a vehicle scenario by algorithm name: the co-simulation
  masters (``jacobi``, ``gauss-seidel``, the error-controlled ``adaptive``) and the
  ``monolithic`` scipy reference.
* :data:`SCENARIO_RUNNERS`: the runner of each scenario kind, read from the kinds' table
  :data:`.scenarios.SCENARIO_KINDS`: a co-simulated kind (``vehicle``) picks the algorithm's
  runner, a bench kind runs its component bench (:data:`.component_benches.BENCHES`).

A new master is a :class:`~.masters.CoSimulationMaster` subclass registered here as
``CoSimulationRunner(TheMaster)``; a new scenario kind is a row of
:data:`.scenarios.SCENARIO_KINDS` (with its bench, if it is one).
"""
from __future__ import annotations

import contextlib
import inspect
import logging
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Optional

from pneumaroll.errors import UserError
from pneumaroll.layout import get_layout
from pneumaroll.naming import did_you_mean

from . import component_benches
from .adaptive import ErrorControlledMaster
from .coupling import CoupledFMUs
from .extremes import StepExtremes
from ..inputs.fmu_files import check_parameters, fmu_path, pneumatics_fmu_path
from .masters import CoSimulationMaster, GaussSeidelMaster, JacobiMaster
from ..inputs.scenarios import SCENARIO_KINDS


@dataclass(frozen=True)
class RunRequest:
    """One resolved run: its :class:`~.settings.RunSettings`, the scenario with its step, stop
    time and output grid applied, the parameter objects and FMU start values, the merged
    overrides and extrapolation order, and the run's live objects (progress callback, guard,
    a reused FMU pair)."""

    settings: Any
    scenario: Any
    truck_params: Any
    pneumatic_params: Any
    truck_start: dict
    pneumatic_start: dict
    overrides: dict = field(default_factory=dict)
    extrapolation: int = 0
    progress: Optional[Callable] = None
    system: Any = None
    guard: Any = None
    """A :class:`~.guard.RunGuard` that ends the run on Ctrl-C or at its time limit."""

    # The settings a runner reads as they were given.
    layout = property(lambda self: self.settings.layout)
    algorithm = property(lambda self: self.settings.algorithm)
    master_options = property(lambda self: self.settings.master_options)
    exchange = property(lambda self: self.settings.exchange)
    """The masters' exchange order (:data:`~.masters.EXCHANGE_ORDERS`)."""
    input_derivatives = property(lambda self: self.settings.input_derivatives)
    """Whether the masters give input derivatives (None: their default)."""
    truck_fmu = property(lambda self: self.settings.truck_fmu)
    pneumatics_fmu = property(lambda self: self.settings.pneumatics_fmu)
    fmu_dir = property(lambda self: self.settings.fmu_dir)
    fmi_version = property(lambda self: self.settings.fmi_version)
    debug_logging = property(lambda self: self.settings.debug_logging)

    layout_def: Any = None
    """The :class:`~pneumaroll.layout.Layout` named ``layout`` (a built-in's, or a file's)."""
    vehicle: Any = None
    """The run's :class:`~..inputs.vehicles.Vehicle` of a steered or tilted run (None: the
    paper's tractor, a_y-driven)."""

    @property
    def plumbing(self):
        """The run's Layout (``layout_def``, else the built-in layout named ``layout``)."""
        return self.layout_def if self.layout_def is not None else get_layout(self.layout)

    def guarded(self, context):
        """``guard.<context>()`` (``inside_fmus`` or ``interruptible``), or no context."""
        return getattr(self.guard, context)() if self.guard is not None else contextlib.nullcontext()


class MasterOptionError(UserError):
    """A master option the chosen master does not have (one line, names it)."""


class CoSimulationRunner:
    """Runs a co-simulation master over the truck and pneumatic FMUs."""

    uses_fmus = True
    coupled = True
    """Capability: a coupling of FMUs with a communication step and input extrapolation (the
    options ``step`` and ``extrapolation`` apply)."""

    def __init__(self, master_class):
        self.master_class = master_class
        base = set(inspect.signature(CoSimulationMaster.__init__).parameters)
        self.options = [name for name in inspect.signature(master_class.__init__).parameters
                        if name not in base]
        """Keyword arguments of this master beyond the common ones (``tolerance`` ...)."""

    def check_options(self, options):
        for name in options:
            if name not in self.options:
                have = f"its options: {', '.join(self.options)}" if self.options else "it has none"
                hint = did_you_mean(name, self.options)
                raise MasterOptionError(f"the {self.master_class.name} master has no option "
                                        f"{name!r} ({have}){hint}")

    @property
    def controls_step(self):
        """Whether the master chooses its own steps (its ``step`` is then the largest)."""
        return getattr(self.master_class, "controls_step", False)

    def run(self, request):
        # FMU code runs in this interpreter: Ctrl-C must not raise inside it (see guard).
        with request.guarded("inside_fmus"):
            return self._run(request)

    def _run(self, request):
        self.check_options(request.master_options)
        system = request.system
        owned = system is None
        if owned:
            version = request.fmi_version
            truck_path = Path(request.truck_fmu or fmu_path("truck", request.fmu_dir, fmi_version=version))
            pneu_path = Path(request.pneumatics_fmu or pneumatics_fmu_path(request.plumbing, request.fmu_dir,
                                                                           fmi_version=version))
            system = CoupledFMUs(truck_path, pneu_path, debug_logging=request.debug_logging)
        truck_start = dict(request.truck_start)
        unit = trailer = None
        if "F0" not in system.truck.variables and "truck.F0" not in request.overrides:
            # A swapped-in truck without our F0 parameter: its static load is its own business;
            # the start-up consistency check then has no number to compare with.
            truck_start.pop("F0", None)
            logging.getLogger("pneumaroll.run").warning(
                "truck FMU %s has no parameter F0: the initial airspring forces are not checked "
                "against its static load", system.truck.path.name)
        try:
            for prefix, instance, start in (("truck", system.truck, truck_start),
                                            ("pneumatics", system.pneumatics,
                                             request.pneumatic_start)):
                check_parameters(prefix, instance, start)
            progress = request.progress
            if request.guard is not None:
                progress = request.guard.progress(progress)
            scenario = request.scenario
            vehicle = request.vehicle
            if vehicle is not None and vehicle.yaw_plane and scenario.steered:
                unit = _yaw_plane_unit(request)
                scenario = scenario.replace(inputs={**scenario.inputs, "a_y": unit.a_y})
            if vehicle is not None and vehicle.trailer_roll_plane:
                trailer = _semitrailer_unit(request, unit)
            master = self.master_class(system, scenario, request.scenario.step,
                                       request.extrapolation, truck_start,
                                       request.pneumatic_start, progress=progress,
                                       exchange=request.exchange,
                                       **_derivative_option(request), **request.master_options)
            for coupled in (unit, trailer):  # the yaw plane first: the trailer reads its a_y
                if coupled is not None:
                    master.coupled_units.append(coupled)
                    master.observers.append(coupled)
            if request.guard is not None:
                request.guard.watch(master)
            extremes = StepExtremes()  # the validity checks see every step, not only samples
            master.observers.append(extremes)
            result = master.run()
            result.metadata["fmus"] = system.describe()
            result.metadata["step_extremes"] = extremes.as_metadata()
            if unit is not None:
                result.metadata["fmus"]["yaw"] = unit.instance.describe()
            if trailer is not None:
                result.metadata["fmus"].update(trailer.describe())
                result.metadata["semitrailer"] = {"layout": trailer.layout_name,
                                                  "coupling": "one way",
                                                  "rolled_over_at": trailer.rolled_over_at}
        finally:
            for coupled in (unit, trailer):
                if coupled is not None:
                    coupled.free()
            if owned:
                system.free()
        return result


def _yaw_plane_unit(request):
    """The :class:`~.yaw_coupling.YawPlaneUnit` of a steered vehicle's run: its FMU beside the
    truck's, its start values from the vehicle and the run's truck parameters."""
    from pneumaroll.yaw_parameters import YawPlaneParams
    from pneumaroll.yaw_plane import static_tire_loads
    from .yaw_coupling import YawPlaneUnit
    start = request.vehicle.yaw_start(request.truck_params)
    path = fmu_path("yaw", request.fmu_dir, fmi_version=request.fmi_version)
    tp = request.truck_params
    return YawPlaneUnit(path, request.scenario, start, static_tire_loads(YawPlaneParams(**start)),
                        wheelbase=tp.a + 0.5 * (tp.b1 + tp.b2),
                        debug_logging=request.debug_logging)


def _semitrailer_unit(request, yaw):
    """The :class:`~.trailer_coupling.SemitrailerUnit` of a vehicle whose semitrailer names a
    layout: its FMU and its layout's pneumatic FMU, its ``a_y`` the yaw plane's (steered) or the
    scenario's (a tilt table)."""
    from pneumaroll.parameters import PneumaticParams
    from pneumaroll.yaw_parameters import YawPlaneParams
    from ..inputs.layout_files import LayoutFileError, resolve_trailer_layout
    from .trailer_coupling import SemitrailerUnit
    vehicle, version = request.vehicle, request.fmi_version
    try:
        layout = resolve_trailer_layout(vehicle.trailer.layout)
    except LayoutFileError as exc:
        raise UserError(f"vehicle {vehicle.name!r}: {exc}") from None
    params = vehicle.semitrailer_parameters()
    pneumatics = PneumaticParams.for_layout(layout)
    pneumatic_start = {"p0_gauge": params.airspring_load / pneumatics.A0,
                       "max_substep": min(float(request.scenario.step), 0.01)}
    trailer_start = {k: v for k, v in vehicle.trailer.parameters.items()
                     if k in params.names()}
    yaw_params = YawPlaneParams(**vehicle.yaw_start(request.truck_params))
    tp = request.truck_params
    behind_cg = 0.5 * (tp.b1 + tp.b2) - yaw_params.fifth_wheel_offset  # as the yaw plane's hitch
    unit = SemitrailerUnit(
        fmu_path("semitrailer", request.fmu_dir, fmi_version=version),
        pneumatics_fmu_path(layout, request.fmu_dir, fmi_version=version),
        trailer_start, pneumatic_start, params.airspring_load, behind_cg,
        a_y=None if yaw is not None else request.scenario.input_signal("a_y"), yaw=yaw,
        debug_logging=request.debug_logging)
    unit.layout_name = layout.name
    return unit


def _derivative_option(request):
    """The master's ``input_derivatives`` keyword when the run names it."""
    value = request.input_derivatives
    return {} if value is None else {"input_derivatives": bool(value)}


class MonolithicRunner:
    """The physics library's scipy reference: truck and network as one ODE, no FMUs."""

    uses_fmus = False
    coupled = False  # one ODE: no communication step, nothing to extrapolate
    controls_step = True  # the integrator chooses its own steps

    def run(self, request):
        from pneumaroll.reference import simulate_reference
        vehicle = request.vehicle
        if vehicle is not None and (request.scenario.steered or vehicle.trailer_roll_plane):
            what = "yaw plane" if request.scenario.steered else "semitrailer roll plane"
            raise UserError(f"the monolithic reference has no {what}: run the vehicle "
                            f"{vehicle.name!r} with a co-simulation master")
        if request.master_options:
            raise MasterOptionError(f"the monolithic reference has no option "
                                    f"{next(iter(request.master_options))!r}")
        sc = request.scenario
        road = {n[4:]: sc.inputs[n] for n in sc.inputs if n.startswith("z_r_")}
        with request.guarded("interruptible"):
            result = simulate_reference(request.plumbing, request.pneumatic_params,
                                        request.truck_params, a_y=sc.input_signal("a_y"),
                                        road=road, stop_time=sc.stop_time,
                                        output_interval=sc.output_interval)
        result.metadata.pop("state", None)
        return result


class VehicleRunner:
    """A vehicle scenario: run by the runner of the requested algorithm."""

    def uses_fmus_for(self, algorithm):
        return ALGORITHMS[algorithm].uses_fmus

    def run(self, request):
        return ALGORITHMS[request.algorithm].run(request)


class ComponentBenchRunner:
    """A component bench of the physics library (no FMUs, no master)."""

    uses_fmus = False

    def __init__(self, function):
        self.function = function

    def uses_fmus_for(self, algorithm):
        return False

    def run(self, request):
        return self.function(request.scenario, request.pneumatic_params)


ALGORITHMS = {
    "jacobi": CoSimulationRunner(JacobiMaster),
    "gauss-seidel": CoSimulationRunner(GaussSeidelMaster),
    "adaptive": CoSimulationRunner(ErrorControlledMaster),
    "monolithic": MonolithicRunner(),
}
"""Runners of a vehicle scenario by algorithm name."""


def is_coupled(algorithm):
    """Whether ``algorithm`` (a name, as a result's metadata records it) couples FMUs with a
    communication step (:attr:`CoSimulationRunner.coupled`); a name this version does not
    know (a result written by another) counts as a co-simulation."""
    runner = ALGORITHMS.get(algorithm)
    return runner is None or runner.coupled

SCENARIO_RUNNERS = {
    name: VehicleRunner() if kind.co_simulated
    else ComponentBenchRunner(component_benches.BENCHES[kind.bench])
    for name, kind in SCENARIO_KINDS.items()}
"""Runners by scenario kind name, following :data:`.scenarios.SCENARIO_KINDS`."""


DEFAULT_ALGORITHM = "jacobi"
DEFAULT_EXTRAPOLATION = 2
"""The default master configuration of ``run()``, the CLI and sweeps: with the built-in
scenarios' steps (5 ms cornering, 10 ms s-turn) the cheapest found by ``pneumaroll
convergence`` to keep the roll error within 1e-4 of the peak on cornering and s-turn for both
layouts (docs/performance.md)."""


def co_simulation_algorithms():
    """Names of the algorithms that are FMU co-simulation masters."""
    return [name for name, runner in ALGORITHMS.items() if isinstance(runner, CoSimulationRunner)]


def uses_fmus(scenario, algorithm):
    """Whether running ``scenario`` with ``algorithm`` needs the FMUs."""
    return SCENARIO_RUNNERS[scenario.kind].uses_fmus_for(algorithm)
