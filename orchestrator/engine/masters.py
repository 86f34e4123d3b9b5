"""Master algorithms for the fixed-step co-simulation.

They are registered by name, beside the monolithic reference and the component benches, in
:data:`.registry.ALGORITHMS`.

Subclassing contract (:class:`CoSimulationMaster`)
-------------------------------------------------
A master owns a :class:`~.coupling.CoupledFMUs` and advances it on the grid ``t_k = k H``.
The base class initialises both FMUs consistently, runs the one stepping loop of every master
(:meth:`CoSimulationMaster.run`: it asks :meth:`~CoSimulationMaster.step` for the next step,
which returns the step it took), has the recorder observe the output instants, accounts the
energy exchanged at each connection and keeps the status (:class:`~.status.RunStatus`:
``created -> running -> finished | failed``).  A fixed-step subclass implements only
:meth:`CoSimulationMaster.advance`; a master that controls its step overrides ``step`` and
``grid`` instead (:mod:`.adaptive`).  ``advance`` must

1. set the truck's inputs for the step through :meth:`_set_truck_inputs` (the forces of
   :meth:`truck_forces`, which applies the input extrapolation order, or with input
   derivatives the extrapolation polynomial itself) and, before the pneumatics step, call
   :meth:`_set_pneumatic_derivatives`,
2. step both FMUs from ``t_k`` to ``t_k + H``, and
3. leave ``self.xv`` / ``self.F_now`` holding the coupling signals at ``t_{k+1}``, with the
   pneumatic outputs evaluated at the truck's new compressions (consistent outputs), by
   reading through :meth:`_read_truck` and :meth:`_read_pneumatics` (or :meth:`_finish_step`).

Speed: each FMU gets one ``fmi2SetReal`` and one ``fmi2GetReal`` per step through preallocated
ports.  Between recording instants only the coupling signals are read (truck ``x, v``: 8
values; pneumatics ``F``: 4), which lets the pneumatic FMU skip its valve-flow evaluation; at a
recording instant (``self.recording``) the full output vectors are read into ``self.y_truck``
/ ``self.y_pneu``.  The results do not depend on what is read when: the FMUs' outputs are
functions of their state and inputs.

Failures are returned as data: ``run()`` always returns a
:class:`~pneumaroll.results.SimulationResult` whose ``success``/``message`` say how it ended.
"""
from __future__ import annotations

import logging
import math

from pneumaroll.errors import PneumarollError
from pneumaroll.interface import master_interface
from pneumaroll.layout import CORNERS
from pneumaroll.results import SimulationResult
from pneumaroll.signals import Constant

from ..inputs.grid import whole_steps
from ..inputs.scenarios import TRUCK_INPUTS
from .coupling import PNEUMATIC_COUPLING_OUTPUTS, TRUCK_COUPLING_OUTPUTS
from .coupling import TRUCK_INPUTS as TRUCK_FMU_INPUTS
from .extrapolation import (EXTRAPOLATION_ORDERS, force_step_mean, input_derivatives,
                            input_step_mean, polynomial_derivatives)
from .fmu import FMUError
from .observer import SampleRecorder
from .status import RunStatus

MASTER_SIGNALS = tuple(master_interface().output_names)
TRUCK_INPUTS_ALL = list(TRUCK_FMU_INPUTS)  # forces, then the scenario's: the truck_in port

DEFAULT_INPUT_DERIVATIVES = True
"""Whether the masters give FMUs that take them input derivatives, unless told: on, since
at every step and for every master it measured more accurate (docs/performance.md)."""
"""The master's own recorded signals: power each side of every airspring, energy residual."""


EXCHANGE_ORDERS = {
    "consistent": "set the truck's new x, v on the pneumatics, then read F (F depends on x "
                  "directly, so F and x belong to the same instant)",
    "standard": "read F right after the step, then set the new x, v: what generic masters "
                "(libcosim, Ecos, fmpy.ssp) do; first-order in H less accurate",
}
"""The two orders of the pneumatic exchange at a step's end."""


class MasterError(PneumarollError, RuntimeError):
    """The co-simulation cannot start (e.g. inconsistent initial state)."""


class RunStopped(MasterError):
    """Raised by a progress callback to end a run early: the master returns the samples
    recorded so far with ``status`` (``"interrupted"``, ``"timeout"``) instead of ``failed``."""

    def __init__(self, status, message):
        super().__init__(message)
        self.status = status


class CoSimulationMaster:
    """Base class of the fixed-step masters.

    Parameters
    ----------
    system : CoupledFMUs
        The instances to drive (already instantiated, not yet set up).
    scenario : Scenario
        Inputs, stop time and recording interval.
    step : float
        Communication step ``H`` [s].
    extrapolation : {0, 1, 2}
        Order of the extrapolation of the truck's force inputs: 0 holds ``F(t_k)``, 1 uses the
        step mean of the linear extrapolation through ``F(t_{k-1}), F(t_k)``, 2 the step mean
        of the quadratic one through ``F(t_{k-2}) ... F(t_k)`` (:mod:`.extrapolation`).
    truck_parameters, pneumatic_parameters : dict
        Start values to set before initialisation (FMU variable names).
    progress : callable, optional
        Called as ``progress(t)`` now and then.
    exchange : {"consistent", "standard"}
        When the pneumatic forces are read at a step's end (see :data:`EXCHANGE_ORDERS`).
    input_derivatives : bool
        Give an FMU that takes input derivatives (``canInterpolateInputs``) the extrapolation
        polynomials (value and derivatives, ``fmi2SetRealInputDerivatives``) instead of their
        step means: the truck the forces' and the scenario inputs', the pneumatics the
        compressions' second derivative (the rates' slope), so that both integrate over a
        step what the other side will do to third order in ``H``.  An FMU without the
        capability gets the step means as without the option; order 0 (hold) uses none.
    """

    name = ""

    def __init__(self, system, scenario, step, extrapolation=0, truck_parameters=None,
                 pneumatic_parameters=None, stop_time=None, progress=None,
                 exchange="consistent", input_derivatives=DEFAULT_INPUT_DERIVATIVES):
        if extrapolation not in EXTRAPOLATION_ORDERS:
            raise ValueError(f"extrapolation order must be one of {EXTRAPOLATION_ORDERS}, "
                             f"got {extrapolation!r}")
        if exchange not in EXCHANGE_ORDERS:
            raise ValueError(f"exchange order must be one of {', '.join(EXCHANGE_ORDERS)}, "
                             f"got {exchange!r}")
        self.read_first = exchange == "standard"
        if not (step > 0 and math.isfinite(step)):
            raise ValueError(f"step must be positive, got {step!r}")
        self.system = system
        self.scenario = scenario
        self.H = float(step)
        self.order = extrapolation
        self.input_derivatives = bool(input_derivatives)
        self._truck_derivatives = self._pneu_derivatives = None  # ports, when used
        self.stop_time = float(stop_time if stop_time is not None else scenario.stop_time)
        n_steps = whole_steps(self.stop_time, self.H)
        if n_steps is None:
            raise MasterError(f"stop time {self.stop_time} s is not a multiple of the step {self.H} s")
        self.n_steps = n_steps
        # An output interval shorter than the step records every step.
        self.decimation = (whole_steps(scenario.output_interval, self.H)
                           if scenario.output_interval > self.H else 1)
        if self.decimation is None:
            raise MasterError(f"output interval {scenario.output_interval} s is not a multiple of the step {self.H} s "
                              "(choose a step that divides it, or set --output-interval)")
        self.truck_parameters = dict(truck_parameters or {})
        self.pneumatic_parameters = dict(pneumatic_parameters or {})
        self.progress = progress
        self.status = RunStatus.CREATED
        self.message = ""
        self._ext = [scenario.input_signal(n) for n in TRUCK_INPUTS]  # a_y first (recorded)
        # Constant inputs (a smooth road, usually) are evaluated once, not once per step.
        self._ext_varying = [(i, sig) for i, sig in enumerate(self._ext)
                             if not isinstance(sig, Constant)]
        self._ext_values = [sig.value if isinstance(sig, Constant) else 0.0 for sig in self._ext]
        self._ext_zeros = [0.0] * len(self._ext)
        self.recording = True  # read the full output vectors at the coming instant
        self.observers = []  # observer.observe(master, t) after every accepted step
        # Further units stepped beside the pair (a steered vehicle's yaw plane,
        # .yaw_coupling.YawPlaneUnit): started before the truck, recorded after the master's
        # signals; each is an observer too.  None: the run of the pair alone.
        self.coupled_units = []
        # A rollover (|LTR| = 1) ends the run when the scenario asks for it: past it the
        # small-angle model diverges.
        names = list(getattr(system, "truck_out_names", ()))
        self._ltr_index = (names.index("ltr") if getattr(scenario, "stop_at_rollover", False)
                           and "ltr" in names else None)

    # ------------------------------------------------------------------ helpers
    def external_inputs(self, t):
        """``a_y`` and road heights for the step starting at ``t``: at its start when holding,
        else their step mean to the order of the force extrapolation (midpoint or Simpson)."""
        values = self._ext_values
        for i, sig in self._ext_varying:
            values[i] = input_step_mean(sig, t, self.H, self.order)
        return list(values)

    def truck_forces(self):
        """The forces the truck holds over the coming step (with input derivatives: the step
        mean of the polynomial it is given, the same value)."""
        return force_step_mean(self.F_now, self.F_prev, self.F_prev2, self.order)

    def _history_times(self, t):
        """``(t_k, t_{k-1}, t_{k-2})`` of the coupling signals' history (newest first)."""
        return (t, t - self.H, t - 2.0 * self.H)

    def _set_truck_inputs(self, t):
        """Set the truck's inputs for the step from ``t``: the step means of the extrapolated
        forces and of the scenario's inputs, or, to a truck that takes input derivatives,
        the extrapolation polynomials' values at ``t`` and their first two derivatives."""
        s = self.system
        if self._truck_derivatives is None:
            s.truck.set(s.truck_in, self.truck_forces() + self.external_inputs(t))
            return
        F, dF, ddF = polynomial_derivatives(self._history_times(t),
                                            (self.F_now, self.F_prev, self.F_prev2), self.order)
        values, first, second = list(self._ext_values), self._ext_zeros[:], self._ext_zeros[:]
        for i, sig in self._ext_varying:
            values[i], first[i], second[i] = input_derivatives(sig, t, self.H, self.order)
        s.truck.set(s.truck_in, F + values)
        if not self._give("truck", dF + first + ddF + second):
            s.truck.set(s.truck_in, self.truck_forces() + self.external_inputs(t))

    def _give(self, side, values):
        """Set the input derivatives of ``side`` (``"truck"``, ``"pneumatics"``); False when
        the FMU refuses them with ``fmi2Error`` although it declares ``canInterpolateInputs``
        (an FMU built with pythonfmu's own binary answers "not supported"): it is then given
        none for the rest of the run, with a warning, and the step means instead."""
        port = self._truck_derivatives if side == "truck" else self._pneu_derivatives
        instance = getattr(self.system, side)
        try:
            instance.set_input_derivatives(port, values)
            return True
        except FMUError as exc:
            if exc.status != "error" or instance.fatal:
                raise
            logging.getLogger("pneumaroll.run").warning(
                "%s refused input derivatives (%s); the run goes on with step means",
                instance.path.name, exc.reason or exc.status)
            setattr(self, "_truck_derivatives" if side == "truck" else "_pneu_derivatives", None)
            return False

    def _set_pneumatic_derivatives(self, t):
        """To pneumatics that take input derivatives: the slope of the rates ``v`` at ``t``
        (the compressions' second derivative) from the polynomial through the truck's last
        rates, so that each spring moves along ``x + v s + a s^2 / 2`` over the step.
        Returns the slopes given (None: none)."""
        if self._pneu_derivatives is None or self.xv_prev is None:
            return None
        history = (self.xv[4:], self.xv_prev[4:],
                   self.xv_prev2[4:] if self.xv_prev2 is not None else None)
        _, acc, _ = polynomial_derivatives(self._history_times(t), history, self.order)
        return acc if self._give("pneumatics", acc) else None

    def _derivative_ports(self):
        """The ports of the input derivatives the run uses (None where it uses none)."""
        s = self.system
        use = self.input_derivatives and self.order > 0
        n = len(TRUCK_INPUTS_ALL)
        self._truck_derivatives = (
            s.truck.derivative_port(TRUCK_INPUTS_ALL * 2, [1] * n + [2] * n)
            if use and s.truck.can_interpolate_inputs else None)
        self._pneu_derivatives = (
            s.pneumatics.derivative_port([f"v_{c}" for c in CORNERS], [1] * 4)
            if use and s.pneumatics.can_interpolate_inputs else None)

    def _read_truck(self):
        """The truck's ``x, v`` of the drive corners (all outputs too when recording)."""
        s = self.system
        if not self.recording:
            return s.truck.get(self._truck_xv)
        self.y_truck = s.truck.get(s.truck_out)
        return [self.y_truck[i] for i in s.idx_xv]

    def _read_pneumatics(self, xv):
        """Set the pneumatic inputs (x, v) and read its outputs: consistent at this instant.
        With the standard exchange order the outputs are read first, at the previous inputs."""
        s = self.system
        if not self.read_first:
            s.pneumatics.set(s.pneu_in, xv)
        if not self.recording:
            F = s.pneumatics.get(self._pneu_F)
        else:
            self.y_pneu = s.pneumatics.get(s.pneu_out)
            F = [self.y_pneu[i] for i in s.idx_F]
        if self.read_first:
            s.pneumatics.set(s.pneu_in, xv)
        return F

    # ------------------------------------------------------------------ the run
    def initialise(self):
        s = self.system
        t0 = 0.0
        self._truck_xv = s.truck.port(TRUCK_COUPLING_OUTPUTS)
        self._pneu_F = s.pneumatics.port(PNEUMATIC_COUPLING_OUTPUTS)
        self._derivative_ports()
        self.recording = True
        for unit in self.coupled_units:  # its outputs at t0 are the truck's inputs there
            unit.start(self, t0)
        s.truck.setup(t0, self.stop_time, self.truck_parameters)
        s.pneumatics.setup(t0, self.stop_time, self.pneumatic_parameters)
        F0 = self.truck_parameters.get("F0")
        s.truck.set(s.truck_in, [F0 if F0 is not None else 0.0] * 4 + self.external_inputs(t0))
        s.truck.exit_initialization()
        s.pneumatics.exit_initialization()
        self.xv = self._read_truck()
        self.F_now = self._read_pneumatics(self.xv)
        self.F_prev = self.F_prev2 = None
        self.xv_prev = self.xv_prev2 = None
        if F0 is not None:
            for corner, F in zip(CORNERS, self.F_now):
                if abs(F - F0) > 1e-6 * abs(F0):
                    raise MasterError(
                        f"inconsistent initial state: pneumatics F_{corner} = {F:.6g} N at t = 0 "
                        f"but truck F0 = {F0:.6g} N")

    def advance(self, k, t):
        """Advance both FMUs over ``[t, t + H]``; see the subclassing contract."""
        raise NotImplementedError

    # ------------------------------------------------------------------ the one loop
    def grid(self):
        """``(tick, end, ticks_per_output)``: the time quantum of the loop [s], the stop time
        and the output interval in ticks.  A fixed-step master's tick is its step ``H``."""
        return self.H, self.n_steps, self.decimation

    def step(self, position, t):
        """One communication step from ``t`` (``position`` ticks from the start); returns the
        step it took, in ticks (as libcosim's ``do_step`` and scipy's ``OdeSolver.step`` do).
        A fixed-step master takes one step ``H`` through :meth:`advance`; a master that
        controls its step overrides this."""
        F_held = self.truck_forces()
        x_before, F_before = self.xv[:4], self.F_now
        self.recording = (position + 1) % self.decimation == 0
        self.advance(position, t)
        self.residual += abs(self._energy_defect(x_before, F_before, F_held))
        self.F_held = F_held
        return 1

    def close(self):
        """Called once the loop has ended, however it ended."""

    def run_metadata(self):
        """Entries the finished run adds to the result's metadata."""
        return {}

    def run(self):
        """Run to the stop time; returns a :class:`SimulationResult` (failures as data).  The
        one stepping loop of every master: it asks :meth:`step` for the next step and has the
        recorder (:class:`~.observer.SampleRecorder`) sample the output instants."""
        tick, end, per_output = self.grid()
        self.recorder = SampleRecorder(self._names(), end // per_output + 1)
        self.residual, self.F_held = 0.0, None
        self.status = RunStatus.RUNNING
        t = 0.0
        try:
            self.initialise()
            self._record(t)
            position = 0
            while position < end:
                t = position * tick
                position += self.step(position, t)
                for observer in self.observers:  # after every accepted step
                    observer.observe(self, position * tick)
                if position % per_output == 0:
                    t = position * tick
                    self._record(t)
            t = position * tick
            self.status = RunStatus.FINISHED
            self.message = "reached the stop time"
        except FMUError as exc:
            self.status = RunStatus.FAILED
            self.message = str(exc)
        except MasterError as exc:  # an interrupt or time limit carries its own status
            self.status = getattr(exc, "status", RunStatus.FAILED)
            self.message = str(exc)
        finally:
            self.close()
        # the recorder's count, not the loop's: a stop raised from the progress callback of
        # the last recorded row leaves the loop after that row was stored.
        return self._result(self.recorder.n_rows, t, self.residual, **self.run_metadata())

    # ------------------------------------------------------------------ recording
    def _names(self):
        s = self.system
        return (["time"] + [f"truck.{n}" for n in s.truck_out_names]
                + [f"pneumatics.{n}" for n in s.pneumatic_out_names] + ["input.a_y"]
                + [f"master.{n}" for n in MASTER_SIGNALS]
                + [name for unit in self.coupled_units for name in unit.names])

    def _record(self, t):
        """The sample at ``t``: the full outputs (read when ``self.recording`` was set), the
        power each side sees at each connection and the energy residual so far."""
        held = self.F_held if self.F_held is not None else self.F_now
        v = self.xv[4:]
        self.recorder.record(t, [t] + self.y_truck + self.y_pneu + [self._ext[0](t)]
                             + [f * vi for f, vi in zip(held, v)]
                             + [f * vi for f, vi in zip(self.F_now, v)] + [self.residual]
                             + [x for unit in self.coupled_units for x in unit.sample()],
                             self.residual)
        if self.progress is not None:
            self.progress(t)
        if self._ltr_index is not None and abs(self.y_truck[self._ltr_index]) >= 1.0:
            raise RunStopped(RunStatus.FINISHED, f"the vehicle rolled over (|LTR| = 1: every high-side "
                                         f"wheel off the ground) at t = {t:.6g} s; the run ends there")

    def _energy_defect(self, x_before, F_before, F_held):
        """Energy handed to the airsprings over the step as the two sides disagree on it: the
        truck pushed with the held force, the pneumatics answered with forces that moved from
        ``F(t_k)`` to ``F(t_k+1)`` (trapezoid)."""
        dW = 0.0
        for x, xb, fb, fn, fh in zip(self.xv, x_before, F_before, self.F_now, F_held):
            dW += (0.5 * (fb + fn) - fh) * (x - xb)
        return dW

    def partial_result(self):
        """The samples recorded so far as a :class:`SimulationResult` with the current status
        (callable from another thread while a step hangs: it reads only finished rows)."""
        r = self.recorder
        return self._result(r.n_rows, r.t_recorded, r.residual)

    def _result(self, n_rows, t, residual, **metadata):
        meta = {"algorithm": self.name, "step": self.H, "extrapolation": self.order,
                "input_derivatives": [side for side, port in (
                    ("truck", self._truck_derivatives), ("pneumatics", self._pneu_derivatives))
                    if port is not None],
                "energy_residual_J": residual, "status": self.status,
                "failed_at": None if self.status == RunStatus.FINISHED else t}
        meta.update(metadata)
        return SimulationResult(self.recorder.table(n_rows),
                                success=self.status == RunStatus.FINISHED, message=self.message,
                                metadata=meta)

    # The common step-end bookkeeping for subclasses.
    def _finish_step(self):
        self.F_prev2, self.F_prev = self.F_prev, self.F_now
        self.xv_prev2, self.xv_prev = self.xv_prev, self.xv
        self.xv = self._read_truck()
        self.F_now = self._read_pneumatics(self.xv)


class JacobiMaster(CoSimulationMaster):
    """Both FMUs step in parallel from the outputs at ``t_k``: the truck holds (or
    extrapolates) the forces, the pneumatics move the springs along ``x_k + v_k (t - t_k)``."""

    name = "jacobi"

    def advance(self, k, t):
        s = self.system
        self._set_truck_inputs(t)
        s.truck.do_step(t, self.H)
        self._set_pneumatic_derivatives(t)
        s.pneumatics.do_step(t, self.H)  # its inputs (x_k, v_k) were set when reading F(t_k)
        self._finish_step()


class GaussSeidelMaster(CoSimulationMaster):
    """The truck steps first; the pneumatics then follow the truck's actual motion over the
    step (compression interpolated linearly between ``x_k`` and ``x_{k+1}``; with input
    derivatives along the parabola from ``x_k`` with slope ``v_k`` to ``x_{k+1}``)."""

    name = "gauss-seidel"

    def advance(self, k, t):
        s = self.system
        self._set_truck_inputs(t)
        s.truck.do_step(t, self.H)
        x_before, v_before = self.xv[:4], self.xv[4:]
        xv_new = self._read_truck()
        H = self.H
        parabola = self._pneu_derivatives is not None
        if parabola:
            s.pneumatics.set(s.pneu_in, x_before + v_before)
            parabola = self._give("pneumatics", [2.0 * (xn - xb - vb * H) / (H * H) for xn, xb, vb
                                                 in zip(xv_new[:4], x_before, v_before)])
        if not parabola:
            secant = [(xn - xb) / H for xn, xb in zip(xv_new[:4], x_before)]
            s.pneumatics.set(s.pneu_in, x_before + secant)
        s.pneumatics.do_step(t, H)
        self.F_prev2, self.F_prev = self.F_prev, self.F_now
        self.xv_prev2, self.xv_prev = self.xv_prev, self.xv
        self.xv = xv_new
        self.F_now = self._read_pneumatics(xv_new)

