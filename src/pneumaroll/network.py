"""A plumbing layout compiled into one state-derivative function (MODEL.md sections 2-3).

:class:`PneumaticNetwork` turns a :class:`~pneumaroll.layout.Layout` and a
:class:`~pneumaroll.parameters.PneumaticParams` into index tables, then evaluates flows with
plain floats (this is the inner loop of every integrator).

State vector ``y`` (see :attr:`PneumaticNetwork.state_names`)::

    [ air mass of each capacitive node (airsprings ml, mr, rl, rr first, then volumes) [kg],
      spool position of each valve (only when tau_valve > 0) [m],
      air taken from the tank [kg], air vented to atmosphere [kg] ]

Air mass is conserved by construction: every link flow is subtracted from one node and added
to another (or booked to the tank / the vent).  Junctions (zero volume) get their pressure from
the flow balance, solved per junction by a safeguarded Newton iteration with analytic slopes
(hose law in ``p1^2 - p2^2``, orifice law in the pressure ratio) inside the bracket spanned by
the pressures around it; the small remaining residual is put onto the junction's largest flow,
so the balance is exact to round-off.

Speed (issue 7): everything the inner loop needs is compiled at construction into tuples of
plain floats; :meth:`PneumaticNetwork.rates` writes into caller-owned lists and allocates
nothing but a few floats.  The junction solve can start from a caller's guess (the fixed-step
integrator passes the previous stage's solution, so one or two Newton evaluations suffice);
without one it starts from the closed-valve laminar balance.  The result does not depend on
the guess beyond the solver tolerance (``JUNCTION_RTOL``).

The interpreted code here is the reference: :meth:`PneumaticNetwork.rates` and
:attr:`PneumaticNetwork.substep` are generated from it per layout (:mod:`pneumaroll.kernel`,
same statements, same bits, about half the time of a sub-step).
"""
from __future__ import annotations

import math

from .airspring import Airspring
from .hose import HoseGeometry, hose_flow_s
from .kernel import build_kernels
from .layout import CORNERS, SOURCES
from .orifice import FLOW_CONSTANT, flow_function_and_slope
from .parameters import PneumaticParams
from .valve import LevelingValveModel

_CAP, _JUNCTION, _SOURCE = 0, 1, 2
_TANK, _ATM = 0, 1

JUNCTION_RTOL = 1e-4
"""A junction's Newton iteration stops once its next step would change the junction's flows
by less than this fraction of their magnitude; the flows are then moved to the Newton point
along their slopes, which leaves a relative flow error of order ``JUNCTION_RTOL**2``
(about 1e-8)."""
JUNCTION_ATOL = 1e-3
"""... or once that step is below this many pascals: the flows' error after the slope
correction is then of order ``k_lam * step^2``, below 1e-15 kg/s (the relative test alone would
ask for a far smaller step where the hose pressure drops are tiny)."""
JUNCTION_MAX_ITER = 100


class PneumaticNetwork:
    """The compiled pneumatic model of one layout.

    Parameters
    ----------
    layout : Layout
        The plumbing description.
    params : PneumaticParams, optional
        Defaults to the layout's own defaults (dead band and hose diameter).
    """

    def __init__(self, layout, params=None):
        if params is None:
            params = PneumaticParams(**layout.defaults)
        self.layout = layout
        self.params = params
        self.valve_model = LevelingValveModel.from_params(params)
        self.has_lag = params.tau_valve > 0.0

        cap_nodes = [n for n in layout.nodes if n.kind == "airspring"]
        cap_nodes.sort(key=lambda n: CORNERS.index(n.name))
        cap_nodes += [n for n in layout.nodes if n.kind == "volume"]
        junctions = [n for n in layout.nodes if n.kind == "junction"]
        self.cap_names = [n.name for n in cap_nodes]
        self.junction_names = [n.name for n in junctions]
        ref = {name: (_CAP, i) for i, name in enumerate(self.cap_names)}
        ref.update({name: (_JUNCTION, j) for j, name in enumerate(self.junction_names)})
        ref.update({name: (_SOURCE, s) for s, name in enumerate(SOURCES)})
        self._ref = ref

        self.hose_names = [h.name for h in layout.hoses]
        self.hoses = [HoseGeometry(h.length, h.diameter or params.hose_diameter)
                      for h in layout.hoses]
        self._hose_ends = [(ref[h.a], ref[h.b]) for h in layout.hoses]

        # Half of each hose's volume goes to each capacitive end (MODEL.md 2.3: a lumped pipe
        # volume represents the compressibility that the paper's eq 10 attenuation stands for).
        dead = [0.0] * len(cap_nodes)
        if params.lump_hose_volume:
            for geom, ends in zip(self.hoses, self._hose_ends):
                for kind, idx in ends:
                    if kind == _CAP:
                        dead[idx] += 0.5 * geom.volume
        self.dead_volumes = dead
        self.springs = [Airspring.from_params(params, dead_volume=dead[i]) for i in range(4)]
        # Extra volumes use the airspring law with a fixed volume and the static pressure.
        self._volumes = [n.volume + dead[4 + k] for k, n in enumerate(cap_nodes[4:])]
        self.n_cap = len(cap_nodes)

        self.valve_names = [v.name for v in layout.valves]
        self._valve_port = [ref[v.port] for v in layout.valves]
        self._valve_sensor = [CORNERS.index(v.sensor) for v in layout.valves]
        self.n_valves = len(layout.valves)

        # Which hoses carry a transport delay: only those between two capacitive nodes (an
        # algebraic junction has no storage to absorb a delayed arrival).
        self.delayed_hoses = [
            k for k, (ea, eb) in enumerate(self._hose_ends)
            if params.transport_delay and ea[0] == _CAP and eb[0] == _CAP]
        self._is_delayed = [k in self.delayed_hoses for k in range(len(self.hoses))]

        # Per-junction connection lists: hoses (index, other end) and valves on it.
        self._junction_hoses = [[] for _ in junctions]
        self._junction_valves = [[] for _ in junctions]
        for k, (ea, eb) in enumerate(self._hose_ends):
            if ea[0] == _JUNCTION:
                self._junction_hoses[ea[1]].append((k, eb, -1.0))
            if eb[0] == _JUNCTION:
                self._junction_hoses[eb[1]].append((k, ea, +1.0))
        for i, (kind, idx) in enumerate(self._valve_port):
            if kind == _JUNCTION:
                self._junction_valves[idx].append(i)

        self.i_lag = self.n_cap
        self.i_tank = self.n_cap + (self.n_valves if self.has_lag else 0)
        self.i_vent = self.i_tank + 1
        self.n_state = self.i_vent + 1
        self.source_pressure = (params.tank_pressure, params.p_atm)
        self.T0 = params.T0
        self._compile()

    def _compile(self):
        """Flatten the tables into tuples of floats for :meth:`rates` (no attribute lookups,
        no per-call allocation in the inner loop)."""
        T0 = self.T0
        # Springs: the same expressions as Airspring.volume / Airspring.pressure, so that the
        # fast path gives the same bits; a radial compliance needs the spring's own iteration.
        self._spring_fast = all(s.radial_compliance == 0.0 for s in self.springs)
        self._spring_consts = tuple((s.V0 + s.dead_volume, s.A0, 0.5 * s.k_area, s.p0, s.rho0, s.n,
                                     s.k_area) for s in self.springs)
        s0 = self.springs[0]
        self._volume_consts = tuple((s0.p0, s0.rho0 * V, s0.n) for V in self._volumes)
        coef = [h.coefficients(T0) for h in self.hoses]
        self._hose_coef = coef
        ends = self._hose_ends
        # Junction plans: hoses (index, other end kind, other end index, sign, k_lam, q_crit,
        # k_turb) and valve indices.
        n_cap = self.n_cap
        self._junction_plan = tuple(
            (tuple((k, other[0], other[1] if other[0] == _CAP else n_cap + other[1], sign)
                   + tuple(coef[k]) for k, other, sign in self._junction_hoses[j]),
             tuple(self._junction_valves[j]),
             tuple((k, sign) for k, _, sign in self._junction_hoses[j]))
            for j in range(len(self.junction_names)))
        self._cap_hoses = tuple((k, ea[1], eb[1]) + tuple(coef[k])
                                for k, (ea, eb) in enumerate(ends)
                                if ea[0] == _CAP and eb[0] == _CAP)
        self._source_hoses = tuple((k, ea[0], ea[1], eb[0], eb[1]) + tuple(coef[k])
                                   for k, (ea, eb) in enumerate(ends)
                                   if _SOURCE in (ea[0], eb[0]))
        # (hose, capacitive node, sign) for a hose between a junction and a capacitive node:
        # the node loses the a->b flow if it is end a, gains it if it is end b.
        self._junction_cap_ends = tuple(
            (k, end[1], sign)
            for k, (ea, eb) in enumerate(ends) if _JUNCTION in (ea[0], eb[0])
            for end, sign in ((ea, -1.0), (eb, 1.0)) if end[0] == _CAP)
        self._zero_cap = [0.0] * self.n_cap
        self._cap_valves = tuple(i for i, (kind, _) in enumerate(self._valve_port) if kind == _CAP)
        vm = self.valve_model
        self._valve_consts = (vm.dead_band, vm.x_ramp, vm.area_supply, vm.area_exhaust)
        self._orifice_k = FLOW_CONSTANT / math.sqrt(T0)  # C / sqrt(T) of air at T0
        self._delayed = tuple(self._is_delayed)
        n_h = len(self.hoses)
        # Work buffers of the last rates() call (read right after by evaluate/the stepper).
        # Capacitive pressures, then tank and atmosphere: one list indexed by every link end.
        self._p = [0.0] * self.n_cap + list(self.source_pressure)
        self._pj = [0.0] * len(self.junction_names)
        self._hq = [0.0] * n_h
        self._sup = [0.0] * self.n_valves
        self._exh = [0.0] * self.n_valves
        self._S_in = [0.0] * self.n_valves
        self._S_out = [0.0] * self.n_valves
        self._sensed = [0.0] * self.n_valves
        self._dep = [[0.0, 0.0] for _ in range(n_h)]
        self._tq = [0.0] * (max((len(plan[0]) for plan in self._junction_plan), default=0)
                            + 2 * self.n_valves)
        self._ts = list(self._tq)
        self._n_terms = 0
        # The inner loop: straight-line code generated for this layout (same statements, same
        # bits as rates_reference, several times fewer interpreter instructions).
        self.rates, self.substep, self.forces = build_kernels(self)

    def rates(self, y, x, dy, arrivals=None, guess=None):  # replaced per instance in _compile
        """``dy/dt`` written into the list ``dy`` (length :attr:`n_state`): the inner loop,
        generated per layout by :func:`pneumaroll.kernel.build_kernels` (see
        :meth:`rates_reference` for the parameters and the interpreted equivalent)."""
        return self.rates_reference(y, x, dy, arrivals, guess)

    def __getstate__(self):
        state = dict(self.__dict__)
        state.pop("rates", None)  # generated code does not pickle; rebuilt on load
        state.pop("substep", None)
        state.pop("forces", None)
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        self.rates, self.substep, self.forces = build_kernels(self)

    # ----------------------------------------------------------------------------- state
    @property
    def state_names(self):
        names = [f"m_{n}" for n in self.cap_names]
        if self.has_lag:
            names += [f"spool_{v}" for v in self.valve_names]
        return names + ["m_tank_used", "m_vented"]

    def initial_state(self):
        """Static state: every capacitive node at the static pressure, valves centred."""
        y = [0.0] * self.n_state
        for i in range(4):
            y[i] = self.springs[i].m0
        rho0 = self.springs[0].rho0
        for k, V in enumerate(self._volumes):
            y[4 + k] = rho0 * V
        return y

    def total_air_mass(self, y):
        """Air in the capacitive nodes [kg] (junctions hold none)."""
        return math.fsum(y[:self.n_cap])

    # ------------------------------------------------------------------------- pressures
    def cap_pressures(self, y, x):
        """Absolute pressures of the capacitive nodes; ``x`` are compressions ml, mr, rl, rr."""
        return self._pressures(y, x)[:self.n_cap]

    def _pressures(self, y, x):
        """Capacitive-node pressures into the work list ``self._p`` (returned)."""
        p = self._spring_pressures(y, x)
        i = 4
        for p0, rho0V, n in self._volume_consts:
            p[i] = p0 * (y[i] / rho0V) ** n
            i += 1
        return p

    def _spring_pressures(self, y, x):
        """The airspring pressures alone into ``self._p[:4]`` (the list is returned)."""
        p = self._p
        if self._spring_fast:
            i = 0
            for Vt, A0, hk, p0, rho0, n, _ in self._spring_consts:
                xi = x[i]
                p[i] = p0 * (y[i] / (rho0 * (Vt - A0 * (xi + hk * xi * xi)))) ** n
                i += 1
        else:
            for i in range(4):
                p[i] = self.springs[i].pressure(y[i], x[i])
        return p

    def cap_temperatures(self, p):
        s = self.springs[0]
        expo = (s.n - 1.0) / s.n
        return [s.T0 * (pi / s.p0) ** expo for pi in p]

    def forces(self, y, x):  # replaced per instance in _compile
        """Airspring forces ``(p - p_a) A(x)`` on the body for ml, mr, rl, rr [N]: generated
        per layout (:func:`pneumaroll.kernel.build_kernels`), the bits of
        :meth:`forces_reference`."""
        return self.forces_reference(y, x)

    def forces_reference(self, y, x):
        """The interpreted airspring forces, one :meth:`Airspring.force` per spring."""
        return [self.springs[i].force(y[i], x[i]) for i in range(4)]

    def sensed(self, y, x):
        """Arm position of each valve: the spool state with a lag, else the sensed compression."""
        if self.has_lag:
            return [y[self.i_lag + i] for i in range(self.n_valves)]
        return [x[s] for s in self._valve_sensor]

    # ----------------------------------------------------------------------------- flows
    def rates_reference(self, y, x, dy, arrivals=None, guess=None):
        """``dy/dt`` written into the list ``dy`` (length :attr:`n_state`), interpreted.

        This is the reference the generated kernel (:mod:`pneumaroll.kernel`) is built from
        and tested against; :meth:`rates` is that kernel.

        Parameters
        ----------
        y : sequence of float
            State.
        x : sequence of float
            Compressions ml, mr, rl, rr [m].
        dy : list of float
            Output, overwritten.
        arrivals : list of float, optional
            Extra inflow to each capacitive node [kg/s] (delayed hose outflows, supplied by
            the fixed-step integrator).  When given, delayed hoses contribute only their
            departures, left in ``self._dep[k] = [from_a, from_b]``.
        guess : sequence of float, optional
            Start of each junction's pressure iteration [Pa].

        The pressures, link flows and junction pressures of this call stay in the network's
        work buffers until the next call (:meth:`evaluate` copies them out).
        """
        n_cap = self.n_cap
        p = self._pressures(y, x)

        # Valve openings (MODEL.md 2.2): the same law as LevelingValveModel.openings.
        n_v = self.n_valves
        S_in, S_out, sensed = self._S_in, self._S_out, self._sensed
        if n_v:
            db, xr, a_in, a_out = self._valve_consts
            lag = self.i_lag if self.has_lag else -1
            for i in range(n_v):
                xs = y[lag + i] if lag >= 0 else x[self._valve_sensor[i]]
                sensed[i] = xs
                if xs > db:
                    S_in[i], S_out[i] = min((xs - db) / xr, 1.0) * a_in, 0.0
                elif xs < -db:
                    S_in[i], S_out[i] = 0.0, min((-xs - db) / xr, 1.0) * a_out
                else:
                    S_in[i] = S_out[i] = 0.0

        hq, sup, exh = self._hq, self._sup, self._exh
        p_src = self.source_pressure
        pj = self._pj
        j = 0
        for plan in self._junction_plan:
            pj[j] = self._solve_junction(plan, p, None if guess is None else guess[j])
            j += 1
        for i in self._cap_valves:
            sup[i], exh[i] = self._cap_valve_flows(i, p)

        dy[:n_cap] = self._zero_cap
        tank = sum(sup)
        vent = sum(exh)
        for i in self._cap_valves:
            idx = self._valve_port[i][1]
            dy[idx] += sup[i] - exh[i]
        # Airspring-to-airspring (and volume) hoses: the flow leaves a and arrives at b, or,
        # delayed, leaves now and arrives later (departures booked for the integrator).
        delayed = self._delayed if arrivals is not None else ()
        for k, ia, ib, kl, qc, kt in self._cap_hoses:
            pa, pb = p[ia], p[ib]
            q = hose_flow_s((pa + pb) * (pa - pb), kl, qc, kt)[0] if pa != pb else 0.0
            hq[k] = q
            if delayed and delayed[k]:
                dep = self._dep[k]
                from_a, from_b = (q, 0.0) if q > 0.0 else (0.0, -q)
                dep[0], dep[1] = from_a, from_b
                dy[ia] -= from_a
                dy[ib] -= from_b
            else:
                dy[ia] -= q
                dy[ib] += q
        # Junction hoses (flows solved with their junction): only the capacitive end books.
        for k, i, sign in self._junction_cap_ends:
            dy[i] += sign * hq[k]
        # Hoses touching the tank or the atmosphere (none in the built-in layouts).
        for k, ka, ia, kb, ib, kl, qc, kt in self._source_hoses:
            if ka != _JUNCTION and kb != _JUNCTION:
                pa = p[ia] if ka == _CAP else p_src[ia]
                pb = p[ib] if kb == _CAP else p_src[ib]
                hq[k] = hose_flow_s((pa + pb) * (pa - pb), kl, qc, kt)[0] if pa != pb else 0.0
            q = hq[k]
            if ka == _CAP:
                dy[ia] -= q
            elif ka == _SOURCE:
                if ia == _TANK:
                    tank += q
                else:
                    vent -= q
            if kb == _CAP:
                dy[ib] += q
            elif kb == _SOURCE:
                if ib == _TANK:
                    tank -= q
                else:
                    vent += q
        if arrivals is not None:
            for i in range(n_cap):
                dy[i] += arrivals[i]
        if self.has_lag:
            tau = self.params.tau_valve
            for i, s in enumerate(self._valve_sensor):
                dy[self.i_lag + i] = (x[s] - y[self.i_lag + i]) / tau
        dy[self.i_tank] = tank
        dy[self.i_vent] = vent

    def evaluate(self, y, x, arrivals=None, guess=None):
        """All flows at state ``y`` and compressions ``x``.

        Parameters
        ----------
        arrivals : list of float, optional
            Extra inflow to each capacitive node [kg/s] (delayed hose outflows, supplied by
            the fixed-step integrator).  When given, delayed hoses contribute only their
            departures.
        guess : sequence of float, optional
            Start of each junction's pressure iteration [Pa] (see :meth:`rates`).

        Returns
        -------
        dict
            ``dm`` (net inflow per capacitive node), ``tank`` and ``vent`` rates, ``hose``
            flows (a to b), ``supply`` and ``exhaust`` flows per valve, pressures ``p_cap``
            and ``p_junction``, and ``departures`` (per delayed hose: ``(from_a, from_b)``).
        """
        dy = [0.0] * self.n_state
        self.rates(y, x, dy, arrivals, guess)
        departures = {}
        if arrivals is not None:
            departures = {k: tuple(self._dep[k]) for k in self.delayed_hoses}
        return {"dm": dy[:self.n_cap], "tank": dy[self.i_tank], "vent": dy[self.i_vent],
                "hose": list(self._hq), "supply": list(self._sup), "exhaust": list(self._exh),
                "p_cap": self._p[:self.n_cap], "p_junction": list(self._pj),
                "departures": departures, "sensed": list(self._sensed), "dy": dy}

    def derivatives(self, y, x, arrivals=None):
        """``dy/dt`` at state ``y`` and compressions ``x`` (a list in :attr:`state_names` order).

        Also returns the evaluation dict (for delayed-hose departures and outputs).
        """
        ev = self.evaluate(y, x, arrivals)
        return ev.pop("dy"), ev

    def valve_net_flows(self, y, x, guess=None):
        """Net flow of each valve into the airsprings, supply minus exhaust [kg/s]."""
        if not self.n_valves:
            return []
        dy = [0.0] * self.n_state
        self.rates(y, x, dy, None, guess)
        return [s - e for s, e in zip(self._sup, self._exh)]

    # ------------------------------------------------------------------------- junctions
    def _cap_valve_flows(self, i, p):
        """Supply and exhaust of a valve whose port is a capacitive node (air at the node's
        polytropic temperature)."""
        idx = self._valve_port[i][1]
        s = self.springs[0]
        T = s.T0 * (p[idx] / s.p0) ** ((s.n - 1.0) / s.n)
        T0 = self.T0
        return self.valve_model.port_flows(self._sensed[i], p[idx], T,
                                           self.source_pressure[_TANK], T0,
                                           self.source_pressure[_ATM], T0)

    def _junction_terms(self, hoses, valves, p, pc):
        """Net inflow ``f`` of a junction at pressure ``p``, its slope ``df/dp`` and the sum
        of the flows' magnitudes; the individual inflows and slopes go to ``self._tq`` /
        ``self._ts`` (hoses, then supply and exhaust of each valve, exhaust counted as an
        inflow of ``-q``)."""
        tq, ts = self._tq, self._ts
        f = df = size = 0.0
        i = 0
        p_src = self.source_pressure
        for _, _, idx, _, kl, qc, kt in hoses:
            po = pc[idx]
            if po != p:
                q, g = hose_flow_s((po + p) * (po - p), kl, qc, kt)
                g *= -2.0 * p  # ds/dp of s = po^2 - p^2
            else:
                q, g = 0.0, -2.0 * p * kl
            tq[i] = q
            ts[i] = g
            f += q
            df += g
            size += q if q > 0.0 else -q
            i += 1
        if valves:
            vm = self.valve_model
            b, lr = vm.b, vm.laminar_ratio
            ck = self._orifice_k
            p_tank, p_atm = p_src
            for v in valves:
                S = self._S_in[v]
                q = g = 0.0
                if S:
                    if p < p_tank:  # tank -> junction
                        psi, dpsi = flow_function_and_slope(p / p_tank, b, lr)
                        q, g = S * ck * p_tank * psi, S * ck * dpsi
                    elif p > p_tank and not vm.check_valve:
                        psi, dpsi = flow_function_and_slope(p_tank / p, b, lr)
                        q = -S * ck * p * psi
                        g = -S * ck * (psi - (p_tank / p) * dpsi)
                tq[i] = q
                ts[i] = g
                f += q
                df += g
                size += q if q > 0.0 else -q
                S = self._S_out[v]
                q = g = 0.0
                if S:
                    if p > p_atm:  # junction -> atmosphere
                        r = p_atm / p
                        psi, dpsi = flow_function_and_slope(r, b, lr)
                        q, g = S * ck * p * psi, S * ck * (psi - r * dpsi)
                    elif p < p_atm:
                        psi, dpsi = flow_function_and_slope(p / p_atm, b, lr)
                        q, g = -S * ck * p_atm * psi, -S * ck * dpsi
                tq[i + 1] = -q
                ts[i + 1] = -g
                f -= q
                df -= g
                size += q if q > 0.0 else -q
                i += 2
        self._n_terms = i
        return f, df, size

    def _solve_junction(self, plan, pc, guess):
        """Pressure of one junction from its flow balance; records its link flows.

        Safeguarded Newton: the bracket ``[lo, hi]`` (the lowest and highest pressure the
        junction connects to) shrinks with the sign of every evaluation; a step that leaves it,
        or a flat spot (choked valve and hoses on the Re = 2300 plateau), bisects instead.
        Once the next step is below :data:`JUNCTION_RTOL`, the flows are moved to the Newton
        point along their slopes and whatever residual remains goes onto the largest flow, so
        that the junction stores exactly nothing.
        """
        hoses, valves, slots = plan
        first = None
        if guess is not None and guess > 0.0:
            # Fast path, taken by most solves: the guess (the previous stage's solution carried
            # forward) already balances the flows to the tolerance after one Newton correction.
            first = self._junction_terms(hoses, valves, guess, pc)
            f, df, size = first
            if df < 0.0 and (abs(f) <= JUNCTION_RTOL * size or abs(f) <= -JUNCTION_ATOL * df):
                self._finish_junction(slots, valves, len(hoses), f / -df)
                return guess - f / df
        p_src = self.source_pressure
        ends = [pc[hose[2]] for hose in hoses]
        for v in valves:
            if self._S_in[v]:
                ends.append(p_src[_TANK])
            if self._S_out[v]:
                ends.append(p_src[_ATM])
        if not ends:
            p = p_src[_ATM]
            self._junction_terms(hoses, valves, p, pc)
            self._finish_junction(slots, valves, len(hoses), 0.0)
            return p
        lo, hi = min(ends), max(ends)
        if hi - lo <= 1e-13 * hi:
            self._junction_terms(hoses, valves, lo, pc)
            self._finish_junction(slots, valves, len(hoses), 0.0)
            return lo
        if guess is not None and lo < guess < hi:
            p = guess
        else:
            first = None
            # Closed-valve laminar balance: sum k_lam (po^2 - p^2) = 0.
            num = den = 0.0
            for (_, _, _, _, kl, _, _), po in zip(hoses, ends):
                num += kl * po * po
                den += kl
            p = math.sqrt(num / den) if den > 0.0 else 0.5 * (lo + hi)
            if not lo < p < hi:
                p = 0.5 * (lo + hi)
        # Bracket a <= root <= b with f(a) >= 0 >= f(b); f_a / f_b stay None until evaluated.
        a, b, f_a, f_b = lo, hi, None, None
        f, side, step = 0.0, 0, 0.0
        for _ in range(JUNCTION_MAX_ITER):
            if first is None:
                f, df, size = self._junction_terms(hoses, valves, p, pc)
            else:
                f, df, size = first  # the fast path's evaluation at the guess
                first = None
            if f > 0.0:
                a, f_a = p, f
                if side > 0 and f_b is not None:
                    f_b *= 0.5  # Illinois: the other end has stayed twice, weaken it
                side = 1
            elif f < 0.0:
                b, f_b = p, f
                if side < 0 and f_a is not None:
                    f_a *= 0.5
                side = -1
            else:
                break
            if df < 0.0:
                step = -f / df
                if abs(f) <= JUNCTION_RTOL * size or abs(step) <= JUNCTION_ATOL:
                    p += step
                    break
                if a < p + step < b:
                    p += step
                    step = 0.0
                    continue
                step = 0.0
            # Newton unusable (a flat spot: choked valve, hoses on the Re = 2300 plateau, or a
            # step out of the bracket): regula falsi on the bracket, Illinois-weighted; an end
            # not evaluated yet is evaluated first.
            if b - a <= 1e-13 * b:
                break
            if f_a is None:
                p = a
            elif f_b is None:
                p = b
            else:
                p = (a * f_b - b * f_a) / (f_b - f_a)
                if not a < p < b:
                    p = 0.5 * (a + b)
        self._finish_junction(slots, valves, len(hoses), step)
        return p

    def _finish_junction(self, slots, valves, n_hoses, step):
        """Store a junction's link flows from ``self._tq``: each moved by ``step`` along its
        slope (the accepted Newton correction, error ~ step^2; 0 for none), then the residual
        (round-off after a correction) moved onto the largest flow (first one on ties), so
        that the junction stores exactly nothing."""
        tq, ts = self._tq, self._ts
        f = 0.0
        big, where = -1.0, -1
        for i in range(self._n_terms):
            q = tq[i] + ts[i] * step if step else tq[i]
            tq[i] = q
            f += q
            a = q if q >= 0.0 else -q
            if a > big and (i < n_hoses or q != 0.0):
                big, where = a, i
        if f != 0.0 and where >= 0:
            tq[where] -= f
        hq = self._hq
        i = 0
        for k, sign in slots:
            hq[k] = tq[i] * sign  # sign +1: junction is end b, so a->b flow is the inflow
            i += 1
        for v in valves:
            self._sup[v] = tq[i]
            self._exh[v] = -tq[i + 1]
            i += 2


def output_names(network):
    """Names of the pneumatic model's outputs, in the order :func:`outputs` returns them."""
    return layout_output_names(network.layout)


def layout_output_names(layout):
    """:func:`output_names` of any network of ``layout`` (no network needs to be built)."""
    names = [f"F_{c}" for c in CORNERS] + [f"p_{c}" for c in CORNERS] + [f"m_{c}" for c in CORNERS]
    names += [f"mdot_{v.name}" for v in layout.valves]
    return names + ["m_total", "m_tank_used", "m_vented"]


def _forces(network, p, x):
    """Airspring forces ``(p - p_a) A(x)`` from the spring pressures ``p[:4]``."""
    p_atm = network.params.p_atm
    return [(p[i] - p_atm) * (c[1] * (1.0 + c[6] * x[i]))
            for i, c in enumerate(network._spring_consts)]


def outputs(network, y, x, evaluation=None, mass_in_transit=0.0, guess=None, full=True):
    """The pneumatic outputs at state ``y`` and compressions ``x`` as a list (see
    :func:`output_names`): forces [N], absolute pressures [Pa], air masses [kg], net valve flow
    into the airsprings (supply minus exhaust) [kg/s], total air mass (nodes plus air in
    transit), air taken from the tank and vented [kg].

    ``guess`` starts the junction solves (see :meth:`PneumaticNetwork.rates`).  With
    ``full=False`` only forces, pressures and masses are computed (no junction solve) and the
    valve flows are NaN placeholders.
    """
    if evaluation is not None:
        p, net_flows = evaluation["p_cap"], [s - e for s, e in zip(evaluation["supply"],
                                                                     evaluation["exhaust"])]
    elif full and network.n_valves:
        net_flows = network.valve_net_flows(y, x, guess)
        p = network._p  # the pressures of that evaluation
    else:
        p = network._spring_pressures(y, x)  # only the airsprings' pressures are outputs
        net_flows = [math.nan if not full else 0.0] * network.n_valves
    out = _forces(network, p, x)
    out += p[:4]
    out += y[:4]
    out += net_flows
    out += [network.total_air_mass(y) + mass_in_transit, y[network.i_tank], y[network.i_vent]]
    return out
