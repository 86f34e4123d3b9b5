"""Run an SSP package with the pneumaroll master (``pneumaroll run FILE.ssp``).

The truck and pneumatic FMUs are taken from the package and driven by the project's master;
the scenario FMU's signals are evaluated by the master itself (the FMU carries them as data
and computes them with the same code, so the truck receives the same values).  Parameter
bindings become start values; the default experiment gives stop time and step unless the
caller overrides them.
"""
from __future__ import annotations

import shutil
import zipfile
from pathlib import Path

from fmpy import read_model_description

from pneumaroll.signals import Constant

from ..inputs.fmu_files import LAYOUT_OF_MODEL
from ..records.temp_folders import make_temp_dir
from ..inputs.scenarios import Scenario
from . import SspError
from .export import SCENARIO_SIGNALS
from .package import finite_number, coupling_roles, extract_fmu, read_package, scenario_signals

# A pneumatic FMU pneumaroll did not build counts as ``balanced`` for the parameter defaults
# the master derives (the truck's static load F0, when the package does not set it).


def package_scenario(system, step=None, stop_time=None):
    """The :class:`Scenario` the package describes (signals, stop time, step)."""
    package = system.package
    doc, inputs = ({}, {})
    if system.scenario is not None:
        doc, inputs = scenario_signals(package, system.scenario)
    truck_values = dict(system.truck.parameters)
    connected = {ec for _, _, end, ec in package.connections if end == system.truck.name}
    for name in SCENARIO_SIGNALS:
        if name not in connected and name in truck_values:
            # An unconnected input with a start value in the package holds that value.
            inputs[name] = Constant(float(truck_values.pop(name)))
    if package.start_time != 0.0:
        raise SspError(f"{package.path.name}: the default experiment starts at "
                       f"{package.start_time} s; the pneumaroll master starts at 0")
    what = f"{package.path.name}: the scenario FMU's"

    def number(key, default, allow_zero=False):
        value = doc.get(key, default)
        if value is None:
            return None
        return finite_number(value, f"{what} {key}", positive=True, allow_zero=allow_zero)

    step = step or package.step or number("step", None) or 1e-3
    stop_time = stop_time or package.stop_time or number("stop_time", None)
    if not stop_time:
        raise SspError(f"{package.path.name}: no stop time (the default experiment has none); "
                       "give --stop-time")
    interval = max(number("output_interval", 0.01), step)
    settle_from = number("settle_from", 0.0, allow_zero=True)
    scenario = Scenario(name=str(doc.get("name", package.name or package.path.stem)),
                        description=str(doc.get("description", "")),
                        paper=str(doc.get("paper", "")),
                        stop_time=float(stop_time), step=float(step), output_interval=interval,
                        settle_from=settle_from, inputs=inputs, source=str(package.path))
    return scenario, truck_values


def _model_name(path):
    return read_model_description(str(path), validate=False).modelName


def _layout_of(pneumatics):
    """The layout of a package's pneumatic FMU: a built-in's name, the Layout a layout file's
    FMU carries, else ``"balanced"`` (a third-party FMU: its defaults are its own)."""
    from pneumaroll.fmus.builder.layout_fmu import layout_document_of
    from pneumaroll.layout import Layout, LayoutError
    model = _model_name(pneumatics)
    if model in LAYOUT_OF_MODEL:
        return LAYOUT_OF_MODEL[model]
    document = layout_document_of(pneumatics)
    try:
        return Layout.from_dict(document) if document is not None else "balanced"
    except LayoutError:
        return "balanced"


def describe_package(path):
    """``(scenario, layout)`` of the package at ``path`` without running it."""
    system = coupling_roles(read_package(path))
    scenario, _ = package_scenario(system)
    tmp = make_temp_dir("ssp")
    try:
        pneumatics = extract_fmu(system.package, system.pneumatics, tmp, "pneumatics")
        layout = _layout_of(pneumatics)
        return scenario, getattr(layout, "name", layout)
    except (zipfile.BadZipFile, KeyError, OSError, ValueError) as exc:
        if isinstance(exc, SspError):
            raise
        raise SspError(f"{Path(path).name}: cannot read the pneumatic FMU: {exc}") from None
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def run_package_with(path, settings, progress=None, guard=None):
    """Run the package at ``path`` with ``settings`` (a
    :class:`~..engine.settings.RunSettings`; its scenario, layout and FMUs are the package's,
    so those fields are not read)."""
    return run_package(path, exchange=settings.exchange, algorithm=settings.algorithm,
                       step=settings.step, stop_time=settings.stop_time,
                       overrides=settings.overrides, extrapolation=settings.extrapolation,
                       progress=progress, debug_logging=settings.debug_logging, guard=guard,
                       output_interval=settings.output_interval,
                       master_options=settings.master_options)


def run_package(path, exchange="consistent", algorithm=None, step=None, stop_time=None,
                overrides=None, extrapolation=None, progress=None, debug_logging=False,
                **run_options):
    """Run the package at ``path``; returns the :class:`~pneumaroll.results.SimulationResult`.

    ``overrides`` (dotted names, ``truck.r_phi``) go over the package's parameter sets;
    ``run_options`` (``guard``, ``output_interval``, ``master_options``) are passed to
    :func:`~..engine.single_run.run`. ``algorithm`` defaults to :data:`~..engine.registry.DEFAULT_ALGORITHM` and
    ``extrapolation`` to 0: a package's default experiment is a fixed step with the inputs held,
    as every generic master runs it (pass 1 or 2 for pneumaroll's extrapolating master).
    """
    from ..engine.single_run import run
    from ..engine.registry import ALGORITHMS, DEFAULT_ALGORITHM
    algorithm = algorithm or DEFAULT_ALGORITHM
    coupled = algorithm not in ALGORITHMS or ALGORITHMS[algorithm].coupled  # unknown: run() says
    if extrapolation is None and coupled:
        extrapolation = 0
    if not coupled:
        raise SspError("a package runs its FMUs: choose a co-simulation algorithm, not monolithic")
    system = coupling_roles(read_package(path))
    scenario, truck_values = package_scenario(system, step, stop_time)
    merged = {f"truck.{k}": v for k, v in truck_values.items()}
    merged.update({f"pneumatics.{k}": v for k, v in system.pneumatics.parameters.items()})
    merged.update(overrides or {})
    # Named pneumaroll-ssp-<pid>-*: removed by a later run should this process be killed.
    tmp = make_temp_dir("ssp")
    try:
        try:
            truck = extract_fmu(system.package, system.truck, tmp, "truck")
            pneumatics = extract_fmu(system.package, system.pneumatics, tmp, "pneumatics")
            layout = _layout_of(pneumatics)
        except (zipfile.BadZipFile, KeyError, OSError, ValueError) as exc:
            if isinstance(exc, SspError):
                raise
            raise SspError(f"{Path(path).name}: cannot read a component FMU: {exc}") from None
        result = run(scenario, layout, algorithm=algorithm, overrides=merged,
                     extrapolation=extrapolation, truck_fmu=truck, pneumatics_fmu=pneumatics,
                     progress=progress, debug_logging=debug_logging, exchange=exchange,
                     **run_options)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    result.metadata["settle_from"] = scenario.settle_from
    result.metadata["package"] = {"file": str(path), "truck": system.truck.name,
                                  "pneumatics": system.pneumatics.name,
                                  "scenario": system.scenario.name if system.scenario else None}
    return result
