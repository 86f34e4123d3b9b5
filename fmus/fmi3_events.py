"""The events inside a communication step that an FMI 3.0 host may ask to stop at
(``fmi3DoStep`` with ``earlyReturnAllowed``).

A pneumatic FMU's leveling valve opens or closes where its sensed compression crosses the
edge of the dead band, ``x_s = +dead_band`` (supply opens or closes) or ``-dead_band`` (exhaust
opens or closes).  Inside a step the compressions move as ``x_k + v_k (t - t_k)`` (the
stepper's input model, :mod:`pneumaroll.stepper`), so the crossing instant is the root of a
linear function, found exactly.  With a valve lag (``tau_valve > 0``) the spool follows the
arm through a state of its own and no early return is offered.

The truck's wheel lift-offs and landings are located inside its own step (its stepper cuts
the step at them) but not yet reported as early returns.  This module is bundled into the
FMUs with the FMI glue; the binary's Python bridge asks it before each step.
"""
from __future__ import annotations

import math


def offers_early_return(slave):
    """Whether the FMU of ``slave`` may return early from a step (its modelDescription's
    ``mightReturnEarlyFromDoStep``): a pneumatic FMU with at least one valve."""
    layout = getattr(slave, "layout", None)
    return layout is not None and bool(getattr(layout, "valves", ()))


def valve_event(slave, h):
    """The time from the current state to the first valve opening or closing within the next
    ``h`` seconds, or None (none in the step, no valves, or a valve lag)."""
    network = getattr(slave, "network", None)
    if network is None or not offers_early_return(slave) or network.has_lag:
        return None
    corners = slave.phys.CORNERS
    band = network.valve_model.dead_band
    first = None
    for valve in slave.layout.valves:
        i = corners.index(valve.sensor)
        x, v = slave._u[i], slave._u[4 + i]
        if v == 0.0 or not (math.isfinite(x) and math.isfinite(v)):
            continue
        for edge in (band, -band):
            s = (edge - x) / v
            if 0.0 < s < h and (first is None or s < first):
                first = s
    return first
