"""Sweep specifications (TOML) and their expansion into cases.

A spec names a scenario, the layouts and the parameters to vary by dotted name::

    scenario = "cornering"              # built-in name or scenario file
    layouts = ["oe", "balanced"]        # default: both (deprecated alias: suspensions)
    algorithm = "jacobi"                # default: runners.DEFAULT_ALGORITHM
    tolerance = 1e-4                    # the adaptive master's (default: its own)
    step = 0.001                        # default: the scenario's
    stop_time = 15.0                    # default: the scenario's
    time_limit = 600                    # per case, wall seconds (default 1800)
    figures = ["peak_roll_deg", "roll_settling_time_s"]   # plotted against each parameter

    [fixed]                             # applied to every case
    "truck.k_aux_roll" = 0.0

    [parameters]                        # a grid: every combination
    "pneumatics.hose_diameter" = [0.006, 0.008, 0.01016]
    "pneumatics.dead_band" = {start = 0.004, stop = 0.008, num = 4}   # linspace (log = true: geomspace)

    [[cases]]                           # explicit cases, each a table of values
    "pneumatics.V0" = 0.008
    "truck.r_phi" = 1.3

    [random]                            # random sampling, reproducible by seed
    n = 20
    seed = 1
    [random.parameters]
    "pneumatics.V0" = {min = 0.008, max = 0.016}          # uniform (log = true: log-uniform)
    "pneumatics.dead_band" = [0.004, 0.008]              # a choice

The cases are the union of the grid, the explicit cases and the random samples (each crossed
with every layout; duplicates count once).  Values are SI numbers or strings with a unit
(``"6 mm"``).  Besides ``truck.*`` and ``pneumatics.*`` parameters, a scenario input's field can
be varied by ``scenario.<input>.<field>`` (manoeuvre severity: ``"scenario.a_y.amplitude"``),
and a generated road's ``scenario.road.class``, ``scenario.road.speed`` and
``scenario.road.seed``.
"""
from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np

from pneumaroll.naming import did_you_mean
from pneumaroll.parameters import ParameterError

from ..engine.extrapolation import EXTRAPOLATION_ORDERS
from ..inputs.grid import GridError, check_step
from ..engine.registry import ALGORITHMS, DEFAULT_ALGORITHM, DEFAULT_EXTRAPOLATION
from ..inputs.overrides import check_name as check_parameter_name, plausible_value, resolve, unit_of
from ..inputs.quantities import QuantityError, quantity
from ..inputs.layout_names import LAYOUTS, LIST_ALIAS, LIST_KEY, layouts_entry
from ..inputs.limits import LIMITS, LimitError, check, high
from pneumaroll.fmus.builder.layout_fmu import layout_digest
from ..inputs.scenarios import Scenario, ScenarioError, field_unit, load
from ..inputs.tomlfile import read_toml
from pneumaroll.errors import UserError


class SweepError(UserError):
    """A sweep spec is malformed or a sweep cannot start; one line naming the file and key."""


TOP_KEYS = ("scenario", LIST_KEY, LIST_ALIAS, "algorithm", "step", "stop_time", "extrapolation",
            "tolerance", "time_limit", "figures", "fixed", "parameters", "cases", "random", "description",
            "vehicle")
DEFAULT_FIGURES = ("peak_roll_deg", "roll_settling_time_s")
DEFAULT_TIME_LIMIT = 1800.0


def key_figure_names():
    """Every key figure ``summary.json`` has, in its order (:data:`.summary.KEY_FIGURES`)."""
    from ..report.summary import KEY_FIGURE_NAMES
    return list(KEY_FIGURE_NAMES)


@dataclass
class Case:
    """One run of a sweep: a layout and its parameter values.

    Attributes
    ----------
    id : str
        Stable identity (layout and a hash of everything that determines the result), also
        the folder name under ``cases/``.
    parameters : dict
        Dotted name -> SI value, as given (swept plus fixed).
    values : dict
        Every swept name -> the value in effect (the layout default where a case leaves it).
    """

    id: str
    layout: str
    parameters: dict
    values: dict

    def overrides(self):
        """The ``truck.*``/``pneumatics.*`` overrides for :func:`~..run.run`."""
        return {k: v for k, v in self.parameters.items() if not k.startswith("scenario.")}

    def scenario_changes(self):
        return {k: v for k, v in self.parameters.items() if k.startswith("scenario.")}


@dataclass
class SweepSpec:
    """A loaded, validated sweep spec (see the module docstring)."""

    source: str
    text: str
    raw: dict
    scenario: Scenario
    layouts: tuple
    algorithm: str
    step: float
    stop_time: float
    extrapolation: int
    time_limit: float
    figures: tuple
    swept: tuple
    cases: list = field(default_factory=list)
    master_options: dict = field(default_factory=dict)
    layout_documents: dict = field(default_factory=dict)
    """The layouts read from files, by name, as plain documents (``Layout.to_dict``): they
    travel with the cases, so that workers need no layout files."""
    vehicle: object = None
    """The cases' :class:`~..inputs.vehicles.Vehicle` (``vehicle`` of the spec, or
    ``--vehicle``); None: the paper's tractor, as a run without ``--vehicle``."""

    @property
    def steered(self):
        """Whether the cases couple a yaw-plane FMU (a steered vehicle on a steered scenario)."""
        return (self.vehicle is not None and self.vehicle.yaw_plane
                and self.scenario.steered)

    def plumbing(self, layout):
        """The Layout a case of layout ``layout`` runs (a file's, or the built-in name)."""
        from pneumaroll.layout import Layout
        document = self.layout_documents.get(layout)
        return layout if document is None else Layout.from_dict(document)

    def describe(self):
        """A JSON-able record for the manifest."""
        return {"source": self.source, "text": self.text, "parsed": self.raw,
                "scenario": self.scenario.name, LIST_KEY: list(self.layouts),
                LIST_ALIAS: list(self.layouts), "algorithm": self.algorithm, "step": self.step, "stop_time": self.stop_time,
                "extrapolation": self.extrapolation, "time_limit_s": self.time_limit,
                "figures": list(self.figures), "swept": list(self.swept), "n_cases": len(self.cases),
                "master_options": dict(self.master_options),
                **({"vehicle": self.vehicle.name} if self.vehicle is not None else {})}


def _err(where, message):
    return SweepError(f"{where}: {message}")


def _suggest(key, valid):
    return did_you_mean(key, valid)


def apply_scenario_changes(scenario, changes):
    """A copy of ``scenario`` with ``{"scenario.<input>.<field>": value}`` applied."""
    if not changes:
        return scenario
    road = {dotted.split(".", 2)[2]: value for dotted, value in changes.items()
            if dotted.startswith(ROAD_PREFIX)}
    if road:
        scenario = scenario.with_road({**scenario.road, **road})
    inputs = dict(scenario.inputs)
    for dotted, value in changes.items():
        if dotted.startswith(ROAD_PREFIX):
            continue
        _, name, fld = dotted.split(".", 2)
        inputs[name] = dataclasses.replace(inputs[name], **{fld: value})
    return scenario.replace(inputs=inputs)


ROAD_PREFIX = "scenario.road."
ROAD_FIELDS = {"class": "", "speed": "m/s", "seed": ""}
"""The fields of a scenario's road a sweep varies (``scenario.road.class``, ``.speed``,
``.seed``) and their SI units."""


def _road_value(dotted, value, where):
    """A swept road field's value: an ISO 8608 class letter, a speed in m/s, a seed."""
    from pneumaroll.road import RoadError, class_value
    fld = dotted[len(ROAD_PREFIX):]
    try:
        if fld == "class":
            class_value(value)
            return str(value).strip().upper()
        if fld == "seed":
            if not isinstance(value, int) or isinstance(value, bool) or value < 0:
                raise _err(where, f"{dotted!r}: a seed is a whole number >= 0, got {value!r}")
            return value
        return quantity(value, dotted, "m/s")
    except (RoadError, QuantityError) as exc:
        raise _err(where, str(exc)) from None


def _road_field(scenario, fld):
    """The scenario's own value of road field ``fld`` (SI)."""
    value = scenario.road.get(fld, 0 if fld == "seed" else None)
    return quantity(value, f"road.{fld}", "m/s") if fld == "speed" else value


def _check_name(dotted, scenario, where, layouts=()):
    """Validate a dotted name; scenario names are checked against the scenario's signals."""
    if str(dotted).startswith(ROAD_PREFIX):
        fld = dotted[len(ROAD_PREFIX):]
        if "class" not in scenario.road:
            raise _err(where, f"{dotted!r}: scenario {scenario.name!r} has no generated road "
                       "(road = { class = ..., speed = ... })")
        if fld not in ROAD_FIELDS:
            raise _err(where, f"{dotted!r}: a road's swept fields are {', '.join(ROAD_FIELDS)}"
                       f"{_suggest(fld, ROAD_FIELDS)}")
        return
    if str(dotted).startswith("scenario."):
        parts = dotted.split(".")
        if len(parts) != 3:
            raise _err(where, f"{dotted!r}: expected 'scenario.<input>.<field>'")
        _, name, fld = parts
        if name not in scenario.inputs:
            raise _err(where, f"{dotted!r}: scenario {scenario.name!r} has no input {name!r}"
                       f"{_suggest(name, scenario.inputs)}")
        signal = scenario.inputs[name]
        fields = [f.name for f in dataclasses.fields(signal)] if dataclasses.is_dataclass(signal) else []
        if fld not in fields:
            raise _err(where, f"{dotted!r}: input {name!r} has no field {fld!r}{_suggest(fld, fields)}")
        return
    try:
        # names only (of the built-in layouts and the spec's files); values are checked per case
        check_parameter_name(dotted, layout=list(layouts))
    except ParameterError as exc:
        raise _err(where, str(exc)) from None


def _value(dotted, value, where, layouts=()):
    """A value in SI: numbers pass, ``"6 mm"`` converts, booleans stay booleans."""
    if isinstance(value, bool):
        return value
    if str(dotted).startswith(ROAD_PREFIX):
        return _road_value(dotted, value, where)
    if str(dotted).startswith("scenario."):
        parts = str(dotted).split(".")
        unit, default = (field_unit(parts[1], parts[2]) if len(parts) == 3 else None), None
    else:
        unit, default = unit_of(dotted, layouts)
    try:
        si = quantity(value, dotted, unit, default)
        if str(dotted).startswith("scenario."):
            return si
        return plausible_value(dotted, si, value, default, layouts)
    except QuantityError as exc:
        raise _err(where, str(exc)) from None


MAX_CASES = LIMITS["cases"].high
"""A spec that makes more cases than this is refused before any case is built (``sweep
--max-cases`` or ``--limit cases=N`` raises the cap); a million cases validate for minutes and
run for days."""
PROGRESS_FROM = 2_000
"""A spec of at least this many cases shows a progress bar while its cases are validated."""


def _too_many(count, where, max_cases):
    max_cases = high("cases") if max_cases is None else max_cases
    if count > max_cases:
        raise _err(where, f"makes {count} cases, more than the limit of {max_cases} "
                   "(give sweep --max-cases to allow more)")


def _grid_values(dotted, spec, where, max_cases=None, layouts=()):
    if isinstance(spec, list):
        if not spec:
            raise _err(where, f"{dotted!r} has no values")
        return [_value(dotted, v, where, layouts) for v in spec]
    if isinstance(spec, dict):
        extra = set(spec) - {"start", "stop", "num", "log"}
        if extra or not {"start", "stop", "num"} <= set(spec):
            raise _err(where, f"{dotted!r}: a range needs start, stop, num (and optional log)")
        start, stop = (_value(dotted, spec[k], where, layouts) for k in ("start", "stop"))
        num = spec["num"]
        if not isinstance(num, int) or isinstance(num, bool) or num < 1:
            raise _err(where, f"{dotted!r}: num must be a positive integer")
        _too_many(num, f"{where}: num", max_cases)
        fn = np.geomspace if spec.get("log", False) else np.linspace
        return [float(v) for v in fn(start, stop, num)]
    return [_value(dotted, spec, where, layouts)]  # a single value: a one-point axis


def _random_cases(doc, scenario, where, max_cases=None, layouts=()):
    if not isinstance(doc, dict):
        raise _err(where, "expected a table ([random] with n, seed, parameters)")
    unknown = set(doc) - {"n", "seed", "parameters"}
    if unknown:
        key = sorted(unknown)[0]
        raise _err(f"{where}.{key}", f"unknown key{_suggest(key, ['n', 'seed', 'parameters'])}")
    n, seed = doc.get("n"), doc.get("seed")
    if not isinstance(n, int) or isinstance(n, bool) or n < 1:
        raise _err(f"{where}.n", "must be a positive integer")
    _too_many(n, f"{where}.n", max_cases)
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise _err(f"{where}.seed", "an integer seed is required (sweeps must be reproducible)")
    try:
        check("seed", seed, f"{where}.seed")
    except LimitError as exc:
        raise SweepError(str(exc)) from None
    params = doc.get("parameters", {})
    if not isinstance(params, dict):
        raise _err(f"{where}.parameters", "expected a table of parameter ranges")
    if not params:
        raise _err(f"{where}.parameters", "nothing to sample")
    rng = np.random.default_rng(seed)
    draws = {}
    for dotted, spec in params.items():
        w = f"{where}.parameters.{dotted}"
        _check_name(dotted, scenario, w, layouts)
        if isinstance(spec, list):
            choices = [_value(dotted, v, w, layouts) for v in spec]
            if not choices:
                raise _err(w, "an empty list has nothing to draw from")
            draws[dotted] = [choices[i] for i in rng.integers(0, len(choices), n)]
        elif isinstance(spec, dict) and {"min", "max"} <= set(spec) and set(spec) <= {"min", "max", "log"}:
            lo, hi = (_value(dotted, spec[k], w, layouts) for k in ("min", "max"))
            if not lo < hi:
                raise _err(w, "min must be below max")
            if spec.get("log", False):
                if lo <= 0:
                    raise _err(w, "log sampling needs min > 0")
                draws[dotted] = list(np.exp(rng.uniform(np.log(lo), np.log(hi), n)))
            else:
                draws[dotted] = list(rng.uniform(lo, hi, n))
        else:
            raise _err(w, "expected a list of choices or {min, max, log}")
    return [{k: float(v[i]) if not isinstance(v[i], bool) else v[i] for k, v in draws.items()}
            for i in range(n)]


IDENTITY_FIELD_NAMES = {"layouts": "suspensions"}
"""Scenario fields named in a case's identity by their alias: a case keeps its id (and a sweep
resumes) whatever the field is called in the code."""


def scenario_identity(scenario):
    """The scenario's part of a case's identity: the text of its dataclass ``repr`` with an
    empty ``source`` (a scenario moved elsewhere is the same), each field under its name in
    :data:`IDENTITY_FIELD_NAMES`."""
    fields = (f.name for f in dataclasses.fields(scenario) if f.repr)
    values = dataclasses.replace(scenario, source="")
    items = [f"{IDENTITY_FIELD_NAMES.get(n, n)}={getattr(values, n)!r}" for n in fields]
    if getattr(scenario, "stop_at_rollover", False):  # outside the repr: see Scenario
        items.append("stop_at_rollover=True")
    return f"{type(scenario).__qualname__}(" + ", ".join(items) + ")"


def case_id(layout, scenario, settings, parameters, content=None):
    """A stable id from everything that determines a case's result: ``<layout>-<hash>``, the
    first 12 hex digits of the SHA-256 of the JSON (sorted keys) of ``{"scenario":
    scenario_identity(scenario), "suspension": layout, "settings": settings, "parameters":
    sorted parameter items}`` (the layout under its alias key ``suspension``), and for a layout
    read from a file, ``"layout_content"``: the digest of its content."""
    identity = {"scenario": scenario_identity(scenario), "suspension": layout,
                "settings": settings, "parameters": sorted(parameters.items())}
    if content is not None:
        identity["layout_content"] = content
    digest = hashlib.sha256(json.dumps(identity, sort_keys=True, default=repr).encode()).hexdigest()
    return f"{layout}-{digest[:12]}"


def _effective(case_params, layout, scenario, swept, where, plumbing=None):
    """Value in effect of every swept name for one case (validates the values too)."""
    overrides = dict(scenario.parameters)
    overrides.update({k: v for k, v in case_params.items() if not k.startswith("scenario.")})
    try:
        truck, pneu, _, _ = resolve(layout, overrides, layout=plumbing)
    except ParameterError as exc:
        raise _err(where, f"{layout} case {case_params}: {exc}") from None
    values = {}
    for dotted in swept:
        prefix, rest = dotted.split(".", 1)
        if prefix == "scenario":
            if dotted in case_params:
                values[dotted] = case_params[dotted]
            elif dotted.startswith(ROAD_PREFIX):
                values[dotted] = _road_field(scenario, dotted[len(ROAD_PREFIX):])
            else:
                name, fld = rest.split(".")
                values[dotted] = getattr(scenario.inputs[name], fld)
        else:
            values[dotted] = getattr(truck if prefix == "truck" else pneu, rest)
    return values


BUILTIN_SWEEPS = resources.files(__package__) / "builtin_sweeps"  # package data
"""The built-in sweep specs (``ride-sweep``), run by name: ``pneumaroll sweep ride-sweep``."""


def builtin_sweep_names():
    return sorted(p.name.removesuffix(".toml") for p in BUILTIN_SWEEPS.iterdir()
                  if p.name.endswith(".toml"))


def builtin_sweep(name):
    """The file of the built-in sweep ``name`` when ``name`` is one and no file of that name
    exists here, else None."""
    name = str(name)
    if name.endswith(".toml") or Path(name).exists() or name not in builtin_sweep_names():
        return None
    return Path(str(BUILTIN_SWEEPS / f"{name}.toml"))


def load_spec(path, max_cases=None, vehicle=None):
    """Read and validate a sweep spec file, or a built-in sweep by name
    (:func:`builtin_sweep_names`); returns a :class:`SweepSpec` with its cases.

    Raises
    ------
    SweepError
        One line naming the file and the key at fault.
    """
    path = builtin_sweep(path) or Path(path)
    doc, text = read_toml(path, SweepError, "sweep spec")
    return from_dict(doc, source=str(path), text=text, base_dir=path.parent, max_cases=max_cases,
                     vehicle=vehicle)


def _table_of(doc, key, where):
    value = doc.get(key, {})
    if not isinstance(value, dict):
        raise _err(f"{where}: {key}", f"expected a table, got {value!r:.40}")
    return value


def spec_vehicle(given, scenario, where, base_dir=Path(".")):
    """The :class:`~..inputs.vehicles.Vehicle` of a spec's ``vehicle`` (a built-in name or a
    file beside the spec; None: none given), refused in one line where it does not fit the
    scenario (as a run refuses it)."""
    from ..engine.single_run import vehicle_for
    from ..inputs.fmu_files import RunError
    if given is None:  # the paper's tractor, which a steered scenario does not fit
        try:
            vehicle_for(None, scenario)
        except RunError as exc:
            raise _err(where, f"{exc} (give the spec a vehicle, or --vehicle)") from None
        return None
    if not isinstance(given, str):
        raise _err(f"{where}: vehicle", f"expected a vehicle name or file, got {given!r:.40}")
    candidate = Path(base_dir) / given
    try:
        return vehicle_for(candidate if given.endswith(".toml") and candidate.is_file()
                           else given, scenario)
    except RunError as exc:
        raise _err(f"{where}: vehicle", str(exc)) from None


def vehicle_identity(vehicle):
    """A vehicle's part of a case's identity (its content, wherever its file lies); given
    only with a vehicle, so the ids of the cases without one stay as they were."""
    return {} if vehicle is None else {"vehicle": repr(dataclasses.replace(vehicle, source=""))}


def from_dict(doc, source="<spec>", text="", base_dir=Path("."), max_cases=None, vehicle=None):
    """Validate a parsed spec (see :func:`load_spec`); more than ``max_cases`` cases is
    refused before they are built.  ``vehicle`` (``--vehicle``) replaces the spec's."""
    where = source
    unknown = set(doc) - set(TOP_KEYS)
    if unknown:
        key = sorted(unknown)[0]
        raise _err(f"{where}: {key}", f"unknown key{_suggest(key, TOP_KEYS)}")
    scenario = _spec_scenario(doc, where, base_dir)
    vehicle = spec_vehicle(vehicle if vehicle is not None else doc.get("vehicle"), scenario,
                           where, base_dir)
    layouts, files = spec_layouts(doc, where, base_dir)
    algorithm, step, stop_time, time_limit, extrapolation, master_options = \
        _spec_settings(doc, where, scenario)
    figures = doc.get("figures", DEFAULT_FIGURES)
    if not isinstance(figures, (list, tuple)) or not all(isinstance(f, str) for f in figures):
        raise _err(f"{where}: figures", f"expected a list of key figure names, got {figures!r:.40}")
    figures = tuple(figures)
    known = key_figure_names()
    for f in figures:
        if f not in known:
            raise _err(f"{where}: figures", f"unknown key figure {f!r}{_suggest(f, known)}")
    fixed, points = _spec_points(doc, where, scenario, len(layouts), max_cases,
                                 list(files.values()))
    swept = tuple(dict.fromkeys(k for p in points for k in p))
    settings = {"algorithm": algorithm, "step": step, "stop_time": stop_time,
                "extrapolation": extrapolation}
    settings.update(master_options)  # only when given: the ids of other sweeps stay as they were
    settings.update(vehicle_identity(vehicle))
    cases, seen = [], set()
    from tqdm import tqdm
    for point in tqdm(points, desc=f"validating {Path(source).name}", unit="case", leave=False,
                      disable=True if len(points) * len(layouts) < PROGRESS_FROM else None):
        params = {**fixed, **point}
        for s in layouts:
            cid = case_id(s, scenario, settings, params,
                          layout_digest(files[s]) if s in files else None)
            if cid in seen:
                continue
            seen.add(cid)
            values = _effective(params, s, scenario, swept, where, files.get(s))
            cases.append(Case(cid, s, params, values))
    return SweepSpec(source=source, text=text, raw=doc, scenario=scenario,
                     layouts=tuple(layouts), algorithm=algorithm, step=step,
                     stop_time=stop_time, extrapolation=extrapolation, time_limit=time_limit,
                     figures=figures, swept=swept, cases=cases, master_options=master_options,
                     layout_documents={name: lay.to_dict() for name, lay in files.items()},
                     vehicle=vehicle)


def _spec_scenario(doc, where, base_dir):
    """The spec's scenario: a built-in name or a file beside the spec."""
    if "scenario" not in doc:
        raise _err(where, "'scenario' is required")
    name = str(doc["scenario"])
    candidate = Path(base_dir) / name
    try:
        return load(candidate if name.endswith(".toml") and candidate.is_file() else name)
    except ScenarioError as exc:
        raise _err(f"{where}: scenario", str(exc)) from None


def spec_layouts(doc, where, base_dir=Path(".")):
    """``(names, {name: Layout})``: the layouts the spec runs (both built-in ones by default),
    and those of them read from layout files (paths relative to the spec's folder)."""
    from ..inputs.layout_files import LayoutFileError, is_layout_file, resolve_layout
    layouts = layouts_entry(doc, lambda message: _err(where, message), list(LAYOUTS))
    key = LIST_ALIAS if LIST_ALIAS in doc else LIST_KEY
    if isinstance(layouts, str):
        layouts = [layouts]
    if not isinstance(layouts, list):
        raise _err(f"{where}: {key}", f"expected a list of layouts, got {layouts!r}")
    names, files = [], {}
    for s in layouts:
        if isinstance(s, str) and is_layout_file(s):
            try:
                layout = resolve_layout(Path(base_dir) / s)
            except LayoutFileError as exc:
                raise _err(f"{where}: {key}", str(exc)) from None
            if layout.name in files and files[layout.name] != layout:
                raise _err(f"{where}: {key}", f"two different layouts named {layout.name!r}")
            files[layout.name] = layout
            names.append(layout.name)
        elif s not in LAYOUTS:
            raise _err(f"{where}: {key}", f"unknown layout {s!r}{_suggest(str(s), LAYOUTS)}")
        else:
            names.append(s)
    return names, files


def _spec_settings(doc, where, scenario):
    """``(algorithm, step, stop_time, time_limit, extrapolation, master_options)`` every case
    shares, checked against the algorithm's capabilities and the scenario's grid."""
    algorithm = doc.get("algorithm", DEFAULT_ALGORITHM)
    if not isinstance(algorithm, str) or algorithm not in ALGORITHMS:
        raise _err(f"{where}: algorithm", f"unknown algorithm {algorithm!r}{_suggest(str(algorithm), ALGORITHMS)}")
    try:
        step = quantity(doc.get("step", scenario.step), "step", "s")
        stop_time = quantity(doc.get("stop_time", scenario.stop_time), "stop_time", "s")
        time_limit = quantity(doc.get("time_limit", DEFAULT_TIME_LIMIT), "time_limit", "s")
    except QuantityError as exc:
        raise _err(where, str(exc)) from None
    if not (0 < step <= stop_time):
        raise _err(f"{where}: step", "must be > 0 and not beyond stop_time")
    if not time_limit > 0:
        raise _err(f"{where}: time_limit", "must be > 0")
    extrapolation = doc.get("extrapolation", DEFAULT_EXTRAPOLATION)
    if extrapolation not in EXTRAPOLATION_ORDERS:
        raise _err(f"{where}: extrapolation",
                   f"must be one of {', '.join(map(str, EXTRAPOLATION_ORDERS))}")
    master_options = {}
    if "tolerance" in doc:
        runner = ALGORITHMS[algorithm]
        if "tolerance" not in getattr(runner, "options", ()):
            raise _err(f"{where}: tolerance", f"the {algorithm} algorithm has no tolerance "
                       "(the adaptive master has)")
        try:
            tolerance = quantity(doc["tolerance"], "tolerance")
        except QuantityError as exc:
            raise _err(f"{where}: tolerance", str(exc)) from None
        if not tolerance > 0:
            raise _err(f"{where}: tolerance", "must be > 0")
        master_options["tolerance"] = tolerance
    if not ALGORITHMS[algorithm].coupled:
        for key in ("step", "extrapolation"):
            if key in doc:
                raise _err(f"{where}: {key}", "does not apply to algorithm 'monolithic'; leave it out")
        extrapolation = 0
    elif scenario.co_simulated:
        try:  # every case has this grid: refuse it before any case runs
            check_step(step, stop_time, "step")
        except GridError as exc:
            raise _err(where, str(exc)) from None
    return algorithm, step, stop_time, time_limit, extrapolation, master_options


def _spec_points(doc, where, scenario, n_layouts, max_cases, layouts=()):
    """``(fixed, points)``: the values every case has (``[fixed]``) and the varied ones of
    each point: the grid of ``[parameters]``, then ``[[cases]]``, then ``[random]``; the
    names are those of the built-in layouts and of ``layouts`` (the spec's files)."""
    fixed = {}
    for dotted, value in _table_of(doc, "fixed", where).items():
        _check_name(dotted, scenario, f"{where}: fixed.{dotted}", layouts)
        fixed[dotted] = _value(dotted, value, f"{where}: fixed.{dotted}", layouts)

    grid = {}
    for dotted, spec in _table_of(doc, "parameters", where).items():
        w = f"{where}: parameters.{dotted}"
        _check_name(dotted, scenario, w, layouts)
        grid[dotted] = _grid_values(dotted, spec, w, max_cases, layouts)
    explicit = doc.get("cases", [])
    if not isinstance(explicit, list):
        raise _err(f"{where}: cases", "expected an array of tables ([[cases]])")
    random_n = doc["random"].get("n", 0) if isinstance(doc.get("random"), dict) else 0
    grid_count = math.prod(len(v) for v in grid.values()) if grid else 0
    count = (grid_count + len(explicit) + (random_n if isinstance(random_n, int) else 0)) \
        * n_layouts
    _too_many(count, where, max_cases)  # before the cases are built
    points = []
    if grid:
        names = list(grid)
        points += [dict(zip(names, combo)) for combo in itertools.product(*grid.values())]
    for i, table in enumerate(explicit):
        if not isinstance(table, dict) or not table:
            raise _err(f"{where}: cases[{i}]", "expected a table of parameter values")
        point = {}
        for dotted, value in table.items():
            _check_name(dotted, scenario, f"{where}: cases[{i}].{dotted}", layouts)
            point[dotted] = _value(dotted, value, f"{where}: cases[{i}].{dotted}", layouts)
        points.append(point)
    if "random" in doc:
        points += _random_cases(doc["random"], scenario, f"{where}: random", max_cases, layouts)
    if not points:
        points = [{}]  # nothing varied: one case per layout
    return fixed, points


# Public names for the design studies (:mod:`..design`), which read parameter names and values
# exactly as sweeps do.
check_name, parameter_value = _check_name, _value


def case_identity_settings(spec):
    """The settings part of a case's identity (:func:`case_id`) for the cases of ``spec``."""
    return {"algorithm": spec.algorithm, "step": spec.step, "stop_time": spec.stop_time,
            "extrapolation": spec.extrapolation, **spec.master_options,
            **vehicle_identity(spec.vehicle)}
