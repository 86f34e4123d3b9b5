"""``pneumaroll convergence``: error against cost of each master, the work-precision diagram.

For one vehicle scenario and one layout, in one process, back to back:

1. the monolithic reference (scipy Radau, tight tolerances) once;
2. every *master configuration* (an algorithm and its force-extrapolation order, written
   ``ALGORITHM:ORDER``, e.g. ``jacobi:2``) at every communication step ``H`` of ``--steps``
   (for an error-controlled master, every tolerance of ``--tolerances`` instead), and at every
   internal sub-step of the pneumatic FMU of ``--max-substeps`` and every sub-step tolerance
   of ``--substep-tolerances`` (0: fixed sub-steps);
3. for each point, the *error* (largest roll deviation from the reference over the peak
   reference roll, on the common output grid) and the *wall time* of the run: the master's
   initialisation, every coupled step and the recording, on an FMU pair instantiated once
   and reset between runs (instantiation is a fixed cost a sweep pays once per worker).

The result is printed as a table, written as ``convergence.json`` (atomically) and drawn as
``work_precision.png``: error against wall time on log-log axes, one line per configuration.

JSON shape (:func:`run_convergence`)::

    {"scenario", "layout", "stop_time_s", "repeat", "clock",
     "reference": {"wall_s", "peak_roll_rad"},
     "points": [{"configuration", "algorithm", "extrapolation", "step_s", "tolerance",
                 "max_substep_s", "substep_tolerance", "wall_s", "cpu_s", "error", "success", "message",
                 "communication_steps", "rejected_steps"}, ...],
     "best": {"<tolerance>": point or null, ...},
     "cpu", "load_average", "versions"}

``best`` names, for each error target, the cheapest point (least wall time) that met it.
Wall times on a shared machine are noisy: ``--repeat`` keeps the fastest of several runs of
each point, ratios between points of one study are more trustworthy than absolute times, and
``cpu_s`` (the process's CPU time over the run: the FMUs run in this process) is less
disturbed by other processes than the wall time.
"""
from __future__ import annotations

import os
import time
from dataclasses import dataclass

import numpy as np

from pneumaroll.errors import UserError
from pneumaroll.naming import did_you_mean

from ..engine.extrapolation import EXTRAPOLATION_ORDERS
from ..inputs.grid import whole_steps

ERROR_TARGETS = (1e-4, 1e-6)
"""Error levels for which the cheapest configuration is reported."""

DEFAULT_CONFIGURATIONS = ("jacobi:0", "jacobi:1", "jacobi:2", "gauss-seidel:1", "gauss-seidel:2")
DEFAULT_STEPS = (0.5e-3, 1e-3, 2e-3, 5e-3, 10e-3)
DEFAULT_TOLERANCES = (1e-3, 1e-4, 1e-5, 1e-6)
ORDER_NAMES = {0: "hold", 1: "linear", 2: "quadratic"}


class ConvergenceError(UserError):
    """A convergence study is asked for something it cannot do (one line, names it)."""


@dataclass(frozen=True)
class Configuration:
    """A master, its input-extrapolation order and whether it gives input derivatives
    (None: the masters' default)."""

    algorithm: str
    extrapolation: int
    input_derivatives: bool = None

    @classmethod
    def parse(cls, text):
        """``"jacobi:2"`` -> ``Configuration("jacobi", 2)``; the order defaults to 0; a third
        part ``on`` / ``off`` sets the input derivatives (``"jacobi:2:off"``)."""
        from ..engine.registry import ALGORITHMS, co_simulation_algorithms
        name, _, order = text.strip().partition(":")
        order, _, derivatives = order.partition(":")
        if derivatives not in ("", "on", "off"):
            raise ConvergenceError(f"input derivatives in {text!r} must be on or off")
        flag = None if not derivatives else derivatives == "on"
        masters = co_simulation_algorithms()
        if name not in masters:
            hint = did_you_mean(name, masters)
            other = " (the monolithic reference is what the error is measured against)" \
                if name in ALGORITHMS else ""
            raise ConvergenceError(f"unknown master {name!r} in {text!r} (one of "
                                   f"{', '.join(masters)}){other}{hint}")
        try:
            order = int(order) if order else 0
        except ValueError:
            order = None
        if order not in EXTRAPOLATION_ORDERS:
            raise ConvergenceError(f"extrapolation order in {text!r} must be one of "
                                   f"{', '.join(map(str, EXTRAPOLATION_ORDERS))}")
        return cls(name, order, flag)

    @property
    def label(self):
        suffix = "" if self.input_derivatives is None else (
            ":on" if self.input_derivatives else ":off")
        return f"{self.algorithm}:{self.extrapolation}{suffix}"

    @property
    def controls_step(self):
        from ..engine.registry import ALGORITHMS
        return ALGORITHMS[self.algorithm].controls_step


def roll_error(result, reference):
    """Largest roll deviation from the reference over the peak reference roll (same grid)."""
    ref = np.asarray(reference["truck.roll"])
    got = np.asarray(result["truck.roll"])
    if got.shape != ref.shape:
        return float("nan")
    peak = float(np.max(np.abs(ref)))
    err = float(np.max(np.abs(got - ref)))
    return err / peak if peak > 0 else err


def _points(configurations, steps, tolerances, max_substeps, substep_tolerances):
    for config in configurations:
        for max_substep in max_substeps:
            for sub_tol in substep_tolerances:
                if config.controls_step:
                    for tol in tolerances:
                        yield config, max(steps), tol, max_substep, sub_tol
                else:
                    for H in steps:
                        yield config, H, None, max_substep, sub_tol


def _pneumatic_overrides(max_substep, substep_tolerance):
    overrides = {} if max_substep is None else {"pneumatics.max_substep": max_substep}
    if substep_tolerance is not None:
        overrides["pneumatics.substep_tolerance"] = substep_tolerance
    return overrides


def run_convergence(scenario="cornering", layout="oe", configurations=DEFAULT_CONFIGURATIONS,
                    steps=DEFAULT_STEPS, tolerances=DEFAULT_TOLERANCES, max_substeps=(None,),
                    substep_tolerances=(None,), stop_time=None, fmu_dir=None, repeat=1, clock="wall", log=None):
    """Run the convergence study; see the module docstring for the result.

    Parameters
    ----------
    scenario : str or Scenario
        A vehicle scenario.
    layout : str, path or Layout
        ``"oe"``, ``"balanced"``, a layout file or a Layout.
    configurations : sequence of str or Configuration
        ``ALGORITHM:ORDER`` of each master configuration.
    steps : sequence of float
        Communication steps H [s] of the fixed-step masters (the largest is the step limit
        of an error-controlled master).
    tolerances : sequence of float
        Tolerances of an error-controlled master.
    max_substeps : sequence of float or None
        Values of the pneumatic FMU's ``max_substep`` [s]; ``None`` keeps the scenario's.
    substep_tolerances : sequence of float or None
        Values of the pneumatic FMU's ``substep_tolerance`` (0: fixed sub-steps, a positive
        value: sub-steps by step doubling, at most ``max_substep``); ``None`` keeps the FMU's.
    stop_time : float, optional
        Shorter run than the scenario's [s].
    fmu_dir : path-like, optional
    repeat : int
        Keep the fastest of ``repeat`` runs of each point.
    clock : {"wall", "cpu"}
        The cost by which ``best`` picks (and the figure plots): wall time, or the CPU time
        of this process (less disturbed by other processes on a shared machine).
    log : callable, optional
        Called with one line per run.
    """
    from .bench import cpu_info
    from ..engine.coupling import CoupledFMUs
    from ..inputs.fmu_files import fmu_path, pneumatics_fmu_path
    from ..engine.single_run import versions

    say = log or (lambda message: None)
    sc, configs, steps, plumbing = _checked_study(scenario, layout, configurations, steps,
                                                  stop_time, substep_tolerances)
    layout = plumbing.name
    load_before = list(os.getloadavg())
    reference, ref_wall, peak = _reference(sc, plumbing, say)

    system = CoupledFMUs(fmu_path("truck", fmu_dir), pneumatics_fmu_path(plumbing, fmu_dir))
    points = []
    try:
        for config, H, tol, max_substep, sub_tol in _points(configs, steps, tolerances,
                                                            max_substeps, substep_tolerances):
            point = _measure_point(system, sc, plumbing, config, H, tol, max_substep, sub_tol,
                                   repeat, reference)
            points.append(point)
            say(format_point(point))
    finally:
        system.free()
    return {"scenario": sc.name, "layout": layout, "stop_time_s": sc.stop_time,
            "repeat": max(1, int(repeat)), "clock": clock,
            "reference": {"wall_s": ref_wall, "peak_roll_rad": peak},
            "points": points,
            "best": {f"{e:g}": cheapest(points, e, clock) for e in ERROR_TARGETS},
            "cpu": cpu_info(), "load_average": [load_before, list(os.getloadavg())],
            "versions": versions()}


def _checked_study(scenario, layout, configurations, steps, stop_time, substep_tolerances):
    """The scenario (with ``stop_time``), the configurations and the sorted steps of a study,
    everything refused that cannot be measured (before the reference is computed)."""
    from pneumaroll.parameters import PneumaticParams
    from ..inputs.scenarios import Scenario, load

    sc = scenario if isinstance(scenario, Scenario) else load(scenario)
    if not sc.co_simulated:
        raise ConvergenceError(f"scenario {sc.name!r} is a {sc.kind}: a convergence study needs "
                               "a vehicle scenario")
    from ..inputs.layout_files import resolve_layout
    plumbing = resolve_layout(layout)  # a built-in name, a layout file or a Layout
    layout = plumbing.name
    if stop_time is not None:
        sc = sc.replace(stop_time=stop_time)
    configs = [c if isinstance(c, Configuration) else Configuration.parse(c)
               for c in configurations]
    steps = sorted(float(H) for H in steps)
    if not steps or not configs:
        raise ConvergenceError("a convergence study needs at least one master and one step")
    for H in steps:
        if H <= sc.output_interval and whole_steps(sc.output_interval, H) is None:
            raise ConvergenceError(f"step {H:g} s does not divide the output interval "
                                   f"{sc.output_interval:g} s of {sc.name!r}")
        if H > sc.output_interval:
            raise ConvergenceError(f"step {H:g} s is longer than the output interval "
                                   f"{sc.output_interval:g} s of {sc.name!r}: the error is "
                                   "measured on that grid")
    for sub_tol in substep_tolerances:
        if sub_tol is not None:
            PneumaticParams.for_layout(plumbing, substep_tolerance=sub_tol)
    return sc, configs, steps, plumbing


def _reference(sc, plumbing, say):
    """The monolithic reference run, its wall time [s] and its peak roll [rad]."""
    from ..engine.single_run import run
    layout = plumbing.name
    say(f"{sc.name} {layout}: monolithic reference")
    t0 = time.perf_counter()
    reference = run(sc, plumbing, algorithm="monolithic")
    ref_wall = time.perf_counter() - t0
    if not reference.success:
        raise ConvergenceError(f"the monolithic reference failed: {reference.message}")
    return reference, ref_wall, float(np.max(np.abs(reference["truck.roll"])))


def _measure_point(system, sc, plumbing, config, H, tol, max_substep, sub_tol, repeat, reference):
    """One point of the study: the fastest of ``repeat`` runs on the reused FMU pair
    ``system``, its cost and its roll error against ``reference``."""
    from ..engine.single_run import run
    overrides = _pneumatic_overrides(max_substep, sub_tol)
    options = {} if tol is None else {"tolerance": tol}
    best = best_cpu = None
    for _ in range(max(1, int(repeat))):
        system.truck.reset()
        system.pneumatics.reset()
        c0, t0 = time.process_time(), time.perf_counter()
        result = run(sc, plumbing, algorithm=config.algorithm, step=H,
                     extrapolation=config.extrapolation, overrides=overrides,
                     master_options=options, system=system,
                     input_derivatives=config.input_derivatives)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        best = wall if best is None else min(best, wall)
        best_cpu = cpu if best_cpu is None else min(best_cpu, cpu)
    meta = result.metadata
    if max_substep is None:
        max_substep = meta["parameters"]["pneumatics"].get("max_substep")
    if sub_tol is None:
        sub_tol = meta["parameters"]["pneumatics"].get("substep_tolerance", 0.0)
    return {"configuration": config.label, "algorithm": config.algorithm,
            "extrapolation": config.extrapolation, "step_s": H, "tolerance": tol,
            "max_substep_s": max_substep, "substep_tolerance": sub_tol,
            "wall_s": best, "cpu_s": best_cpu,
            "error": roll_error(result, reference) if result.success else None,
            "success": result.success, "message": result.message,
            "communication_steps": meta.get("communication_steps",
                                            int(round(sc.stop_time / H))),
            "rejected_steps": meta.get("rejected_steps", 0)}


CLOCKS = {"wall": "wall_s", "cpu": "cpu_s"}
"""What "cost" means: wall time of the run, or this process's CPU time over it."""


def cheapest(points, target, clock="wall"):
    """The point of least cost whose error is at most ``target`` (None if none is)."""
    ok = [p for p in points if p["success"] and p["error"] is not None and p["error"] <= target]
    return min(ok, key=lambda p: p[CLOCKS[clock]]) if ok else None


def _setting(point):
    if point["tolerance"] is not None:
        return f"tol {point['tolerance']:.0e}"
    return f"H {point['step_s'] * 1e3:g} ms"


def _substep_setting(point):
    tol = point.get("substep_tolerance") or 0.0
    return f"{tol:.0e}" if tol else "fixed"


def format_point(point):
    error = f"{point['error']:.2e}" if point["error"] is not None else "failed"
    return (f"{point['configuration']:16s} {_setting(point):>12s} "
            f"{point['max_substep_s'] * 1e3:8.3g} {_substep_setting(point):>8s} "
            f"{point['communication_steps']:7d} "
            f"{point['wall_s']:8.3f} {point['cpu_s']:8.3f} {error:>9s}")


def format_table(res):
    """The study as the plain-text table ``pneumaroll convergence`` prints."""
    lines = [f"pneumaroll convergence: {res['scenario']} / {res['layout']}, "
             f"{res['stop_time_s']:g} s; error = max |roll - reference| / peak reference roll",
             f"monolithic reference: {res['reference']['wall_s']:.3f} s wall", "",
             f"{'configuration':16s} {'setting':>12s} {'sub [ms]':>8s} {'sub tol':>8s} "
             f"{'steps':>7s} "
             f"{'wall [s]':>8s} {'cpu [s]':>8s} {'error':>9s}"]
    lines += [format_point(p) for p in res["points"]]
    lines.append("")
    for target, p in res["best"].items():
        lines.append(f"cheapest with error <= {target}: " + (
            "none" if p is None else f"{p['configuration']} {_setting(p)}, max_substep "
            f"{p['max_substep_s'] * 1e3:g} ms, sub-steps {_substep_setting(p)}: "
            f"{p['wall_s']:.3f} s wall, {p['cpu_s']:.3f} s CPU, "
            f"error {p['error']:.2e}"))
    lines.append("load average before / after: " + " / ".join(
        " ".join(f"{v:.2f}" for v in la) for la in res["load_average"]))
    return "\n".join(lines)


# Okabe-Ito colours (distinguishable with the common colour-vision deficiencies), and a
# marker and dash pattern per configuration so that the lines differ without colour too.
COLOURS = ("#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000", "#F0E442")
MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*")
DASHES = ("-", "--", "-.", ":", (0, (5, 1)), (0, (3, 1, 1, 1, 1, 1)), (0, (1, 1)), (0, (8, 2)))


def configuration_style(i):
    """Colour, marker and dash pattern of the ``i``-th line: no two of the first 64 share all
    three (the colour cycles every 8 lines, the dash pattern every 64, the marker with both)."""
    n = len(COLOURS)
    return dict(color=COLOURS[i % n], linestyle=DASHES[(i // n) % len(DASHES)],
                marker=MARKERS[(i + i // n) % len(MARKERS)])


def work_precision_figure(res, path):
    """Error against wall time on log-log axes, one line per configuration and sub-step."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import FuncFormatter

    from ..report.figure_style import save_figure

    lines = {}
    for p in res["points"]:
        if p["success"] and p["error"]:
            key = (p["configuration"], p["max_substep_s"], p.get("substep_tolerance") or 0.0)
            lines.setdefault(key, []).append(p)
    cost = CLOCKS[res.get("clock", "wall")]
    # The legend sits to the right of the axes (constrained layout makes room for it).
    fig, ax = plt.subplots(figsize=(10.5, 5.5), layout="constrained")
    for i, ((config, sub, sub_tol), pts) in enumerate(lines.items()):
        pts = sorted(pts, key=lambda p: p[cost])
        label = f"{config} ({ORDER_NAMES.get(pts[0]['extrapolation'], '')})"
        if len({k[1] for k in lines}) > 1:
            label += f", sub-step {sub * 1e3:g} ms"
        if len({k[2] for k in lines}) > 1:
            label += f", sub-steps {'tol %.0e' % sub_tol if sub_tol else 'fixed'}"
        ax.loglog([p[cost] for p in pts], [p["error"] for p in pts], label=label,
                  markersize=5, **configuration_style(i))
        for p in pts:
            ax.annotate(_setting(p).split(" ", 1)[1], (p[cost], p["error"]), fontsize=6,
                        xytext=(3, 3), textcoords="offset points")
    for target in ERROR_TARGETS:
        ax.axhline(target, color="0.6", linewidth=0.8, linestyle=":")
    ax.set_xlabel("wall time of the run [s]" if cost == "wall_s"
                  else "CPU time of the run [s] (the FMUs run in the master's process)")
    ax.set_ylabel("roll error / peak roll [-]")
    ax.set_title(f"work-precision: {res['scenario']}, {res['layout']} ({res['stop_time_s']:g} s "
                 f"simulated; reference {res['reference']['wall_s']:.2f} s)", fontsize=9)
    # Plain numbers at 1, 2 and 5 of each decade: the default minor labels overlap.
    plain = FuncFormatter(lambda v, _: f"{v:g}" if f"{v:.0e}"[0] in "125" else "")
    ax.xaxis.set_major_formatter(plain)
    ax.xaxis.set_minor_formatter(plain)
    ax.grid(True, which="both", linewidth=0.3)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0,
              frameon=False, title="one line per configuration", title_fontsize=7)
    save_figure(path, fig)
    plt.close(fig)
    return path
