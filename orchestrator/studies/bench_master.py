"""The master's own Python per coupled step (``pneumaroll bench``'s ``master``): the stepping
loop of a run over FMUs that cost nothing, so that beside the FMI calls' cost (``calls``) and
the physics' the share of the orchestrator is visible.

The null FMUs (:class:`NullInstance`) have the variables of the project's truck and pneumatic
interface tables, take input derivatives, return zeros and do nothing else: what is left is
the master's extrapolation, bookkeeping, energy account, step extremes and recording, as a
run of the same configuration executes them (only the FMU layer's ctypes calls, each about
0.4 us on a native FMU, are missing).
"""
from __future__ import annotations

import time
from pathlib import Path
from types import SimpleNamespace

from pneumaroll.interface import pneumatic_interface, truck_interface
from pneumaroll.layout import get_layout

from ..engine.coupling import (PNEUMATIC_COUPLING_OUTPUTS, PNEUMATIC_INPUTS,
                               TRUCK_COUPLING_OUTPUTS, TRUCK_INPUTS)
from ..engine.extremes import StepExtremes
from ..engine.masters import JacobiMaster


class NullInstance:
    """An FMU of ``names`` (its variables) whose calls do nothing and whose outputs are 0."""

    fatal = False
    can_interpolate_inputs = True

    def __init__(self, name, names):
        self.name, self.path, self.time = name, Path(f"{name}.null"), 0.0
        self.variables = dict.fromkeys(names)

    def port(self, names):
        return [0.0] * len(names)

    def derivative_port(self, names, orders):
        return self.port(names)

    def get(self, port):
        return port[:]

    def set(self, port, values):
        pass

    set_input_derivatives = set

    def setup(self, start_time=0.0, stop_time=None, parameters=None):
        pass

    def exit_initialization(self):
        pass

    def do_step(self, t, h):
        pass


def null_system(layout):
    """A :class:`~..engine.coupling.CoupledFMUs` look-alike over two :class:`NullInstance`."""
    truck, pneumatics = truck_interface(), pneumatic_interface(get_layout(layout))
    t = NullInstance("truck", [v.name for v in truck.variables])
    p = NullInstance("pneumatics", [v.name for v in pneumatics.variables])
    t_out, p_out = list(truck.output_names), list(pneumatics.output_names)
    return SimpleNamespace(
        truck=t, pneumatics=p, truck_out_names=t_out, pneumatic_out_names=p_out,
        truck_in=t.port(TRUCK_INPUTS), truck_out=t.port(t_out), pneu_in=p.port(PNEUMATIC_INPUTS),
        pneu_out=p.port(p_out), idx_xv=[t_out.index(n) for n in TRUCK_COUPLING_OUTPUTS],
        idx_F=[p_out.index(n) for n in PNEUMATIC_COUPLING_OUTPUTS])


def time_master(scenario, layout, step, extrapolation, repeat=3):
    """``(wall, cpu)`` seconds per coupled step of a Jacobi run of ``scenario`` at ``step``
    over null FMUs, with the step extremes observed as a run observes them; the fastest of
    ``repeat`` runs."""
    best = None
    for _ in range(max(1, int(repeat))):
        master = JacobiMaster(null_system(layout), scenario, step, extrapolation)
        master.observers.append(StepExtremes())
        c0, t0 = time.process_time(), time.perf_counter()
        result = master.run()
        spent = (time.perf_counter() - t0, time.process_time() - c0)
        if not result.success:
            raise RuntimeError(f"bench master run failed: {result.message}")
        best = spent if best is None else (min(best[0], spent[0]), min(best[1], spent[1]))
    return best[0] / master.n_steps, best[1] / master.n_steps


def master_figures(scenario, layout, step, default_step, default_order, repeat=3):
    """The bench's ``master`` entry: microseconds of the master's own Python per step, in the
    bench's 1 ms hold configuration (``hold_us``) and in the default one (``default_us``:
    quadratic extrapolation with input derivatives, the scenario's step), wall and CPU."""
    out = {}
    for key, h, order in (("hold", step, 0), ("default", default_step, default_order)):
        wall, cpu = time_master(scenario.replace(step=h), layout, h, order, repeat)
        out[f"{key}_us"], out[f"{key}_cpu_us"] = 1e6 * wall, 1e6 * cpu
    return out
