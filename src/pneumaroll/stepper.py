"""Fixed-step integration of a pneumatic network over communication steps.

This is what the pneumatic FMU runs: deterministic, any step size, state fully inspectable
(for FMU get/set/serialize).  Over a step of length ``H`` the inputs are the compressions
``x_k`` and rates ``v_k`` at its start; inside the step the compressions move as
``x_k + v_k (t - t_k)`` (the rate is exactly what the truck sends for that).  The step is cut
into ``ceil(H / max_substep)`` equal RK4 sub-steps.

Stiffness: junction pressures are algebraic (see :mod:`pneumaroll.network`), so the only
dynamics left are airspring masses (time constants of 20 ms and more) and the optional valve
lag; RK4 at 1 ms is well inside its stability limit for them.

Transport delay (``transport_delay=True``): a delayed hose's departures leave their node at
once and are kept as packets (air in transit) that arrive ``L / c`` later, rounded to the
sub-step grid; the packets are part of the state.
"""
from __future__ import annotations

import math
from collections import deque

from .layout import CORNERS


class PhysicsError(ValueError):
    """A state or input left the model's domain; the message names the variable and value."""


class PneumaticStepper:
    """Integrator of one :class:`~pneumaroll.network.PneumaticNetwork`.

    Attributes
    ----------
    t : float
        Time of the current state [s].
    y : list of float
        Network state (see ``network.state_names``).
    transit : dict
        For each delayed hose index, a deque of ``[arrival_time, mass_to_b, mass_to_a]``.
    """

    def __init__(self, network, t0=0.0):
        self.network = network
        self.max_substep = network.params.max_substep
        self.reset(t0)

    def reset(self, t0=0.0):
        self.t = float(t0)
        self.y = self.network.initial_state()
        self.transit = {k: deque() for k in self.network.delayed_hoses}

    # -------------------------------------------------------------------- checks
    def check_inputs(self, x, v):
        """Raise :class:`PhysicsError` for a non-finite input or a compression outside the
        airspring's stroke (area or volume not positive)."""
        for name, values in (("x", x), ("v", v)):
            for corner, value in zip(CORNERS, values):
                if not math.isfinite(value):
                    raise PhysicsError(f"{name}_{corner} is not finite ({value!r})")
        for i, corner in enumerate(CORNERS):
            spring = self.network.springs[i]
            if not spring.stroke_ok(x[i]):
                raise PhysicsError(f"x_{corner} = {x[i]!r} m is outside the airspring's stroke "
                                   f"(area {spring.area(x[i]):.4g} m2, volume {spring.volume(x[i]):.4g} m3)")

    def check_state(self):
        for name, value in zip(self.network.state_names, self.y):
            if not math.isfinite(value):
                raise PhysicsError(f"state {name} is not finite ({value!r})")
        for name, value in zip(self.network.cap_names, self.y):
            if value <= 0.0:
                raise PhysicsError(f"air mass m_{name} = {value!r} kg: pressure not positive")

    # ---------------------------------------------------------------------- step
    def step(self, H, x, v):
        """Advance the state by ``H`` with compressions ``x`` and rates ``v`` (ml, mr, rl, rr)
        given at the step's start.  Raises :class:`PhysicsError` on a bad input or state."""
        if not (H > 0.0 and math.isfinite(H)):
            raise PhysicsError(f"step size {H!r} must be positive and finite")
        x_end = [xi + vi * H for xi, vi in zip(x, v)]
        self.check_inputs(x, v)
        self.check_inputs(x_end, v)
        n = max(1, math.ceil(H / self.max_substep - 1e-9))
        h = H / n
        t0 = self.t
        for i in range(n):
            self._substep(t0 + i * h, h, x, v, i * h)
        self.t = t0 + H
        self.check_state()

    def _substep(self, t, h, x0, v, s0):
        net = self.network
        y = self.y
        arrivals = self._pop_arrivals(t, h) if self.transit else None

        def at(s):
            return [xi + vi * s for xi, vi in zip(x0, v)]

        k1, e1 = net.derivatives(y, at(s0), arrivals)
        y2 = [a + 0.5 * h * b for a, b in zip(y, k1)]
        k2, e2 = net.derivatives(y2, at(s0 + 0.5 * h), arrivals)
        y3 = [a + 0.5 * h * b for a, b in zip(y, k2)]
        k3, e3 = net.derivatives(y3, at(s0 + 0.5 * h), arrivals)
        y4 = [a + h * b for a, b in zip(y, k3)]
        k4, e4 = net.derivatives(y4, at(s0 + h), arrivals)
        w = h / 6.0
        self.y = [a + w * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
                  for a, b1, b2, b3, b4 in zip(y, k1, k2, k3, k4)]
        for k, queue in self.transit.items():
            # The same RK4 weights as the node masses, so what left equals what is in transit.
            da = [e["departures"][k] for e in (e1, e2, e3, e4)]
            from_a = w * (da[0][0] + 2.0 * da[1][0] + 2.0 * da[2][0] + da[3][0])
            from_b = w * (da[0][1] + 2.0 * da[1][1] + 2.0 * da[2][1] + da[3][1])
            if from_a or from_b:
                queue.append([t + 0.5 * h + net.hoses[k].delay, from_a, from_b])

    def _pop_arrivals(self, t, h):
        """Inflow per capacitive node over the sub-step ``[t, t+h)`` from packets due then."""
        net = self.network
        arrivals = [0.0] * net.n_cap
        horizon = t + h * (1.0 - 1e-9)
        for k, queue in self.transit.items():
            (_, ia), (_, ib) = net._hose_ends[k]
            while queue and queue[0][0] < horizon:
                _, to_b, to_a = queue.popleft()
                arrivals[ib] += to_b / h
                arrivals[ia] += to_a / h
        return arrivals

    # ------------------------------------------------------------------- outputs
    def mass_in_transit(self):
        return math.fsum(p[1] + p[2] for q in self.transit.values() for p in q)

    def total_air_mass(self):
        """Air in the nodes plus air in transit [kg]."""
        return self.network.total_air_mass(self.y) + self.mass_in_transit()

    # ---------------------------------------------------------------------- state
    def get_state(self):
        """A plain, JSON-serialisable snapshot of everything that evolves."""
        return {"t": self.t, "y": list(self.y),
                "transit": {str(k): [list(p) for p in q] for k, q in self.transit.items()}}

    def set_state(self, state):
        self.t = float(state["t"])
        y = [float(v) for v in state["y"]]
        if len(y) != self.network.n_state:
            raise PhysicsError(f"state has {len(y)} values, the network needs {self.network.n_state}")
        self.y = y
        self.transit = {k: deque([list(p) for p in state["transit"].get(str(k), [])])
                        for k in self.network.delayed_hoses}
