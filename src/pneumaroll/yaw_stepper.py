"""The yaw plane over communication steps: an exact zero-order hold per step
(:class:`~pneumaroll.stepping.Stepper`; docs/model.md section 10).

The speed, the steer angle and the cornering stiffnesses (from the tire loads, and past
friction from the slip at the step's start) are held over a step, so the step is
``[x; delta] <- expm([[A, B], [0, 0]] H) [x; delta]``, cached while the speed, the
stiffnesses and ``H`` stay the same (a steady run at constant loads computes it once).
The input vector is :data:`~pneumaroll.yaw_plane.INPUT_NAMES`' order, the outputs
:data:`~pneumaroll.yaw_plane.OUTPUT_NAMES`'.
"""
from __future__ import annotations

import math

import numpy as np

from .errors import PhysicsError
from .linalg import expm
from .yaw_plane import AXLES, INPUT_LIMITS, LOAD_CORNERS, YawPlaneModel

MAX_STATE_MAGNITUDE = 1e7
"""A restored state's velocities [m/s], rates [rad/s], angle [rad] and forces [N] are at most
this in magnitude (the forces reach 1e6 N at most)."""


FORCE_SCALE = 1.0e5
"""The unit [N] the axle forces are exponentiated in: an axle's cornering stiffness times a
slip of a few degrees, so every state is of order one."""


class YawPlaneStepper:
    """Integrator of one :class:`~pneumaroll.yaw_plane.YawPlaneModel`."""

    output_levels = ()

    def __init__(self, params, t0=0.0):
        self.model = YawPlaneModel(params)
        self.t = float(t0)
        self.state = self.model.initial_state()
        self._cached = (None, None)  # ((H, u, stiffnesses), (Phi, Gamma))

    # -- inputs --------------------------------------------------------------------------
    @staticmethod
    def check_inputs(u):
        """Raise :class:`PhysicsError` naming the first input outside the model's domain."""
        steer, speed, loads = u[0], u[1], u[2:]
        low, high = INPUT_LIMITS["speed"]
        if not (math.isfinite(speed) and low <= speed <= high):
            raise PhysicsError(f"speed = {speed!r} m/s is outside [{low:g}, {high:g}] m/s: the "
                               "single-track model's slip angles divide by the forward speed")
        if not (math.isfinite(steer) and abs(steer) <= INPUT_LIMITS["steer"]):
            raise PhysicsError(f"steer = {steer!r} rad is beyond +-{INPUT_LIMITS['steer']:g} rad "
                               "(the model's small angles)")
        for corner, load in zip(LOAD_CORNERS, loads):
            if not (math.isfinite(load) and 0.0 <= load <= INPUT_LIMITS["load"]):
                raise PhysicsError(f"F_tire_{corner} = {load!r} N is not a tire load in "
                                   f"[0, {INPUT_LIMITS['load']:g}] N")

    def _slips(self, u):
        alpha = self.model.slip_rows(u[1]) @ self.state
        alpha[0] -= u[0]
        return alpha

    def _transition(self, H, speed, stiffness):
        key = (H, speed, tuple(stiffness))
        if self._cached[0] != key:
            A, B = self.model.matrices(speed, stiffness)
            n = self.model.n_state
            M = np.zeros((n + 1, n + 1))
            M[:n, :n], M[:n, n] = A, B
            # The exponential is accurate relative to the matrix's norm: with the forces in N
            # beside velocities in m/s that norm is the force rows', and the motion's entries
            # lose digits.  The forces are therefore exponentiated in units of FORCE_SCALE
            # (a similarity transform, exact: expm(S^-1 M S) = S^-1 expm(M) S).
            scale = np.ones(n + 1)
            scale[self.model.n_motion:n] = FORCE_SCALE
            E = expm(M * H * np.outer(1.0 / scale, scale)) * np.outer(scale, 1.0 / scale)
            self._cached = (key, (E[:n, :n], E[:n, n]))
        return self._cached[1]

    # -- Stepper -------------------------------------------------------------------------
    def advance(self, H, u, derivatives=None):
        """One exact step of ``H`` with the inputs ``u`` held (input derivatives are not
        used: the interface gives every input order 0).  Returns None (outputs on demand)."""
        self.check_inputs(u)
        stiffness = self.model.stiffness(u[2:], self._slips(u))
        Phi, Gamma = self._transition(H, u[1], stiffness)
        new = Phi @ self.state + Gamma * u[0]
        if not np.all(np.isfinite(new)):
            raise PhysicsError("yaw-plane state is no longer finite")
        self.state = new
        self.t += H
        return None

    def inputs_after(self, H, u, derivatives):
        return list(u)

    def outputs(self, u, count=None):
        """The outputs at the current state and inputs ``u`` (:data:`OUTPUT_NAMES`)."""
        self.check_inputs(u)
        m, x = self.model, self.state
        slips = dict(zip(m.axles, self._slips(u)))
        forces = {axle: x[m.force_index(axle)] for axle in m.axles}
        stiffness = dict(zip(m.axles, m.stiffness(u[2:], list(slips.values()))))
        per_axle = lambda values: [float(values.get(axle, 0.0)) for axle in AXLES]  # noqa: E731
        return ([float(v) for v in motion_outputs(m, x, u[1])]
                + per_axle(slips) + per_axle(forces) + per_axle(stiffness))

    def get_state(self):
        return self.state.tolist()

    def check_restorable(self, state):
        for i, value in enumerate(state):
            if (isinstance(value, bool) or not isinstance(value, (int, float))
                    or not (math.isfinite(value) and abs(value) <= MAX_STATE_MAGNITUDE)):
                raise PhysicsError(f"yaw-plane state value {i} is {value!r}: not finite or "
                                   f"beyond {MAX_STATE_MAGNITUDE:g}")

    def set_state(self, state):
        values = [float(v) for v in state]
        if len(values) != self.model.n_state:
            raise PhysicsError(f"yaw-plane state has {len(values)} values, needs "
                               f"{self.model.n_state}")
        self.check_restorable(values)
        self.state = np.array(values)

    def snapshot(self):
        return self.state  # a step replaces the array, never writes into it

    def restore(self, snapshot):
        self.state = snapshot


def motion_outputs(model, x, speed):
    """The first seven outputs (:data:`~pneumaroll.yaw_plane.OUTPUT_NAMES`: the units'
    lateral accelerations, yaw rates, the articulation and the side slips) at state ``x`` and
    speed ``speed``; linear in ``x``, so the native FMU's C is traced from it."""
    dv, dr, dr_t = model.accelerations(x, speed)
    g = model.geometry
    trailer = model.params.trailer
    r, r_t = x[1], (x[3] if trailer else 0.0)
    theta = x[2] if trailer else 0.0
    # The trailer's lateral velocity at its CG, through the hitch (docs/model.md 10.2).
    v_t = x[0] - g.hitch * r + speed * theta - g.kingpin_to_cg * r_t if trailer else 0.0
    dv_t = (dv - g.hitch * dr + speed * (r - r_t) - g.kingpin_to_cg * dr_t) if trailer else 0.0
    a_y = dv + speed * r
    a_y_t = dv_t + speed * r_t if trailer else 0.0
    return [a_y, a_y_t, r, r_t, theta, x[0] / speed, v_t / speed]
