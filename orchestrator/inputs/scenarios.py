"""Scenarios as TOML files (docs/model.md section 6), built-in or written by a user.

A vehicle scenario names its inputs as signals and may override parameters::

    name = "cornering"
    description = "right-hand turn, 0.15 g"
    stop_time = 15.0
    step = 0.001                  # communication step H [s]
    output_interval = 0.01        # recorded samples [s]
    settle_from = 7.2             # key figures: settling is measured after this time
    stop_at_rollover = false      # end the run (as finished) once the vehicle's |LTR| = 1
    [inputs.a_y]                  # truck inputs: a_y, z_r_fl ... z_r_rr
    type = "trapezoid"            # constant, trapezoid, sine, half-sine, table, sum
    amplitude = "-0.15 g"         # numbers are SI, or strings with a unit
    t_on = 2.0
    t_off = 7.0
    ramp = 0.2
    [parameters]                  # overrides by dotted name
    "truck.r_phi" = 1.0

A ``road`` table (``road = { class = "C", speed = "80 km/h", seed = 1 }``, or ``file`` for a
measured profile) sets every road height (:mod:`.roads`).

Bench scenarios (``kind = "airspring-bench"`` / ``"valve-bench"``) test one component of the
physics directly.  A ``table`` signal takes ``time`` and ``value`` arrays, or ``file`` (a CSV
path, relative to the scenario file) with ``column``.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np

from pneumaroll import signals
from pneumaroll.interface import truck_interface
from pneumaroll.layout import CORNERS
from pneumaroll.constants import G
from pneumaroll.naming import did_you_mean, xml_illegal
from pneumaroll.parameters import Plausible

from .layout_names import LAYOUTS, LIST_ALIAS, LIST_KEY, layouts_entry
from .plausibility import check_plausible, is_bare, note_once
from .quantities import MAX_MAGNITUDE, QuantityError, quantity
from .tomlfile import builtin_or_file, read_limited, read_toml
from pneumaroll.errors import UserError

BUILTIN_DIR = resources.files(__package__) / "builtin_scenarios"  # package data, wherever installed
_DRIVEN = [v for v in truck_interface().inputs if v.name not in {f"F_{c}" for c in CORNERS}]
TRUCK_INPUTS = tuple(v.name for v in _DRIVEN)
"""The truck inputs a scenario drives, in the truck's order: every input of its interface table
but the airspring forces the pneumatics send (lateral acceleration, road heights)."""
INPUT_UNITS = {v.name: v.unit for v in _DRIVEN}
"""SI unit of each truck input a scenario drives (from the same table)."""
FIELD_UNITS = {"t_on": "s", "t_off": "s", "ramp": "s", "t_start": "s", "duration": "s",
               "frequency": "Hz", "periods": "1", "time": "s"}
"""SI unit of the signal fields that are not in the unit of the input itself."""


STILL_SAMPLES = 2001
"""At most this many samples show a road height still after ``settle_from``
(:meth:`Scenario.drive_road_step`)."""


def field_unit(input_name, field_name):
    """The SI unit of field ``field_name`` of a signal driving ``input_name`` (``"s"``, ``"m"``)."""
    return FIELD_UNITS.get(field_name, INPUT_UNITS.get(input_name))


class ScenarioError(UserError):
    """A scenario is unknown or malformed; the message names the file and the problem."""


@dataclass(frozen=True)
class ScenarioKind:
    """What the code that runs, checks and draws a scenario asks of its kind.

    Attributes
    ----------
    name : str
        The ``kind`` of a scenario file.
    co_simulated : bool
        The truck and a pneumatic layout coupled by a master (or by the monolithic reference
        in its place): the communication step, output grid, extrapolation and algorithm apply,
        and so do convergence studies, SSP export and the FMUs.
    bench : str
        The component bench run instead (a key of :data:`.component_benches.BENCHES` and of
        :data:`.plots.BENCH_FIGURES`); empty for a co-simulated kind.
    """

    name: str
    co_simulated: bool
    bench: str = ""


SCENARIO_KINDS = {kind.name: kind for kind in (
    ScenarioKind("vehicle", co_simulated=True),
    ScenarioKind("airspring-bench", co_simulated=False, bench="airspring"),
    ScenarioKind("valve-bench", co_simulated=False, bench="valve"),
)}
"""Every scenario kind by name: a new kind is a row here (and its bench and figures)."""
KINDS = tuple(SCENARIO_KINDS)


@dataclass(frozen=True)
class Scenario:
    """A resolved scenario: signals are callables, numbers are SI."""

    name: str
    kind: str = "vehicle"
    description: str = ""
    paper: str = ""
    stop_time: float = 10.0
    step: float = 1e-3
    output_interval: float = 0.01
    settle_from: float = 0.0
    # Not in the repr (a sweep case's identity, which must not change for the scenarios that
    # existed before the field): sweep.spec.scenario_identity adds it when it is set.
    stop_at_rollover: bool = field(default=False, repr=False)
    inputs: dict = field(default_factory=dict)
    parameters: dict = field(default_factory=dict)
    layouts: tuple = LAYOUTS
    bench: dict = field(default_factory=dict)
    source: str = ""
    # The scenario's road table as written, the folder its file is relative to and the stop
    # time its inputs were built for (outside the repr: the inputs they make are in it).
    road: dict = field(default_factory=dict, repr=False)
    road_dir: str = field(default=".", repr=False)
    road_until: float = field(default=0.0, repr=False)
    # A steered scenario's front-wheel steer angle [rad] and forward speed [m/s] (signals), or
    # instead of the steer its path driver (STEERED_KEYS); outside the repr as the road.
    steer: object = field(default=None, repr=False)
    speed: object = field(default=None, repr=False)
    driver: dict = field(default_factory=dict, repr=False)
    # A tilt table's platform angle [rad] (a signal; TILT_KEY), which sets inputs.a_y.
    tilt: object = field(default=None, repr=False)

    @property
    def tilted(self):
        """Whether the scenario is a tilt table: every roll plane of any vehicle stands on the
        platform (its ``a_y`` is ``g tan`` of the angle), nothing steers."""
        return self.tilt is not None

    @property
    def steered(self):
        """Whether the scenario steers (a ``steer`` signal or a path ``driver``): its vehicle
        needs a yaw plane, which gives the truck its ``a_y``."""
        return self.steer is not None or bool(self.driver)

    @property
    def kind_traits(self):
        """This scenario's :class:`ScenarioKind`."""
        return SCENARIO_KINDS[self.kind]

    @property
    def co_simulated(self):
        """Whether the scenario is run by co-simulation (:attr:`ScenarioKind.co_simulated`)."""
        return self.kind_traits.co_simulated

    def input_signal(self, name):
        return self.inputs.get(name, signals.Constant(0.0))

    def replace(self, **changes):
        """A copy with ``changes``; a road is built again for a longer stop time (its profile
        would end before the run)."""
        import dataclasses
        new = dataclasses.replace(self, **changes)
        if new.road and "inputs" not in changes and new.stop_time > new.road_until * (1 + 1e-12):
            return new.with_road(new.road)
        return new

    def drive_road_step(self):
        """The step [m] of the drive axles' road heights before ``settle_from`` when all four
        stay still from ``settle_from`` to the end (sampled on the output grid), else 0.0: a
        step-down or drop test's input (the EU 96/53 figures apply)."""
        names = [f"z_r_{c}" for c in CORNERS]
        if not all(name in self.inputs for name in names):
            return 0.0
        samples = round((self.stop_time - self.settle_from) / self.output_interval) + 1
        after = np.linspace(self.settle_from, self.stop_time, min(max(2, samples), STILL_SAMPLES))
        steps = []
        for name in names:
            signal = self.input_signal(name)
            held = np.array([signal(t) for t in after])
            if np.ptp(held) > 1e-9:
                return 0.0
            steps.append(float(held[0]) - float(signal(0.0)))
        return float(np.mean(steps)) if min(map(abs, steps)) > 1e-6 else 0.0

    def with_road(self, road):
        """A copy on the road table ``road`` (the form of a scenario file's), its road heights
        built for this scenario's stop time."""
        import dataclasses
        inputs = {k: v for k, v in self.inputs.items() if not k.startswith("z_r_")}
        inputs.update(_road_inputs({"road": road, "parameters": self.parameters}, inputs,
                                   self.stop_time, self.road_dir))
        return dataclasses.replace(self, inputs=inputs, road=dict(road), road_until=self.stop_time)


def builtin_names():
    return sorted(p.stem for p in BUILTIN_DIR.glob("*.toml"))


def load(name_or_path):
    """A built-in scenario by name, or a scenario file by path."""
    return load_file(builtin_or_file(name_or_path, BUILTIN_DIR, ScenarioError, "scenario"))


def load_file(path):
    path = Path(path)
    doc, _ = read_toml(path, ScenarioError, "scenario")
    try:
        return from_dict(doc, base_dir=path.parent, source=str(path))
    except (ScenarioError, QuantityError, ValueError, TypeError) as exc:
        raise ScenarioError(f"{path}: {exc}") from None


STEERED_KEYS = {"steer", "speed", "driver"}
"""A steered scenario's tables: ``steer`` (a signal of the front wheels' angle), ``speed`` (a
signal of the forward speed), or instead of ``steer`` a ``driver`` holding a path radius
(``driver = { radius = "100 m" }``, :data:`DRIVER_FIELDS`)."""
DRIVER_FIELDS = {"radius": ("m", None), "time_constant": ("s", 0.5)}
"""The path driver's fields: the radius it holds [m] (ISO 8855's sign of the curvature: > 0 a
left turn, < 0 a right turn, as the paper's) and the time constant of its curvature loop [s]
(assumed 0.5 s: quick against a speed ramp of minutes, slow against the yaw modes)."""
TILT_KEY = "tilt"
"""A tilt table's table: a signal of the platform's angle (> 0 raises the vehicle's left side,
so the right tires carry more, as in a left turn: ``a_y = g tan(angle) > 0``;
:class:`pneumaroll.signals.TiltLateral`)."""
TILT_PLAUSIBLE = Plausible(-0.9, 0.9, "deg", "SAE J2180's tables tilt to 50 deg at most")
STEERED_PLAUSIBLE = {
    "steer": Plausible(-0.6, 0.6, "deg", "a truck's front wheels turn at most about 35 deg"),
    "speed": Plausible(1.0, 45.0, "km/h", "the model needs at least 1 m/s; trucks drive below "
                                          "160 km/h"),
}

_TOP_KEYS = {"name", "kind", "description", "paper", "stop_time", "step", "output_interval",
             "settle_from", "stop_at_rollover", "inputs", "parameters", LIST_KEY, LIST_ALIAS,
             "bench", "road", TILT_KEY} | STEERED_KEYS


def from_dict(doc, base_dir=Path("."), source=""):
    unknown = set(doc) - _TOP_KEYS
    if unknown:
        key = sorted(unknown)[0]
        hint = did_you_mean(key, sorted(_TOP_KEYS))
        raise ScenarioError(f"unknown key {key!r}{hint}")
    for key in ("inputs", "parameters", "bench"):
        if not isinstance(doc.get(key, {}), dict):
            raise ScenarioError(f"{key} must be a table ([{key}]), got {doc[key]!r:.40}")
    for key in ("name", "kind", "description", "paper"):
        if key in doc and not isinstance(doc[key], str):
            raise ScenarioError(f"{key} must be a string, got {doc[key]!r:.40}")
        if key in doc and xml_illegal(doc[key]) is not None:  # the SSP files carry them
            raise ScenarioError(f"{key} holds the control character {xml_illegal(doc[key])!r}, "
                                "which an SSP or FMU description cannot carry")
    kind = doc.get("kind", "vehicle")
    if kind not in KINDS:
        raise ScenarioError(f"kind {kind!r} is not one of {KINDS}")
    inputs = {}
    for name, spec in doc.get("inputs", {}).items():
        if name not in TRUCK_INPUTS:
            hint = did_you_mean(name, TRUCK_INPUTS)
            raise ScenarioError(f"unknown input {name!r}{hint}")
        inputs[name] = build_signal(spec, f"inputs.{name}", base_dir, INPUT_UNITS[name],
                                    input_plausible(name))
        _note_bare_g(name, spec, source)
    if "stop_time" not in doc:
        raise ScenarioError("stop_time is required: the run's length (e.g. stop_time = 20.0, "
                            "in s, or \"20 s\")")
    stop_time = quantity(doc["stop_time"], "stop_time", "s")
    step = quantity(doc.get("step", 1e-3), "step", "s")
    output_interval = quantity(doc.get("output_interval", 0.01), "output_interval", "s")
    if not stop_time > 0:
        raise ScenarioError("stop_time must be > 0")
    if not 0 < step <= stop_time:
        raise ScenarioError("step must be > 0 and not beyond stop_time")
    if not output_interval > 0:
        raise ScenarioError("output_interval must be > 0")
    if "road" in doc:
        inputs.update(_road_inputs(doc, inputs, stop_time, base_dir))
    settle_from = quantity(doc.get("settle_from", 0.0), "settle_from", "s")
    if not 0 <= settle_from < stop_time:
        raise ScenarioError(f"settle_from must be >= 0 and before stop_time ({stop_time:g} s), "
                            f"got {settle_from:g} s")
    layouts = layouts_entry(doc, ScenarioError)
    if isinstance(layouts, str):
        layouts = (layouts,)
    key = LIST_ALIAS if LIST_ALIAS in doc else LIST_KEY
    if not isinstance(layouts, (list, tuple)) or not all(isinstance(s, str) for s in layouts):
        raise ScenarioError(f"{key} must be a list of 'oe', 'balanced' and layout files, got "
                            f"{layouts!r}")
    layouts = tuple(_layout_entry(s, key, base_dir) for s in layouts)
    steering = _steering(doc, inputs, base_dir)
    steering.update(_tilt(doc, inputs, base_dir))
    stop_at_rollover = doc.get("stop_at_rollover", False)
    if not isinstance(stop_at_rollover, bool):
        raise ScenarioError(f"stop_at_rollover must be true or false, got {stop_at_rollover!r}")
    return Scenario(
        name=str(doc.get("name", Path(source).stem if source else "scenario")), kind=kind,
        description=str(doc.get("description", "")), paper=str(doc.get("paper", "")),
        stop_time=stop_time, step=step, output_interval=output_interval,
        settle_from=settle_from, stop_at_rollover=stop_at_rollover, inputs=inputs,
        parameters=_checked_parameters(doc.get("parameters", {})), layouts=layouts,
        bench=dict(doc.get("bench", {})), source=source, road=dict(doc.get("road") or {}),
        road_dir=str(base_dir), road_until=stop_time if "road" in doc else 0.0, **steering)


def _steering(doc, inputs, base_dir):
    """The ``steer``, ``speed`` and ``driver`` fields of a steered scenario (none of them: an
    empty dict), checked together."""
    given = STEERED_KEYS & set(doc)
    if not given:
        return {}
    if "speed" not in doc or not ({"steer", "driver"} & given):
        raise ScenarioError("a steered scenario needs a speed and either a steer or a driver "
                            f"table (it has {', '.join(sorted(given))})")
    if "steer" in doc and "driver" in doc:
        raise ScenarioError("steer and driver both steer: give one of them")
    if "a_y" in inputs:
        raise ScenarioError("inputs.a_y and a steered scenario's steer/driver: the yaw plane "
                            "gives the truck its a_y; leave inputs.a_y out")
    out = {"speed": build_signal(doc["speed"], "speed", base_dir, "m/s",
                                 STEERED_PLAUSIBLE["speed"])}
    if "steer" in doc:
        out["steer"] = build_signal(doc["steer"], "steer", base_dir, "rad",
                                    STEERED_PLAUSIBLE["steer"])
        return out
    driver = doc["driver"]
    if not isinstance(driver, dict):
        raise ScenarioError(f"driver must be a table (driver = {{ radius = \"100 m\" }}), got "
                            f"{driver!r:.40}")
    unknown = sorted(set(driver) - set(DRIVER_FIELDS))
    if unknown:
        raise ScenarioError(f"driver: unknown field {unknown[0]!r}"
                            f"{did_you_mean(unknown[0], sorted(DRIVER_FIELDS))}")
    values = {}
    for key, (unit, default) in DRIVER_FIELDS.items():
        if key not in driver and default is None:
            raise ScenarioError(f"driver needs {key!r} (in {unit})")
        values[key] = quantity(driver.get(key, default), f"driver.{key}", unit)
        if not (values[key] != 0 if key == "radius" else values[key] > 0):
            rule = "not 0 (> 0 turns left, < 0 right)" if key == "radius" else "> 0"
            raise ScenarioError(f"driver.{key} must be {rule}, got {values[key]:g} {unit}")
    out["driver"] = values
    return out


def _tilt(doc, inputs, base_dir):
    """A tilt table's ``tilt`` signal (``{"tilt": signal}``) and the ``a_y`` it gives the
    roll planes (put into ``inputs``); ``{}`` without one."""
    if TILT_KEY not in doc:
        return {}
    if "a_y" in inputs:
        raise ScenarioError("inputs.a_y and tilt: the tilt table gives the truck its a_y "
                            "(g tan of the angle); leave inputs.a_y out")
    steered = sorted(STEERED_KEYS & set(doc))
    if steered:
        raise ScenarioError(f"tilt and {steered[0]}: a tilt table stands still (no speed, no "
                            "steer); give one or the other")
    angle = build_signal(doc[TILT_KEY], TILT_KEY, base_dir, "rad", TILT_PLAUSIBLE)
    inputs["a_y"] = signals.TiltLateral(angle)
    return {"tilt": angle}


def _road_inputs(doc, inputs, stop_time, base_dir):
    """The road heights of the scenario's ``road`` table (:mod:`.roads`); refused beside a
    road height given as a signal."""
    from .roads import scenario_road
    given = sorted(name for name in inputs if name.startswith("z_r_"))
    if given:
        raise ScenarioError(f"road: inputs.{given[0]} is given too; a road sets every road height")
    parameters = doc.get("parameters", {})
    return scenario_road(doc["road"], stop_time, parameters if isinstance(parameters, dict) else {},
                         Path(base_dir), ScenarioError)


def _checked_parameters(parameters):
    """The scenario's ``[parameters]`` as written, their values checked now (dimension and
    plausible range, so a refusal names the file) where the name is a built-in parameter's
    with a unit; every name is checked when the run resolves them for its layout."""
    from .overrides import plausible_value, unit_of
    for dotted, value in parameters.items():
        unit, default = unit_of(dotted)
        if unit and not isinstance(value, bool):
            where = f"parameters.{dotted}"
            plausible_value(dotted, quantity(value, where, unit, default), value, default,
                            what=where)
    return dict(parameters)


MAX_TABLE_BYTES = 64 << 20
"""A table file (``type = "table"``, ``file = ...``) larger than this (64 MiB) is refused
unread."""


def _layout_entry(entry, key, base_dir):
    """A built-in layout name as it is, a layout file as its path (relative to the scenario
    file), read and checked now (one line naming the problem)."""
    from .layout_files import LayoutFileError, is_layout_file, read_layout
    if not is_layout_file(entry):
        if entry not in LAYOUTS:
            raise ScenarioError(f"{key}: unknown layout {entry!r} (built in: {', '.join(LAYOUTS)}, "
                                f"or a layout file){did_you_mean(entry, LAYOUTS)}")
        return entry
    path = Path(base_dir) / entry
    try:
        read_layout(path)
    except LayoutFileError as exc:
        raise ScenarioError(f"{key}: {exc}") from None
    return str(path)


_SIGNAL_FIELDS = {
    "constant": (signals.Constant, {"value"}),
    "trapezoid": (signals.Trapezoid, {"amplitude", "t_on", "t_off", "ramp"}),
    "sine": (signals.Sine, {"amplitude", "frequency", "t_start", "periods"}),
    "half-sine": (signals.HalfSineBump, {"height", "t_start", "duration"}),
}
SIGNAL_TYPES = tuple(_SIGNAL_FIELDS) + ("table", "sum")


def _required(cls):
    import dataclasses
    return {f.name for f in dataclasses.fields(cls)
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING}


INPUT_PLAUSIBLE = {
    "a_y": Plausible(-2 * G, 2 * G, "g", "no road vehicle corners beyond 2 g; tires give about 1 g"),
    "z_r": Plausible(-0.5, 0.5, "mm", "road heights: a kerb or pothole, not a wall"),
}
"""The plausible range of the values of each kind of truck input a scenario drives
(:mod:`.plausibility`): ``a_y``, and the road heights ``z_r_*``."""


def input_plausible(name):
    """The plausible range of truck input ``name`` (``"z_r_ml"``: the road heights')."""
    return INPUT_PLAUSIBLE.get(name, INPUT_PLAUSIBLE.get(name.rsplit("_", 1)[0]))


def _in_input_unit(value, where, unit, plausible):
    """A value in the unit of the input it drives, converted and checked as plausible."""
    return check_plausible(where, quantity(value, where, unit), unit, plausible, value)


def _bare_values(spec):
    """The bare numbers of a signal description in the unit of its input (a constant, an
    amplitude, a height, a table's values; a sum's terms)."""
    if is_bare(spec):
        return [float(spec)]
    if not isinstance(spec, dict):
        return []
    if spec.get("type") == "sum":
        return [v for term in spec.get("terms") or () for v in _bare_values(term)]
    values = spec.get("value") if isinstance(spec.get("value"), list) else []
    given = [*values, *(spec.get(k) for k in ("value", "amplitude", "height")
                        if not isinstance(spec.get(k), list))]
    return [float(v) for v in given if is_bare(v)]


def _note_bare_g(name, spec, source):
    """One logged line where every value of an ``a_y`` signal of a scenario file is a bare
    number below 2 m/s^2: bare numbers are SI, so ``0.3`` is 0.03 g, which a number in g
    would be.  (A scenario the code builds, a sine dwell's, means its SI numbers.)"""
    values = _bare_values(spec) if name == "a_y" and source else []
    largest = max((abs(v) for v in values), default=0.0)
    if 0.0 < largest < 2.0:
        note_once("pneumaroll.scenarios",
                  f"{source}: inputs.a_y is in m/s^2, not g (bare numbers are SI: "
                  f"the largest, {largest:g} m/s^2, is {largest / G:.3g} g); write \"-0.15 g\" "
                  "for g")


def build_signal(spec, where, base_dir=Path("."), unit=None, plausible=None):
    """A signal callable from its TOML description; ``unit`` is the SI unit of the input it
    drives (values with units are converted to it and refused in another dimension), and its
    values must lie in ``plausible`` (:data:`INPUT_PLAUSIBLE`)."""
    if isinstance(spec, (int, float, str)) and not isinstance(spec, bool):
        return signals.Constant(_in_input_unit(spec, where, unit, plausible))
    if not isinstance(spec, dict) or "type" not in spec:
        raise ScenarioError(f"{where}: a signal needs a 'type' (one of {', '.join(SIGNAL_TYPES)})")
    kind = spec["type"]
    fields = {k: v for k, v in spec.items() if k != "type"}
    if kind == "sum":
        terms = fields.get("terms")
        if not isinstance(terms, list) or not terms:
            raise ScenarioError(f"{where}: a sum needs 'terms', a list of signals")
        return signals.Sum(tuple(build_signal(t, f"{where}.terms[{i}]", base_dir, unit, plausible)
                                 for i, t in enumerate(terms)))
    if kind == "table":
        return _table(fields, where, base_dir, unit, plausible)
    if kind not in _SIGNAL_FIELDS:
        hint = did_you_mean(str(kind), SIGNAL_TYPES)
        raise ScenarioError(f"{where}: unknown signal type {kind!r} (valid types: "
                            f"{', '.join(SIGNAL_TYPES)}){hint}")
    cls, allowed = _SIGNAL_FIELDS[kind]
    extra = set(fields) - allowed
    if extra:
        raise ScenarioError(f"{where}: unknown field {sorted(extra)[0]!r} for {kind} (fields: {', '.join(sorted(allowed))})")
    missing = _required(cls) - set(fields)
    if missing:
        raise ScenarioError(f"{where}: a {kind} signal needs {', '.join(repr(m) for m in sorted(missing))} "
                            f"(fields: {', '.join(sorted(allowed))})")
    values = {k: (quantity(v, f"{where}.{k}", FIELD_UNITS[k]) if k in FIELD_UNITS
                  else _in_input_unit(v, f"{where}.{k}", unit, plausible))
              for k, v in fields.items()}
    problem = _signal_problem(kind, values)
    if problem:
        raise ScenarioError(f"{where}: {problem}")
    return cls(**values)


def _signal_problem(kind, v):
    """What makes a signal's fields unusable, or ``""``."""
    if kind == "trapezoid":
        if v.get("ramp", 0.2) < 0:
            return "ramp must be >= 0"
        if v["t_off"] < v["t_on"]:
            return f"t_off ({v['t_off']} s) must not be before t_on ({v['t_on']} s)"
    if kind == "sine" and not (v["frequency"] > 0 and v.get("periods", 1.0) > 0):
        return "frequency and periods must be > 0"
    if kind == "half-sine" and not v["duration"] > 0:
        return "duration must be > 0"
    return ""


def _table(fields, where, base_dir, unit=None, plausible=None):
    if "file" in fields:
        if not isinstance(fields["file"], str):
            raise ScenarioError(f"{where}.file must be a file name, got {fields['file']!r:.40}")
        path = (Path(base_dir) / fields["file"]).resolve()
        data = _read_table(path, where)
        column = fields.get("column")
        names = tuple(data)
        if column not in names:
            raise ScenarioError(f"{where}: table {path.name} has no column {column!r} (has {', '.join(names[1:])})")
        time = np.asarray(data[names[0]], dtype=float)
        value = np.asarray(data[column], dtype=float) * quantity(fields.get("scale", 1.0),
                                                                f"{where}.scale", unit)
        _check_table(time, value, where, path.name)
        for v in value:
            check_plausible(f"{where} (table {path.name})", float(v), unit, plausible)
        return signals.Table(tuple(time), tuple(value))
    if not all(isinstance(fields.get(k, []), list) for k in ("time", "value")):
        raise ScenarioError(f"{where}: a table's 'time' and 'value' are lists of numbers")
    try:
        time = [quantity(t, f"{where}.time", "s") for t in fields["time"]]
        value = [_in_input_unit(v, f"{where}.value", unit, plausible) for v in fields["value"]]
    except KeyError as exc:
        raise ScenarioError(f"{where}: a table needs {exc.args[0]!r} (or 'file' and 'column')") from None
    if len(time) != len(value) or len(time) < 1:
        raise ScenarioError(f"{where}: a table needs as many 'time' as 'value' entries (at least one)")
    _check_table(np.asarray(time), np.asarray(value), where)
    return signals.Table(tuple(time), tuple(value))


def _read_table(path, where):
    """``{column name: array}`` of a CSV table (a header of names, then rows of numbers, the
    first column the time), read up to :data:`MAX_TABLE_BYTES`."""
    import io
    raw = read_limited(path, ScenarioError, f"table ({where}.file)", MAX_TABLE_BYTES)
    try:
        text = raw.decode("utf-8")
        header, _, body = text.partition("\n")
        names = [n.strip().strip('"') for n in header.strip().split(",")]
        rows = np.loadtxt(io.StringIO(body), delimiter=",", ndmin=2, dtype=float)
    except (ValueError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"{where}: cannot read table {str(path)!r}: "
                            f"{str(exc).splitlines()[0] if str(exc) else type(exc).__name__}") from None
    if len(names) < 2 or rows.shape[0] < 1 or rows.shape[1] != len(names):
        raise ScenarioError(f"{where}: table {path.name} needs a header of column names (time "
                            "first, then values) and at least one row of as many numbers")
    return {name: rows[:, i] for i, name in enumerate(names)}


def _check_table(time, value, where, name=None):
    """Finite times that do not decrease, finite values."""
    what = f"table {name}" if name else "table"
    for label, column in (("time", time), ("value", value)):
        bad = np.flatnonzero(~np.isfinite(column) | (np.abs(column) > MAX_MAGNITUDE))
        if bad.size:
            raise ScenarioError(f"{where}: {what} {label} [{bad[0]}] is {float(column[bad[0]])!r}, not a "
                                "finite number in range")
    if np.any(np.diff(time) < 0):
        raise ScenarioError(f"{where}: {what} times must not decrease")
