"""A plumbing layout compiled into one state-derivative function (docs/model.md sections 2-3).

:class:`PneumaticNetwork` turns a :class:`~pneumaroll.layout.Layout` and a
:class:`~pneumaroll.parameters.PneumaticParams` into a :class:`~pneumaroll.plan.NetworkPlan`
(the structure) and the parameter values the kernels read (:meth:`kernel_constants`), then
evaluates flows with plain floats (this is the inner loop of every integrator).

State vector ``y`` (see :attr:`PneumaticNetwork.state_names`)::

    [ air mass of each capacitive node (airsprings ml, mr, rl, rr first, then volumes) [kg],
      spool position of each valve (only when tau_valve > 0) [m],
      air taken from the tank [kg], air vented to atmosphere [kg] ]

Air mass is conserved by construction: every link flow is subtracted from one node and added
to another (or booked to the tank / the vent).  Junctions (zero volume) get their pressure from
the flow balance, solved per junction by a safeguarded Newton iteration with analytic slopes
(hose law in ``p1^2 - p2^2``, orifice law in the pressure ratio) inside the bracket spanned by
the pressures around it; the small remaining residual is put onto the junction's largest flow,
so the balance is exact to round-off.  The solve can start from a caller's guess (the
fixed-step integrator passes the previous stage's solution, so one or two Newton evaluations
suffice); without one it starts from the closed-valve laminar balance.  The result does not
depend on the guess beyond the solver tolerance (``JUNCTION_RTOL``).

The evaluation itself is generated per plan (:mod:`pneumaroll.kernel`) and bound to each
network's parameters and work lists: :attr:`PneumaticNetwork.rates`,
:attr:`~PneumaticNetwork.substep`, :attr:`~PneumaticNetwork.forces`,
:attr:`~PneumaticNetwork.airsprings`, junction solves included.
"""
from __future__ import annotations

import dataclasses
import math

from .airspring import Airspring
from .end_stops import END_STOP_LAW, stop_coefficients
from .hose import HoseGeometry
from .junction import JUNCTION_ATOL, JUNCTION_MAX_ITER, JUNCTION_RTOL
from .kernel import build_kernels
from .inline import Law
from .kernel_constants import kernel_constants
from .interface import pneumatic_interface
from .orifice import FLOW_CONSTANT
from .layout import VALVE_PARAMETERS
from .parameters import ParameterError, PneumaticParams, element_parameter_name
from .plan import NetworkPlan, NodeKind, Source
from .valve import LevelingValveModel

__all__ = ["JUNCTION_ATOL", "JUNCTION_MAX_ITER", "JUNCTION_RTOL", "PneumaticNetwork",
           "Workspace", "check_parameters", "layout_output_names", "output_names", "outputs",
           "plan_choices"]


def check_parameters(layout, params):
    """Raise :class:`~pneumaroll.parameters.ParameterError` where the parameters and the
    layout's elements' own values do not make a network: some valves with a spool lag and
    others without (a lag is a state of every valve), or error-controlled sub-steps with a
    delayed hose (packets of air in transit arrive on the grid of fixed sub-steps).  The
    message names the valve or the hoses."""
    lags = [params.valve_parameter(v, "tau_valve") for v in layout.valves]
    if (params.tau_valve > 0.0 or any(tau > 0.0 for tau in lags)) and not all(
            tau > 0.0 for tau in lags):
        lagging = [v.name for v, tau in zip(layout.valves, lags) if tau > 0.0]
        still = [v.name for v, tau in zip(layout.valves, lags) if not tau > 0.0]
        raise ParameterError(f"valve {still[0]!r} has no spool lag (tau_valve 0) while "
                             f"valve {lagging[0]!r} has one: either every valve lags or none "
                             "does; give it a tau_valve of its own or set the layout's "
                             "(pneumatics.tau_valve; in a layout file, [defaults] tau_valve)")
    _check_heat_model(layout, params)
    if params.substep_tolerance:
        plan = NetworkPlan.from_layout(layout, transport_delay=params.transport_delay)
        if plan.delayed_hoses:
            names = ", ".join(plan.hose_names[k] for k in plan.delayed_hoses)
            raise ParameterError(f"substep_tolerance > 0 needs fixed sub-steps: the hoses "
                                 f"{names} have a transport delay, whose packets of air in "
                                 "transit arrive on the grid of fixed sub-steps")


def _check_heat_model(layout, params):
    """What the airsprings' heat model needs: a gas exponent above 1 (its c_v is
    R / (n - 1)), rigid bags (no radial compliance) and valves that feed junctions (a valve
    on an airspring would exhaust air at the polytropic temperature)."""
    if not params.heat_transfer_coefficient > 0.0:
        return
    if params.n <= 1.0:
        raise ParameterError(f"heat_transfer_coefficient > 0 needs n > 1 (the heat model's "
                             f"air has c_v = R / (n - 1)), got n = {params.n!r}")
    if params.radial_compliance:
        raise ParameterError("heat_transfer_coefficient > 0 needs radial_compliance 0: the "
                             "heat model does not cover a compliant bag")
    on_spring = [v.name for v in layout.valves if next(
        n.kind for n in layout.nodes if n.name == v.port) == "airspring"]
    if on_spring:
        raise ParameterError(f"heat_transfer_coefficient > 0 needs every valve to feed a "
                             f"junction: valve {on_spring[0]!r} feeds an airspring directly")


def plan_choices(params, valve_lags):
    """The structural choices the parameters make (keywords of
    :meth:`~pneumaroll.plan.NetworkPlan.from_layout`): a spool lag when any valve has one
    (``valve_lags``: each valve's ``tau_valve``), the layout-wide transport delay, radially
    compliant airsprings, the heat model.  One function, so that a native model can trace
    which plan a parameter set selects (:mod:`pneumaroll.network_c`)."""
    return {"has_lag": params.tau_valve > 0.0 or any(tau > 0.0 for tau in valve_lags),
            "transport_delay": params.transport_delay,
            "compliant_springs": params.radial_compliance != 0.0,
            "has_heat": params.heat_transfer_coefficient > 0.0}


class Workspace:
    """The lists one evaluation fills (read right after by :meth:`PneumaticNetwork.evaluate`
    and the stepper): capacitive pressures followed by the tank and atmosphere pressures
    (``p``, one list indexed by every link end), junction pressures, hose flows (a to b),
    valve supply and exhaust flows, valve areas and sensed positions, and per hose the air
    leaving each end (``dep``, delayed hoses only)."""

    def __init__(self, plan, source_pressure):
        n_h, n_v = len(plan.hoses), plan.n_valves
        self.p = [0.0] * plan.n_cap + list(source_pressure)
        self.pj = [0.0] * len(plan.junctions)
        self.hq = [0.0] * n_h
        self.sup = [0.0] * n_v
        self.exh = [0.0] * n_v
        self.s_in = [0.0] * n_v
        self.s_out = [0.0] * n_v
        self.sensed = [0.0] * n_v
        self.dep = [[0.0, 0.0] for _ in range(n_h)]


class PneumaticNetwork:
    """The compiled pneumatic model of one layout.

    Parameters
    ----------
    layout : Layout
        The plumbing description.
    params : PneumaticParams, optional
        Defaults to the layout's own defaults (dead band and hose diameter).
    valve_model : LevelingValveModel, optional
        Defaults to the one the parameters describe (with a check valve).

    Attributes
    ----------
    plan : NetworkPlan
        The structure.
    work : Workspace
        What the last evaluation left: pressures, flows, junction pressures.
    rates : callable
        ``rates(y, x, dy, arrivals=None, guess=None)`` writes ``dy/dt`` into the list ``dy``
        (length :attr:`n_state`) and fills :attr:`work`.  ``x`` are the compressions ml, mr,
        rl, rr [m]; ``arrivals`` an extra inflow per capacitive node [kg/s] (delayed hose
        outflows, from the fixed-step integrator: delayed hoses then contribute only their
        departures, left in ``work.dep[k] = [from_a, from_b]``); ``guess`` a start for each
        junction's pressure iteration [Pa].
    substep : callable
        ``substep(y, x0, v, acc, off, h, arrivals, pj, dpj)``: one classical RK4 sub-step of
        length ``h`` starting ``off`` into a step along the compressions
        ``x0 + v s + acc s^2 / 2`` (``acc``: their second time derivatives [m/s^2]), the junction
        guesses ``pj``, ``dpj`` updated in place; returns ``(new_y, departures)``.
    forces, airsprings : callable
        ``forces(y, x, v=None)``: the airspring forces ``(p - p_a) A(x)`` plus the end stops' at
        the compression rates ``v`` (None: at rest) [N]; ``airsprings(y, x, v=None)``:
        those followed by the four absolute pressures [Pa].
    """

    def __init__(self, layout, params=None, valve_model=None):
        if params is None:
            params = PneumaticParams.for_layout(layout)
        self.layout = layout
        self.params = params
        self.valve_model = valve_model or LevelingValveModel.from_params(params)
        # Each valve's own model: the layout's, with the valve's own values where it has them.
        self.valve_models = [
            dataclasses.replace(self.valve_model, **{
                field: params.valve_parameter(v, name) for field, name in VALVE_PARAMETERS.items()
                if hasattr(params, element_parameter_name(name, v.name))})
            for v in layout.valves]
        # Each valve's spool lag: its own (tau_valve_<valve>) or the layout's.
        self.valve_lags = [params.valve_parameter(v, "tau_valve") for v in layout.valves]
        check_parameters(layout, params)
        choices = plan_choices(params, self.valve_lags)
        self.has_lag = choices["has_lag"]
        plan = self.plan = NetworkPlan.from_layout(
            layout, check_valve=self.valve_model.check_valve, **choices)
        self.cap_names = list(plan.cap_names)
        self.junction_names = list(plan.junction_names)
        self.hose_names = list(plan.hose_names)
        self.valve_names = list(plan.valve_names)
        self.n_cap = plan.n_cap
        self.n_valves = plan.n_valves
        self.i_lag, self.i_tank, self.i_vent = plan.i_lag, plan.i_tank, plan.i_vent
        self.n_state = plan.n_state
        self.delayed_hoses = list(plan.delayed_hoses)
        self.source_pressure = (params.tank_pressure, params.p_atm)
        self.T0 = params.T0

        # A hose's length is its parameter hose_length_<hose> where the set has one.
        self.hoses = [HoseGeometry(params.hose_length(h), h.diameter or params.hose_diameter)
                      for h in layout.hoses]
        self.hose_coefficients = [h.coefficients(self.T0) for h in self.hoses]
        # Each delayed hose's delay: its own where the layout gives one, else L / c (eq 9).
        self.delays = {k: params.hose_delay(layout.hoses[k]) or self.hoses[k].delay
                       for k in self.delayed_hoses}
        # Half of each hose's volume goes to each capacitive end (docs/model.md 2.3: a lumped pipe
        # volume represents the compressibility that the paper's eq 10 attenuation stands for).
        dead = [0.0] * self.n_cap
        if params.lump_hose_volume:
            for geom, link in zip(self.hoses, plan.hoses):
                for end in (link.a, link.b):
                    if end.kind == NodeKind.CAPACITIVE:
                        dead[end.index] += 0.5 * geom.volume
        self.dead_volumes = dead
        # An airspring's own volume at design height where the layout gives one (V0_<corner>).
        node_of = {n.name: n for n in layout.nodes}
        self.springs = [Airspring.from_params(params, dead_volume=dead[i],
                                              V0=params.node_volume(node_of[plan.cap_names[i]]))
                        for i in range(4)]
        # Extra volumes use the airspring law with a fixed volume and the static pressure.
        self.volumes = [params.node_volume(node_of[name]) + dead[i]
                        for i, name in enumerate(plan.cap_names) if i >= 4]
        # The heat model's wall conductance per airspring, h A_wall [W/K].
        self.wall_conductances = [params.heat_transfer_coefficient * s.wall_area()
                                  for s in self.springs]
        self.orifice_k = FLOW_CONSTANT / math.sqrt(self.T0)  # C / sqrt(T) of air at T0
        self.stop_coefficients = stop_coefficients(params)  # the end stops' (pneumaroll.end_stops)
        self.work = Workspace(plan, self.source_pressure)
        self._bind_kernels()

    def _bind_kernels(self):
        kernels = build_kernels(self.plan, self.kernel_constants(), self.work,
                                self.cap_valve_flows, self.springs)
        self.rates, self.substep = kernels.rates, kernels.substep
        self.forces, self.airsprings = kernels.forces, kernels.airsprings

    def kernel_constants(self):
        """The parameter values the generated kernels read, by name
        (:data:`pneumaroll.kernel_constants.KERNEL_CONSTANTS`)."""
        return kernel_constants(self)

    def __getstate__(self):
        state = dict(self.__dict__)
        for name in ("rates", "substep", "forces", "airsprings"):
            state.pop(name, None)  # generated code does not pickle; bound again on load
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        self._bind_kernels()

    # ----------------------------------------------------------------------------- state
    @property
    def state_names(self):
        return self.plan.state_names

    def initial_state(self):
        """Static state: every capacitive node at the static pressure, valves centred."""
        y = [0.0] * self.n_state
        for i in range(4):
            y[i] = self.springs[i].m0
        rho0 = self.springs[0].rho0
        for k, V in enumerate(self.volumes):
            y[4 + k] = rho0 * V
        if self.plan.has_heat:  # the air at T0, at its reference density: theta = T0
            y[self.plan.i_heat:self.plan.i_heat + 4] = [self.T0] * 4
        return y

    def total_air_mass(self, y):
        """Air in the capacitive nodes [kg] (junctions hold none)."""
        return math.fsum(y[:self.n_cap])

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
        work = self.work
        departures = {}
        if arrivals is not None:
            departures = {k: tuple(work.dep[k]) for k in self.delayed_hoses}
        return {"dm": dy[:self.n_cap], "tank": dy[self.i_tank], "vent": dy[self.i_vent],
                "hose": list(work.hq), "supply": list(work.sup), "exhaust": list(work.exh),
                "p_cap": work.p[:self.n_cap], "p_junction": list(work.pj),
                "departures": departures, "sensed": list(work.sensed), "dy": dy}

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
        return [s - e for s, e in zip(self.work.sup, self.work.exh)]

    # ------------------------------------------------------------------------- junctions
    def valve_crossing(self, x, v, h):
        """The time from now to the first valve opening or closing within ``h`` while the
        compressions move as ``x + v s``, or None.

        Each valve opens or closes where its sensed compression (one airspring's, or the mean
        of a pair's: ``VALVE_AREAS_LAW``'s ``x_s``) crosses its own dead band's edges
        ``+-dead_band``; along a straight path that instant is a linear function's root.  A
        crossing within round-off of the start is the one a step just ended at (the host set
        ``x`` a few ulps short of the edge): not a new one."""
        first = None
        for port, valve in zip(self.plan.valves, self.valve_models):
            xs, vs = _sensed(port.sensors, x), _sensed(port.sensors, v)
            if not (math.isfinite(xs) and math.isfinite(vs)):
                continue
            s = VALVE_CROSSING_LAW.function(xs, vs, valve.dead_band, h)
            if s > 0.0 and (first is None or s < first):
                first = s
        return first

    def cap_valve_flows(self, i, p):
        """Supply and exhaust of valve ``i`` whose port is a capacitive node (air at the
        node's polytropic temperature), with the pressures ``p`` of :attr:`Workspace.p`."""
        idx = self.plan.valves[i].port.index
        T = self.springs[0].temperature(p[idx])
        T0 = self.T0
        return self.valve_models[i].port_flows(self.work.sensed[i], p[idx], T,
                                           self.source_pressure[Source.TANK], T0,
                                           self.source_pressure[Source.ATMOSPHERE], T0)


VALVE_CROSSING_LAW = Law("valve_crossing", ("xs", "vs", "dead_band", "h"), ("s",), """
s = -1.0
if vs != 0.0:
    t = (dead_band - xs) / vs
    if 1e-12 * h < t and t < h:
        s = t
    t = (-dead_band - xs) / vs
    if 1e-12 * h < t and t < h and (s < 0.0 or t < s):
        s = t
""", "The first time within h a valve's sensed compression xs, moving at vs, crosses an edge "
     "of its dead band (-1: none); a crossing within round-off of the start is the one a step "
     "just ended at, not a new one.")
"""One valve's next opening or closing along a straight path (the native FMUs' C is translated
from it)."""


def _sensed(sensors, values):
    """What a valve's arm senses of ``values``: its airspring's, or the mean of a pair's, as
    the kernels compute it (``kernel_source._sensed``)."""
    if len(sensors) == 1:
        return values[sensors[0]]
    a, b = sensors
    return 0.5 * (values[a] + values[b])


def output_names(network):
    """Names of the pneumatic model's outputs, in the order :func:`outputs` returns them."""
    return layout_output_names(network.layout)


def layout_output_names(layout):
    """:func:`output_names` of any network of ``layout`` (no network needs to be built): its
    interface table's outputs (:func:`pneumaroll.interface.pneumatic_interface`)."""
    return pneumatic_interface(layout).output_names


def outputs(network, y, x, evaluation=None, mass_in_transit=0.0, guess=None, full=True, v=None):
    """The pneumatic outputs at state ``y``, compressions ``x`` and compression rates ``v``
    (None: at rest; only the end stops' damping reads them) as a list (see
    :func:`output_names`): forces [N], absolute pressures [Pa], air masses [kg], net valve flow
    into the airsprings (supply minus exhaust) [kg/s], total air mass (nodes plus air in
    transit), air taken from the tank and vented [kg].

    ``guess`` starts the junction solves (see :meth:`PneumaticNetwork.rates`).  With
    ``full=False`` only forces, pressures and masses are computed (no junction solve) and the
    valve flows are NaN placeholders.
    """
    if evaluation is not None or (full and network.n_valves):
        if evaluation is not None:
            p = evaluation["p_cap"]
            net_flows = [s - e for s, e in zip(evaluation["supply"], evaluation["exhaust"])]
        else:
            net_flows = network.valve_net_flows(y, x, guess)
            p = network.work.p  # the pressures of that evaluation
        p_atm = network.params.p_atm
        x_jounce, x_rebound, *stops = network.stop_coefficients
        rates = v if v is not None else [0.0] * 4
        out = [(p[i] - p_atm) * network.springs[i].area(x[i])
               + END_STOP_LAW.function(x[i], rates[i], x_jounce, x_rebound, *stops)
               for i in range(4)]
        out += p[:4]
    else:
        out = network.airsprings(y, x, v)  # forces and pressures, no junction solve
        net_flows = [math.nan if not full else 0.0] * network.n_valves
    out += y[:4]
    out += net_flows
    out += [network.total_air_mass(y) + mass_in_transit, y[network.i_tank], y[network.i_vent]]
    return out
