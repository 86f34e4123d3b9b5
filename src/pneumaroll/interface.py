"""The coupling interface of each model kind, as one table of variables (docs/model.md section 5).

Every place that needs to know a model's inputs and outputs reads these tables: the FMUs
register their variables from them (names, SI units, descriptions, start values) and write
their ModelStructure from the direct feedthrough listed here; the co-simulation's coupling
check and the tests read the same rows.
"""
from __future__ import annotations

import enum
import functools
from dataclasses import dataclass

from . import units
from .layout import CORNERS, LAYOUTS, get_layout
from .yaw_parameters import YawPlaneParams
from .yaw_plane import AXLE_CORNERS, AXLES, LOAD_CORNERS, static_tire_loads

ALL_CORNERS = ("fl", "fr") + CORNERS
"""Every wheel corner of the tractor: front left and right, then the drive-axle corners."""


class Causality(enum.Enum):
    INPUT = "input"
    OUTPUT = "output"


@dataclass(frozen=True)
class ArrayElement:
    """Where a scalar variable sits in an array (an FMI 3.0 FMU's ``Float64`` array with a
    ``<Dimension>``): element ``index`` of ``array``, whose elements are labelled ``labels``
    in order (the drive-axle corners ml, mr, rl, rr, at which the truck and the pneumatics are
    coupled)."""

    array: str
    labels: tuple[str, ...]
    index: int


def corner_element(stem, corner):
    """The element of array ``stem`` over the drive-axle corners that corner ``corner`` is,
    or None for a corner outside them (the front axle stays scalar)."""
    return ArrayElement(stem, CORNERS, CORNERS.index(corner)) if corner in CORNERS else None


@dataclass(frozen=True)
class Variable:
    """One interface variable.

    ``feedthrough`` names the inputs an output depends on directly (within the same
    communication point); ``start`` is an input's start value; ``display`` names the display
    unit the variable is shown in (FMI ``displayUnit``, figures, summaries), None for the
    default of its SI unit (:data:`pneumaroll.units.DISPLAY_UNITS`).  ``derivative_order`` is,
    for an input, the highest order of its time derivative the model uses over a step when a
    host gives it (FMI ``fmi2SetRealInputDerivatives``; 0: none, the input is held).
    ``element`` says which element of an array the variable is (:class:`ArrayElement`; None
    for a scalar in every FMI version).
    """

    name: str
    unit: str
    causality: Causality
    description: str
    feedthrough: tuple[str, ...] = ()
    start: float = 0.0
    display: str | None = None
    derivative_order: int = 0
    element: ArrayElement | None = None

    @property
    def display_unit(self):
        """The :class:`~pneumaroll.units.DisplayUnit` this variable is shown in, or None."""
        return units.display_unit(self.unit, self.display)


@dataclass(frozen=True)
class Interface:
    """The variables of one model kind, inputs and outputs each in their vector order."""

    kind: str
    variables: tuple[Variable, ...]
    output_derivative_order: int = 0
    """The order up to which the model gives its outputs' time derivatives exactly (FMI
    ``maxOutputDerivativeOrder``)."""

    @property
    def interpolates_inputs(self):
        """Whether the model uses input derivatives (FMI ``canInterpolateInputs``)."""
        return any(v.derivative_order > 0 for v in self.inputs)

    @property
    def inputs(self):
        return tuple(v for v in self.variables if v.causality == Causality.INPUT)

    @property
    def outputs(self):
        return tuple(v for v in self.variables if v.causality == Causality.OUTPUT)

    @property
    def input_names(self):
        return [v.name for v in self.inputs]

    @property
    def output_names(self):
        return [v.name for v in self.outputs]

    def __getitem__(self, name):
        for v in self.variables:
            if v.name == name:
                return v
        raise KeyError(name)


def _var(name, unit, causality, description, feedthrough=(), start=0.0, display=None,
         derivative_order=0, element=None):
    return Variable(name, unit, causality, description, tuple(feedthrough), float(start), display,
                    int(derivative_order), element)


def pneumatic_interface(layout):
    """Inputs compressions and rates of the four airsprings; outputs forces, pressures, air
    masses, each valve's net flow and the air totals, for plumbing ``layout``."""
    IN, OUT = Causality.INPUT, Causality.OUTPUT
    # Input derivatives (docs/model.md 5): x's first is its rate (it replaces v on the spring's
    # path), x's second and v's first its acceleration: the spring then moves along the
    # quadratic path x + v s + a s^2 / 2 over the step.
    rows = [_var(f"x_{c}", "m", IN, f"Compression (jounce positive) of airspring {c}, from the "
                 "truck", derivative_order=2, element=corner_element("x", c)) for c in CORNERS]
    rows += [_var(f"v_{c}", "m/s", IN, f"Compression rate of airspring {c}, from the truck",
                  derivative_order=1, element=corner_element("v", c)) for c in CORNERS]
    rows += [_var(f"F_{c}", "N", OUT, f"Airspring force (p - p_a) A(x) of {c} on body (up) and "
                  "axle (down), to the truck", [f"x_{c}"], element=corner_element("F", c))
             for c in CORNERS]
    rows += [_var(f"p_{c}", "Pa", OUT, f"Absolute air pressure in airspring {c}", [f"x_{c}"],
                  element=corner_element("p", c)) for c in CORNERS]
    rows += [_var(f"m_{c}", "kg", OUT, f"Air mass in airspring {c}", display="g",
                  element=corner_element("m", c)) for c in CORNERS]
    rows += [_var(f"mdot_{v.name}", "kg/s", OUT, f"Net air flow of leveling valve {v.name} into "
                  "the airsprings (supply minus exhaust)", _valve_feedthrough(layout, v))
             for v in layout.valves]
    rows += [_var("m_total", "kg", OUT, "Air in all capacitive nodes plus air in transit in the "
                  "hoses", display="g"),
             _var("m_tank_used", "kg", OUT, "Air taken from the supply tank since the start",
                  display="g"),
             _var("m_vented", "kg", OUT, "Air vented to atmosphere since the start", display="g")]
    return Interface("pneumatics", tuple(rows))


def _valve_feedthrough(layout, valve):
    """A valve's net flow depends on its sensed compression and on the compressions of the
    airsprings at its port (directly, or through the hoses of the junction it feeds)."""
    kinds = {n.name: n.kind for n in layout.nodes}
    corners = set(valve.sensors)
    if kinds[valve.port] == "airspring":
        corners.add(valve.port)
    elif kinds[valve.port] == "junction":
        for hose in layout.hoses:
            if valve.port in (hose.a, hose.b):
                other = hose.b if hose.a == valve.port else hose.a
                if kinds.get(other) == "airspring":
                    corners.add(other)
    return [f"x_{c}" for c in sorted(corners)]


TRUCK_OUTPUTS = (("roll", "pitch", "heave") + tuple(f"x_{c}" for c in ALL_CORNERS)
                 + tuple(f"v_{c}" for c in ALL_CORNERS)
                 + tuple(f"F_tire_{c}" for c in ALL_CORNERS)
                 + ("ltr_front", "ltr_middle", "ltr_rear", "ltr"))
"""The truck's outputs in vector order."""


def truck_interface(F0=0.0):
    """Inputs drive-axle airspring forces (start ``F0``), lateral acceleration and road
    heights; outputs body angles and heave, compressions, rates and tire loads."""
    IN, OUT = Causality.INPUT, Causality.OUTPUT
    # Every input may vary over a step as the polynomial of its first two derivatives, which
    # the truck's step integrates exactly (pneumaroll.truck.input_derivative_matrix).
    rows = [_var(f"F_{c}", "N", IN, f"Absolute airspring force on the body at {c} (static value "
                 "F0), from the pneumatics", start=F0, derivative_order=2,
                 element=corner_element("F", c)) for c in CORNERS]
    rows.append(_var("a_y", "m/s2", IN, "Vehicle lateral acceleration, ISO 8855 (towards the turn "
                     "centre; right turn < 0)", derivative_order=2))
    rows += [_var(f"z_r_{c}", "m", IN, f"Road height under the {c} tire", derivative_order=2,
                  element=corner_element("z_r", c)) for c in ALL_CORNERS]
    rows += [_var("roll", "rad", OUT, "Body roll angle phi (> 0 raises the left side)"),
             _var("pitch", "rad", OUT, "Body pitch angle theta (> 0 lowers the front)"),
             _var("heave", "m", OUT, "Body heave z (up) from static equilibrium")]
    rows += [_var(f"x_{c}", "m", OUT, f"Suspension compression (jounce positive) at {c}",
                  element=corner_element("x", c)) for c in ALL_CORNERS]
    rows += [_var(f"v_{c}", "m/s", OUT, f"Suspension compression rate at {c}",
                  element=corner_element("v", c)) for c in ALL_CORNERS]
    rows += [_var(f"F_tire_{c}", "N", OUT, f"Tire normal load (static plus dynamic) at corner {c}",
                  [f"z_r_{c}"], element=corner_element("F_tire", c)) for c in ALL_CORNERS]
    road = [f"z_r_{c}" for c in ALL_CORNERS]
    rows += [_var(f"ltr_{axle}", "1", OUT, f"Load transfer ratio of the {axle} axle, (F_right - "
                  "F_left) / (F_right + F_left) of its tire loads (< 0: the left side carries more, "
                  "as in a right-hand turn; -1 or +1: one wheel off the ground)", road)
             for axle in ("front", "middle", "rear")]
    rows.append(_var("ltr", "1", OUT, "Load transfer ratio of the vehicle, (sum of right - sum of "
                     "left tire loads) / (sum of all); -1 or +1 when one side's wheels are all off "
                     "the ground", road))
    # Outputs are linear in the state and the road (the load transfer ratios rational in the
    # tire loads), the state's derivatives linear in state and inputs: exact to any order the
    # input derivatives reach; two are given.
    return Interface("truck", tuple(rows), output_derivative_order=2)


TRAILER_CORNERS = ("t1l", "t1r", "t2l", "t2r")
"""The semitrailer tandem's corners: first (front) and second axle, left and right; its
airsprings are the pneumatic network's four corners (:data:`TRAILER_NETWORK_CORNERS`)."""
TRAILER_NETWORK_CORNERS = dict(zip(TRAILER_CORNERS, CORNERS))
"""Which of a pneumatic network's corners (ml, mr, rl, rr) each semitrailer airspring is."""
SEMITRAILER_OUTPUTS = (("roll", "pitch", "heave") + tuple(f"x_{c}" for c in TRAILER_CORNERS)
                       + tuple(f"v_{c}" for c in TRAILER_CORNERS)
                       + tuple(f"F_tire_{c}" for c in TRAILER_CORNERS)
                       + ("F_kingpin", "M_fifth_wheel", "F_y_kingpin")
                       + ("ltr_trailer1", "ltr_trailer2", "ltr"))
"""The semitrailer's outputs in vector order."""


def semitrailer_interface(F0=0.0):
    """Inputs the tandem's airspring forces (start ``F0``), the semitrailer's lateral
    acceleration, road heights and the tractor's fifth wheel (height, rate, roll); outputs body
    angles and heave, compressions, rates, tire loads, the kingpin's loads on the tractor and
    the load transfer ratios (docs/model.md section 11)."""
    IN, OUT = Causality.INPUT, Causality.OUTPUT
    rows = [_var(f"F_{c}", "N", IN, f"Absolute airspring force on the body at {c} (static value "
                 f"F0), from the pneumatics' corner {TRAILER_NETWORK_CORNERS[c]}", start=F0,
                 derivative_order=2) for c in TRAILER_CORNERS]
    rows.append(_var("a_y", "m/s2", IN, "Semitrailer lateral acceleration, ISO 8855 (towards the "
                     "turn centre; right turn < 0), from the yaw plane", derivative_order=2))
    rows += [_var(f"z_r_{c}", "m", IN, f"Road height under the {c} tire", derivative_order=2)
             for c in TRAILER_CORNERS]
    rows += [_var("z_fifth_wheel", "m", IN, "Height of the tractor's fifth wheel from its static "
                  "position, from the truck", derivative_order=2),
             _var("v_fifth_wheel", "m/s", IN, "Vertical velocity of the tractor's fifth wheel",
                  derivative_order=2),
             _var("roll_tractor", "rad", IN, "The tractor's roll angle (> 0 raises its left "
                  "side), from the truck", derivative_order=2)]
    rows += [_var("roll", "rad", OUT, "Sprung-mass roll angle phi (> 0 raises the left side)"),
             _var("pitch", "rad", OUT, "Sprung-mass pitch angle theta (> 0 lowers the front)"),
             _var("heave", "m", OUT, "Sprung-mass heave z (up) from static equilibrium")]
    rows += [_var(f"x_{c}", "m", OUT, f"Airspring compression (jounce positive) at {c}")
             for c in TRAILER_CORNERS]
    rows += [_var(f"v_{c}", "m/s", OUT, f"Airspring compression rate at {c}")
             for c in TRAILER_CORNERS]
    rows += [_var(f"F_tire_{c}", "N", OUT, f"Tire normal load (static plus dynamic) at corner {c}",
                  [f"z_r_{c}"]) for c in TRAILER_CORNERS]
    rows += [_var("F_kingpin", "N", OUT, "Vertical load of the kingpin on the tractor's fifth "
                  "wheel (static plus dynamic, > 0 down)", ["z_fifth_wheel", "v_fifth_wheel"]),
             _var("M_fifth_wheel", "N.m", OUT, "Roll moment of the semitrailer on the tractor "
                  "through the fifth wheel (> 0 raises the tractor's left side; 0 within the "
                  "lash)", ["roll_tractor"]),
             _var("F_y_kingpin", "N", OUT, "Lateral force of the kingpin on the tractor (ISO y, "
                  "> 0 to the left): the kingpin's share of the sprung mass's inertia force",
                  ["a_y"])]
    road = [f"z_r_{c}" for c in TRAILER_CORNERS]
    rows += [_var(f"ltr_trailer{k}", "1", OUT, f"Load transfer ratio of the tandem's axle {k}, "
                  "(F_right - F_left) / (F_right + F_left) (< 0: the left side carries more; -1 "
                  "or +1: one wheel off the ground)", road[2 * k - 2:2 * k]) for k in (1, 2)]
    rows.append(_var("ltr", "1", OUT, "Load transfer ratio of the semitrailer, (sum of right - sum "
                     "of left tire loads) / (sum of all)", road))
    return Interface("semitrailer", tuple(rows), output_derivative_order=2)


def yaw_plane_interface():
    """Inputs steer angle, speed and tire loads (start: the loads at rest); outputs each unit's
    lateral acceleration, yaw rate and side slip, the articulation, and each axle's slip angle,
    lateral force and cornering stiffness (docs/model.md section 10)."""
    IN, OUT = Causality.INPUT, Causality.OUTPUT
    at_rest = dict(zip(LOAD_CORNERS, static_tire_loads(YawPlaneParams())))
    rows = [_var("steer", "rad", IN, "Steer angle of the front wheels, ISO 8855 (> 0 turns left)"),
            _var("speed", "m/s", IN, "Forward speed, held over a step (at least 1 m/s)",
                 start=1.0, display="km/h")]
    rows += [_var(f"F_tire_{c}", "N", IN, f"Tire normal load at corner {c}, from the roll plane "
                  "(start: the load at rest)", start=at_rest[c]) for c in LOAD_CORNERS]
    rows += [_var("a_y_tractor", "m/s2", OUT, "Tractor lateral acceleration at its CG, ISO 8855 "
                  "(towards the turn centre; right turn < 0), to the truck", ["speed"]),
             _var("a_y_trailer", "m/s2", OUT, "Semitrailer lateral acceleration at its CG, ISO "
                  "8855", ["speed"]),
             _var("yaw_rate_tractor", "rad/s", OUT, "Tractor yaw rate (> 0 turning left)"),
             _var("yaw_rate_trailer", "rad/s", OUT, "Semitrailer yaw rate"),
             _var("articulation", "rad", OUT, "Articulation angle, tractor yaw minus trailer yaw "
                  "(> 0 in a left turn)"),
             _var("side_slip_tractor", "rad", OUT, "Tractor side-slip angle at its CG, v / u",
                  ["speed"]),
             _var("side_slip_trailer", "rad", OUT, "Semitrailer side-slip angle at its CG",
                  ["speed"])]
    rows += [_var(f"alpha_{a}", "rad", OUT, f"Slip angle of the {a} axle, ISO 8855 (F_y = -C "
                  "alpha)", ["steer", "speed"] if a == "front" else ["speed"]) for a in AXLES]
    rows += [_var(f"F_y_{a}", "N", OUT, f"Lateral tire force of the {a} axle (> 0 to the left)")
             for a in AXLES]
    rows += [_var(f"C_{a}", "N/rad", OUT, f"Cornering stiffness of the {a} axle over the step, "
                  "from its tire loads (capped at friction)",
                  ["steer", "speed"] + [f"F_tire_{c}" for c in AXLE_CORNERS[a]]) for a in AXLES]
    return Interface("yaw-plane", tuple(rows))


def airspring_bench_interface():
    """Signals of the airspring bench (paper Fig 5-6): one closed spring swept in compression."""
    OUT = Causality.OUTPUT
    return Interface("airspring-bench", (
        _var("x", "m", OUT, "Compression of the airspring (jounce positive) from design height"),
        _var("V", "m3", OUT, "Airspring volume"),
        _var("p", "Pa", OUT, "Absolute air pressure in the airspring"),
        _var("A", "m2", OUT, "Effective area"),
        _var("F", "N", OUT, "Airspring force (p - p_a) A")))


def bench_pressure_label(pressure_gauge):
    """The name part of a valve-bench port-A pressure: ``"29psig"``."""
    return f"{pressure_gauge / units.PSI:.0f}psig"


VALVE_BENCH_PRESSURES = (29 * units.PSI, 44 * units.PSI, 58 * units.PSI)
"""The paper's port-A gauge pressures of the valve bench (Fig 7-8) [Pa]."""


def valve_bench_interface(port_pressures_gauge=VALVE_BENCH_PRESSURES):
    """Signals of the leveling-valve bench (paper Fig 7-8): arm position, flow areas, and the
    flows through ports P and T with port A at each gauge pressure in turn."""
    OUT = Causality.OUTPUT
    rows = [_var("arm", "m", OUT, "Arm position (sensed compression, jounce positive)"),
            _var("area_P", "m2", OUT, "Effective flow area of the supply path P->A"),
            _var("area_T", "m2", OUT, "Effective flow area of the exhaust path A->T")]
    for pg in port_pressures_gauge:
        label = bench_pressure_label(pg)
        rows += [_var(f"mdot_P_{label}", "kg/s", OUT, f"Mass flow P->A with A at {label}"),
                 _var(f"mdot_T_{label}", "kg/s", OUT, f"Mass flow A->T with A at {label}")]
    return Interface("valve-bench", tuple(rows))


def master_interface():
    """The master's own signals: power each side of every coupled airspring and the energy
    residual of the coupling (docs/validation.md)."""
    OUT = Causality.OUTPUT
    rows = [_var(f"power_{side}_{c}", "W", OUT, f"Power of the airspring force at {c} on the "
                 f"{side} side") for side in ("truck", "pneumatics") for c in CORNERS]
    rows.append(_var("energy_residual", "J", OUT, "Energy the coupling created or lost"))
    return Interface("master", tuple(rows))


# Tables built once per process: find() is called for every signal a figure or summary shows.
@functools.lru_cache(maxsize=None)
def _builtin_pneumatic_interface(layout_name):
    return pneumatic_interface(get_layout(layout_name))


_TRUCK_TABLE = functools.lru_cache(maxsize=None)(truck_interface)
_MASTER_TABLE = functools.lru_cache(maxsize=None)(master_interface)
_YAW_TABLE = functools.lru_cache(maxsize=None)(yaw_plane_interface)
_SEMITRAILER_TABLE = functools.lru_cache(maxsize=None)(semitrailer_interface)


def _pneumatic_candidates(context):
    # The result's layout first; "suspension" is the key results of earlier versions carry.
    named = context.get("layout") or context.get("suspension")
    names = ([named] if named in LAYOUTS else []) + [n for n in LAYOUTS if n != named]
    return [_builtin_pneumatic_interface(n) for n in names]


def _bench_candidates(context):
    pressures = context.get("port_pressures_gauge") or VALVE_BENCH_PRESSURES
    return [airspring_bench_interface(), valve_bench_interface(tuple(pressures))]


SIGNAL_SOURCES = {
    "truck": lambda context: [_TRUCK_TABLE()],
    "input": lambda context: [_TRUCK_TABLE()],  # the master records the truck's inputs
    "pneumatics": _pneumatic_candidates,
    "bench": _bench_candidates,
    "master": lambda context: [_MASTER_TABLE()],
    "yaw": lambda context: [_YAW_TABLE()],
    "semitrailer": lambda context: [_SEMITRAILER_TABLE()],
}
"""For the model part of a signal path, the interface tables its variable may be in (given
the result's metadata)."""


def find(path, context=None):
    """The :class:`Variable` behind a signal path (``"truck.roll"``, ``"pneumatics.p_ml"``,
    ``"input.a_y"``, ``"bench.F"``), or None when no interface table has it.

    ``context`` is a result's metadata: its ``layout`` picks the pneumatic interface first
    (valve names differ between layouts), its ``port_pressures_gauge`` the valve bench's."""
    model, _, name = path.rpartition(".")
    candidates = SIGNAL_SOURCES.get(model)
    for interface in candidates(context or {}) if candidates else ():
        try:
            return interface[name]
        except KeyError:
            continue
    return None
