"""``pneumaroll bench``: what a coupled run costs, against the cost of the FMI exchange alone.

In one process, back to back on the same machine:

1. *load*: fresh extraction of the three FMUs, then instantiation, ``setupExperiment`` and
   initialisation of each (``load_s`` is the sum);
2. per layout, the co-simulation (Jacobi, the scenario's inputs, ``H`` = 1 ms by default):
   wall time of the master's run (initialisation, every coupled step, recording);
3. per layout, the *floor*: the same master loop over two trivial pythonfmu FMUs with the same
   Real inputs and outputs that do no arithmetic (:mod:`.bench_floor`, built by the bench itself);
4. per layout, the monolithic reference (scipy Radau) on the same scenario;
5. per layout, the time of one network sub-step with the Python kernel and the compiled one
   (:mod:`.bench_kernels`);
6. per layout, the accuracy-per-cost figures (:mod:`.accuracy_goals`): the default master
   configuration and the error-controlled master at tolerance 1e-6, each with its error
   against the reference, its wall time and its speed-up over the 1 ms Jacobi run;
7. peak resident memory of the process.

Ratios are only meaningful within one run: the floor is measured on the same machine, in the
same process, minutes apart from the co-simulation.

JSON shape (``pneumaroll bench --json``, :func:`run_bench`)::

    {
      "scenario": "cornering", "algorithm": "jacobi", "step_s": 0.001,
      "simulated_s": 15.0, "steps": 15000, "repeat": 3,
      "layouts": {
        "oe":       {"cosim_wall_s", "floor_wall_s", "floor_ratio", "realtime_factor",
                     "us_per_step", "floor_us_per_step", "monolithic_wall_s",
                     "roll_error_rel", "cosim_cpu_s", "floor_cpu_s",
                     "substep_python_us", "substep_c_us", "substep_c_call_us"},
        "balanced": {... same keys ...}
      },
        "accuracy": {"oe": {"default": {...}, "tight": {...}}, "balanced": {...}},
        # per layout and goal (:mod:`.accuracy_goals`): "configuration", "wall_s", "cpu_s",
        # "roll_error_rel", "goal_error", "goal_wall_s", "error_met", "wall_met",
        # "realtime_factor", "speedup_vs_1ms", "speedup_vs_monolithic"
      # worst case over the layouts:
      "cosim_wall_s": max, "floor_wall_s": min, "floor_ratio": max,
      "realtime_factor": min, "monolithic_wall_s": max,
      "load_s": float, "load": {"extract_s", "instantiate_init_s", "per_fmu": {name: s}},
      "peak_rss_mb": float,
      "calls": {FMU name: {"native", "set_us", "do_step_us", "get_us"}},  # .bench_calls
      "threads": {FMU name: {"native", "steps_per_s": {"1": rate, "2": rate}, "scaling"}},  # .bench_threads
      "master": {layout: {"hold_us", "hold_cpu_us", "default_us", "default_cpu_us"}},
      # the master's own Python per step over null FMUs (.bench_master)
      "cpu": {"model": str, "cores": int, "machine": str},
      "load_average": [[1, 5, 15 min] before, [...] after],
      "versions": {"pneumaroll", "fmpy", "numpy", "python", "pythonfmu"}
    }

All times are wall-clock seconds (``time.perf_counter``); each is the fastest of ``repeat``
runs (default 3), the co-simulation, floor and reference runs interleaved so that a slow spell
of a shared machine hits all of them alike (single runs on the 2-core VM vary by about 30 %).
``roll_error_rel`` is the largest roll difference between the co-simulation and the monolithic
reference over the peak reference roll (the accuracy the speed was bought with).
"""
from __future__ import annotations

import os
import platform
import resource
import shutil
import time
from pathlib import Path

import numpy as np

from .accuracy_goals import GOALS, format_goals, goal_entry, time_goal
from ..engine.coupling import CoupledFMUs
from .bench_calls import time_calls
from .bench_floor import build_floor_fmu
from .bench_master import master_figures
from .bench_kernels import KEYS as SUBSTEP_KEYS, time_substeps
from .bench_threads import format_threads, time_threads
from ..engine.fmu import FMUInstance, extract_once
from ..records.temp_folders import make_temp_dir
from ..engine.masters import JacobiMaster
from ..engine.registry import DEFAULT_EXTRAPOLATION
from ..inputs.overrides import resolve
from ..inputs.fmu_files import FMU_NAMES, fmu_path
from ..engine.single_run import LAYOUTS, run, versions
from ..inputs.scenarios import load

LAYOUT_KEYS = ("cosim_wall_s", "floor_wall_s", "floor_ratio", "realtime_factor", "us_per_step",
               "floor_us_per_step", "monolithic_wall_s", "roll_error_rel", "cosim_cpu_s",
               "floor_cpu_s") + SUBSTEP_KEYS
"""Keys of each per-layout entry of the result."""

TOP_KEYS = ("cosim_wall_s", "floor_wall_s", "floor_ratio", "realtime_factor",
            "monolithic_wall_s", "load_s", "peak_rss_mb", "cpu", "versions", "layouts",
            "accuracy", "calls", "threads", "master")
"""Top-level keys every result has (see the module docstring for the rest)."""


def cpu_info():
    """CPU model name, core count and machine architecture of this host."""
    model = platform.processor() or ""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    model = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return {"model": model or "unknown", "cores": os.cpu_count() or 1,
            "machine": platform.machine()}


def peak_rss_mb():
    """Peak resident set size of this process [MB] (Linux reports kB, macOS bytes)."""
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak / (1024.0 * 1024.0) if platform.system() == "Darwin" else peak / 1024.0


def measure_load(paths):
    """Extraction, instantiation and initialisation time of each FMU.

    Extraction is timed on a fresh copy (fmpy.extract into a temporary folder) so that a
    process that has used the FMUs before still measures it; instantiation and
    initialisation use the pneumaroll FMU layer, as a run does.
    """
    from fmpy import extract
    per_fmu, extract_s, init_s = {}, 0.0, 0.0
    for name, path in paths.items():
        tmp = str(make_temp_dir("bench"))  # pid in the name: removed later if we are killed
        try:
            t0 = time.perf_counter()
            extract(str(path), unzipdir=tmp)
            t_extract = time.perf_counter() - t0
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
        extract_once(path)  # the run's own cached extraction, outside the timing
        t0 = time.perf_counter()
        inst = FMUInstance(path, f"bench-{name}")
        try:
            inst.setup(0.0, 1.0)
            inst.exit_initialization()
            t_init = time.perf_counter() - t0
        finally:
            inst.free()
        per_fmu[name] = t_extract + t_init
        extract_s += t_extract
        init_s += t_init
    return {"extract_s": extract_s, "instantiate_init_s": init_s, "per_fmu": per_fmu}


def _timed_master(truck_path, pneu_path, scenario, step, truck_start=None, pneu_start=None):
    """Wall time of one Jacobi master run over a pair of FMUs, and its result."""
    system = CoupledFMUs(truck_path, pneu_path)
    try:
        master = JacobiMaster(system, scenario, step, 0, truck_start, pneu_start)
        c0, t0 = time.process_time(), time.perf_counter()
        result = master.run()
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    finally:
        system.free()
    if not result.success:
        raise RuntimeError(f"bench run failed: {result.message}")
    return wall, cpu, result


def run_bench(scenario="cornering", step=1e-3, stop_time=None, layouts=LAYOUTS,
              fmu_dir=None, work_dir=None, repeat=3, log=None):
    """Measure the co-simulation, its floor, the reference, loading and memory.

    Parameters
    ----------
    scenario : str or Scenario
        A vehicle scenario (default the 15 s cornering manoeuvre).
    step : float
        Communication step H [s].
    stop_time : float, optional
        Shorter (or longer) run than the scenario's [s].
    layouts : sequence of str
        Pneumatic layouts to time.
    fmu_dir : path-like, optional
        Folder of the built FMUs (default ``build/fmus``; built when missing).
    work_dir : path-like, optional
        Where the floor FMUs are built (default ``build/bench``).
    repeat : int
        Repeat each timed run (interleaved) and keep the fastest; default 3.
    log : callable, optional
        Called with one line of progress per measurement.

    Returns
    -------
    dict
        See the module docstring.
    """
    say = log or (lambda message: None)
    base = load(scenario) if isinstance(scenario, str) else scenario
    base = base.replace(stop_time=stop_time or base.stop_time)  # the goals use its own step
    sc = base.replace(step=step)
    work = Path(work_dir) if work_dir is not None else Path("build/bench")
    paths = {"truck": fmu_path("truck", fmu_dir)}
    paths.update({lay: fmu_path(lay, fmu_dir) for lay in layouts})
    from pneumaroll.fmus.builder.build import is_stale
    if is_stale(paths["truck"].parent):
        say("warning: the FMUs are older than their sources (run 'make fmus')")

    load_before = list(os.getloadavg())  # other work on the machine shows in the wall times
    say("loading the FMUs")
    load_info = measure_load({FMU_NAMES[k]: p for k, p in paths.items()})
    say("building the floor FMUs")
    floor = {"truck": build_floor_fmu("truck", paths["truck"], work)}
    floor.update({lay: build_floor_fmu(lay, paths[lay], work) for lay in layouts})

    entries, accuracy = {}, {}
    for lay in layouts:
        entries[lay], accuracy[lay] = _time_layout(lay, base, sc, step, paths, floor, repeat, say)
    say("timing the FMI calls of a step")
    calls = {FMU_NAMES[k]: time_calls(p, k, repeat=repeat) for k, p in paths.items()}
    result = _bench_result(sc, step, repeat, entries, accuracy, load_info, load_before)
    result["calls"] = calls
    say("timing the FMUs on threads")
    result["threads"] = {FMU_NAMES[k]: time_threads(p, k, repeat=repeat) for k, p in paths.items()}
    say("timing the master's own Python per step")
    result["master"] = {lay: master_figures(sc, lay, step, base.step, DEFAULT_EXTRAPOLATION,
                                            repeat) for lay in layouts}
    return result


def _time_layout(lay, base, sc, step, paths, floor, repeat, say):
    """The timings of one layout: the accuracy goals (on ``base``, the scenario's own step),
    the co-simulation and its floor at ``step`` and the monolithic reference, each the
    fastest of ``repeat`` interleaved runs; returns ``(entry, accuracy)``."""
    n_steps = int(round(sc.stop_time / step))
    _, _, truck_start, pneu_start = resolve(lay, dict(sc.parameters))
    cosim = floor_s = mono = cosim_cpu = floor_cpu = None
    goal_runs = {}
    goal_system = CoupledFMUs(paths["truck"], paths[lay])
    try:
        for _ in range(max(1, int(repeat))):
            for goal in GOALS:
                say(f"{lay}: {goal.name} configuration ({goal.label})")
                wall, cpu, goal_result = time_goal(goal, base, lay, goal_system)
                best = goal_runs.get(goal.name)
                goal_runs[goal.name] = (min(wall, best[0]) if best else wall,
                                        min(cpu, best[1]) if best else cpu, goal_result)
            say(f"{lay}: co-simulation")
            wall, cpu, result = _timed_master(paths["truck"], paths[lay], sc, step, truck_start,
                                              pneu_start)
            cosim = wall if cosim is None else min(cosim, wall)
            cosim_cpu = cpu if cosim_cpu is None else min(cosim_cpu, cpu)
            say(f"{lay}: floor")
            wall, cpu, _ = _timed_master(floor["truck"], floor[lay], sc, step)
            floor_s = wall if floor_s is None else min(floor_s, wall)
            floor_cpu = cpu if floor_cpu is None else min(floor_cpu, cpu)
            say(f"{lay}: monolithic reference")
            t0 = time.perf_counter()
            ref = run(sc, lay, algorithm="monolithic")
            wall = time.perf_counter() - t0
            mono = wall if mono is None else min(mono, wall)
    finally:
        goal_system.free()
    accuracy = {goal.name: goal_entry(goal, *goal_runs[goal.name], ref, sc.stop_time,
                                      cosim, mono) for goal in GOALS}
    peak = float(np.max(np.abs(ref["truck.roll"])))
    err = float(np.max(np.abs(result["truck.roll"] - ref["truck.roll"])))
    entry = {
        "cosim_wall_s": cosim, "floor_wall_s": floor_s, "floor_ratio": cosim / floor_s,
        "realtime_factor": sc.stop_time / cosim, "us_per_step": 1e6 * cosim / n_steps,
        "floor_us_per_step": 1e6 * floor_s / n_steps, "monolithic_wall_s": mono,
        "roll_error_rel": err / peak if peak > 0 else err,
        "cosim_cpu_s": cosim_cpu, "floor_cpu_s": floor_cpu}
    say(f"{lay}: one network sub-step, compiled and in Python")
    entry.update(time_substeps(lay, repeat))
    return entry, accuracy


def _bench_result(sc, step, repeat, entries, accuracy, load_info, load_before):
    """The bench's result (the module docstring): the layouts' entries and the worst of
    them, the loading, memory, machine and versions."""
    values = entries.values()
    return {
        "scenario": sc.name, "algorithm": "jacobi", "step_s": step, "simulated_s": sc.stop_time,
        "steps": int(round(sc.stop_time / step)), "repeat": max(1, int(repeat)),
        "layouts": entries, "accuracy": accuracy,
        "cosim_wall_s": max(e["cosim_wall_s"] for e in values),
        "floor_wall_s": min(e["floor_wall_s"] for e in values),
        "floor_ratio": max(e["floor_ratio"] for e in values),
        "realtime_factor": min(e["realtime_factor"] for e in values),
        "monolithic_wall_s": max(e["monolithic_wall_s"] for e in values),
        "load_s": load_info["extract_s"] + load_info["instantiate_init_s"], "load": load_info,
        "peak_rss_mb": peak_rss_mb(), "cpu": cpu_info(), "versions": versions(),
        "load_average": [load_before, list(os.getloadavg())]}


def format_table(res):
    """The bench result as the plain-text table ``pneumaroll bench`` prints."""
    cpu = res["cpu"]
    lines = [f"pneumaroll bench: {res['scenario']}, {res['simulated_s']:g} s at H = "
             f"{res['step_s'] * 1e3:g} ms, {res['algorithm']} ({res['steps']} coupled steps)",
             f"machine: {cpu['model']}, {cpu['cores']} cores ({cpu['machine']})", "",
             f"{'layout':10s} {'cosim [s]':>10s} {'floor [s]':>10s} {'ratio':>6s} "
             f"{'realtime':>9s} {'us/step':>8s} {'floor us':>9s} {'monolithic [s]':>15s} "
             f"{'roll err':>9s}"]
    for lay, e in res["layouts"].items():
        lines.append(f"{lay:10s} {e['cosim_wall_s']:10.3f} {e['floor_wall_s']:10.3f} "
                     f"{e['floor_ratio']:6.2f} {e['realtime_factor']:8.1f}x "
                     f"{e['us_per_step']:8.1f} {e['floor_us_per_step']:9.1f} "
                     f"{e['monolithic_wall_s']:15.3f} {e['roll_error_rel']:9.2e}")
    lines += ["", "one network sub-step [us]: " + ", ".join(
        f"{lay} Python {e['substep_python_us']:.1f} / compiled {e['substep_c_us']:.2f} "
        f"(one ctypes call {e['substep_c_call_us']:.1f})" for lay, e in res["layouts"].items())]
    lines += ["", "FMI calls of one step [us] (set inputs / doStep / get outputs):"] + [
        f"  {name} ({'native' if c['native'] else 'Python runtime'}): {c['set_us']:.1f} / "
        f"{c['do_step_us']:.1f} / {c['get_us']:.1f}" for name, c in res.get("calls", {}).items()]
    lines += format_threads(res.get("threads"))
    lines += ["", "the master's own Python per step [us] (null FMUs; wall / CPU): " + ", ".join(
        f"{lay} hold {m['hold_us']:.1f} / {m['hold_cpu_us']:.1f}, default {m['default_us']:.1f}"
        f" / {m['default_cpu_us']:.1f}" for lay, m in res.get("master", {}).items())]
    load_info = res["load"]
    lines += ["", f"worst case: floor_ratio {res['floor_ratio']:.2f}, realtime_factor "
                  f"{res['realtime_factor']:.1f}x, cosim {res['cosim_wall_s']:.3f} s",
              f"load + init of {len(load_info['per_fmu'])} FMUs: {res['load_s']:.3f} s "
              f"(extract {load_info['extract_s']:.3f} s, instantiate + init "
              f"{load_info['instantiate_init_s']:.3f} s)",
              f"peak resident memory: {res['peak_rss_mb']:.0f} MB",
              "CPU time (this process) cosim / floor [s]: " + ", ".join(
                  f"{lay} {e['cosim_cpu_s']:.3f} / {e['floor_cpu_s']:.3f}"
                  for lay, e in res["layouts"].items()),
              "load average before / after: " + " / ".join(
                  " ".join(f"{v:.2f}" for v in la) for la in res["load_average"]),
              "versions: " + ", ".join(f"{k} {v}" for k, v in res["versions"].items())]
    lines += format_goals(res["accuracy"])
    return "\n".join(lines)
