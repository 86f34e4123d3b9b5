"""The events inside a communication step that an FMI 3.0 host may ask to stop at
(``fmi3DoStep`` with ``earlyReturnAllowed``).

A pneumatic FMU's leveling valve opens or closes where its sensed compression crosses the
edge of the dead band, ``x_s = +dead_band`` (supply opens or closes) or ``-dead_band`` (exhaust
opens or closes).  Inside a step the compressions move as ``x_k + v_k (t - t_k)`` (the
stepper's input model, :mod:`pneumaroll.stepper`), so the crossing instant is the root of a
linear function, found exactly.  With a valve lag (``tau_valve > 0``) the spool follows the
arm through a state of its own and no early return is offered.

The truck's wheels leave or meet the ground where a would-be tire load changes sign; its
stepper cuts a step at such a switch itself (:mod:`pneumaroll.truck_stepper`).  For an early
return the instant is found here by bisection on trial steps of the stepper from the current
state (each undone), to :data:`EVENT_TIME_TOLERANCE`; only a step that holds a switch pays for
it (one trial step of the whole length tells).

This module is bundled into the FMUs with the FMI glue; the binary's Python bridge asks it
before each step.
"""
from __future__ import annotations

import math

EVENT_TIME_TOLERANCE = 1e-10
"""How closely [s] a wheel's lift-off or landing is located for an early return."""


def offers_early_return(slave):
    """Whether the FMU of ``slave`` may return early from a step (its modelDescription's
    ``mightReturnEarlyFromDoStep``): a pneumatic FMU with at least one valve, or the truck."""
    return has_valves(slave) or has_wheel_contact(slave)


def has_valves(slave):
    """A pneumatic FMU whose layout has a leveling valve."""
    layout = getattr(slave, "layout", None)
    return layout is not None and bool(getattr(layout, "valves", ()))


def has_wheel_contact(slave):
    """The truck: a stepper with contact modes."""
    return hasattr(getattr(slave, "stepper", None), "_airborne")


def first_event(slave, h):
    """The time from the current state to the first event of the next ``h`` seconds (a valve
    opening or closing, a wheel leaving or meeting the ground), or None."""
    if has_valves(slave):
        return valve_event(slave, h)
    if has_wheel_contact(slave):
        return contact_event(slave, h)
    return None


def valve_event(slave, h):
    """The time from the current state to the first valve opening or closing within the next
    ``h`` seconds, or None (none in the step, no valves, or a valve lag)."""
    network = getattr(slave, "network", None)
    if network is None or not has_valves(slave) or network.has_lag:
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
            # A crossing within round-off of the step's start is the one just returned at
            # (the host set x a few ulps short of the edge): not a new event.
            if 1e-12 * h < s < h and (first is None or s < first):
                first = s
    return first


def _mode_after(slave, s):
    """The contact mode after a trial step of ``s`` from the current state (undone), or None
    when the step leaves the model's domain."""
    stepper = slave.stepper
    saved, t = stepper.snapshot(), stepper.t
    try:
        stepper.advance(s, slave._u)
        return stepper._airborne
    except slave.phys.PhysicsError:
        return None
    finally:
        stepper.restore(saved)
        stepper.t = t


def contact_event(slave, h):
    """The time from the current state to the first wheel lift-off or landing within ``h``,
    or None."""
    now = slave.stepper._airborne
    after = _mode_after(slave, h)
    if after is None or after == now:
        return None
    lo, hi = 0.0, h
    while hi - lo > EVENT_TIME_TOLERANCE:
        mid = 0.5 * (lo + hi)
        if _mode_after(slave, mid) == now:
            lo = mid
        else:
            hi = mid
    return hi if hi < h else None
