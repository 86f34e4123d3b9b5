"""Random road profiles after ISO 8608 (docs/model.md section 6.2) and what the truck's wheels
see of a profile.

A profile is two wheel tracks, ``z_left`` and ``z_right`` [m], sampled every ``dx`` metres
along ``x``.  A generated track has the displacement PSD of its ISO 8608 class,
``Gd(n) = Gd(n0) (n / n0)^-w`` with ``n0 = 0.1 cycles/m`` and waviness ``w = 2``, between
``N_MIN`` and ``N_MAX`` (the standard's range of spatial frequencies), and none outside it.

The two tracks are correlated with the coherence of :func:`track_coherence` (an assumption, not
ISO 8608's: the standard gives no coherence): long waves lift both wheels alike, short ones
differ between the tracks.

Each axle of the truck runs over the same track, delayed by its distance behind the front
axle over the speed (:func:`corner_signals`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import UserError

N0 = 0.1
"""ISO 8608's reference spatial frequency [cycles/m]."""
WAVINESS = 2.0
"""ISO 8608's waviness ``w`` of the classified roads: ``Gd ~ n^-2``."""
N_MIN, N_MAX = 0.011, 2.83
"""ISO 8608's range of spatial frequencies [cycles/m] (wavelengths of 91 m to 0.35 m)."""
ROAD_CLASSES = {cls: 16e-6 * 4.0 ** i for i, cls in enumerate("ABCDEFGH")}
"""``Gd(n0)`` [m^3] of each ISO 8608 class: the geometric mean of its band (A: 16e-6 m^3,
each class four times the one before)."""
CLASS_BAND = 2.0
"""A class's band is ``Gd(n0) / 2`` to ``Gd(n0) * 2`` (ISO 8608: its limits are the means of
the classes either side, geometrically)."""
COHERENCE_DECAY = 3.0
"""``kappa`` of :func:`track_coherence` (assumed)."""
DEFAULT_TRACK = 2.0
"""Distance between the wheel tracks a generated road is made for [m] (the truck's tracks are
1.93-2.03 m)."""
DEFAULT_DX = 0.05
"""Sample spacing of a generated road [m] (a 0.35 m wave, ISO 8608's shortest, has 7 samples)."""


class RoadError(UserError):
    """A road class, length, spacing or profile that cannot be used."""


def class_psd(road_class, n):
    """ISO 8608 ``Gd(n)`` [m^3] of ``road_class`` (``"A"``..``"H"``) at spatial frequencies
    ``n`` [cycles/m], inside ``N_MIN..N_MAX`` (0 outside)."""
    gd0 = class_value(road_class)
    n = np.asarray(n, dtype=float)
    inside = (n >= N_MIN) & (n <= N_MAX)
    return np.where(inside, gd0 * (np.where(n > 0, n, N0) / N0) ** -WAVINESS, 0.0)


def class_value(road_class):
    """``Gd(n0)`` [m^3] of an ISO 8608 class, refused in one line if there is no such class."""
    key = str(road_class).strip().upper()
    if key not in ROAD_CLASSES:
        raise RoadError(f"road class {road_class!r} is not an ISO 8608 class "
                        f"(one of {', '.join(ROAD_CLASSES)})")
    return ROAD_CLASSES[key]


def track_coherence(n, track=DEFAULT_TRACK):
    """The coherence ``gamma(n) = exp(-kappa n b)`` between the two tracks ``b`` apart at
    spatial frequency ``n`` (assumed, :data:`COHERENCE_DECAY`; the magnitude-squared coherence
    a Welch estimate gives is ``gamma^2``): 0.94 at a 100 m wave, 0.55 at 10 m, 0.05 at 1 m."""
    return np.exp(-COHERENCE_DECAY * np.asarray(n, dtype=float) * track)


@dataclass(frozen=True)
class RoadProfile:
    """Two wheel tracks sampled along ``x`` (metres, ``x`` increasing)."""

    x: np.ndarray
    z_left: np.ndarray
    z_right: np.ndarray

    def __post_init__(self):
        x, left, right = (np.asarray(v, dtype=float) for v in (self.x, self.z_left, self.z_right))
        if x.ndim != 1 or len(x) < 2 or left.shape != x.shape or right.shape != x.shape:
            raise RoadError("a road profile needs at least two rows of x, z_left, z_right")
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(left)) and np.all(np.isfinite(right))):
            raise RoadError("a road profile holds a value that is not a finite number")
        if np.any(np.diff(x) <= 0):
            raise RoadError("a road profile's x must increase from row to row")
        object.__setattr__(self, "x", x)
        object.__setattr__(self, "z_left", left)
        object.__setattr__(self, "z_right", right)

    @property
    def length(self):
        return float(self.x[-1] - self.x[0])


def generate(road_class, length, seed, dx=DEFAULT_DX, track=DEFAULT_TRACK):
    """A seeded ISO 8608 road of ``road_class`` over ``length`` metres.

    Each track is a sum of waves at the spatial frequencies ``k / L`` of the periodic record
    (``L`` the profile's length) with complex Gaussian amplitudes of variance ``2 Gd(n) dn``,
    so its variance is ``integral Gd dn``.  The right track is
    ``gamma A + sqrt(1 - gamma^2) B`` of the left one ``A`` and an independent one ``B``, wave
    by wave: the same PSD, the coherence :func:`track_coherence`.  The same seed gives the same
    road."""
    gd0 = class_value(road_class)
    if not (math.isfinite(length) and math.isfinite(dx) and 0 < dx <= 0.5 and length >= 20 * dx):
        raise RoadError(f"a road needs 0 < dx <= 0.5 m and a length of at least 20 samples "
                        f"(got length {length:g} m, dx {dx:g} m)")
    count = int(round(length / dx)) + 1
    period = count * dx
    n = np.fft.rfftfreq(count, dx)
    psd = class_psd(road_class, n) if gd0 else np.zeros_like(n)
    rng = np.random.default_rng(seed)

    def waves():
        return (rng.standard_normal(len(n)) + 1j * rng.standard_normal(len(n))) / math.sqrt(2.0)

    amplitude = np.sqrt(2.0 * psd / period)  # E|c|^2 = 2 Gd dn, dn = 1 / L
    a, b = waves(), waves()
    gamma = track_coherence(n, track)
    left = amplitude * a
    right = amplitude * (gamma * a + np.sqrt(1.0 - gamma**2) * b)
    # irfft(X)[j] = (1/N) sum X_k e^{...} over both halves: X_k = N c_k / 2 gives Re sum c_k e^{...}
    z_left = np.fft.irfft(left * count / 2.0, count)
    z_right = np.fft.irfft(right * count / 2.0, count)
    return RoadProfile(np.arange(count) * dx, z_left, z_right)


def lead_in(profile, distance, start=0.0):
    """The profile level (zero) over its first ``start`` metres, then raised from zero over
    ``distance`` metres (a raised cosine), so wheels that start at rest at height zero meet it
    without a step; ``distance = 0``: the profile as it is."""
    if not distance > 0:
        return profile
    s = np.clip((profile.x - profile.x[0] - start) / distance, 0.0, 1.0)
    w = 0.5 - 0.5 * np.cos(np.pi * s)
    return RoadProfile(profile.x, profile.z_left * w, profile.z_right * w)


def axle_offsets(truck_params):
    """Distance [m] of each corner (fl..rr) behind the front axle: 0, 0, a + b1, a + b1,
    a + b2, a + b2."""
    p = truck_params
    return (0.0, 0.0, p.a + p.b1, p.a + p.b1, p.a + p.b2, p.a + p.b2)


def corner_tables(profile, speed, truck_params, stop_time):
    """``{corner: (time, height)}`` of the road under each wheel (fl..rr) of a truck driving
    the profile at ``speed`` [m/s] from ``t = 0`` to ``stop_time``: the rear axle starts at the
    profile's first ``x``, each axle meets the height at ``x`` when it gets there (the left
    wheels the left track).  Refused when the profile is too short for the run."""
    from .interface import ALL_CORNERS
    if not (math.isfinite(speed) and speed > 0):
        raise RoadError(f"the road's speed must be > 0, got {speed!r} m/s")
    offsets = axle_offsets(truck_params)
    rear = max(offsets)
    needed = rear + speed * stop_time
    if profile.length < needed:
        raise RoadError(f"the road profile is {profile.length:.1f} m long; a run of {stop_time:g} s "
                        f"at {speed:g} m/s needs {needed:.1f} m (wheelbase included)")
    tables = {}
    for corner, offset in zip(ALL_CORNERS, offsets):
        start = profile.x[0] + rear - offset  # where this axle stands at t = 0
        end = start + speed * stop_time
        track = profile.z_left if corner.endswith("l") else profile.z_right
        keep = (profile.x >= start) & (profile.x <= end)
        x = np.concatenate([[start], profile.x[keep], [end]])
        z = np.interp(x, profile.x, track)
        time = (x - start) / speed
        unique = np.concatenate([[True], np.diff(time) > 0])
        tables[corner] = (time[unique], z[unique])
    return tables
