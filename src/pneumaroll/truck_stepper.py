"""Fixed-step integration of the truck over communication steps (exact zero-order hold).

The truck is linear given its inputs, so a step of length ``H`` with the inputs held is the
exact map ``s <- Phi s + Gamma u`` (:meth:`~pneumaroll.truck.TruckModel.discretise`).  Both it
and the outputs are one matrix-vector product each over the augmented vector
``w = [state, u, 1]`` (:func:`~pneumaroll.truck.augmented_step_matrix`,
:func:`~pneumaroll.truck.augmented_output_matrix`); ``ndarray.dot`` is about twice as fast as
``@`` on arrays this small (no ufunc machinery).  Implements
:class:`~pneumaroll.stepping.Stepper`; the input vector is
``[F_ml, F_mr, F_rl, F_rr, a_y, z_r_fl, ..., z_r_rr]`` (:func:`pneumaroll.interface.truck_interface`).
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

    def __init__(self, params, t0=0.0):
        self.model = truck.TruckModel(params)
        self.t = float(t0)
        self.state = self.model.initial_state()
        self._step_matrix = (None, None)  # (H, M): truck.augmented_step_matrix, cached per H
        self._C = truck.augmented_output_matrix(self.model)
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
        M, C = self._step_matrix_for(H), self._C
        w = self._w
        w[self._n:-1] = [F[0] - F0, F[1] - F0, F[2] - F0, F[3] - F0, a, *zr]
        # dot returns a new array, so a snapshot of the old state stays valid.
        new = M.dot(w)
        w[:self._n] = new
        out = C.dot(w).tolist()
        # Every state component enters some output with a non-zero weight, so a state that
        # is no longer finite shows in their sum.
        if not math.isfinite(sum(out)):
            w[:self._n] = self.state
            raise PhysicsError("truck state is no longer finite")
        self.state = new
        self.t += H
        return out

    def outputs(self, u, count=None):
        C, w, n = self._C, self._w, self._n  # w[:n] is the state already
        # Only the road heights reach the outputs.  The force and a_y slots keep the values of
        # the last accepted step (always finite; their columns of C are zero): a force set to
        # inf since then must not turn the outputs into 0 * inf = NaN.
        zr = u[5:11]
        w[n + 5:-1] = zr
        if math.isfinite(sum(zr)):
            return C.dot(w).tolist()
        with np.errstate(invalid="ignore", over="ignore"):  # 0 * inf in the product: NaN out
            return C.dot(w).tolist()

    def get_state(self):
        return self.state.tolist()

    def set_state(self, state):
        values = [float(v) for v in state]
        if len(values) != len(self.state):
            raise PhysicsError(f"truck state has {len(values)} values, needs {len(self.state)}")
        self.state = self.model.initial_state()
        self.state[:] = values
        self._w[:self._n] = self.state

    def snapshot(self):
        return self.state  # a step replaces the array, never writes into it

    def restore(self, snapshot):
        self.state = snapshot
        self._w[:self._n] = snapshot
