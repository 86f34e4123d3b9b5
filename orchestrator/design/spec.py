"""Design-study specs (TOML): the design space, the scenarios, objectives, constraints, counts.

A spec is read by both ``pneumaroll optimize`` (which needs ``[[objectives]]`` and
``[optimize]``) and ``pneumaroll sensitivity`` (which needs ``[sensitivity]``)::

    description = "..."
    scenarios = ["cornering", "s-turn"]     # built-in names or scenario files; every evaluation runs all
    layouts = ["balanced"]                  # one or more (names or layout files); with several,
                                            # the layout is a design variable
    algorithm = "jacobi"                    # as in sweeps: algorithm, step, extrapolation, tolerance
    stop_time = 20.0                        # all scenarios, or a table {cornering = 20.0, "s-turn" = 25.0}
    time_limit = 600                        # per run, wall seconds
    seed = 1                                # required: a study is reproducible from spec and seed

    [fixed]                                 # applied to every run (and to the OE/balanced references)
    "truck.k_aux_roll" = 0.0

    [parameters]                            # the design space: bounds with units, as --set takes them
    "pneumatics.hose_diameter" = {min = "6 mm", max = "12.7 mm"}
    "truck.r_phi" = {min = 0.75, max = 1.3}

    [[objectives]]                          # "<scenario>:<key figure>" ("<key figure>" with one scenario)
    figure = "cornering:peak_roll_deg"
    sense = "min"                           # or "max"
    [[objectives]]
    figure = "cornering:air_used_kg"

    [[constraints]]                         # bounds in the key figure's own unit
    figure = "cornering:final_roll_deg"
    max = 0.5

    [optimize]
    population = 12
    generations = 6

    [sensitivity]
    method = "sobol"                        # Saltelli/Sobol (default) or "morris"
    samples = 16                            # sobol: base N, a power of 2 (N (D + 2) evaluations);
                                            # morris: trajectories (N (D + 1) evaluations)
    levels = 4                              # morris grid levels (even)
    figures = ["cornering:peak_roll_deg"]   # default: every objective, else every key figure

The scenario settings are validated by the sweep's own spec reader (one sweep spec per
scenario), so a setting means the same in a sweep and in a study, and a design point's run has
the case id a sweep would give it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from pneumaroll.errors import UserError
from pneumaroll.naming import did_you_mean
from pneumaroll.parameters import ParameterError

from ..inputs.layout_names import LAYOUTS, LIST_ALIAS, LIST_KEY, layouts_entry
from ..inputs.overrides import resolve, unit_of
from ..inputs.layout_files import is_layout_file
from ..inputs.limits import LimitError, check
from ..sweep.spec import (SweepError, case_identity_settings, check_name, from_dict as sweep_from_dict,
                          key_figure_names, parameter_value, spec_layouts)
from ..inputs.tomlfile import read_toml


class DesignError(UserError):
    """A design-study spec is malformed or a study cannot start; one line naming file and key."""


TOP_KEYS = ("description", "scenarios", LIST_KEY, LIST_ALIAS, "algorithm", "step", "stop_time",
            "extrapolation", "tolerance", "time_limit", "seed", "fixed", "parameters",
            "objectives", "constraints", "optimize", "sensitivity", "vehicle")
SCENARIO_SETTINGS = ("algorithm", "step", "extrapolation", "tolerance", "time_limit", "vehicle")
DEFAULT_TIME_LIMIT = 900.0
METHODS = ("sobol", "morris")


@dataclass(frozen=True)
class FigureRef:
    """A key figure of one scenario's run: ``cornering:peak_roll_deg``."""

    scenario: str
    figure: str

    @property
    def key(self):
        return f"{self.scenario}:{self.figure}"

    @property
    def unit(self):
        """The unit the figure is given in (the suffix of its name), ``"-"`` for none."""
        return figure_unit(self.figure)

    @property
    def label(self):
        unit = self.unit
        return f"{self.figure} ({self.scenario})" + (f" [{unit}]" if unit != "-" else "")


UNIT_SUFFIXES = {"deg": "deg", "s": "s", "kg": "kg", "psi": "psi", "lbf": "lbf", "in": "in",
                 "g": "g", "J": "J"}


def figure_unit(name):
    """The unit of a key figure from its name's suffix (``peak_roll_deg`` -> ``deg``), else
    the unit its row of the key-figure table gives (``ride_aw_vertical`` -> ``m/s2``), else
    ``"-"``."""
    suffix = name.rsplit("_", 1)[-1]
    if suffix in UNIT_SUFFIXES:
        return UNIT_SUFFIXES[suffix]
    from ..report.summary import KEY_FIGURES
    return next((f.unit for f in KEY_FIGURES if f.name == name and f.unit), "-")


@dataclass(frozen=True)
class Objective:
    ref: FigureRef
    sense: str  # "min" or "max"


@dataclass(frozen=True)
class Constraint:
    ref: FigureRef
    min: float | None
    max: float | None


@dataclass(frozen=True)
class Bound:
    """A design variable: dotted name and bounds in SI."""

    name: str
    low: float
    high: float

    @property
    def si_unit(self):
        return unit_of(self.name)[0] or "1"


@dataclass
class DesignSpec:
    """A loaded, validated study spec (see the module docstring)."""

    source: str
    text: str
    raw: dict
    runs: dict            # scenario name -> SweepSpec (its settings and scenario)
    layouts: tuple
    seed: int
    fixed: dict
    bounds: tuple         # of Bound
    objectives: tuple = ()
    constraints: tuple = ()
    optimize: dict = field(default_factory=dict)
    sensitivity: dict = field(default_factory=dict)
    layout_files: dict = field(default_factory=dict)
    """The layouts read from files, by name (``Layout`` s); the others are built in."""

    @property
    def names(self):
        return [b.name for b in self.bounds]

    def layout_content(self, layout):
        """The digest of a file layout's content (part of its case ids), None if built in."""
        from pneumaroll.fmus.builder.layout_fmu import layout_digest
        plumbing = self.layout_files.get(layout)
        return None if plumbing is None else layout_digest(plumbing)

    def settings_of(self, scenario):
        """Identity settings of a scenario's runs (:func:`..sweep.spec.case_identity_settings`)."""
        return case_identity_settings(self.runs[scenario])

    def describe(self):
        return {"source": self.source, "text": self.text, "parsed": self.raw,
                "scenarios": list(self.runs), LIST_KEY: list(self.layouts), "seed": self.seed,
                "parameters": {b.name: [b.low, b.high] for b in self.bounds},
                "objectives": [{"figure": o.ref.key, "sense": o.sense} for o in self.objectives],
                "constraints": [{"figure": c.ref.key, "min": c.min, "max": c.max}
                                for c in self.constraints],
                "optimize": self.optimize,
                "sensitivity": {**self.sensitivity, "figures": [r.key for r in self.sensitivity.get("figures", [])]}
                if self.sensitivity else {}}


def _err(where, message):
    return DesignError(f"{where}: {message}")


def load_spec(path, vehicle=None):
    """Read and validate a study spec; raises :class:`DesignError` (one line).  ``vehicle``
    (``--vehicle``) replaces the spec's ``vehicle``."""
    path = Path(path)
    doc, text = read_toml(path, DesignError, "study spec")
    if vehicle is not None:
        doc = {**doc, "vehicle": vehicle}
    return from_dict(doc, source=str(path), text=text, base_dir=path.parent)


def _table(doc, key, where):
    value = doc.get(key, {})
    if not isinstance(value, dict):
        raise _err(f"{where}: {key}", "expected a table")
    return value


def _keys(table, allowed, where):
    unknown = sorted(set(table) - set(allowed))
    if unknown:
        raise _err(f"{where}.{unknown[0]}", f"unknown key{did_you_mean(unknown[0], allowed)}")


def _int(table, key, default, where, bound=None):
    """A whole number within its bound in :data:`..inputs.limits.LIMITS` (``bound``, by default
    ``key``), checked before anything of its size is built."""
    try:
        return check(bound or key, table.get(key, default), f"{where}.{key}")
    except LimitError as exc:
        raise DesignError(str(exc)) from None


def from_dict(doc, source="<spec>", text="", base_dir=Path(".")):
    """Validate a parsed study spec (see :func:`load_spec`)."""
    where = source
    _keys(doc, TOP_KEYS, where + ":")
    seed = doc.get("seed")
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise _err(f"{where}: seed", "an integer seed is required (a study must be reproducible)")
    try:
        check("seed", seed, f"{where}: seed")
    except LimitError as exc:
        raise DesignError(str(exc)) from None
    layouts, files, written = _layouts(doc, where, base_dir)
    runs = _runs(doc, where, source, base_dir, written)
    first = next(iter(runs.values()))
    fixed = {k: v for k, v in (first.cases[0].parameters if first.cases else {}).items()}
    bounds = _bounds(doc, where, runs, fixed, layouts, files)
    objectives = _objectives(doc, where, runs)
    constraints = _constraints(doc, where, runs)
    optimize = _optimize(doc, where)
    sensitivity = _sensitivity(doc, where, runs, objectives)
    _check_runs(where, len(runs), optimize, sensitivity, len(bounds))
    return DesignSpec(source=source, text=text, raw=doc, runs=runs, layouts=layouts, seed=seed,
                      fixed=fixed, bounds=tuple(bounds), objectives=tuple(objectives),
                      constraints=tuple(constraints), optimize=optimize, sensitivity=sensitivity,
                      layout_files=files)


def _check_runs(where, n_scenarios, optimize, sensitivity, n_parameters):
    """Refuse a study of more runs than a sweep may have (the bound ``cases``), before any
    design is drawn: optimize runs population x generations designs, sensitivity N (D + 2)
    (Sobol) or N (D + 1) (Morris), each in every scenario."""
    counts = {}
    if optimize:
        counts["optimize"] = optimize["population"] * optimize["generations"]
    if sensitivity:
        counts["sensitivity"] = sensitivity["samples"] * (
            n_parameters + (2 if sensitivity["method"] == "sobol" else 1))
    for table, designs in counts.items():
        try:
            check("cases", designs * n_scenarios, f"{where}: {table} (runs of the study)")
        except LimitError as exc:
            raise DesignError(str(exc)) from None


def _layouts(doc, where, base_dir):
    """``(names, {name: Layout}, file entries as written)``: the study's layouts (balanced by
    default), read by the sweep's reader, so that a layout file means the same in a sweep and
    in a study (paths relative to the spec's folder)."""
    entries = layouts_entry(doc, lambda m: _err(where, m), ["balanced"])
    entries = [entries] if isinstance(entries, str) else entries
    if not isinstance(entries, list) or not entries:
        raise _err(f"{where}: {LIST_KEY}", "expected a non-empty list of layouts")
    try:
        names, files = spec_layouts({LIST_KEY: entries}, where, base_dir)
    except SweepError as exc:
        raise DesignError(str(exc)) from None
    written = [s for s in entries if isinstance(s, str) and is_layout_file(s)]
    return tuple(dict.fromkeys(names)), files, written


def _runs(doc, where, source, base_dir, layout_files=()):
    """``{scenario name: SweepSpec}``: each scenario of the study, read by the sweep's
    reader (scenario, settings, fixed values, time grid), with its stop time."""
    scenarios = doc.get("scenarios")
    if isinstance(scenarios, str):
        scenarios = [scenarios]
    if not isinstance(scenarios, list) or not scenarios:
        raise _err(f"{where}: scenarios", "a non-empty list of scenario names or files is required")
    stop = doc.get("stop_time", {})
    runs = {}
    for name in scenarios:
        sub = {k: doc[k] for k in SCENARIO_SETTINGS if k in doc}
        # Every run may hold the references (OE and balanced) and the study's layout files.
        sub.update({"scenario": name, LIST_KEY: list(LAYOUTS) + list(layout_files),
                    "fixed": dict(doc.get("fixed", {}))})
        if sub.get("time_limit") is None:
            sub["time_limit"] = DEFAULT_TIME_LIMIT
        if isinstance(stop, dict):
            if name in stop:
                sub["stop_time"] = stop[name]
        else:
            sub["stop_time"] = stop
        try:  # the sweep's reader checks scenario, settings, fixed values and the time grid
            run = sweep_from_dict(sub, source=source, base_dir=base_dir)
        except SweepError as exc:
            raise DesignError(str(exc)) from None
        if run.scenario.name in runs:
            raise _err(f"{where}: scenarios", f"scenario {run.scenario.name!r} is named twice")
        runs[run.scenario.name] = run
    if isinstance(stop, dict):
        for name in stop:
            if name not in runs and name not in scenarios:  # a scenario's name or as written
                raise _err(f"{where}: stop_time.{name}",
                           f"not one of the study's scenarios{did_you_mean(name, runs)}")
    return runs


def _bounds(doc, where, runs, fixed, layouts, files):
    """The design variables' :class:`Bound` s (names, units, ranges the physics accepts)."""
    params = _table(doc, "parameters", where)
    if not params:
        raise _err(f"{where}: parameters", "the design space is empty: give at least one "
                   "parameter with {min, max}")
    bounds = []
    for dotted, spec in params.items():
        w = f"{where}: parameters.{dotted}"
        try:
            for run in runs.values():
                check_name(dotted, run.scenario, w)
        except SweepError as exc:
            raise DesignError(str(exc)) from None
        if dotted in fixed:
            raise _err(w, "is also in [fixed]; a parameter is either fixed or varied")
        if not (isinstance(spec, dict) and set(spec) == {"min", "max"}):
            raise _err(w, "expected bounds {min = ..., max = ...} (with units, as --set takes them)")
        try:
            low, high = (parameter_value(dotted, spec[k], w) for k in ("min", "max"))
        except SweepError as exc:
            raise DesignError(str(exc)) from None
        if isinstance(low, bool) or isinstance(high, bool):
            raise _err(w, "a design variable must be a number, not a flag")
        if not low < high:
            raise _err(w, f"empty range: min ({spec['min']!r}) must be below max ({spec['max']!r})")
        if not dotted.startswith("scenario."):
            for layout in layouts:  # both ends must be values the physics accepts
                for end in (low, high):
                    try:
                        resolve(layout, {**{k: v for k, v in fixed.items()
                                            if not k.startswith("scenario.")}, dotted: end},
                                layout=files.get(layout))
                    except ParameterError as exc:
                        raise _err(w, f"{layout}: {exc}") from None
        bounds.append(Bound(dotted, low, high))
    return bounds


def _figure_ref(text, w, runs):
    """A ``'<scenario>:<key figure>'`` of the study as a :class:`FigureRef`."""
    known = key_figure_names()
    if not isinstance(text, str) or not text:
        raise _err(w, "expected '<scenario>:<key figure>'")
    scenario, _, figure = text.rpartition(":")
    if not scenario:
        if len(runs) > 1:
            raise _err(w, f"{text!r}: name the scenario, e.g. '{next(iter(runs))}:{text}'")
        scenario = next(iter(runs))
    if scenario not in runs:
        raise _err(w, f"{text!r}: {scenario!r} is not one of the study's scenarios"
                   f"{did_you_mean(scenario, runs)}")
    if figure not in known:
        raise _err(w, f"{text!r}: {figure!r} is not a key figure{did_you_mean(figure, known)}")
    return FigureRef(scenario, figure)


def _tables(doc, key, allowed, where):
    """``(where, table)`` of each entry of an array of tables ``[[key]]``."""
    raw = doc.get(key, [])
    if not isinstance(raw, list):
        raise _err(f"{where}: {key}", f"expected an array of tables ([[{key}]])")
    for i, table in enumerate(raw):
        w = f"{where}: {key}[{i}]"
        if not isinstance(table, dict):
            raise _err(w, f"expected a table {{{', '.join(allowed)}}}")
        _keys(table, allowed, w)
        yield w, table


def _objectives(doc, where, runs):
    """The study's :class:`Objective` s (``[[objectives]]``)."""
    objectives = []
    for w, table in _tables(doc, "objectives", ("figure", "sense"), where):
        sense = table.get("sense", "min")
        if sense not in ("min", "max"):
            raise _err(f"{w}.sense", f"must be 'min' or 'max', got {sense!r}")
        objectives.append(Objective(_figure_ref(table.get("figure"), f"{w}.figure", runs), sense))
    if len({o.ref for o in objectives}) != len(objectives):
        raise _err(f"{where}: objectives", "an objective is named twice")

    return objectives


def _constraints(doc, where, runs):
    """The study's :class:`Constraint` s (``[[constraints]]``)."""
    constraints = []
    for w, table in _tables(doc, "constraints", ("figure", "min", "max"), where):
        lo, hi = table.get("min"), table.get("max")
        for k, v in (("min", lo), ("max", hi)):
            if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float))
                                  or not math.isfinite(v)):
                raise _err(f"{w}.{k}", f"expected a finite number in the key figure's unit, got {v!r}")
        if lo is None and hi is None:
            raise _err(w, "give min, max or both")
        if lo is not None and hi is not None and not lo < hi:
            raise _err(w, "min must be below max")
        constraints.append(Constraint(_figure_ref(table.get("figure"), f"{w}.figure", runs),
                                      None if lo is None else float(lo),
                                      None if hi is None else float(hi)))

    return constraints


def _optimize(doc, where):
    """The ``[optimize]`` settings (population, generations), or an empty table."""
    optimize = _table(doc, "optimize", where)
    if optimize:
        w = f"{where}: optimize"
        _keys(optimize, ("population", "generations"), w)
        optimize = {"population": _int(optimize, "population", 12, w),
                    "generations": _int(optimize, "generations", 5, w)}

    return optimize


def _sensitivity(doc, where, runs, objectives):
    """The ``[sensitivity]`` settings (method, samples, levels, resamples, figures), or an
    empty table."""
    known = key_figure_names()
    sensitivity = _table(doc, "sensitivity", where)
    if sensitivity or "sensitivity" in doc:
        w = f"{where}: sensitivity"
        _keys(sensitivity, ("method", "samples", "levels", "figures", "resamples"), w)
        method = sensitivity.get("method", "sobol")
        if method not in METHODS:
            raise _err(f"{w}.method", f"unknown method {method!r}{did_you_mean(str(method), METHODS)}")
        samples = _int(sensitivity, "samples", 16 if method == "sobol" else 8, w)
        if method == "sobol" and (samples < 4 or samples & (samples - 1)):
            raise _err(f"{w}.samples", f"Saltelli/Sobol sampling needs a power of 2 >= 4, got {samples}")
        levels = _int(sensitivity, "levels", 4, w)
        if method == "morris" and levels % 2:
            raise _err(f"{w}.levels", f"Morris screening needs an even number of levels, got {levels}")
        figures = sensitivity.get("figures")
        if figures is None:
            refs = [o.ref for o in objectives] or [FigureRef(s, f) for s in runs for f in known]
        else:
            if not isinstance(figures, list) or not figures:
                raise _err(f"{w}.figures", "expected a non-empty list of '<scenario>:<key figure>'")
            refs = [_figure_ref(f, f"{w}.figures", runs) for f in figures]
        resamples = _int(sensitivity, "resamples", 200, w)
        try:
            check("bootstrap", samples * resamples, f"{w}: samples x resamples")
        except LimitError as exc:
            raise DesignError(str(exc)) from None
        sensitivity = {"method": method, "samples": samples, "levels": levels,
                       "resamples": resamples, "figures": list(dict.fromkeys(refs))}
    return sensitivity


def require_optimize(spec):
    """Refuse a spec ``pneumaroll optimize`` cannot run (before any run)."""
    if not spec.optimize:
        raise _err(spec.source, "no [optimize] table (population, generations)")
    if len(spec.objectives) < 2:
        raise _err(f"{spec.source}: objectives", "a Pareto front needs at least two "
                   f"[[objectives]], got {len(spec.objectives)}")


def require_sensitivity(spec):
    """Refuse a spec ``pneumaroll sensitivity`` cannot run (before any run)."""
    if not spec.sensitivity:
        raise _err(spec.source, "no [sensitivity] table (method, samples)")
    if spec.sensitivity["method"] == "sobol" and len(spec.bounds) < 2:
        raise _err(f"{spec.source}: parameters", "Sobol indices need at least two parameters")
