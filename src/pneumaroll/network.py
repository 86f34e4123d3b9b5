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
the flow balance, solved per junction by a bracketed root search; the small remaining residual
is put onto the junction's largest flow, so the balance is exact to round-off.
"""
from __future__ import annotations

import math

from .airspring import Airspring
from .hose import HoseGeometry, hose_flow
from .layout import CORNERS, SOURCES
from .orifice import orifice_flow
from .parameters import PneumaticParams
from .valve import LevelingValveModel

_CAP, _JUNCTION, _SOURCE = 0, 1, 2
_TANK, _ATM = 0, 1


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
        p = [self.springs[i].pressure(y[i], x[i]) for i in range(4)]
        if self.n_cap > 4:
            s = self.springs[0]
            p += [s.p0 * (y[4 + k] / (s.rho0 * V)) ** s.n for k, V in enumerate(self._volumes)]
        return p

    def cap_temperatures(self, p):
        s = self.springs[0]
        expo = (s.n - 1.0) / s.n
        return [s.T0 * (pi / s.p0) ** expo for pi in p]

    def forces(self, y, x):
        """Airspring forces ``(p - p_a) A(x)`` on the body for ml, mr, rl, rr [N]."""
        return [self.springs[i].force(y[i], x[i]) for i in range(4)]

    def sensed(self, y, x):
        """Arm position of each valve: the spool state with a lag, else the sensed compression."""
        if self.has_lag:
            return [y[self.i_lag + i] for i in range(self.n_valves)]
        return [x[s] for s in self._valve_sensor]

    # ----------------------------------------------------------------------------- flows
    def evaluate(self, y, x, arrivals=None):
        """All flows at state ``y`` and compressions ``x``.

        Parameters
        ----------
        arrivals : list of float, optional
            Extra inflow to each capacitive node [kg/s] (delayed hose outflows, supplied by
            the fixed-step integrator).  When given, delayed hoses contribute only their
            departures.

        Returns
        -------
        dict
            ``dm`` (net inflow per capacitive node), ``tank`` and ``vent`` rates, ``hose``
            flows (a to b), ``supply`` and ``exhaust`` flows per valve, pressures ``p_cap``
            and ``p_junction``, and ``departures`` (per delayed hose: ``(from_a, from_b)``).
        """
        p_cap = self.cap_pressures(y, x)
        T_cap = self.cap_temperatures(p_cap)
        sensed = self.sensed(y, x)
        n_h = len(self.hoses)
        dm = [0.0] * self.n_cap
        hose_q = [0.0] * n_h
        supply = [0.0] * self.n_valves
        exhaust = [0.0] * self.n_valves
        source = [0.0, 0.0]  # net outflow from tank, net outflow from atmosphere
        T0 = self.T0
        p_src = self.source_pressure
        p_junction = []
        valve_areas = [self.valve_model.flow_areas(s) for s in sensed]

        def pressure_of(ref):
            kind, idx = ref
            if kind == _CAP:
                return p_cap[idx], T_cap[idx]
            if kind == _SOURCE:
                return p_src[idx], T0
            return p_junction[idx], T0

        for j in range(len(self.junction_names)):
            p_junction.append(self._solve_junction(j, p_cap, T_cap, valve_areas, pressure_of))

        for j in range(len(self.junction_names)):
            self._junction_flows(j, p_junction[j], valve_areas, pressure_of,
                                 hose_q, supply, exhaust)

        vm = self.valve_model
        for i, (kind, idx) in enumerate(self._valve_port):
            if kind == _CAP:
                S_in, S_out = valve_areas[i]
                q_in, q_out = vm.port_flows(sensed[i], p_cap[idx], T_cap[idx], p_src[_TANK], T0,
                                            p_src[_ATM], T0) if (S_in or S_out) else (0.0, 0.0)
                supply[i], exhaust[i] = q_in, q_out
                dm[idx] += q_in - q_out
        for i in range(self.n_valves):
            source[_TANK] += supply[i]
            source[_ATM] -= exhaust[i]

        departures = {}
        for k, ((ka, ia), (kb, ib)) in enumerate(self._hose_ends):
            if ka == _JUNCTION or kb == _JUNCTION:
                q = hose_q[k]  # solved with the junction
            else:
                pa, _ = pressure_of((ka, ia))
                pb, _ = pressure_of((kb, ib))
                q = self.hoses[k].flow(pa, pb, T0)
                hose_q[k] = q
            if arrivals is not None and self._is_delayed[k]:
                from_a, from_b = (q, 0.0) if q > 0.0 else (0.0, -q)
                departures[k] = (from_a, from_b)
                dm[ia] -= from_a
                dm[ib] -= from_b
                continue
            if ka == _CAP:
                dm[ia] -= q
            elif ka == _SOURCE:
                source[ia] += q
            if kb == _CAP:
                dm[ib] += q
            elif kb == _SOURCE:
                source[ib] -= q
        if arrivals is not None:
            for i, a in enumerate(arrivals):
                dm[i] += a
        return {"dm": dm, "tank": source[_TANK], "vent": -source[_ATM], "hose": hose_q,
                "supply": supply, "exhaust": exhaust, "p_cap": p_cap, "p_junction": p_junction,
                "departures": departures, "sensed": sensed}

    def derivatives(self, y, x, arrivals=None):
        """``dy/dt`` at state ``y`` and compressions ``x`` (a list in :attr:`state_names` order).

        Also returns the evaluation dict (for delayed-hose departures and outputs).
        """
        ev = self.evaluate(y, x, arrivals)
        dy = ev["dm"] + [0.0] * (self.n_state - self.n_cap)
        if self.has_lag:
            tau = self.params.tau_valve
            for i, s in enumerate(self._valve_sensor):
                dy[self.i_lag + i] = (x[s] - y[self.i_lag + i]) / tau
        dy[self.i_tank] = ev["tank"]
        dy[self.i_vent] = ev["vent"]
        return dy, ev

    # ------------------------------------------------------------------------- junctions
    def _junction_inflow(self, j, p, valve_areas, pressure_of):
        """Net inflow to junction ``j`` if it were at pressure ``p`` [kg/s] (decreasing in p)."""
        T0 = self.T0
        total = 0.0
        for k, other, _ in self._junction_hoses[j]:
            total += self.hoses[k].flow(pressure_of(other)[0], p, T0)
        for i in self._junction_valves[j]:
            S_in, S_out = valve_areas[i]
            if S_in or S_out:
                q_in, q_out = _valve_flows(self.valve_model, S_in, S_out, p, T0,
                                           self.source_pressure)
                total += q_in - q_out
        return total

    def _solve_junction(self, j, p_cap, T_cap, valve_areas, pressure_of):
        candidates = [pressure_of(other)[0] for _, other, _ in self._junction_hoses[j]]
        for i in self._junction_valves[j]:
            S_in, S_out = valve_areas[i]
            if S_in:
                candidates.append(self.source_pressure[_TANK])
            if S_out:
                candidates.append(self.source_pressure[_ATM])
        if not candidates:
            return self.source_pressure[_ATM]
        lo, hi = min(candidates), max(candidates)
        if hi - lo <= 1e-13 * hi:
            return lo
        f = lambda p: self._junction_inflow(j, p, valve_areas, pressure_of)  # noqa: E731
        return _illinois(f, lo, hi, f(lo), f(hi))

    def _junction_flows(self, j, p, valve_areas, pressure_of, hose_q, supply, exhaust):
        """Record the link flows of junction ``j`` at its solved pressure, with the residual
        moved onto the largest flow so that the junction stores exactly nothing."""
        terms = []  # (magnitude, kind, index)
        T0 = self.T0
        residual = 0.0
        for k, other, sign in self._junction_hoses[j]:
            po, _ = pressure_of(other)
            q_in = self.hoses[k].flow(po, p, T0)
            hose_q[k] = q_in * sign  # sign +1: junction is end b, so a->b flow is the inflow
            residual += q_in
            terms.append((abs(q_in), "hose", k, sign))
        p_src = self.source_pressure
        for i in self._junction_valves[j]:
            S_in, S_out = valve_areas[i]
            q_in, q_out = _valve_flows(self.valve_model, S_in, S_out, p, T0, p_src)
            supply[i], exhaust[i] = q_in, q_out
            residual += q_in - q_out
            if q_in:
                terms.append((abs(q_in), "supply", i, 1.0))
            if q_out:
                terms.append((abs(q_out), "exhaust", i, -1.0))
        if not terms or residual == 0.0:
            return
        _, kind, idx, sign = max(terms, key=lambda t: t[0])
        if kind == "hose":
            hose_q[idx] -= residual * sign
        elif kind == "supply":
            supply[idx] -= residual
        else:
            exhaust[idx] += residual


def _valve_flows(vm, S_in, S_out, p, T, p_src):
    """Supply (tank->port, check valve) and exhaust (port->atmosphere) flows for given areas."""
    q_in = orifice_flow(S_in, p_src[_TANK], T, p, T, vm.b, vm.laminar_ratio) if S_in else 0.0
    if vm.check_valve and q_in < 0.0:
        q_in = 0.0
    q_out = orifice_flow(S_out, p, T, p_src[_ATM], T, vm.b, vm.laminar_ratio) if S_out else 0.0
    return q_in, q_out


def _illinois(f, lo, hi, f_lo, f_hi, rtol=1e-13, max_iter=100):
    """Root of a decreasing function on ``[lo, hi]`` with ``f(lo) >= 0 >= f(hi)``
    (Illinois variant of regula falsi: bracketing, superlinear)."""
    if f_lo <= 0.0:
        return lo
    if f_hi >= 0.0:
        return hi
    side = 0
    for _ in range(max_iter):
        p = (lo * f_hi - hi * f_lo) / (f_hi - f_lo)
        if not lo < p < hi:
            p = 0.5 * (lo + hi)
        fp = f(p)
        if fp == 0.0:
            return p
        if fp > 0.0:
            lo, f_lo = p, fp
            if side == 1:
                f_hi *= 0.5
            side = 1
        else:
            hi, f_hi = p, fp
            if side == -1:
                f_lo *= 0.5
            side = -1
        if hi - lo <= rtol * hi:
            break
    return 0.5 * (lo + hi)


def output_names(network):
    """Names of the pneumatic model's outputs, in the order :func:`outputs` returns them."""
    names = [f"F_{c}" for c in CORNERS] + [f"p_{c}" for c in CORNERS] + [f"m_{c}" for c in CORNERS]
    names += [f"mdot_{v}" for v in network.valve_names]
    return names + ["m_total", "m_tank_used", "m_vented"]


def outputs(network, y, x, evaluation=None, mass_in_transit=0.0):
    """The pneumatic outputs at state ``y`` and compressions ``x`` as a list (see
    :func:`output_names`): forces [N], absolute pressures [Pa], air masses [kg], net valve flow
    into the airsprings (supply minus exhaust) [kg/s], total air mass (nodes plus air in
    transit), air taken from the tank and vented [kg]."""
    ev = evaluation if evaluation is not None else network.evaluate(y, x)
    p = ev["p_cap"]
    out = [(p[i] - network.params.p_atm) * network.springs[i].area(x[i]) for i in range(4)]
    out += p[:4] + list(y[:4])
    out += [s - e for s, e in zip(ev["supply"], ev["exhaust"])]
    out += [network.total_air_mass(y) + mass_in_transit, y[network.i_tank], y[network.i_vent]]
    return out
