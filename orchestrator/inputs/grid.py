"""The time grid of a run: communication step, stop time and output interval, checked together.

The step must divide the stop time (a fixed-step master ends exactly at the stop time).  The
recorded samples lie on a multiple of the step: a scenario's own output interval that the step
does not divide is replaced by the nearest finer interval that is a whole number of steps and
divides the run (so any step that divides the stop time works without further options); an
interval the user asks for explicitly is used as given or refused.
"""
from __future__ import annotations

import math

from pneumaroll.errors import UserError

_TOLERANCE = 1e-9
"""The one tolerance of "a step divides an interval" (relative to the number of steps)."""
MAX_STEPS = 100_000_000
"""More communication steps than this is refused: hours of computing, never what was meant."""


class GridError(UserError):
    """A step, stop time or output interval that do not fit together; names the option."""


def _whole(ratio):
    """``round(ratio)`` if ``ratio`` is a whole number (to rounding error), else ``None``."""
    n = round(ratio)
    return n if n >= 1 and abs(ratio - n) <= _TOLERANCE * max(1.0, ratio) else None


def whole_steps(interval, step):
    """The number of steps ``step`` in ``interval`` when it is a whole number >= 1 (to
    rounding error: the grid's one tolerance), else ``None``.  Every check that a step divides
    an interval (stop time, output interval) is this one."""
    return _whole(interval / step)


def _dividing_steps(stop_time, near):
    """A few round steps near ``near`` that divide ``stop_time`` (for the message)."""
    out = []
    for exponent in range(-6, 1):
        for mantissa in (1, 2, 2.5, 4, 5):
            h = mantissa * 10.0 ** exponent
            if h <= stop_time and _whole(stop_time / h):
                out.append(h)
    out.sort(key=lambda h: abs(math.log(h / near)))
    return sorted(out[:2])


def check_step(step, stop_time, what="--step"):
    """Raise :class:`GridError` unless ``step`` divides ``stop_time``; returns the step count."""
    if not (step > 0 and math.isfinite(step)):
        raise GridError(f"{what} must be > 0, got {step!r}")
    if step > stop_time:
        raise GridError(f"{what} {step:g} s is longer than the stop time {stop_time:g} s")
    if stop_time / step > MAX_STEPS:
        raise GridError(f"{what} {step:g} s with the stop time {stop_time:g} s makes "
                        f"{stop_time / step:.3g} steps (at most {MAX_STEPS:.0e})")
    n = _whole(stop_time / step)
    if n is None:
        hint = ", ".join(f"{h:g}" for h in _dividing_steps(stop_time, step))
        raise GridError(f"{what} {step:g} s does not divide the stop time {stop_time:g} s "
                        f"({stop_time / step:.6g} steps); choose one that does, e.g. {hint}")
    return n


def output_interval_for(step, stop_time, requested, explicit=False, step_name="--step"):
    """The output interval to record with: ``requested`` when it is a whole number of steps
    that divides the run, else (``explicit`` False) the longest such interval below it.
    ``step_name`` names the step in messages (the option, or a scenario file's field).

    Raises
    ------
    GridError
        ``explicit`` and ``requested`` is not a whole number of steps dividing the run.
    """
    n_steps = check_step(step, stop_time, step_name)
    ratio = requested / step
    k = _whole(ratio)
    if k is not None and n_steps % k == 0:
        return requested
    if explicit:
        if not requested > 0:
            raise GridError(f"--output-interval must be > 0, got {requested!r}")
        if k is None:
            raise GridError(f"--output-interval {requested:g} s is not a whole number of steps "
                            f"of {step:g} s")
        raise GridError(f"--output-interval {requested:g} s does not divide the stop time "
                        f"{stop_time:g} s")
    k = max(1, min(n_steps, math.floor(ratio + _TOLERANCE)))
    while n_steps % k:
        k -= 1
    return k * step
