"""Input signals of the scenarios (docs/model.md section 6) as small callable objects.

Each signal is a frozen dataclass with ``__call__(t) -> float``, so scenarios are data and the
same signal drives the monolithic reference and the co-simulation master.  The formulas of the
shaped signals are laws (:class:`~pneumaroll.inline.Law`), so that the native scenario FMU's C
is translated from the very statements Python runs (``docs/native.md``).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .inline import Law

TRAPEZOID_LAW = Law("signal_trapezoid", ("t", "amplitude", "t_on", "t_off", "ramp"), ("value",), """
if t <= t_on:
    value = 0.0
elif t < t_on + ramp:
    value = amplitude * (t - t_on) / ramp
elif t <= t_off:
    value = amplitude
elif t < t_off + ramp:
    value = amplitude * (1.0 - (t - t_off) / ramp)
else:
    value = 0.0
""", "The trapezoid's value at t (:class:`Trapezoid`).")

# 3.141592653589793 is math.pi: the C translator takes numbers, not math's constants.
SINE_LAW = Law("signal_sine", ("t", "amplitude", "frequency", "t_start", "periods"), ("value",), """
s = t - t_start
if s <= 0.0 or s >= periods / frequency:
    value = 0.0
else:
    value = amplitude * math.sin(2.0 * 3.141592653589793 * frequency * s)
""", "The sine's value at t (:class:`Sine`).")

HALF_SINE_LAW = Law("signal_half_sine", ("t", "height", "t_start", "duration"), ("value",), """
s = t - t_start
if s <= 0.0 or s >= duration:
    value = 0.0
else:
    value = height * math.sin(3.141592653589793 * s / duration)
""", "The half-sine bump's value at t (:class:`HalfSineBump`).")

TILT_LATERAL_LAW = Law("signal_tilt_lateral", ("angle", "g"), ("value",), """
value = g * math.tan(angle)
""", "A tilt table's lateral load per unit weight at platform angle ``angle`` (:class:`TiltLateral`).")

SHAPE_LAWS = {"Trapezoid": TRAPEZOID_LAW, "Sine": SINE_LAW, "HalfSineBump": HALF_SINE_LAW}
"""The shaped signals' laws by class name; each law's parameters after ``t`` are the class's
fields in order."""


_trapezoid, _sine, _half_sine = (TRAPEZOID_LAW.function, SINE_LAW.function,
                                HALF_SINE_LAW.function)
_tilt_lateral = TILT_LATERAL_LAW.function


@dataclass(frozen=True)
class Constant:
    value: float = 0.0

    def __call__(self, t):
        return self.value


@dataclass(frozen=True)
class Trapezoid:
    """0 until ``t_on``, linear ramp to ``amplitude`` over ``ramp``, hold, ramp back to 0 over
    ``ramp`` from ``t_off``."""

    amplitude: float
    t_on: float
    t_off: float
    ramp: float = 0.2

    def __call__(self, t):
        return _trapezoid(t, self.amplitude, self.t_on, self.t_off, self.ramp)


@dataclass(frozen=True)
class Sine:
    """``amplitude sin(2 pi f (t - t_start))`` for ``periods`` full periods, else 0."""

    amplitude: float
    frequency: float
    t_start: float = 0.0
    periods: float = 1.0

    def __call__(self, t):
        return _sine(t, self.amplitude, self.frequency, self.t_start, self.periods)


@dataclass(frozen=True)
class HalfSineBump:
    """A half-sine bump of ``height`` lasting ``duration`` from ``t_start``."""

    height: float
    t_start: float
    duration: float

    def __call__(self, t):
        return _half_sine(t, self.height, self.t_start, self.duration)


@dataclass(frozen=True)
class Table:
    """Linear interpolation in a table of ``(time, value)``; held at the ends."""

    time: tuple
    value: tuple

    def __post_init__(self):
        t = np.asarray(self.time, dtype=float)
        if t.ndim != 1 or len(t) < 1 or len(t) != len(self.value):
            raise ValueError("table needs equally long, non-empty time and value columns")
        if np.any(np.diff(t) < 0):
            raise ValueError("table time column must be non-decreasing")
        object.__setattr__(self, "time", tuple(float(v) for v in t))
        object.__setattr__(self, "value", tuple(float(v) for v in self.value))
        # The arrays np.interp searches (O(log n) per call), built once: converting the tuples
        # on every call cost 363 ms per evaluation of a table of 1e6 points.
        object.__setattr__(self, "_t", np.asarray(self.time, dtype=float))
        object.__setattr__(self, "_v", np.asarray(self.value, dtype=float))

    def __call__(self, t):
        return float(np.interp(t, self._t, self._v))


@dataclass(frozen=True)
class Sum:
    """The sum of several signals (e.g. two bumps on one wheel)."""

    terms: tuple

    def __call__(self, t):
        # In order from 0.0, as the native scenario FMU adds them (Python 3.12's sum() of
        # floats compensates its rounding: another result in the last bits).
        total = 0.0
        for term in self.terms:
            total += term(t)
        return total


@dataclass(frozen=True)
class TiltLateral:
    """The lateral load per unit weight of a tilted platform, ``g tan(angle(t))`` [m/s2]: a
    tilt table's (SAE J2180, ISO 16333) signal ``angle`` [rad] as the lateral acceleration a
    level vehicle would need for the same ratio of lateral to vertical load (the ratio J2180
    reads its static rollover threshold from, ``tan`` of the angle)."""

    angle: object

    def __call__(self, t):
        from .constants import G
        return _tilt_lateral(self.angle(t), G)
