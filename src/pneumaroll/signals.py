"""Input signals of the scenarios (docs/model.md section 6) as small callable objects.

Each signal is a frozen dataclass with ``__call__(t) -> float``, so scenarios are data and the
same signal drives the monolithic reference and the co-simulation master.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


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
        if t <= self.t_on:
            return 0.0
        if t < self.t_on + self.ramp:
            return self.amplitude * (t - self.t_on) / self.ramp
        if t <= self.t_off:
            return self.amplitude
        if t < self.t_off + self.ramp:
            return self.amplitude * (1.0 - (t - self.t_off) / self.ramp)
        return 0.0


@dataclass(frozen=True)
class Sine:
    """``amplitude sin(2 pi f (t - t_start))`` for ``periods`` full periods, else 0."""

    amplitude: float
    frequency: float
    t_start: float = 0.0
    periods: float = 1.0

    def __call__(self, t):
        s = t - self.t_start
        if s <= 0.0 or s >= self.periods / self.frequency:
            return 0.0
        return self.amplitude * math.sin(2.0 * math.pi * self.frequency * s)


@dataclass(frozen=True)
class HalfSineBump:
    """A half-sine bump of ``height`` lasting ``duration`` from ``t_start``."""

    height: float
    t_start: float
    duration: float

    def __call__(self, t):
        s = t - self.t_start
        if s <= 0.0 or s >= self.duration:
            return 0.0
        return self.height * math.sin(math.pi * s / self.duration)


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
        return sum(term(t) for term in self.terms)


@dataclass(frozen=True)
class TiltLateral:
    """The lateral load per unit weight of a tilted platform, ``g tan(angle(t))`` [m/s2]: a
    tilt table's (SAE J2180, ISO 16333) signal ``angle`` [rad] as the lateral acceleration a
    level vehicle would need for the same ratio of lateral to vertical load (the ratio J2180
    reads its static rollover threshold from, ``tan`` of the angle)."""

    angle: object

    def __call__(self, t):
        from .constants import G
        return G * math.tan(self.angle(t))
