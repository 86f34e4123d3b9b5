"""Fixed-step integration of a pneumatic network over communication steps.

This is what the pneumatic FMU runs: deterministic, any step size, state fully inspectable
(for FMU get/set/serialize).  Over a step of length ``H`` the inputs are the compressions
``x_k`` and rates ``v_k`` at its start; inside the step the compressions move as
``x_k + v_k (t - t_k)`` (the rate is exactly what the truck sends for that).  The step is cut
into ``ceil(H / max_substep)`` equal RK4 sub-steps, or, with ``substep_tolerance > 0``, into
sub-steps chosen by step doubling (see :meth:`PneumaticStepper.step`).  Given the compressions'
second derivatives ``a_k`` too (a host's input derivatives), the springs move along the
quadratic path ``x_k + v_k s + a_k s^2 / 2`` instead, which takes the local error of the
straight path (``x'' H^3 / 6`` in the work done) out of the coupling.

Stiffness: junction pressures are algebraic (see :mod:`pneumaroll.network`), so the only
dynamics left are airspring masses (time constants of 20 ms and more) and the optional valve
lag; RK4 at 1 ms is well inside its stability limit for them.

Transport delay (``transport_delay=True``, or a layout hose's own ``delay``): a delayed hose's
departures leave their node at once and are kept as packets (air in transit) that arrive
``L / c`` (or the hose's own delay) later, rounded to the sub-step grid; the packets are part
of the state.
"""
from __future__ import annotations

import math
from collections import deque

from .errors import PhysicsError
from .kernel_c import compilable
from .kernel_native import kernel_choice, native_kernel
from .time_constants import SHORTEST_CAPPED_SUBSTEP, stable_substep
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


MIN_SUBSTEP = 1e-6
"""Shortest sub-step the error control takes [s] (the lower limit of ``max_substep``): a
sub-step this short is accepted whatever its error estimate, so that a step always ends."""

SUBSTEP_COUNT_SLACK = 1e-9
"""A step of ``H`` takes ``ceil(H / max_substep - SUBSTEP_COUNT_SLACK)`` fixed sub-steps: a
ratio a rounding above a whole number takes that whole number."""

NO_ACCELERATION = (0.0, 0.0, 0.0, 0.0)
"""The compressions' second derivatives of a straight path (the default): the kernel then
computes ``x + v s + 0.0`` exactly as the straight path ``x + v s``."""

_SAFETY, _LEAST_FACTOR, _MOST_FACTOR = 0.9, 0.2, 5.0
"""Step-size controller: next sub-step ``h * clip(0.9 (tol / err)^(1/5), 0.2, 5)``."""

_CONTROL_EXPONENT = 0.2
"""The controller's power of ``tol / err``: 1 / (RK4's order + 1)."""

_DOUBLING_ERROR_DIVISOR = 15.0
"""Step doubling's error estimate of RK4: the two half sub-steps' difference from the full
one over ``2^4 - 1``."""

LAST_SUBSTEP_SLACK = 1e-9
"""A sub-step within this fraction of the rest of the step ends it (the last one covers
the rest exactly)."""

ARRIVAL_SLACK = 1e-9
"""A packet in transit arrives in the sub-step ``[t, t + h)`` when due before
``t + h (1 - ARRIVAL_SLACK)`` (its arrival time rounded to the sub-step grid)."""


def _error_scales(network, y0):
    """Per state, the magnitude its local error is measured against: a node's static air
    mass, the total static air mass for the tank and vent counters, the valve's travel to
    full opening for a spool position, the initial temperature for a potential temperature
    (the heat model)."""
    n_cap = network.n_cap
    total = math.fsum(y0[:n_cap])
    scales = list(y0[:n_cap])
    if network.has_lag:
        scales += [vm.dead_band + vm.x_ramp for vm in network.valve_models]
    if network.plan.has_heat:
        scales += [network.T0] * 4
    scales += [total, total]
    return [1.0 / s for s in scales]


def _holds_complex(tb):
    """Whether a frame of traceback ``tb`` holds a complex number in a local variable."""
    while tb is not None:
        if any(isinstance(v, complex) for v in tb.tb_frame.f_locals.values()):
            return True
        tb = tb.tb_next
    return False


def _left_domain(exc, substep):
    """The :class:`PhysicsError` that an exception raised inside a step stands for when the
    state left the model's domain (``exc`` itself if it is one), or None for any other
    exception, which is a bug and is raised as it is."""
    if isinstance(exc, PhysicsError):
        return exc
    if isinstance(exc, (OverflowError, ZeroDivisionError, FloatingPointError)):
        return PhysicsError(f"a sub-step of {substep:.3g} s overflowed or divided by zero "
                            f"({exc}): the state left the model's domain within the step; "
                            "check the parameters or lower pneumatics.max_substep")
    # A negative base to the polytropic power gives a complex number, not an error: the first
    # comparison with it raises a TypeError.  Told apart by the complex value in the frames the
    # error passed through (not by the message's wording), off the hot path.
    if ((isinstance(exc, TypeError) and _holds_complex(exc.__traceback__))
            or (isinstance(exc, ValueError) and str(exc) == "math domain error")):
        return PhysicsError(_NEGATIVE_AIR.format(substep=substep))
    return None


MAX_MASS_RATIO = 10.0
"""A restored node's air mass is at most this many times its static mass: the tank, the only
source, holds about 1.6 times the static pressure, and compression changes volume, not mass."""

_NEGATIVE_AIR = (
    "a sub-step of {substep:.3g} s drove an air mass or volume negative (the "
    "polytropic pressure became complex or undefined): the state left the model's "
    "domain within the step (a network too stiff for the sub-step, or a spring at the "
    "end of its volume); check the parameters or lower pneumatics.max_substep")


class PneumaticStepper:
    """Integrator of one :class:`~pneumaroll.network.PneumaticNetwork`.

    Parameters
    ----------
    network : PneumaticNetwork
    t0 : float
        Start time [s].
    kernel : {"c", "python"}, optional
        The sub-step kernel: ``"c"`` (the default unless ``PNEUMAROLL_KERNEL`` says
        otherwise) runs the plan's compiled kernel, all fixed sub-steps of a step in one call
        (:mod:`pneumaroll.kernel_native`; a plan that calls back into Python, radially
        compliant airsprings, runs the Python one); ``"python"`` the generated Python kernel,
        the reference the compiled one is checked against (same results to the last bits on
        the platforms tested).

    Attributes
    ----------
    t : float
        Time of the current state [s].
    y : list of float
        Network state (see ``network.state_names``).
    transit : dict
        For each delayed hose index, a deque of ``[arrival_time, mass_to_b, mass_to_a]``.
    substeps_taken : int
        RK4 sub-steps (kernel calls, those of rejected trials included) since construction: a
        cost counter for studies, not part of the state.
    h_next : float
        Sub-step the error control tries first in the next step [s] (0: none yet; only with
        ``substep_tolerance > 0``).  Part of the state.
    p_junction, dp_junction : list of float
        Junction pressures at the start of the last sub-step and their change over it [Pa]
        (0 before the first step): the junction solves of the next sub-step start from their
        linear extrapolation.  Part of the state (:meth:`get_state`) so that a restored run
        continues bit for bit; the guess changes results only within the solver's tolerance
        (``pneumaroll.network.JUNCTION_RTOL``).
    """

    def __init__(self, network, t0=0.0, kernel=None):
        self.network = network
        self.kernel = kernel_choice(kernel)
        self._bind_kernel()
        self.substep_tolerance = network.params.substep_tolerance
        # Fixed sub-steps are never longer than RK4's stability allows for this network's
        # fastest mode (pneumaroll.time_constants), whatever max_substep says; controlled ones
        # need no cap (a growing mode shows in their error estimate, which cuts the sub-step).
        self.stable_substep = stable_substep(network)
        self.max_substep = network.params.max_substep
        if not self.substep_tolerance and self.stable_substep >= SHORTEST_CAPPED_SUBSTEP:
            self.max_substep = min(self.max_substep, self.stable_substep)
        self.substeps_taken = 0
        # Compressions strictly inside every spring's stroke: inputs there skip the exact
        # (slower) per-spring check; anything else gets it (see check_inputs).
        self._safe_stroke = [_safe_stroke(s) for s in network.springs]
        self._common_stroke = (max(lo for lo, _ in self._safe_stroke),
                               min(hi for _, hi in self._safe_stroke))
        self.reset(t0)

    def _bind_kernel(self):
        """The sub-step kernel: the compiled one (:mod:`pneumaroll.kernel_native`) where the
        plan has one and :attr:`kernel` is ``"c"``, else the generated Python one."""
        net = self.network
        self._native = None
        if self.kernel == "c" and compilable(net.plan):
            self._native = native_kernel(net.plan, net.kernel_constants())
        self._substep_kernel = net.substep if self._native is None else self._native.substep

    def __getstate__(self):
        state = dict(self.__dict__)
        state.pop("_native", None)  # a loaded library does not pickle; bound again on load
        state.pop("_substep_kernel", None)
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        self._bind_kernel()

    def reset(self, t0=0.0):
        self.t = float(t0)
        self.y = self.network.initial_state()
        self._inv_scale = _error_scales(self.network, self.y)
        self.h_next = 0.0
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

    def first_event(self, H, u):
        """The time from the current state to the first valve opening or closing within the
        next ``H`` along the inputs ``u`` (:meth:`PneumaticNetwork.valve_crossing`, each
        valve's own dead band and sensed airsprings), or None; None with a valve lag (the
        spool follows the arm through a state of its own: no instant is known beforehand)."""
        if self.network.has_lag:
            return None
        return self.network.valve_crossing(u[0:4], u[4:8], H)

    def beyond_stroke(self, x):
        """``(corner, end, limit)`` of each airspring whose compression ``x`` is past its
        stroke (``stroke_jounce`` / ``stroke_rebound``, both positive [m]), where the end stop
        takes the load (its force law is assumed, docs/model.md 2.1)."""
        params = self.network.params
        if -params.stroke_rebound <= min(x) and max(x) <= params.stroke_jounce:
            return ()  # the usual case, in two C-level calls
        found = []
        for corner, xi in zip(CORNERS, x):
            if xi > params.stroke_jounce:
                found.append((corner, "jounce", params.stroke_jounce))
            elif xi < -params.stroke_rebound:
                found.append((corner, "rebound", params.stroke_rebound))
        return found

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

    def _check_compiled_state(self, substep):
        """:meth:`check_state` after the compiled kernel, which meets a negative air mass or
        volume with NaN or a finite wrong value where the Python kernel raises: the same
        domain exit is reported in the same words."""
        try:
            self.check_state()
        except PhysicsError as exc:
            raise PhysicsError(_NEGATIVE_AIR.format(substep=substep) + f" ({exc})") from None

    # ---------------------------------------------------------------------- step
    def step(self, H, x, v, acc=None):
        """Advance the state by ``H`` with compressions ``x`` and rates ``v`` (ml, mr, rl, rr)
        given at the step's start, the springs moving along ``x + v s + acc s^2 / 2``
        (``acc``: the compressions' second derivatives [m/s^2]; ``None`` or zeros: the
        straight path, bit for bit as without it).  Raises :class:`PhysicsError` on a bad
        input or state (the state is then left as it was before the step; so it is after a
        math error of a state gone wild, which is re-raised)."""
        if not (H > 0.0 and math.isfinite(H)):
            raise PhysicsError(f"step size {H!r} must be positive and finite")
        if acc is None or not any(acc):
            acc = NO_ACCELERATION
            # The compressions move from x to x + v H; unless both ends are surely valid, each
            # end is checked exactly.
            if not self._surely_valid(x, v, H):
                self.check_inputs(x, v)
                self.check_inputs([xi + vi * H for xi, vi in zip(x, v)], v)
        else:
            self._check_path(H, x, v, acc)
        n = max(1, math.ceil(H / self.max_substep - SUBSTEP_COUNT_SLACK))
        t0 = self.t
        before = self.y, list(self.p_junction), list(self.dp_junction), self.h_next
        try:
            if self.substep_tolerance:
                self._controlled_substeps(t0, H, x, v, acc)
            else:
                h = H / n
                if self._native is not None and not self.transit:
                    # All sub-steps in one native call (packets in transit stay in Python).
                    self.y = self._native.step(self.y, x, v, acc, H, n, self.p_junction,
                                               self.dp_junction)
                else:
                    for i in range(n):
                        self._substep(t0 + i * h, h, x, v, acc, i * h)
                self.substeps_taken += n
            if self._native is None:
                self.check_state()
            else:
                self._check_compiled_state(H / n)
        except Exception as exc:
            # Without transport delay this undoes the step completely; with it the caller's
            # snapshot (the FMU keeps one) also restores the packets in transit.
            self.y, self.p_junction, self.dp_junction, self.h_next = before
            left = _left_domain(exc, H / n)
            if left is None or left is exc:
                raise
            raise left from None
        self.t = t0 + H

    # ------------------------------------------------------------ Stepper protocol
    output_levels = (4, 12)
    """The forces need four pressures; pressures and masses no junction solve."""

    def advance(self, H, u, derivatives=None):
        """:meth:`step` with the input vector ``u = [x_ml..x_rr, v_ml..v_rr]``.

        ``derivatives``: ``{(input position, order): value}`` of the inputs' time derivatives
        at the step's start (a host's input derivatives; docs/model.md 5).  The spring's path
        is ``x + x' s + x'' s^2 / 2``: ``x'`` is the first derivative of ``x`` where given, else
        the rate input ``v`` (the same quantity); ``x''`` the second derivative of ``x`` where
        given, else the first of ``v``, else 0."""
        x, v = u[0:4], u[4:8]
        if not derivatives:
            self.step(H, x, v)
            return
        self.step(H, x, *self._path(v, derivatives))

    @staticmethod
    def _path(v, derivatives):
        """The spring path's slopes and accelerations given the rates ``v`` and the inputs'
        derivatives (see :meth:`advance`)."""
        get = derivatives.get
        slope = [get((i, 1), v[i]) for i in range(4)]
        return slope, [get((i, 2), get((4 + i, 1), 0.0)) for i in range(4)]

    def inputs_after(self, H, u, derivatives):
        """The inputs at the end of a step of ``H``: each moved along its own derivatives
        (``u + u' H + u'' H^2 / 2``); an input given none stays as it was set."""
        end = list(u)
        for (k, order), value in (derivatives or {}).items():
            end[k] += value * (H if order == 1 else 0.5 * H * H)
        return end

    def outputs(self, u, count=None):
        """The outputs of :func:`pneumaroll.network.outputs` at the current state and the
        inputs ``u``, bit for bit, whoever reads them how often: the junction solves of the
        valve flows start from the extrapolated junction pressures, which are part of the
        state (a cold start costs the balanced layout about five times as much).  ``count``
        <= 4 gives the forces alone, <= 12 no valve flows (NaN)."""
        x, v = u[0:4], u[4:8]
        self.check_inputs(x, v)
        if count is not None and count <= 4:
            return self.network.forces(self.y, x, v)
        full = count is None or count > 12
        return outputs(self.network, self.y, x, full=full, v=v,
                       guess=self.junction_guess() if full else None,
                       mass_in_transit=self.mass_in_transit() if self.transit else 0.0)

    def snapshot(self):
        # step() undoes a failed step itself; only air in transit (transport delay) is
        # mutated in place and needs a copy.
        return self.get_state() if self.transit else None

    def restore(self, snapshot):
        if snapshot is not None:
            self.set_state(snapshot)

    def _check_path(self, H, x, v, acc):
        """Check the quadratic path ``x + v s + acc s^2 / 2`` over ``[0, H]``: finite second
        derivatives, and every spring inside its stroke at both ends and at the path's turning
        point where that lies inside the step (its extreme there)."""
        # Fast: the path lies within the straight one's bounds widened by max |acc| H^2 / 2.
        margin = 0.5 * H * H * max(abs(a) for a in acc)
        lo, hi = self._common_stroke
        x_lo, x_hi = min(x), max(x)
        if (math.isfinite(sum(x) + sum(v) + margin) and lo < x_lo - margin and x_hi + margin < hi
                and lo < x_lo + H * min(v) - margin and x_hi + H * max(v) + margin < hi):
            return
        for corner, a in zip(CORNERS, acc):
            if not math.isfinite(a):
                raise PhysicsError(f"the second derivative of x_{corner} is not finite ({a!r})")
        self.check_inputs(x, v)
        ends = [xi + vi * H + 0.5 * ai * H * H for xi, vi, ai in zip(x, v, acc)]
        rates = [vi + ai * H for vi, ai in zip(v, acc)]
        self.check_inputs(ends, rates)
        for i, (xi, vi, ai) in enumerate(zip(x, v, acc)):
            s = -vi / ai if ai else -1.0
            if 0.0 < s < H:
                turning = list(x)
                turning[i] = xi + vi * s + 0.5 * ai * s * s
                self.check_inputs(turning, v)

    def _controlled_substeps(self, t0, H, x, v, acc=NO_ACCELERATION):
        """Cover the step ``[t0, t0 + H]`` by RK4 sub-steps of at most ``max_substep`` whose
        local error, estimated by step doubling, is within ``substep_tolerance``.

        Each trial takes one sub-step of length ``h`` and two of ``h / 2`` from the same state;
        the two half sub-steps are kept (no local extrapolation, so that the air that left a
        delayed hose stays the air the kept solution moved) and ``|y_half - y_full| / 15``,
        the classical estimate of their error, scaled per state (:func:`_error_scales`), is
        compared with the tolerance.  The next ``h`` follows the usual fifth-root controller;
        the first of the next step is :attr:`h_next`.  A trial costs three kernel calls, so
        at equal sub-step this is three times the fixed-step cost; it pays where the
        tolerance lets the sub-step grow beyond the fixed one."""
        tol = self.substep_tolerance
        h = min(self.h_next or self.max_substep, self.max_substep)
        s = 0.0
        while True:
            last = h >= (H - s) * (1.0 - LAST_SUBSTEP_SLACK)
            h_try = H - s if last else h
            y0, pj0, dpj0 = self.y, list(self.p_junction), list(self.dp_junction)
            transit0 = self._copy_transit() if self.transit else None
            self._substep(t0 + s, h_try, x, v, acc, s)
            y_full = self.y
            self.y, self.p_junction, self.dp_junction = y0, list(pj0), list(dpj0)
            if transit0 is not None:
                self.transit = self._copy_transit(transit0)
            half = 0.5 * h_try
            self._substep(t0 + s, half, x, v, acc, s)
            self._substep(t0 + s + half, half, x, v, acc, s + half)
            self.substeps_taken += 3
            err = max(abs(a - b) * w for a, b, w in zip(self.y, y_full, self._inv_scale))
            err /= _DOUBLING_ERROR_DIVISOR
            factor = (_MOST_FACTOR if err == 0.0 else
                      min(_MOST_FACTOR, max(_LEAST_FACTOR, _SAFETY * (tol / err) ** _CONTROL_EXPONENT)))
            if not math.isfinite(err):
                raise PhysicsError(f"the sub-step of {h_try:.3g} s gave a non-finite state")
            accepted = err <= tol or h_try <= MIN_SUBSTEP
            h_new = min(self.max_substep, max(MIN_SUBSTEP, h_try * factor))
            if accepted:
                s += h_try
                if last:
                    # A last sub-step cut short by the step's end says little about the size
                    # the next step can start with.
                    self.h_next = max(h_new, min(h, self.max_substep))
                    return
                h = h_new
            else:
                self.y, self.p_junction, self.dp_junction = y0, pj0, dpj0
                if transit0 is not None:
                    self.transit = transit0
                h = h_new

    def _copy_transit(self, transit=None):
        return {k: deque([list(p) for p in q])
                for k, q in (self.transit if transit is None else transit).items()}

    def _substep(self, t, h, x0, v, acc, s0):
        """One classical RK4 sub-step of length ``h`` starting ``s0`` into the step, by the
        network's generated kernel (:attr:`PneumaticNetwork.substep`); the packets of air that
        left a delayed hose join its transit queue."""
        net = self.network
        arrivals = self._pop_arrivals(t, h) if self.transit else None
        self.y, departures = self._substep_kernel(self.y, x0, v, acc, s0, h, arrivals,
                                         self.p_junction, self.dp_junction)
        if departures is not None:
            for k, (from_a, from_b) in zip(net.delayed_hoses, departures):
                if from_a or from_b:
                    self.transit[k].append([t + 0.5 * h + net.delays[k], from_a, from_b])

    def _pop_arrivals(self, t, h):
        """Inflow per capacitive node over the sub-step ``[t, t+h)`` from packets due then."""
        net = self.network
        arrivals = [0.0] * net.n_cap
        horizon = t + h * (1.0 - ARRIVAL_SLACK)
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
                "dp_junction": list(self.dp_junction), "h_next": self.h_next,
                "transit": {str(k): [list(p) for p in q] for k, q in self.transit.items()}}

    def set_state(self, state):
        y = [float(v) for v in state["y"]]
        if len(y) != self.network.n_state:
            raise PhysicsError(f"state has {len(y)} values, the network needs {self.network.n_state}")
        self.check_restorable(state)
        self.t = float(state["t"])
        self.y = y
        nj = len(self.network.junction_names)
        # States saved without junction guesses (older builds) start the solves afresh.
        self.p_junction = [float(v) for v in state.get("p_junction", [0.0] * nj)]
        self.dp_junction = [float(v) for v in state.get("dp_junction", [0.0] * nj)]
        self.h_next = float(state.get("h_next", 0.0))
        if len(self.p_junction) != nj or len(self.dp_junction) != nj:
            raise PhysicsError(f"state has {len(self.p_junction)} junction pressures, the "
                               f"network has {nj} junctions")
        self.transit = {k: deque([list(p) for p in state["transit"].get(str(k), [])])
                        for k in self.network.delayed_hoses}

    def check_restorable(self, state):
        """Refuse (:class:`PhysicsError` naming the value) a :meth:`get_state` document without
        physical sense, before anything of it is set: every number finite, each air mass
        positive and at most :data:`MAX_MASS_RATIO` times its static mass (more would need a
        pressure far above the tank's), junction pressures positive or 0 (none yet)."""
        network = self.network
        static = network.initial_state()
        values = [("time t", state.get("t")), ("h_next", state.get("h_next", 0.0))]
        values += list(zip(network.state_names, state.get("y", ())))
        for key in ("p_junction", "dp_junction"):
            values += [(f"{key}[{j}]", p) for j, p in enumerate(state.get(key, ()))]
        values += [(f"transit[{k}]", v) for k, q in dict(state.get("transit", {})).items()
                   for packet in q for v in packet]
        for name, value in values:
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise PhysicsError(f"state {name} is not a finite number ({value!r})")
        for i, (node, mass) in enumerate(zip(network.cap_names, state.get("y", ()))):
            most = MAX_MASS_RATIO * static[i]
            if not 0.0 < mass <= most:
                raise PhysicsError(f"state air mass m_{node} = {mass!r} kg is not in (0, "
                                   f"{most:.3g}] kg (at most {MAX_MASS_RATIO:g} times its "
                                   "static mass)")
        if any(p < 0.0 for p in state.get("p_junction", ())):
            raise PhysicsError(f"state junction pressures {state['p_junction']!r} are not positive")
