"""The accuracy-per-cost figures of ``pneumaroll bench``: how fast an answer one can trust is.

Three goals, each a master configuration chosen with ``pneumaroll convergence``
(docs/performance.md; input derivatives on, the default) and an (error, wall time) pair it is
meant to reach on the 15 s cornering manoeuvre:

* ``default``: the configuration a plain ``pneumaroll run`` uses; goal roll error <= 1e-4 of
  the peak roll in <= 0.03 s;
* ``fast``: the same master at H = 10 ms, the longest step whose error stays below 1e-4 for
  both layouts (7e-6 OE, 2e-5 balanced; 20 ms gives 1.8e-4 balanced); same goal;
* ``tight``: the error-controlled master at tolerance 1e-5 with steps up to 20 ms (errors
  3e-7 OE, 6e-7 balanced); goal error <= 1e-6 in <= 0.15 s.

(The wall-time goals are the targets of the compiled-kernel work; docs/performance.md says
how far the measured times are from them and what bounds them.)

Each is timed like the bench's other runs (wall time of the run on an FMU pair instantiated
beforehand, fastest of the repeats) and reported with its error against the monolithic
reference and with two ratios measured in the same run, which survive a busy machine better
than the seconds do: against the bench's fixed-step Jacobi run at 1 ms (``speedup_vs_1ms``) and
against the monolithic reference (``speedup_vs_monolithic``).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..engine.registry import DEFAULT_ALGORITHM, DEFAULT_EXTRAPOLATION


@dataclass(frozen=True)
class AccuracyGoal:
    """A master configuration and the error and wall time it should reach."""

    name: str
    algorithm: str
    extrapolation: int
    error: float
    wall_s: float
    step: float = None  # None: the scenario's own step
    options: dict = field(default_factory=dict)
    output_interval: float = None  # None: the scenario's (a step longer than it needs one)

    @property
    def label(self):
        opts = "".join(f" {k} {v:g}" for k, v in self.options.items())
        step = "scenario step" if self.step is None else f"H {self.step * 1e3:g} ms"
        return f"{self.algorithm}:{self.extrapolation}, {step}{opts}"


GOALS = (
    AccuracyGoal("default", DEFAULT_ALGORITHM, DEFAULT_EXTRAPOLATION, 1e-4, 0.03),
    AccuracyGoal("fast", DEFAULT_ALGORITHM, DEFAULT_EXTRAPOLATION, 1e-4, 0.03, step=0.01),
    AccuracyGoal("tight", "adaptive", 2, 1e-6, 0.15, step=0.02, options={"tolerance": 1e-5},
                 output_interval=0.02),
)

GOAL_KEYS = ("configuration", "wall_s", "cpu_s", "roll_error_rel", "goal_error", "goal_wall_s",
             "error_met", "wall_met", "realtime_factor", "speedup_vs_1ms",
             "speedup_vs_monolithic")
"""Keys of each goal's entry per layout."""


def time_goal(goal, scenario, layout, system):
    """Run ``goal``'s configuration once on ``system`` (reset first); ``(wall, cpu, result)``."""
    from ..engine.single_run import run
    system.truck.reset()
    system.pneumatics.reset()
    c0, t0 = time.process_time(), time.perf_counter()
    result = run(scenario, layout, algorithm=goal.algorithm, step=goal.step,
                 extrapolation=goal.extrapolation, master_options=dict(goal.options),
                 output_interval=goal.output_interval, system=system)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    if not result.success:
        raise RuntimeError(f"bench run {goal.name} ({goal.label}) failed: {result.message}")
    return wall, cpu, result


def goal_entry(goal, wall, cpu, result, reference, simulated_s, cosim_1ms_s, monolithic_s):
    """The reported figures of one goal on one layout."""
    ref = np.asarray(reference["truck.roll"])
    peak = float(np.max(np.abs(ref)))
    # The reference at the run's own output times (a goal may record more sparsely).
    times, own = np.asarray(reference["time"]), np.asarray(result["time"])
    at = np.minimum(np.searchsorted(times, own - 1e-9), len(times) - 1)
    if not np.allclose(times[at], own, rtol=0.0, atol=1e-9):
        raise RuntimeError(f"bench goal {goal.name}: its output times are not the reference's")
    err = float(np.max(np.abs(np.asarray(result["truck.roll"]) - ref[at])))
    error = err / peak if peak > 0 else err
    return {"configuration": goal.label, "wall_s": wall, "cpu_s": cpu, "roll_error_rel": error,
            "goal_error": goal.error, "goal_wall_s": goal.wall_s,
            "error_met": error <= goal.error, "wall_met": wall <= goal.wall_s,
            "realtime_factor": simulated_s / wall, "speedup_vs_1ms": cosim_1ms_s / wall,
            "speedup_vs_monolithic": monolithic_s / wall}


def format_goals(accuracy):
    """Plain-text lines of the accuracy-per-cost figures (``pneumaroll bench``)."""
    lines = ["", "accuracy per cost (goal: error <= target in <= wall-time target):",
             f"{'layout':10s} {'goal':8s} {'wall [s]':>9s} {'cpu [s]':>8s} {'error':>9s} "
             f"{'targets':>16s} {'met':>9s} {'x 1 ms':>7s} {'x mono':>7s}  configuration"]
    for layout, goals in accuracy.items():
        for name, e in goals.items():
            met = ("err " if e["error_met"] else "-   ") + ("wall" if e["wall_met"] else "-")
            lines.append(f"{layout:10s} {name:8s} {e['wall_s']:9.3f} {e['cpu_s']:8.3f} "
                         f"{e['roll_error_rel']:9.2e} {e['goal_error']:7.0e} / "
                         f"{e['goal_wall_s']:4.2f} s "
                         f"{met:>9s} {e['speedup_vs_1ms']:7.2f} {e['speedup_vs_monolithic']:7.2f}"
                         f"  {e['configuration']}")
    return lines
