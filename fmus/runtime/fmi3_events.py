"""The events inside a communication step that an FMI 3.0 host may ask to stop at
(``fmi3DoStep`` with ``earlyReturnAllowed``).

The steppers know their own events (``first_event(H, u)``): a pneumatic FMU's leveling valves
open or close where each valve's sensed compression crosses its own dead band's edges
(:meth:`pneumaroll.network.PneumaticNetwork.valve_crossing`; none offered with a valve lag),
the truck's wheels leave or meet the ground where a would-be tire load changes sign
(:meth:`pneumaroll.truck_stepper.TruckStepper.first_event`).  This module says which FMUs offer
an early return and asks the slave's stepper; it is bundled into the FMUs with the FMI glue,
and the binary's Python bridge asks it before each step.
"""
from __future__ import annotations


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
    if not offers_early_return(slave):
        return None
    return slave.stepper.first_event(h, slave._u)
