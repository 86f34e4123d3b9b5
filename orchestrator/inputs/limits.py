"""The bounds of every size a command or study is asked for: one table, read by every consumer.

A size a user writes (a population, a number of samples, a figure's dpi) decides how much memory
and time a command takes before it has done anything; past these bounds a typing slip
(``population = 1000000000``, ``--dpi 5000``) would allocate gigabytes or run for days, so it is
refused in one line before anything is built.  A user who means it raises a bound with
``--limit NAME=VALUE`` (any sub-command; ``--max-cases`` is the sweep's older spelling of
``--limit cases=N``), or from Python with :func:`overridden`.  Lower bounds are what the method
needs and cannot be moved.  ``docs/cli.md`` lists the table.
"""
from __future__ import annotations

import contextlib
import contextvars
import math
from dataclasses import dataclass

from pneumaroll.errors import UserError


class LimitError(UserError):
    """A size outside its bound, or a ``--limit`` that names no bound; one line."""


@dataclass(frozen=True)
class Limit:
    """A bound: the smallest value the method needs, the default largest, what it counts."""

    low: float
    high: float
    what: str
    integer: bool = True


LIMITS = {
    "cases": Limit(1, 100_000, "cases of a sweep spec or runs of a study"),
    "population": Limit(4, 2_000, "designs per generation of optimize"),
    "generations": Limit(1, 10_000, "generations of optimize"),
    "samples": Limit(2, 65_536, "base samples (sobol) or trajectories (morris) of sensitivity"),
    "resamples": Limit(10, 100_000, "bootstrap resamples of sensitivity's confidence intervals"),
    "levels": Limit(2, 1_000, "grid levels of Morris screening"),
    "bootstrap": Limit(1, 50_000_000, "samples x resamples of sensitivity (its bootstrap draws "
                       "one index per sample and resample)"),
    "seed": Limit(0, 2**32 - 1, "the random seed of a study"),
    "frequencies": Limit(1, 200, "dwell frequencies of frequency-response"),
    "frequency": Limit(1e-3, 10.0, "a dwell frequency [Hz]", integer=False),
    "dpi": Limit(1, 1200, "figure resolution [dots per inch]", integer=False),
    "figure_pixels": Limit(1, 250e6, "pixels of one raster figure (width x height x dpi^2)",
                           integer=False),
}
"""Name -> :class:`Limit`; ``--limit NAME=VALUE`` raises ``high``."""

_OVERRIDES = contextvars.ContextVar("pneumaroll_limits", default={})


def high(name):
    """The largest value of ``name`` allowed now (the table's, or an override's)."""
    return _OVERRIDES.get().get(name, LIMITS[name].high)


def check(name, value, where):
    """``value`` if it is within the bound ``name``, else :class:`LimitError` naming ``where``.

    A bound's ``integer`` values must be whole numbers (not ``1e9``, not ``True``)."""
    limit = LIMITS[name]
    number = isinstance(value, (int, float)) and not isinstance(value, bool)
    if limit.integer and not (number and isinstance(value, int)):
        raise LimitError(f"{where}: must be a whole number, got {value!r}")
    if not number or not math.isfinite(value):
        raise LimitError(f"{where}: must be a finite number, got {value!r}")
    top = high(name)
    if value < limit.low:
        kind = "a whole number" if limit.integer else "a number"
        raise LimitError(f"{where}: must be {kind} >= {limit.low:g}, got {value!r}")
    if value > top:
        shown = f"{value:g}" if isinstance(value, float) else str(value)
        top = int(top) if limit.integer else f"{top:g}"
        raise LimitError(f"{where}: {shown} is more than the limit of {top} ({limit.what}; "
                         f"give --limit {name}=N to allow more)")
    return value


def parse_override(text):
    """``"dpi=2400"`` -> ``("dpi", 2400.0)``; a :class:`LimitError` names what is wrong."""
    name, sep, value = (part.strip() for part in str(text).partition("="))
    if not sep or name not in LIMITS:
        from pneumaroll.naming import did_you_mean
        raise LimitError(f"--limit {text!r}: expected NAME=VALUE with NAME one of "
                         f"{', '.join(LIMITS)}{did_you_mean(name, LIMITS) if sep else ''}")
    limit = LIMITS[name]
    try:
        number = int(value) if limit.integer else float(value)
    except ValueError:
        number = None
    if number is None or not math.isfinite(number) or number < limit.low:
        raise LimitError(f"--limit {text!r}: expected a {'whole ' if limit.integer else ''}number "
                         f">= {limit.low:g}")
    return name, number


@contextlib.contextmanager
def overridden(mapping):
    """Within the block, the bounds of ``mapping`` (``{name: high}``) replace the table's."""
    for name in mapping:
        if name not in LIMITS:
            raise LimitError(f"unknown limit {name!r} (one of {', '.join(LIMITS)})")
    token = _OVERRIDES.set({**_OVERRIDES.get(), **mapping})
    try:
        yield
    finally:
        _OVERRIDES.reset(token)
