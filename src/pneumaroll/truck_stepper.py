"""Fixed-step integration of the truck over communication steps (exact zero-order hold).

The truck is linear given its inputs, so a step of length ``H`` with the inputs held is the
exact map ``s <- Phi s + Gamma u`` (:meth:`~pneumaroll.truck.TruckModel.discretise`).  Both it
and the outputs are one matrix-vector product each over the augmented vector
``w = [state, u, 1]`` (:func:`~pneumaroll.truck.augmented_step_matrix`,
:func:`~pneumaroll.truck.augmented_output_matrix`); ``ndarray.dot`` is about twice as fast as
``@`` on arrays this small (no ufunc machinery).  Implements
:class:`~pneumaroll.stepping.Stepper`; the input vector is
``[F_ml, F_mr, F_rl, F_rr, a_y, z_r_fl, ..., z_r_rr]`` (:func:`pneumaroll.interface.truck_interface`).

Wheel lift-off: the tires cannot pull (:func:`~pneumaroll.truck.mode_matrices`).  While every
wheel stays on the ground a step is the one product above, unchanged.  When a step would end
with a wheel's load below zero (or an airborne wheel's would-be load above zero), the step is
taken again as a piecewise-linear exact step: the instant the first wheel leaves (or meets) the
ground is located by bisection on the exact map of the current contact mode, and the rest of
the step continues in the new mode from there.  So the step stays exact in every mode and
the contact switches within ``EVENT_TOLERANCE`` of a step of its true instant.
"""
from __future__ import annotations

import math

import numpy as np

from . import truck
from .errors import PhysicsError


class TruckStepper:
    """Integrator of one :class:`~pneumaroll.truck.TruckModel`.

    Parameters
    ----------
    params : TruckParams
    t0 : float
        Start time [s].
    """

    output_levels = ()
    EVENT_TOLERANCE = 1e-9
    """Relative width [of the step] to which the instant of a lift-off or landing is located."""
    MAX_EVENTS = 64
    """Contact switches handled within one step; past them the step ends in the mode its end
    state gives (a wheel chattering on the ground faster than this)."""

    def __init__(self, params, t0=0.0):
        self.model = truck.TruckModel(params)
        self.t = float(t0)
        self.state = self.model.initial_state()
        self._step_matrix = (None, None)  # (H, M): truck.augmented_step_matrix, cached per H
        self._C_ground = truck.augmented_output_matrix(self.model)
        self._C = self._C_ground
        self._G = self._C_ground[truck.TIRE_LOADS]  # would-be tire loads, whatever the mode
        self._airborne = truck.ALL_ON_GROUND
        self._F0 = self.model.params.F0
        limits = self.model.INPUT_LIMITS
        self._limits = (limits["dF"], limits["a_y"], limits["z_r"])
        # w = [state, F - F0, a_y, z_r, 1], preallocated: a step is the one product M @ w and
        # the outputs the one product C @ w.  w[:n] always equals self.state (every path that
        # replaces the state writes it there too).
        self._n = truck.N_STATE
        self._w = np.zeros(truck.N_AUGMENTED)
        self._w[-1] = 1.0

    def _step_matrix_for(self, H):
        h, M = self._step_matrix
        if h != H:
            M = truck.augmented_step_matrix(self.model, H)
            self._step_matrix = (H, M)
        return M

    def _matrix(self, h, airborne):
        if not any(airborne):
            return self._step_matrix_for(h)
        return truck.mode_step_matrix(self.model, h, airborne)

    def _set_mode(self, airborne):
        airborne = tuple(bool(a) for a in airborne)
        if airborne != self._airborne:
            self._airborne = airborne
            self._C = truck.mode_output_matrix(self.model, airborne)

    def _mode_of(self, w):
        """The contact mode a state (in ``w``) is in: a wheel is off the ground while its
        would-be load is negative."""
        return tuple(g < 0.0 for g in self._G.dot(w))

    def advance(self, H, u):
        """One exact step of length ``H``; returns the outputs at the new state (they cost
        one more product, and a master reads them next)."""
        F, a, zr = u[0:4], u[4], u[5:11]
        F0 = self._F0
        lim_F, lim_a, lim_z = self._limits
        # Fast domain test: one C-level sum catches NaN and inf (min/max alone could skip a
        # NaN), then the limits; the model's own check names the offending input whenever
        # this one does not pass.
        if not (math.isfinite(sum(u)) and max(F) - F0 <= lim_F and F0 - min(F) <= lim_F
                and abs(a) <= lim_a and max(zr) <= lim_z and min(zr) >= -lim_z):
            self.model.check_inputs(self.model.inputs(F, a, zr))
        w = self._w
        w[self._n:-1] = [F[0] - F0, F[1] - F0, F[2] - F0, F[3] - F0, a, *zr]
        airborne = self._airborne
        # dot returns a new array, so a snapshot of the old state stays valid.
        new = self._matrix(H, airborne).dot(w)
        w[:self._n] = new
        out = self._C.dot(w).tolist()
        loads = out[15:21] if not any(airborne) else self._G.dot(w).tolist()
        if any((g < 0.0) != off for g, off in zip(loads, airborne)):
            w[:self._n] = self.state
            new = self._advance_with_contact_events(H)
            out = self._C.dot(w).tolist()
        # Every state component enters some output with a non-zero weight, so a state that
        # is no longer finite shows in their sum.
        if not math.isfinite(sum(out)):
            w[:self._n] = self.state
            raise PhysicsError("truck state is no longer finite")
        self.state = new
        self.t += H
        return out + truck.load_transfer_ratios(out[15:21])

    def _advance_with_contact_events(self, H):
        """The step as a sequence of exact steps between contact switches (``w`` holds the
        state at the step's start and the inputs); leaves the end state in ``w`` and the mode
        in ``self._airborne``, returns the end state."""
        w, n = self._w, self._n
        done = 0.0
        airborne = self._airborne
        for _ in range(self.MAX_EVENTS):
            rest = H - done
            start = w[:n].copy()
            new = self._matrix(rest, airborne).dot(w)
            w[:n] = new
            if self._mode_of(w) == airborne:
                return new
            # Bisect the first instant the mode differs from ``airborne`` in (0, rest].
            lo, hi, s_hi = 0.0, rest, new
            while hi - lo > self.EVENT_TOLERANCE * H:
                mid = 0.5 * (lo + hi)
                w[:n] = start
                s_mid = truck.mode_step_matrix(self.model, mid, airborne).dot(w)
                w[:n] = s_mid
                if self._mode_of(w) == airborne:
                    lo = mid
                else:
                    hi, s_hi = mid, s_mid
            w[:n] = s_hi
            done += hi
            airborne = self._mode_of(w)
            self._set_mode(airborne)
            if H - done <= self.EVENT_TOLERANCE * H:
                return s_hi
        # Still switching: finish the step in the mode the state has now.
        rest = H - done
        new = self._matrix(rest, airborne).dot(w)
        w[:n] = new
        self._set_mode(self._mode_of(w))
        return new

    def outputs(self, u, count=None):
        C, w, n = self._C, self._w, self._n  # w[:n] is the state already
        # Only the road heights reach the outputs.  The force and a_y slots keep the values of
        # the last accepted step (always finite; their columns of C are zero): a force set to
        # inf since then must not turn the outputs into 0 * inf = NaN.
        zr = u[5:11]
        w[n + 5:-1] = zr
        if math.isfinite(sum(zr)):
            out = C.dot(w).tolist()
        else:
            with np.errstate(invalid="ignore", over="ignore"):  # 0 * inf in the product: NaN out
                out = C.dot(w).tolist()
        if count is not None and count <= truck.N_LINEAR_OUTPUTS:
            return out
        return out + truck.load_transfer_ratios(out[15:21])

    def get_state(self):
        return self.state.tolist()

    def set_state(self, state):
        values = [float(v) for v in state]
        if len(values) != len(self.state):
            raise PhysicsError(f"truck state has {len(values)} values, needs {len(self.state)}")
        self.state = self.model.initial_state()
        self.state[:] = values
        self._w[:self._n] = self.state
        self._set_mode(self._mode_of(self._w))

    def snapshot(self):
        # A step replaces the state array, never writes into it; the contact mode goes along.
        return self.state, self._airborne

    def restore(self, snapshot):
        self.state, airborne = snapshot
        self._w[:self._n] = self.state
        self._set_mode(airborne)
