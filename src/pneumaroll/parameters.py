"""Typed, validated parameter sets (docs/model.md section 7).

Values are the SI column of docs/model.md section 7 (the paper's Table 1 and 2 SI values).

Every parameter is a dataclass field carrying its SI unit, a description and whether the paper
gives it or it is **assumed**.  One table (:meth:`ParameterSet.table`) drives validation, the
FMU parameter lists and the CLI's ``--set NAME=VALUE``, so names and units are defined once.
"""
from __future__ import annotations

import dataclasses
import functools
import math
import re
from dataclasses import dataclass, field

from . import constants
from .naming import did_you_mean
from .errors import UserError

_CHECKS = {
    "positive": (lambda v: v > 0, "must be > 0"),
    "nonnegative": (lambda v: v >= 0, "must be >= 0"),
    "open_unit": (lambda v: 0 < v < 1, "must lie in (0, 1)"),
    "any": (lambda v: True, ""),
}


@dataclass(frozen=True)
class Plausible:
    """The values a parameter can have on a real truck, generously: ``low``-``high`` [SI],
    shown in ``unit`` (any unit of its dimension, ``"mm"``), for the reason ``why``.

    Beyond validity (``check``, ``limits``: what the equations accept), a value outside it is
    a slip, most often a number in another unit (``dead_band = 4`` meant as mm is 4 m): the
    orchestrator refuses what a user gives outside it and suggests the unit that lands inside
    (``orchestrator/inputs/plausibility.py``).  The parameter sets themselves do not check it,
    so a study of the model beyond real trucks stays possible from Python."""

    low: float
    high: float
    unit: str
    why: str


def parameter(default, unit, description, *, check="positive", assumed=False, limits=None,
              plausible=None):
    """Declare one parameter: its default, SI unit, description and validity check.

    Parameters
    ----------
    default : float or bool
        Default value in SI units.
    unit : str
        SI unit (``"Pa"``, ``"m"``, ``"1"`` for dimensionless, ``""`` for flags).
    description : str
        One line that says what the parameter is.
    check : {"positive", "nonnegative", "open_unit", "any"}
        Validity rule applied on construction.
    assumed : bool
        True where the paper gives no value and this is a documented default.
    limits : tuple of float, optional
        ``(lowest, highest)`` valid value (inclusive, SI), beyond ``check``: where a value is
        legal in sign but outside what the model is meant for (or would never finish).
    plausible : tuple, optional
        ``(low, high, unit, why)``: the :class:`Plausible` range of a dimensioned parameter.
    """
    return field(default=default, metadata={
        "unit": unit, "description": description, "check": check, "assumed": assumed,
        "limits": limits, "plausible": Plausible(*plausible) if plausible else None})


def borrowed_fields(cls, names):
    """``make_dataclass`` field specs of the parameters ``names`` of the set ``cls``, with its
    defaults and table rows: a set that shares another's rows describes the same thing."""
    own = {f.name: f for f in dataclasses.fields(cls)}
    return [(name, float, field(default=own[name].default, metadata=own[name].metadata))
            for name in names]


def valid_range(metadata, default=None):
    """The valid range of a parameter as text: ``"> 0"``, ``"[1e-05, 0.01]"``, ``"true/false"``."""
    if isinstance(default, bool):
        return "true/false"
    if metadata.get("limits"):
        lo, hi = metadata["limits"]
        return f"[{lo:g}, {hi:g}]"
    return {"positive": "> 0", "nonnegative": ">= 0", "open_unit": "(0, 1)", "any": "any"}[metadata["check"]]


class ParameterError(UserError):
    """A parameter value or name is invalid; the message names the parameter."""


SMALLEST_SUBSTEP_TOLERANCE = 1e-12
"""Smallest positive ``substep_tolerance``: below it the error estimate of step doubling
measures the junction solves' round-off, and the sub-step would shrink to its floor."""


@dataclass(frozen=True)
class ParameterSet:
    """Base of the parameter sets: validation on construction and a metadata table."""

    PREFIX = ""
    """The dotted prefix of the set's names in messages (``"truck."``)."""

    NOT_PARAMETERS = {}
    """Names of the paper's values that no equation reads, so they are deliberately not
    parameters (an FMU parameter that changes nothing would mislead): name -> why."""

    def __post_init__(self):
        for f in dataclasses.fields(self):
            object.__setattr__(self, f.name, self._valid(f, getattr(self, f.name)))
        self._check_consistency()

    @classmethod
    def check_one(cls, name, value):
        """``value`` of parameter ``name`` as construction would store it, or the
        :class:`ParameterError` construction would raise (before the set exists)."""
        return cls._valid(next(f for f in dataclasses.fields(cls) if f.name == name), value)

    @classmethod
    def _valid(cls, f, value):
        if isinstance(f.default, bool):
            if not isinstance(value, (bool, int)) or value not in (0, 1, True, False):
                raise ParameterError(f"{f.name} must be a boolean, got {value!r}")
            return bool(value)
        try:
            value = float(value)
        except (TypeError, ValueError):
            raise ParameterError(f"{f.name} must be a number, got {value!r}") from None
        if not math.isfinite(value):
            raise ParameterError(f"{f.name} must be finite, got {value!r}")
        ok, rule = _CHECKS[f.metadata["check"]]
        if not ok(value):
            unit = f.metadata["unit"]
            shown = f"{value!r} {unit}" if unit and unit != "1" else repr(value)
            raise ParameterError(f"{cls.PREFIX}{f.name} {rule} (in {unit or 'SI'}), got "
                                 f"{shown}")
        limits = f.metadata.get("limits")
        if limits and not limits[0] <= value <= limits[1]:
            raise ParameterError(f"{f.name} must lie in {valid_range(f.metadata)} "
                                 f"{f.metadata['unit']}, got {value!r}")
        return value

    def _check_consistency(self):
        """Cross-parameter checks; subclasses override."""

    @classmethod
    def table(cls):
        """Rows ``(name, default, unit, description, assumed)`` for every parameter."""
        return [(f.name, f.default, f.metadata["unit"], f.metadata["description"],
                 f.metadata["assumed"]) for f in dataclasses.fields(cls)]

    @classmethod
    def ranges(cls):
        """``{name: valid range as text}`` for every parameter."""
        return {f.name: valid_range(f.metadata, f.default) for f in dataclasses.fields(cls)}

    @classmethod
    def plausible_ranges(cls):
        """``{name: Plausible}`` of every parameter that has a plausible range."""
        return {f.name: f.metadata["plausible"] for f in dataclasses.fields(cls)
                if f.metadata.get("plausible")}

    @classmethod
    def names(cls):
        return [f.name for f in dataclasses.fields(cls)]

    def replace(self, **changes):
        """A copy with some parameters changed; an unknown name raises :class:`ParameterError`
        that suggests the closest valid name."""
        for name in changes:
            check_name(name, self.names(), kind=f"{type(self).__name__} parameter",
                       why_not=self.NOT_PARAMETERS)
        return dataclasses.replace(self, **changes)

    def as_dict(self):
        return dataclasses.asdict(self)


def check_name(name, valid, kind="parameter", why_not=None):
    """Raise :class:`ParameterError` for a name not in ``valid``, suggesting the closest one
    or, for a name in ``why_not``, saying why it is not a parameter."""
    if name in valid:
        return
    if why_not and name in why_not:
        raise ParameterError(f"{name!r} is not a {kind}: {why_not[name]}")
    hint = did_you_mean(name, valid)
    raise ParameterError(f"unknown {kind} name {name!r}{hint}")


@dataclass(frozen=True)
class PneumaticParams(ParameterSet):
    """Parameters of the drive-axle pneumatic suspension (paper Table 1, docs/model.md 2 and 7).

    Layout-specific defaults (dead band, hose diameter) come from :meth:`for_layout`.
    All pressures named ``*_gauge`` are gauge; everything else is absolute.
    """

    PREFIX = "pneumatics."

    p0_gauge: float = parameter(482633.0, "Pa", "Airspring static pressure at design height (gauge); 70 psi", plausible=(10000.0, 1500000.0, 'kPa', 'truck airsprings work at about 3-200 psi'))
    A0: float = parameter(0.048387, "m2", "Airspring effective area at design height; 75 in2 (Table 1's 0.1936 m2 is four springs)", plausible=(0.005, 0.5, 'cm2', 'bellows of 80-800 mm effective diameter'))
    k_area: float = parameter(0.7874, "1/m", "Effective-area gradient per unit compression, A = A0 (1 + k x); 0.02 /in", plausible=(0.05, 10.0, '1/m', 'area gradients of truck airsprings, about 0.001-0.25 /in'))
    V0: float = parameter(0.01229, "m3", "Airspring volume at design height (assumed, ~A0 h0 = 75 in2 x 10 in = 750 in3; range 0.008-0.016)", assumed=True, plausible=(0.0001, 0.1, 'L', 'a 0.1 L bellows to a 100 L spring with its reservoir'))
    n: float = parameter(1.4, "1", "Polytropic exponent of the airspring air (assumed; 1 isothermal, 1.4 adiabatic)", assumed=True, limits=(1.0, 1.67))
    radial_compliance: float = parameter(0.0, "m3/Pa", "Radial elastic volume change per unit gauge pressure (eq 5 option; assumed 0 = off)", check="nonnegative", assumed=True, plausible=(0.0, 1e-07, 'L/bar', "up to 10 L of volume change per bar; the paper's springs have none"))
    heat_transfer_coefficient: float = parameter(0.0, "W/(m2.K)", "Heat transfer coefficient between the airspring air and its walls; > 0 switches on the heat model, an energy balance per airspring with a temperature state (assumed 0 = off: the polytropic law of eq 2)", check="nonnegative", assumed=True, plausible=(0.0, 10000.0, 'W/(m2.K)', 'natural to strongly forced convection of air on a wall, up to 10 kW/(m2 K)'))
    T_wall: float = parameter(constants.T_REF, "K", "Airspring wall temperature of the heat model (assumed the initial air temperature, 68 F)", assumed=True, plausible=(223.15, 373.15, 'degC', 'walls between -50 and 100 degC'))
    tank_pressure_gauge: float = parameter(827371.0, "Pa", "Supply tank pressure (gauge), ideal source; 120 psi", plausible=(50000.0, 2000000.0, 'kPa', 'truck air systems run at 7-150 psi; tanks are rated to about 290 psi'))
    T0: float = parameter(constants.T_REF, "K", "Initial air temperature; 68 F", plausible=(223.15, 373.15, 'degC', 'air between -50 and 100 degC'))
    p_atm: float = parameter(constants.P_ATM, "Pa", "Atmospheric pressure (absolute)", plausible=(50000.0, 110000.0, 'kPa', 'sea level to about 5500 m altitude'))
    dead_band: float = parameter(0.008, "m", "Leveling-valve dead band, +- (OE 0.32 in, balanced 0.16 in)", check="nonnegative", plausible=(0.0, 0.2, 'mm', "leveling valves' bands are a few mm; 200 mm holds a valve shut whatever the motion"))
    x_ramp: float = parameter(0.0127, "m", "Arm travel beyond the dead band to full valve opening (assumed 0.5 in)", assumed=True, plausible=(0.0001, 0.2, 'mm', "the valve arm's travel to full opening, a fraction of a mm to its whole stroke"))
    valve_area_supply: float = parameter(5e-6, "m2", "Leveling-valve maximum effective area, supply P->A (assumed)", check="nonnegative", assumed=True, plausible=(0.0, 0.001, 'mm2', 'orifices up to 36 mm in diameter'))
    valve_area_exhaust: float = parameter(4e-6, "m2", "Leveling-valve maximum effective area, exhaust A->T (assumed)", check="nonnegative", assumed=True, plausible=(0.0, 0.001, 'mm2', 'orifices up to 36 mm in diameter'))
    critical_ratio: float = parameter(0.528, "1", "Orifice critical pressure ratio b (assumed ideal-nozzle value)", check="open_unit", assumed=True)
    laminar_ratio: float = parameter(0.999, "1", "Pressure ratio above which orifice flow is blended to a linear law (regularisation)", check="open_unit", assumed=True)
    tau_valve: float = parameter(0.0, "s", "First-order lag of the valve spool behind the arm (0 = none, as in the paper)", check="nonnegative", assumed=True, plausible=(0.0, 1.0, 'ms', 'a spool lag up to 1 s'))
    hose_diameter: float = parameter(0.006, "m", "Hose inner diameter (OE 0.236 in, balanced 0.4 in)", plausible=(0.001, 0.5, 'mm', 'air hoses of 1 mm bore; up to 0.5 m, a pipe as wide as a volume'))
    transport_delay: bool = parameter(False, "", "Delay hose outflow by L/c with air in transit tracked (fixed sub-steps only: substep_tolerance 0)", check="any")
    lump_hose_volume: bool = parameter(True, "", "Add half of each hose's volume to each capacitive end node", check="any")
    max_substep: float = parameter(1e-3, "s", "Largest internal integration sub-step of the fixed-step integrator", assumed=True, limits=(1e-6, 1e-2))
    substep_tolerance: float = parameter(0.0, "1", "Local error per sub-step, relative to each state's scale, that step doubling keeps the RK4 sub-steps within (0 = fixed sub-steps of max_substep)", check="nonnegative", assumed=True, limits=(0.0, 1e-2))
    stroke_jounce: float = parameter(0.0889, "m", "Airspring jounce travel from design height to the bump stop (assumed 3.5 in); the bump stop acts beyond it; passing it is logged as a warning and flagged in a run's summary", assumed=True, plausible=(0.005, 0.5, 'mm', 'airspring strokes of 5 mm to 0.5 m'))
    stroke_rebound: float = parameter(0.1143, "m", "Airspring rebound travel from design height to full extension (assumed 4.5 in); the rebound limit acts beyond it; passing it is logged as a warning and flagged in a run's summary", assumed=True, plausible=(0.005, 0.5, 'mm', 'airspring strokes of 5 mm to 0.5 m'))
    # End stops (pneumaroll.end_stops): progressive, F = rate d^2 / (2 depth) at a penetration d past a limit.
    bump_stop_rate: float = parameter(1.0e6, "N/m", "Jounce bump-stop rate reached at bump_stop_depth past stroke_jounce (assumed: the internal rubber bumper takes about 12.5 kN at 1 in, 50 kN at 2 in; 0 = no stop)", check="nonnegative", assumed=True, plausible=(0.0, 1000000000.0, 'N/m', 'up to a rigid stop (a tire is about 1e6 N/m)'))
    bump_stop_depth: float = parameter(0.025, "m", "Penetration past stroke_jounce at which the bump stop reaches bump_stop_rate (assumed 1 in)", assumed=True, plausible=(0.001, 0.2, 'mm', 'rubber bumpers of 1-200 mm'))
    rebound_stop_rate: float = parameter(2.0e6, "N/m", "Rebound-limit rate reached at rebound_stop_depth past stroke_rebound (assumed: a strap or damper end, stiffer than the bumper; 0 = no limit)", check="nonnegative", assumed=True, plausible=(0.0, 1000000000.0, 'N/m', 'up to a rigid stop (a tire is about 1e6 N/m)'))
    rebound_stop_depth: float = parameter(0.01, "m", "Penetration past stroke_rebound at which the rebound limit reaches rebound_stop_rate (assumed 0.4 in)", assumed=True, plausible=(0.001, 0.2, 'mm', 'straps and damper ends of 1-200 mm'))
    # Their damping (pneumaroll.end_stops): damping (d / depth) v inside a stop, zero at contact.
    bump_stop_damping: float = parameter(0.0, "N.s/m", "Jounce bump-stop damping reached at bump_stop_depth, force damping (d / depth) v at a penetration d and compression rate v (assumed 0 = undamped; a rubber bumper's is about 2e4 N s/m, docs/model.md 2.1)", check="nonnegative", assumed=True, plausible=(0.0, 1000000.0, 'N.s/m', 'up to 5700 lbf.s/in, as the dampers'))
    rebound_stop_damping: float = parameter(0.0, "N.s/m", "Rebound-limit damping reached at rebound_stop_depth, as bump_stop_damping (assumed 0 = undamped; about 3e4 N s/m, docs/model.md 2.1)", check="nonnegative", assumed=True, plausible=(0.0, 1000000.0, 'N.s/m', 'up to 5700 lbf.s/in, as the dampers'))

    NOT_PARAMETERS = {
        "h0": "the airspring's design height (10 in) is where compressions are measured from; "
              "the model needs only the volume there, V0 (~A0 h0), and the area A0",
        "hose_roughness": "the paper's hoses (1.2e-7 m) are hydraulically smooth at these "
                          "diameters, so the hose law is Blasius's smooth-pipe friction, which "
                          "has no roughness",
    }

    @classmethod
    def for_layout(cls, layout_name, **overrides):
        """Defaults of the named layout (``"oe"`` or ``"balanced"``) with optional overrides.

        ``layout_name`` may also be a :class:`~pneumaroll.layout.Layout`.  A layout with hoses
        adds one parameter per hose, its length ``hose_length_<hose>`` (:func:`with_hoses`),
        defaulting to the layout's own length, and one per element's own value
        (:func:`element_parameters`)."""
        from .layout import LAYOUTS, Layout  # the layouts' module imports nothing of this one
        layout = layout_name if isinstance(layout_name, Layout) else LAYOUTS.get(layout_name)
        name = layout.name if layout is not None else layout_name
        # The layout's own defaults (a built-in one's from its file), the one table of them;
        # a name no layout has gets the plain defaults.
        base = dict(layout.defaults) if layout is not None else {}
        elements = element_parameters(layout) if layout is not None else ()
        if layout is not None and (layout.hoses or elements):
            cls = with_hoses(tuple((h.name, h.length) for h in layout.hoses), elements)
        for key in overrides:
            check_name(key, cls.names(), kind="pneumatics parameter", why_not=cls.NOT_PARAMETERS)
        base.update(overrides)
        return cls(**base)

    def hose_length(self, hose):
        """The length of the layout's ``hose`` [m]: its ``hose_length_<hose>`` parameter where
        this set has one (:meth:`for_layout`), else the length the layout gives."""
        return getattr(self, hose_length_name(hose.name), hose.length)

    def hose_delay(self, hose):
        """The layout's ``hose``'s own transport delay [s] (its ``hose_delay_<hose>``), or
        None: its ``L / c``."""
        return getattr(self, element_parameter_name("hose_delay", hose.name), hose.fixed_delay)

    def valve_parameter(self, valve, name):
        """The value of parameter ``name`` (``"dead_band"``, ``"x_ramp"``,
        ``"valve_area_supply"``, ``"valve_area_exhaust"``, ``"tau_valve"``) for the layout's
        ``valve``: its own
        (``dead_band_<valve>``, see :func:`element_parameters`) where this set has one, else
        the layout's."""
        return getattr(self, element_parameter_name(name, valve.name), getattr(self, name))

    def node_volume(self, node):
        """The volume [m3] of a layout's extra volume (its ``volume_<node>``), or of an
        airspring at design height (its ``V0_<corner>`` where it has its own, else ``V0``)."""
        if node.kind == "airspring":
            return getattr(self, element_parameter_name("V0", node.name), self.V0)
        return getattr(self, element_parameter_name("volume", node.name), node.volume)

    def _check_consistency(self):
        if self.V0 <= 0:
            raise ParameterError(f"V0 must be > 0, got {self.V0!r}")
        if self.tank_pressure_gauge + self.p_atm <= 0:
            raise ParameterError("tank_pressure_gauge gives a non-positive absolute pressure")
        if self.p0_gauge + self.p_atm <= 0:
            raise ParameterError("p0_gauge gives a non-positive absolute pressure")
        if 0.0 < self.substep_tolerance < SMALLEST_SUBSTEP_TOLERANCE:
            raise ParameterError(
                f"substep_tolerance must be 0 (fixed sub-steps) or at least "
                f"{SMALLEST_SUBSTEP_TOLERANCE:g} (the junction solves' round-off), got "
                f"{self.substep_tolerance!r}")
        if self.substep_tolerance and self.transport_delay:
            raise ParameterError("substep_tolerance > 0 needs transport_delay off: packets of "
                                 "air in transit arrive on the grid of fixed sub-steps")
        if self.laminar_ratio <= self.critical_ratio:
            raise ParameterError(
                f"laminar_ratio ({self.laminar_ratio}) must exceed critical_ratio ({self.critical_ratio})")

    @property
    def p0(self):
        """Airspring static pressure, absolute [Pa]."""
        return self.p0_gauge + self.p_atm

    @property
    def tank_pressure(self):
        """Tank pressure, absolute [Pa]."""
        return self.tank_pressure_gauge + self.p_atm

    @property
    def F0(self):
        """Static airspring force (p0 - p_a) A0 [N]; 23353 N (5250 lbf) by default."""
        return self.p0_gauge * self.A0


@dataclass(frozen=True)
class TruckParams(ParameterSet):
    """Parameters of the 9-DOF tri-axle tractor model (paper Table 2, docs/model.md 4 and 7)."""

    PREFIX = "truck."

    m: float = parameter(126141.885 / constants.G, "kg", "Sprung mass (loaded); 28357.8 lbf weight", plausible=(1000.0, 60000.0, 'kg', "a light truck's sprung mass to a fully loaded three-axle tractor's"))
    I_r: float = parameter(17855.7, "kg.m2", "Sprung-mass roll moment of inertia", plausible=(1000.0, 500000.0, 'kg.m2', 'the roll inertia of such a sprung mass (about m (0.4-2 m)^2)'))
    I_p: float = parameter(71422.8, "kg.m2", "Sprung-mass pitch moment of inertia", plausible=(5000.0, 2000000.0, 'kg.m2', 'the pitch inertia of such a sprung mass (about m (0.6-6 m)^2)'))
    k_f: float = parameter(121306.0, "N/m", "Front leaf-spring stiffness, per side", plausible=(10000.0, 100000000.0, 'N/m', 'leaf springs of 57 lbf/in to nearly rigid'))
    c_f: float = parameter(17049.3, "N.s/m", "Front damper, per side", check="nonnegative", plausible=(0.0, 1000000.0, 'N.s/m', 'up to 5700 lbf.s/in'))
    c_r: float = parameter(28845.6, "N.s/m", "Drive-axle damper, per corner", check="nonnegative", plausible=(0.0, 1000000.0, 'N.s/m', 'up to 5700 lbf.s/in'))
    m_uf: float = parameter(3114.97 / constants.G, "kg", "Front unsprung mass, per side (700 lbf)", plausible=(20.0, 3000.0, 'kg', "a wheel end to a heavy steer axle's half"))
    m_ur: float = parameter(4450.0 / constants.G, "kg", "Drive-axle unsprung mass, per corner (1000 lbf)", plausible=(20.0, 3000.0, 'kg', "a wheel end to a heavy drive axle's half"))
    k_tf: float = parameter(919370.0, "N/m", "Front tire stiffness, per side", plausible=(100000.0, 1000000000.0, 'N/m', 'truck tires of 570 lbf/in to nearly rigid'))
    k_tr: float = parameter(1838740.0, "N/m", "Drive-axle tire stiffness, per corner", plausible=(100000.0, 1000000000.0, 'N/m', 'truck tires (twin or single) of 570 lbf/in to nearly rigid'))
    a: float = parameter(4.1402, "m", "CG to front axle", plausible=(0.5, 15.0, 'm', 'wheelbases of trucks'))
    b1: float = parameter(0.762, "m", "CG to middle (first drive) axle", plausible=(0.0, 10.0, 'm', "the CG to an axle behind it, within a truck's length"))
    b2: float = parameter(2.1336, "m", "CG to rear drive axle", plausible=(0.0, 12.0, 'm', "the CG to an axle behind it, within a truck's length"))
    c: float = parameter(2.032, "m", "Front track", plausible=(1.0, 3.0, 'm', 'vehicle tracks (road vehicles are at most 2.6 m wide)'))
    d: float = parameter(1.9304, "m", "Drive-axle track", plausible=(1.0, 3.0, 'm', 'vehicle tracks (road vehicles are at most 2.6 m wide)'))
    r_phi: float = parameter(1.0, "m", "Roll arm: CG height above the roll axis (assumed; range 0.75-1.3)", check="nonnegative", assumed=True, plausible=(0.0, 3.0, 'm', 'a CG up to 3 m above the roll axis (a road vehicle is at most about 4 m high)'))
    r_theta: float = parameter(1.0, "m", "Pitch arm: CG height above the pitch axis (assumed)", check="nonnegative", assumed=True, plausible=(0.0, 3.0, 'm', 'a CG up to 3 m above the pitch axis (a road vehicle is at most about 4 m high)'))
    k_aux_roll: float = parameter(0.0, "N.m/rad", "Auxiliary roll stiffness of each drive axle, body to axle (assumed 0 as in the paper)", check="nonnegative", assumed=True, plausible=(0.0, 100000000.0, 'N.m/rad', 'anti-roll bars up to nearly rigid, 100 MN m/rad per axle'))
    F0: float = parameter(482633.0 * 0.048387, "N", "Static load of each drive airspring, (p0 - p_a) A0; must match the pneumatics", plausible=(1000.0, 200000.0, 'N', 'airspring loads of 225-45000 lbf'))
    # Load transfer through the axles (docs/model.md 4.2); 0 is the paper's roll-plane model.
    h_unsprung: float = parameter(0.0, "m", "Height of the unsprung masses' centre (the wheel centre) above the ground: their own m_u a_y acts there, moving tire load (assumed 0 as in the paper's model; about 0.5 m for 22.5 in wheels)", check="nonnegative", assumed=True, plausible=(0.0, 1.5, 'm', 'wheel centres up to 1.5 m above the ground'))
    h_rc: float = parameter(0.0, "m", "Roll-centre height above the ground: each axle's share of m a_y acts there, moving tire load directly (assumed 0 as in the paper's model; a truck's is about 0.6-0.9 m)", check="nonnegative", assumed=True, plausible=(0.0, 2.0, 'm', 'roll centres up to 2 m above the ground'))
    body_fixed: bool = parameter(False, "", "Hold the sprung mass still (the paper's Figure 9 bench)", check="any")
    roll_inertia_about_cg: bool = parameter(False, "", "Read I_r as the roll inertia about the CG: the body rolls about the roll axis with I_r + m r_phi^2 (assumed false: I_r is about the roll axis, as eq 14 uses it; the paper does not say)", check="any", assumed=True)

    @property
    def roll_inertia(self):
        """The sprung mass's roll inertia about the roll axis [kg m2], the one eq (14) needs:
        ``I_r`` itself, or with :attr:`roll_inertia_about_cg` ``I_r + m r_phi^2`` (the
        parallel axis: the model has no lateral degree of freedom, so the body rolls about
        the roll axis, ``r_phi`` below the CG)."""
        return self.I_r + self.m * self.r_phi**2 if self.roll_inertia_about_cg else self.I_r

    @property
    def front_static_load(self):
        """Static front suspension load per side from pitch equilibrium, F0 (b1 + b2) / a [N]."""
        return self.F0 * (self.b1 + self.b2) / self.a

    # -- load case: the static state of a truck re-levelled at its sprung mass ----------------
    def levelled_airspring_load(self):
        """The static load of each drive airspring [N] once the leveling valves have brought
        the sprung mass ``m`` back to design height: vertical equilibrium,
        ``m g = 2 F_front + 4 F0``, with the front load from pitch equilibrium,
        ``F_front = F0 (b1 + b2) / a`` (:attr:`front_static_load`); so
        ``F0 = m g / (4 + 2 (b1 + b2) / a)``.  Derived, not from the paper: the paper gives one
        load (its F0, 5250 lbf, carries the default ``m`` to within 0.1 %)."""
        return self.m * constants.G / (4.0 + 2.0 * (self.b1 + self.b2) / self.a)

    def own_radius_of_gyration_squared(self):
        """``k^2`` [m2]: the sprung mass's roll inertia about its own CG per unit mass:
        ``I_r / m - r_phi^2`` where ``I_r`` is about the roll axis (``r_phi`` below the CG; 0
        where ``I_r < m r_phi^2``), ``I_r / m`` with :attr:`roll_inertia_about_cg`."""
        if self.roll_inertia_about_cg:
            return self.I_r / self.m
        return max(0.0, self.I_r / self.m - self.r_phi ** 2)

    def with_payload(self, mass, cg_height, roll_inertia=None):
        """This truck with a payload on its sprung mass (docs/model.md, 4.3 "Payload"): mass
        ``mass`` [kg] with its CG ``cg_height`` [m] above the roll axis (as ``r_phi``) and
        its own roll inertia about that CG ``roll_inertia`` [kg m2] (None: the body's own
        radius of gyration, :meth:`own_radius_of_gyration_squared`, times ``mass``).

        ``m' = m + m_p``; ``r_phi' = (m r_phi + m_p h_p) / m'``; the roll inertia by the
        parallel axis in the reading ``I_r`` has: about the roll axis
        ``I_r' = I_r + I_p + m_p h_p^2``; about the CG (:attr:`roll_inertia_about_cg`)
        ``I_r' = I_r + m (r_phi - r_phi')^2 + I_p + m_p (h_p - r_phi')^2``, which gives the
        same inertia about the roll axis (:attr:`roll_inertia`).  The payload sits over the
        sprung CG lengthwise, so ``a``, ``b1``, ``b2``, ``I_p`` and ``r_theta`` stay as they
        are."""
        if roll_inertia is None:
            roll_inertia = mass * self.own_radius_of_gyration_squared()
        total = self.m + mass
        r_phi = (self.m * self.r_phi + mass * cg_height) / total
        if self.roll_inertia_about_cg:
            I_r = (self.I_r + self.m * (self.r_phi - r_phi) ** 2 + roll_inertia
                   + mass * (cg_height - r_phi) ** 2)
        else:
            I_r = self.I_r + roll_inertia + mass * cg_height ** 2
        return dataclasses.replace(self, m=total, r_phi=r_phi, I_r=I_r)


@dataclass(frozen=True)
class Payload(ParameterSet):
    """A payload on the sprung mass (:meth:`TruckParams.with_payload`): not FMU parameters,
    folded into the truck's ``m``, ``r_phi`` and ``I_r`` before a run (``--set payload.mass``)."""

    PREFIX = "payload."

    mass: float = parameter(0.0, "kg", "Payload mass added to the sprung mass (over its CG lengthwise; the paper has none); needs cg_height", check="nonnegative", assumed=True, plausible=(0.0, 4e4, "kg", "up to a loaded trailer's share on the drive axles"))
    cg_height: float = parameter(0.0, "m", "Height of the payload's CG above the roll axis (as truck.r_phi)", check="any", assumed=True, plausible=(-1.0, 4.0, "m", "a CG within a road vehicle's 4 m height"))
    roll_inertia: float = parameter(0.0, "kg.m2", "The payload's own roll inertia about its CG (not given: its mass times the body's own radius of gyration squared, I_r / m - r_phi^2)", check="nonnegative", assumed=True, plausible=(0.0, 5e5, "kg.m2", "as the sprung mass's"))


# -- hose lengths: one parameter per hose of a layout ---------------------------------------
def hose_length_name(hose_name):
    """The parameter that sets the length of the hose named ``hose_name``:
    ``hose_length_`` and the name with every character other than a letter, digit or ``_``
    as ``_`` (``"valve_left-ml"`` -> ``hose_length_valve_left_ml``), so that it is also a
    valid FMU variable and ``--set`` name."""
    return "hose_length_" + re.sub(r"\W", "_", str(hose_name))


def element_parameter_name(parameter_name, element_name):
    """The parameter of one element's own value: ``"dead_band"`` of valve ``"valve_left"`` is
    ``dead_band_valve_left`` (the element's name as in :func:`hose_length_name`)."""
    return f"{parameter_name}_" + re.sub(r"\W", "_", str(element_name))


def element_parameters(layout):
    """The parameters of ``layout``'s elements beyond the hoses' lengths, as rows ``(name,
    default, unit, description, check)``: each volume's size ``volume_<volume>``, and where the
    layout gives an element its own value, that value's parameter (a valve's
    ``dead_band_<valve>``, ``x_ramp_<valve>``, ``valve_area_supply_<valve>``,
    ``valve_area_exhaust_<valve>``, ``tau_valve_<valve>``, an airspring's ``V0_<corner>``, a hose's delay
    ``hose_delay_<hose>``).  An element without its own value follows the layout's parameter
    (``dead_band`` sets every valve that has none of its own)."""
    rows = []
    for node in layout.nodes:
        if node.kind == "volume":
            rows.append((element_parameter_name("volume", node.name), float(node.volume), "m3",
                         f"Volume of {node.name} (assumed {float(node.volume):g} m3 by the "
                         "layout)", "positive"))
        elif node.kind == "airspring" and node.volume:
            rows.append((element_parameter_name("V0", node.name), float(node.volume), "m3",
                         f"Volume of airspring {node.name} at design height (assumed "
                         f"{float(node.volume):g} m3 by the layout; the others' is V0)",
                         "positive"))
    for valve in layout.valves:
        for name, value in valve.own_parameters().items():
            unit = next(f.metadata["unit"] for f in dataclasses.fields(PneumaticParams)
                        if f.name == name)
            check = "nonnegative" if name == "dead_band" else "positive"
            rows.append((element_parameter_name(name, valve.name), float(value), unit,
                         f"{name} of valve {valve.name} (assumed {float(value):g} {unit} by the "
                         f"layout; the other valves' is {name})", check))
    for hose in layout.hoses:
        if hose.fixed_delay is not None:
            rows.append((element_parameter_name("hose_delay", hose.name),
                         float(hose.fixed_delay), "s",
                         f"Transport delay of hose {hose.name} (assumed {float(hose.fixed_delay):g}"
                         " s by the layout, instead of its L / c)", "positive"))
    return tuple(rows)


ELEMENT_PLAUSIBLE = {
    "hose_length": (0.01, 100.0, "m", "hoses of 1 cm to 100 m"),
    "volume": (1e-6, 1.0, "L", "a 1 mL chamber to a 1 m3 reservoir"),
    "hose_delay": (0.0, 1.0, "ms", "up to 1 s, the time sound takes through 340 m of hose"),
}
"""The plausible ranges of the per-element parameters that have no layout-wide parameter;
the others (``dead_band_<valve>``, ``V0_<corner>``, ...) have the range of the parameter they
stand for."""


def _element_plausible(key):
    """The plausible range of element parameter ``key``: that of its parameter
    (``dead_band_valve_left``: ``dead_band``) or of :data:`ELEMENT_PLAUSIBLE`."""
    ranges = {**{k: tuple(dataclasses.astuple(v)) for k, v in
                 PneumaticParams.plausible_ranges().items()}, **ELEMENT_PLAUSIBLE}
    base = max((name for name in ranges if key.startswith(name + "_")), key=len, default=None)
    return ranges.get(base)


@functools.lru_cache(maxsize=64)
def with_hoses(hoses, elements=()):
    """The :class:`PneumaticParams` of a layout with hoses ``((name, length), ...)``: the same
    parameters plus ``hose_length_<name>`` per hose [m], defaulting to the layout's length,
    and the rows ``elements`` of :func:`element_parameters`.  Built once per set of hoses and
    elements; its instances pickle by value (:func:`_hose_params`)."""
    names = [hose_length_name(name) for name, _ in hoses] + [row[0] for row in elements]
    base = set(PneumaticParams.names())
    if len(set(names)) != len(names) or base & set(names):
        clash = sorted({n for n in names if names.count(n) > 1} | (base & set(names)))
        raise ParameterError(f"elements whose names differ only in punctuation share the "
                             f"parameter {clash[0]!r}; rename one of them")
    fields = [(key, float, parameter(float(length), "m",
                                     f"Length of hose {name} (assumed {float(length):g} m "
                                     f"by the layout; the hose law's resistance scales with it)",
                                     assumed=True, plausible=ELEMENT_PLAUSIBLE["hose_length"]))
              for key, (name, length) in zip(names, hoses)]
    fields += [(key, float, parameter(default, unit, description, check=check, assumed=True,
                                      plausible=_element_plausible(key)))
               for key, default, unit, description, check in elements]
    cls = dataclasses.make_dataclass("PneumaticParams", fields, bases=(PneumaticParams,),
                                     frozen=True, namespace={"HOSES": hoses,
                                                             "ELEMENTS": elements})
    cls.__module__ = __name__
    cls.__reduce__ = lambda self: (_hose_params, (self.HOSES, self.as_dict(), self.ELEMENTS))
    return cls


def _hose_params(hoses, values, elements=()):
    """Unpickle a :func:`with_hoses` parameter set."""
    return with_hoses(hoses, elements)(**values)
