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

from .errors import PneumarollError
from .layout import CORNERS
from .network import outputs


def _safe_stroke(spring):
    """``(-r, r)``: compressions where area and volume of ``spring`` are certainly positive.

    For ``|x| <= r <= 1`` with ``r (1 + |k|) <= V / (2 A0)`` and ``|k| r <= 1/2`` the volume
    stays above half of its design value and the area above half of ``A0``, far from the
    boundary where round-off could matter; outside, :meth:`Airspring.stroke_ok` decides.
    """
    k = abs(spring.k_area)
    r = min(1.0, 0.5 * (spring.V0 + spring.dead_volume) / (spring.A0 * (1.0 + k)))
    if k > 0.0:
        r = min(r, 0.5 / k)
    return (-r, r) if r > 0.0 else (0.0, 0.0)


class PhysicsError(PneumarollError, ValueError):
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
    p_junction, dp_junction : list of float
        Junction pressures at the start of the last sub-step and their change over it [Pa]
        (0 before the first step): the junction solves of the next sub-step start from their
        linear extrapolation.  Part of the state (:meth:`get_state`) so that a restored run
        continues bit for bit; the guess changes results only within the solver's tolerance
        (``pneumaroll.network.JUNCTION_RTOL``).
    """

    def __init__(self, network, t0=0.0):
        self.network = network
        self.max_substep = network.params.max_substep
        # Compressions strictly inside every spring's stroke: inputs there skip the exact
        # (slower) per-spring check; anything else gets it (see check_inputs).
        self._safe_stroke = [_safe_stroke(s) for s in network.springs]
        self._common_stroke = (max(lo for lo, _ in self._safe_stroke),
                               min(hi for _, hi in self._safe_stroke))
        self.reset(t0)

    def reset(self, t0=0.0):
        self.t = float(t0)
        self.y = self.network.initial_state()
        self.transit = {k: deque() for k in self.network.delayed_hoses}
        self.p_junction = [0.0] * len(self.network.junction_names)  # 0: no guess yet
        self.dp_junction = [0.0] * len(self.network.junction_names)

    # -------------------------------------------------------------------- checks
    def _surely_valid(self, x, v, H=0.0):
        """True when ``x`` and ``x + v H`` are finite and inside every spring's safe stroke, in
        a few C-level calls (finite inputs of physical size give a finite sum; the bounds of
        the end compressions follow from min and max, rounding being monotonic)."""
        lo, hi = self._common_stroke
        x_lo, x_hi = min(x), max(x)
        return (math.isfinite(sum(x) + sum(v)) and lo < x_lo and x_hi < hi
                and lo < x_lo + H * min(v) and x_hi + H * max(v) < hi)

    def check_inputs(self, x, v):
        """Raise :class:`PhysicsError` for a non-finite input or a compression outside the
        airspring's stroke (area or volume not positive)."""
        if self._surely_valid(x, v):
            return
        if not math.isfinite(sum(x) + sum(v)):
            for name, values in (("x", x), ("v", v)):
                for corner, value in zip(CORNERS, values):
                    if not math.isfinite(value):
                        raise PhysicsError(f"{name}_{corner} is not finite ({value!r})")
        for i, corner in enumerate(CORNERS):
            lo, hi = self._safe_stroke[i]
            if lo < x[i] < hi:
                continue
            spring = self.network.springs[i]
            if not spring.stroke_ok(x[i]):
                raise PhysicsError(f"x_{corner} = {x[i]!r} m is outside the airspring's stroke "
                                   f"(area {spring.area(x[i]):.4g} m2, volume {spring.volume(x[i]):.4g} m3)")

    def check_state(self):
        y = self.y
        n_cap = self.network.n_cap
        if math.isfinite(sum(y)) and min(y[:n_cap]) > 0.0:
            return  # the usual case, in two C-level calls
        if not math.isfinite(sum(y)):
            for name, value in zip(self.network.state_names, y):
                if not math.isfinite(value):
                    raise PhysicsError(f"state {name} is not finite ({value!r})")
        for i in range(n_cap):
            if not y[i] > 0.0:
                raise PhysicsError(f"air mass m_{self.network.cap_names[i]} = {y[i]!r} kg: "
                                   "pressure not positive")

    # ---------------------------------------------------------------------- step
    def step(self, H, x, v):
        """Advance the state by ``H`` with compressions ``x`` and rates ``v`` (ml, mr, rl, rr)
        given at the step's start.  Raises :class:`PhysicsError` on a bad input or state (the
        state is then left as it was before the step; so it is after a math error of a state
        gone wild, which is re-raised)."""
        if not (H > 0.0 and math.isfinite(H)):
            raise PhysicsError(f"step size {H!r} must be positive and finite")
        # The compressions move from x to x + v H; unless both ends are surely valid, each end
        # is checked exactly.
        if not self._surely_valid(x, v, H):
            self.check_inputs(x, v)
            self.check_inputs([xi + vi * H for xi, vi in zip(x, v)], v)
        n = max(1, math.ceil(H / self.max_substep - 1e-9))
        t0 = self.t
        before = self.y, list(self.p_junction), list(self.dp_junction)
        try:
            h = H / n
            for i in range(n):
                self._substep(t0 + i * h, h, x, v, i * h)
            self.check_state()
        except (ValueError, ArithmeticError):
            # Without transport delay this undoes the step completely; with it the caller's
            # snapshot (the FMU keeps one) also restores the packets in transit.
            self.y, self.p_junction, self.dp_junction = before
            raise
        except TypeError as exc:
            # A negative base to the polytropic power gives a complex number, not an error;
            # the first comparison with it raises this.  Guarded here, off the hot path.
            if "complex" not in str(exc):
                raise
            self.y, self.p_junction, self.dp_junction = before
            raise PhysicsError(
                f"a sub-step of {H / n:.3g} s drove an air mass or volume negative (the "
                "polytropic pressure became complex): the state left the model's domain within "
                "the step (a network too stiff for the sub-step, or a spring at the end of its "
                "volume); check the parameters or lower pneumatics.max_substep") from None
        self.t = t0 + H

    # ------------------------------------------------------------ Stepper protocol
    output_levels = (4, 12)
    """The forces need four pressures; pressures and masses no junction solve."""

    def advance(self, H, u):
        """:meth:`step` with the input vector ``u = [x_ml..x_rr, v_ml..v_rr]``."""
        self.step(H, u[0:4], u[4:8])

    def outputs(self, u, count=None):
        """The outputs of :func:`pneumaroll.network.outputs` at the current state and the
        inputs ``u``, bit for bit, whoever reads them how often: the junction solves of the
        valve flows start from the extrapolated junction pressures, which are part of the
        state (a cold start costs the balanced layout about five times as much).  ``count``
        <= 4 gives the forces alone, <= 12 no valve flows (NaN)."""
        x, v = u[0:4], u[4:8]
        self.check_inputs(x, v)
        if count is not None and count <= 4:
            return self.network.forces(self.y, x)
        full = count is None or count > 12
        return outputs(self.network, self.y, x, full=full,
                       guess=self.junction_guess() if full else None,
                       mass_in_transit=self.mass_in_transit() if self.transit else 0.0)

    def snapshot(self):
        # step() undoes a failed step itself; only air in transit (transport delay) is
        # mutated in place and needs a copy.
        return self.get_state() if self.transit else None

    def restore(self, snapshot):
        if snapshot is not None:
            self.set_state(snapshot)

    def _substep(self, t, h, x0, v, s0):
        """One classical RK4 sub-step of length ``h`` starting ``s0`` into the step, by the
        network's generated kernel (:attr:`PneumaticNetwork.substep`); the packets of air that
        left a delayed hose join its transit queue."""
        net = self.network
        arrivals = self._pop_arrivals(t, h) if self.transit else None
        self.y, departures = net.substep(self.y, x0, v, s0, h, arrivals,
                                         self.p_junction, self.dp_junction)
        if departures is not None:
            for k, (from_a, from_b) in zip(net.delayed_hoses, departures):
                if from_a or from_b:
                    self.transit[k].append([t + 0.5 * h + net.hoses[k].delay, from_a, from_b])

    def _pop_arrivals(self, t, h):
        """Inflow per capacitive node over the sub-step ``[t, t+h)`` from packets due then."""
        net = self.network
        arrivals = [0.0] * net.n_cap
        horizon = t + h * (1.0 - 1e-9)
        for k, queue in self.transit.items():
            hose = net.plan.hoses[k]
            ia, ib = hose.a.index, hose.b.index
            while queue and queue[0][0] < horizon:
                _, to_b, to_a = queue.popleft()
                arrivals[ib] += to_b / h
                arrivals[ia] += to_a / h
        return arrivals

    # ------------------------------------------------------------------- outputs
    def junction_guess(self):
        """The junction pressures extrapolated to the present (the start of the next sub-step's
        solves), or ``None`` before the first step: a warm start for evaluating the outputs at
        this state, a function of the state alone (see :meth:`get_state`)."""
        if not self.p_junction or min(self.p_junction) <= 0.0:
            return None
        return [p + dp for p, dp in zip(self.p_junction, self.dp_junction)]

    def mass_in_transit(self):
        return math.fsum(p[1] + p[2] for q in self.transit.values() for p in q)

    def total_air_mass(self):
        """Air in the nodes plus air in transit [kg]."""
        return self.network.total_air_mass(self.y) + self.mass_in_transit()

    # ---------------------------------------------------------------------- state
    def get_state(self):
        """A plain, JSON-serialisable snapshot of everything that evolves."""
        return {"t": self.t, "y": list(self.y), "p_junction": list(self.p_junction),
                "dp_junction": list(self.dp_junction),
                "transit": {str(k): [list(p) for p in q] for k, q in self.transit.items()}}

    def set_state(self, state):
        self.t = float(state["t"])
        y = [float(v) for v in state["y"]]
        if len(y) != self.network.n_state:
            raise PhysicsError(f"state has {len(y)} values, the network needs {self.network.n_state}")
        self.y = y
        nj = len(self.network.junction_names)
        # States saved without junction guesses (older builds) start the solves afresh.
        self.p_junction = [float(v) for v in state.get("p_junction", [0.0] * nj)]
        self.dp_junction = [float(v) for v in state.get("dp_junction", [0.0] * nj)]
        if len(self.p_junction) != nj or len(self.dp_junction) != nj:
            raise PhysicsError(f"state has {len(self.p_junction)} junction pressures, the "
                               f"network has {nj} junctions")
        self.transit = {k: deque([list(p) for p in state["transit"].get(str(k), [])])
                        for k in self.network.delayed_hoses}
