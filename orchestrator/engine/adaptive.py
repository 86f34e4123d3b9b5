"""An error-controlled co-simulation master: variable communication step with rollback.

The master couples the FMUs as :class:`~.masters.JacobiMaster` does, but chooses each
communication step from the estimated coupling error, in the spirit of libcosim's ECCO and of
OMSimulator's variable-step masters:

*Estimate.*  After a step the master knows what each side was given and what the other side
actually did.  Per force connection, the *extrapolation defect* is the difference between the
force the truck held over the step (the step mean of the extrapolated force) and the step mean
the pneumatics actually produced (trapezoid of ``F(t_k)``, ``F(t_k+1)``); per compression
connection it is the distance between where the pneumatics moved the spring
(``x_k + v_k H``) and where the truck actually took it (``x_{k+1}``).  Each defect is weighed by
a scale (the static airspring load ``F0``; the rated stroke of 0.1 m) and the tolerance; the
estimate is the largest weighted defect, ``err <= 1`` accepts the step.

*Controller.*  A PI controller (Soederlind; ECCO's defaults ``k_P = 0.2``, ``k_I = 0.15``, safety
0.9) proposes ``H_next = H err^-(k_I + k_P) err_prev^k_P``.  The step is then rounded *down* to
one of the sizes ``H_max / 2^j`` (``j = 0 ... levels``) whose grid the current time lies on:
the truck FMU computes its exact zero-order-hold matrices once per step size (and caches a
few), so a small set of sizes keeps that cheap, and every output instant (a multiple of
``H_max``) is met exactly.  The step grows by at most one level (doubling) per step.

*Rejection.*  A step with ``err > 1`` is undone: both FMUs return to the state saved before it
(``fmi2GetFMUstate`` / ``fmi2SetFMUstate``) and the master to its own saved signals, and the
step is retried at the level the controller proposes (at least one level finer).  On the
finest level a step is accepted whatever its estimate (counted in ``forced_steps``).

The force extrapolation uses the polynomial through the last one or two accepted points at
their actual, unequal spacing (:func:`.extrapolation.force_step_mean_nonuniform`).
"""
from __future__ import annotations

import math

from ..inputs.grid import whole_steps
from .extrapolation import force_step_mean_nonuniform
from .masters import DEFAULT_INPUT_DERIVATIVES
from .fmu import FMUError
from .masters import CoSimulationMaster, MasterError

STROKE_SCALE = 0.1
"""Scale of the compression defect [m] (the order of the airsprings' stroke)."""

DEFAULT_TOLERANCE = 3e-4
"""Default tolerance: measured with ``pneumaroll convergence`` (docs/performance.md), it keeps
the roll error of cornering and s-turn at 1.5e-5 to 3.5e-5 of the peak roll for both layouts,
a factor of 3 inside 1e-4."""


class ErrorControlledMaster(CoSimulationMaster):
    """Variable-step Jacobi master with a PI step controller and rollback.

    Parameters
    ----------
    system, scenario, extrapolation, truck_parameters, pneumatic_parameters, stop_time, progress
        As for :class:`~.masters.CoSimulationMaster` (extrapolation 2 is the useful choice).
    step : float
        Largest communication step ``H_max`` [s]; it must divide the output interval.
    tolerance : float
        Accepted weighted defect per step (see the module docstring); default
        :data:`DEFAULT_TOLERANCE`.
    levels : int
        Number of halvings of ``H_max`` the controller may use (default 6: down to
        ``H_max / 64``).
    """

    name = "adaptive"
    controls_step = True
    K_P, K_I, SAFETY = 0.2, 0.15, 0.9
    GROW_MAX, SHRINK_MIN = 2.0, 0.2

    def __init__(self, system, scenario, step, extrapolation=2, truck_parameters=None,
                 pneumatic_parameters=None, stop_time=None, progress=None,
                 exchange="consistent", tolerance=DEFAULT_TOLERANCE, levels=6,
                 input_derivatives=DEFAULT_INPUT_DERIVATIVES):
        super().__init__(system, scenario, step, extrapolation, truck_parameters,
                         pneumatic_parameters, stop_time, progress, exchange, input_derivatives)
        if not (tolerance > 0 and math.isfinite(tolerance)):
            raise ValueError(f"tolerance must be positive, got {tolerance!r}")
        if int(levels) != levels or not 0 <= levels <= 12:
            raise ValueError(f"levels must be an integer from 0 to 12, got {levels!r}")
        if whole_steps(scenario.output_interval, step) is None:
            raise MasterError(f"the largest step {step:g} s must divide the output interval "
                              f"{scenario.output_interval:g} s")
        self.H_max = self.H
        self.tolerance = float(tolerance)
        self.levels = int(levels)
        self.ticks_per_max = 1 << self.levels  # time is counted in ticks of H_max / 2^levels
        self.tick = self.H_max / self.ticks_per_max
        self.F_scale = None
        self._states = None
        self.accepted = self.rejected = self.forced = 0

    # ------------------------------------------------------------------ one attempt
    def _save(self):
        s = self.system
        # pythonfmu 0.7.0 leaks the old state (about 4 kB) when fmi2GetFMUstate overwrites
        # one in place, as FMI allows: free the previous states and take new ones instead.
        self._free_states()
        self._states = (s.truck.get_state(), s.pneumatics.get_state())
        self._saved = (self.F_now, self.F_prev, self.F_prev2, self._times, self.xv,
                       self.xv_prev, self.xv_prev2, self.y_truck, self.y_pneu)

    def _restore(self, t):
        s = self.system
        s.truck.set_state(self._states[0], t)
        s.pneumatics.set_state(self._states[1], t)
        (self.F_now, self.F_prev, self.F_prev2, self._times, self.xv,
         self.xv_prev, self.xv_prev2, self.y_truck, self.y_pneu) = self._saved

    def truck_forces(self):
        return force_step_mean_nonuniform(self._times, (self.F_now, self.F_prev, self.F_prev2),
                                          self.H, self.order)

    def _history_times(self, t):
        return self._times

    def attempt(self, t, H):
        """Step both FMUs over ``[t, t + H]`` (Jacobi); returns ``(err, F_held, x_before,
        F_before)`` with the weighted defect ``err`` (see the module docstring)."""
        s = self.system
        self.H = H
        F_held = self.truck_forces()
        x_before, v_before, F_before = self.xv[:4], self.xv[4:], self.F_now
        self._set_truck_inputs(t)
        s.truck.do_step(t, H)
        acc = self._set_pneumatic_derivatives(t)
        s.pneumatics.do_step(t, H)
        self.F_prev2, self.F_prev = self.F_prev, self.F_now
        self.xv_prev2, self.xv_prev = self.xv_prev, self.xv
        self._times = (t + H,) + self._times[:2]
        self.xv = self._read_truck()
        self.F_now = self._read_pneumatics(self.xv)
        err_F = max(abs(0.5 * (fb + fn) - fh) for fb, fn, fh in zip(F_before, self.F_now, F_held))
        # Where the pneumatics moved each spring (along the parabola when given the slope of
        # the rates) against where the truck took it.
        acc = acc or (0.0,) * 4
        err_x = max(abs(xn - (xb + vb * H + 0.5 * a * H * H))
                    for xn, xb, vb, a in zip(self.xv[:4], x_before, v_before, acc))
        err = max(err_F / self.F_scale, err_x / STROKE_SCALE) / self.tolerance
        return err, F_held, x_before, F_before

    def _level_for(self, H, position, level_now):
        """The coarsest level whose step does not exceed ``H``, at most one coarser than
        ``level_now``, and whose grid the time ``position`` (in ticks) lies on."""
        level = 0 if H >= self.H_max else min(self.levels,
                                               math.ceil(math.log2(self.H_max / H) - 1e-9))
        level = max(level, level_now - 1)
        while position % (self.ticks_per_max >> level):  # a step of 1 tick always fits
            level += 1
        return level

    # ------------------------------------------------------------------ the run
    def initialise(self):
        for inst in (self.system.truck, self.system.pneumatics):
            if not inst.md.coSimulation.canGetAndSetFMUstate:
                raise MasterError(f"the adaptive master rolls steps back, and {inst.path.name} "
                                  "cannot get and set its state (canGetAndSetFMUstate)")
        super().initialise()
        self._times = (0.0,)
        self.F_scale = max(max(abs(f) for f in self.F_now), 1.0)
        self.err_prev = 1.0
        self.level = self.levels // 2

    def grid(self):
        """Time is counted in ticks of ``H_max / 2**levels``; a step is a power-of-two number
        of ticks on its own level's grid."""
        return (self.tick, self.n_steps * self.ticks_per_max,
                self.decimation * self.ticks_per_max)

    def step(self, position, t):
        """Attempt steps from ``t`` until one is accepted (each rejected one rolled back, the
        step halved at least); returns the accepted step in ticks."""
        ticks_per_output = self.decimation * self.ticks_per_max
        while True:
            size = self.ticks_per_max >> self.level
            self.recording = (position + size) % ticks_per_output == 0
            self._save()
            err, F_held, x_before, F_before = self.attempt(t, size * self.tick)
            if err > 1.0 and self.level < self.levels:
                self.rejected += 1
                self._restore(t)
                proposal = size * self.tick * max(self.SHRINK_MIN, self.SAFETY * err ** -0.5)
                self.level = max(self.level + 1, self._level_for(proposal, position, self.level))
                continue
            self.forced += err > 1.0
            self.accepted += 1
            self.residual += abs(self._energy_defect(x_before, F_before, F_held))
            self.F_held = F_held
            e = max(err, 1e-10)
            factor = self.SAFETY * e ** -(self.K_I + self.K_P) * self.err_prev ** self.K_P
            factor = min(self.GROW_MAX, max(self.SHRINK_MIN, factor))
            self.err_prev = e
            self.level = self._level_for(size * self.tick * factor, position + size, self.level)
            return size

    def close(self):
        self._free_states()
        self.H = self.H_max

    def run_metadata(self):
        return {"tolerance": self.tolerance, "communication_steps": self.accepted,
                "rejected_steps": self.rejected, "forced_steps": self.forced,
                "smallest_step": self.tick}

    def _free_states(self):
        states = self._states
        if states is None:
            return
        self._states = None
        for inst, state in zip((self.system.truck, self.system.pneumatics), states):
            # After fmi2Fatal only fmi2FreeInstance is allowed (the instance's owner calls it).
            if state is not None and not inst.fatal:
                try:
                    inst.free_state(state)
                except FMUError:
                    pass  # a failed instance is freed as a whole by its owner
