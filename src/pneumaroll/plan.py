"""The compiled structure of a plumbing layout: what connects to what, as typed data.

A :class:`NetworkPlan` is what is left of a :class:`~pneumaroll.layout.Layout` once names are
resolved to indices: the capacitive nodes (the four airsprings first, then extra volumes), the
hoses with their two ends, each junction with the hoses and valves on it, and the valves with
their port and sensed corner.  It holds no parameter values, only the few structural choices
that parameters make (a valve lag or the heat model adds states, a transport delay adds departures, a radial
compliance needs the airspring's own iteration).  So one plan serves every parameter set of a
layout: the network (:class:`~pneumaroll.network.PneumaticNetwork`: sizes, state names, dead
volumes, constants), the stepper, the kernel generator (:mod:`pneumaroll.kernel`) and the
tests' reference all read it, and it keys the cache of generated kernels.

Every class is frozen and hashable.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass

from .layout import CORNERS, SOURCES


class _Named(enum.IntEnum):
    def __repr__(self):  # evaluable, so that a plan's repr is Python source
        return f"{type(self).__name__}.{self.name}"


class NodeKind(_Named):
    """What a hose end or a valve port is attached to."""

    CAPACITIVE = 0
    """An airspring or an extra volume: holds air, its mass is a state."""
    JUNCTION = 1
    """No volume: its pressure follows from the flow balance."""
    SOURCE = 2
    """The tank or the atmosphere: a fixed pressure."""


class Source(_Named):
    """Index of a source node (the order of :data:`pneumaroll.layout.SOURCES`)."""

    TANK = 0
    ATMOSPHERE = 1


@dataclass(frozen=True)
class End:
    """One end of a link: ``kind`` and the index among the nodes of that kind."""

    kind: NodeKind
    index: int


@dataclass(frozen=True)
class HoseLink:
    """Hose ``index`` from end ``a`` to end ``b`` (positive flow is a to b).

    ``delayed``: the hose carries a transport delay (only between two capacitive nodes: an
    algebraic junction has no storage to absorb a delayed arrival).
    """

    index: int
    a: End
    b: End
    delayed: bool = False


@dataclass(frozen=True)
class JunctionHose:
    """A hose seen from a junction: the hose, its other end, and ``sign`` +1.0 when the
    junction is the hose's end b (the a-to-b flow is then the junction's inflow), -1.0 when it
    is end a."""

    hose: int
    other: End
    sign: float


@dataclass(frozen=True)
class ValvePort:
    """Leveling valve ``index``: port A on node ``port``, arm on the corners ``sensors``
    (0-3): one, or two whose mean compression the arm senses."""

    index: int
    port: End
    sensors: tuple[int, ...]


@dataclass(frozen=True)
class JunctionPlan:
    """Junction ``index``: the hoses and the valves (indices) attached to it."""

    index: int
    hoses: tuple[JunctionHose, ...]
    valves: tuple[int, ...]


@dataclass(frozen=True)
class NetworkPlan:
    """The structure of one compiled network (see the module docstring)."""

    layout: str
    cap_names: tuple[str, ...]
    junction_names: tuple[str, ...]
    hose_names: tuple[str, ...]
    valve_names: tuple[str, ...]
    hoses: tuple[HoseLink, ...]
    junctions: tuple[JunctionPlan, ...]
    valves: tuple[ValvePort, ...]
    has_lag: bool = False
    """A first-order spool lag per valve (``tau_valve > 0``): one more state each."""
    compliant_springs: bool = False
    """The airsprings have a radial compliance: their pressure is their own fixed-point
    iteration (:data:`~pneumaroll.airspring.COMPLIANT_PRESSURE_LAW`, inlined)."""
    check_valve: bool = True
    """A check valve blocks flow from port A back to the tank."""
    has_heat: bool = False
    """The airsprings' heat model (``heat_transfer_coefficient > 0``): a potential temperature
    per airspring, four more states."""

    @classmethod
    def from_layout(cls, layout, *, has_lag=False, transport_delay=False,
                    compliant_springs=False, check_valve=True, has_heat=False):
        """The plan of ``layout`` with the given structural choices."""
        caps = sorted((n for n in layout.nodes if n.kind == "airspring"),
                      key=lambda n: CORNERS.index(n.name))
        caps += [n for n in layout.nodes if n.kind == "volume"]
        junctions = [n.name for n in layout.nodes if n.kind == "junction"]
        ends = {n.name: End(NodeKind.CAPACITIVE, i) for i, n in enumerate(caps)}
        ends.update({name: End(NodeKind.JUNCTION, j) for j, name in enumerate(junctions)})
        ends.update({name: End(NodeKind.SOURCE, s) for s, name in enumerate(SOURCES)})
        cap = NodeKind.CAPACITIVE
        # A hose's own delay (Layout: True, False or seconds) before the layout-wide switch.
        hoses = tuple(
            HoseLink(k, ends[h.a], ends[h.b],
                     delayed=bool(transport_delay if h.delay is None else h.delay is not False)
                     and ends[h.a].kind == cap and ends[h.b].kind == cap)
            for k, h in enumerate(layout.hoses))
        valves = tuple(ValvePort(i, ends[v.port], tuple(CORNERS.index(s) for s in v.sensors))
                       for i, v in enumerate(layout.valves))
        plans = []
        for j in range(len(junctions)):
            here = End(NodeKind.JUNCTION, j)
            attached = []
            for hose in hoses:
                if hose.a == here:
                    attached.append(JunctionHose(hose.index, hose.b, -1.0))
                if hose.b == here:
                    attached.append(JunctionHose(hose.index, hose.a, +1.0))
            plans.append(JunctionPlan(j, tuple(attached),
                                      tuple(v.index for v in valves if v.port == here)))
        return cls(layout=layout.name, cap_names=tuple(n.name for n in caps),
                   junction_names=tuple(junctions), hose_names=tuple(h.name for h in layout.hoses),
                   valve_names=tuple(v.name for v in layout.valves), hoses=hoses,
                   junctions=tuple(plans), valves=valves, has_lag=has_lag,
                   compliant_springs=compliant_springs, check_valve=check_valve,
                   has_heat=has_heat)

    # ------------------------------------------------------------------ sizes and indices
    @property
    def n_cap(self):
        """Capacitive nodes: the four airsprings, then the extra volumes."""
        return len(self.cap_names)

    @property
    def n_valves(self):
        return len(self.valves)

    @property
    def i_lag(self):
        """State index of the first spool position (with a valve lag)."""
        return self.n_cap

    @property
    def i_heat(self):
        """State index of the first airspring's potential temperature (with the heat model)."""
        return self.n_cap + (self.n_valves if self.has_lag else 0)

    @property
    def i_tank(self):
        """State index of the air taken from the tank."""
        return self.i_heat + (4 if self.has_heat else 0)

    @property
    def i_vent(self):
        """State index of the air vented to atmosphere."""
        return self.i_tank + 1

    @property
    def n_state(self):
        return self.i_vent + 1

    @property
    def state_names(self):
        names = [f"m_{n}" for n in self.cap_names]
        if self.has_lag:
            names += [f"spool_{v}" for v in self.valve_names]
        if self.has_heat:
            names += [f"theta_{n}" for n in self.cap_names[:4]]
        return names + ["m_tank_used", "m_vented"]

    # ------------------------------------------------------------------ link groups
    @property
    def delayed_hoses(self):
        """Indices of the hoses with a transport delay."""
        return tuple(h.index for h in self.hoses if h.delayed)

    @property
    def cap_hoses(self):
        """Hoses between two capacitive nodes (their flow needs no junction solve)."""
        cap = NodeKind.CAPACITIVE
        return tuple(h for h in self.hoses if h.a.kind == cap and h.b.kind == cap)

    @property
    def source_hoses(self):
        """Hoses with an end on the tank or the atmosphere."""
        return tuple(h for h in self.hoses if NodeKind.SOURCE in (h.a.kind, h.b.kind))

    @property
    def junction_cap_ends(self):
        """``(hose, capacitive node, sign)`` for each capacitive end of a junction hose: the
        node loses the a-to-b flow if it is end a (sign -1.0), gains it if it is end b."""
        return tuple(
            (h.index, end.index, sign)
            for h in self.hoses if NodeKind.JUNCTION in (h.a.kind, h.b.kind)
            for end, sign in ((h.a, -1.0), (h.b, 1.0)) if end.kind == NodeKind.CAPACITIVE)

    @property
    def cap_valves(self):
        """Valves whose port is a capacitive node."""
        return tuple(v.index for v in self.valves if v.port.kind == NodeKind.CAPACITIVE)

    def pressure_slot(self, end):
        """Index of ``end``'s pressure in a list of the capacitive pressures followed by the
        source pressures (a junction has none there)."""
        if end.kind == NodeKind.CAPACITIVE:
            return end.index
        if end.kind == NodeKind.SOURCE:
            return self.n_cap + end.index
        raise ValueError(f"junction {self.junction_names[end.index]!r} has no fixed pressure slot")
