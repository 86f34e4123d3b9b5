"""The EU air-suspension equivalence check (Council Directive 96/53/EC, Annex II; docs/model.md
9, "Road-friendliness"): the frequency and damping ratio of the sprung mass's free transient
vertical oscillation above the drive axles, from a step-down test (the ``drop-test`` scenario).

eu_natural_frequency_hz
    The frequency [Hz] of the free oscillation of the sprung mass above the drive-axle group
    (Annex II 2.5: not higher than 2.0 Hz): the damped frequency the directive's definition
    gives (``sqrt(K/M - C^2/4M^2) / 2 pi``), from the spacing of the oscillation's extrema.
eu_damping_ratio
    The mean damping ratio ``D`` (Annex II 2.3: more than 20 % of critical), from the
    logarithmic decrement of successive extrema.
eu_road_friendly
    Both criteria met (True / False).

The oscillation is the body's vertical displacement above the drive-axle group (the mean of
``z + s_i theta`` over the four drive corners, docs/model.md 4.2) from ``settle_from`` (the
scenario's: the moment the drive axles' road has stepped down) to the end, about the course it
settles along (:func:`final_course`).  The figures apply to a run whose drive-axle road
heights stepped before ``settle_from`` and stay still after it
(``metadata["drive_road_step"]``); any other run has them ``None`` with the reason.
"""
from __future__ import annotations

import math

import numpy as np

from pneumaroll.truck import DRIVE

from . import ride

EU_FIGURES = ("eu_natural_frequency_hz", "eu_damping_ratio", "eu_road_friendly")
MAX_FREQUENCY = 2.0
"""Annex II 2.5: the sprung mass's frequency is not higher than 2.0 Hz."""
MIN_DAMPING_RATIO = 0.2
"""Annex II 2.3: the mean damping ratio is more than 20 % of critical damping."""
EXTREMA = 3
"""The first extrema the decrement is taken over (two half cycles): a suspension damped to
the directive's 20 % or more has decayed to a few per cent of its first swing by then."""
SMALLEST_EXTREMUM = 0.02
"""Extrema smaller than this fraction of the first are left out (the leveling valves' slow
creep and the axles' own oscillation would decide them, not the body's decay); an oscillation
still swinging by more than this fraction of its largest swing over the record's second half
has not died out."""
SLOWEST = 4.0
"""The creep's time constant is at least a quarter of the second half of the record: a slow
course, never a fast exponential that would follow the oscillation's last swings (and grow
without bound extended back)."""


def free_decay(t, y):
    """``(frequency [Hz], damping ratio, why)`` of a free decaying oscillation ``y(t)`` about
    its final course, from its first :data:`EXTREMA` extrema of alternating sign; ``why`` is
    ``""``, or the reason both are None.

    The oscillation is taken about its final course (:func:`final_course`): the value it
    decays to, with a slow creep of that value (the leveling valves', the air moving between
    connected springs) taken out.  For ``A exp(-zeta w_n t) cos(w_d t - phi)`` the extrema are
    exactly half a damped period apart and successive ones shrink by ``exp(-delta)``,
    ``delta = pi zeta / sqrt(1 - zeta^2)`` (the half-cycle logarithmic decrement), so
    ``zeta = delta / sqrt(pi^2 + delta^2)``; each extremum is refined by the parabola through
    its sample and its neighbours.  Undetermined when the oscillation has not died out over the
    second half of the record (to :data:`SMALLEST_EXTREMUM` of its largest swing: its course
    there would not be the final one), or with fewer than two extrema (an oscillation too
    damped to swing back)."""
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    d = y - final_course(t, y)
    tail = t >= t[0] + 0.5 * (t[-1] - t[0])
    if np.max(np.abs(d[tail])) > SMALLEST_EXTREMUM * np.max(np.abs(d)):
        return None, None, (f"the oscillation has not died out by the second half of the run: "
                            f"run at least {2 * t[-1] - t[0]:.3g} s")
    times, sizes = decay_extrema(t, d)
    if len(sizes) < 2:
        return None, None, ("the oscillation does not swing back after the step (fewer than "
                            "two extrema of its decay)")
    half_periods = np.diff(times)
    decrements = np.log(np.abs(np.array(sizes[:-1]) / np.array(sizes[1:])))
    ratios = decrements / np.sqrt(math.pi**2 + decrements**2)
    return float(1.0 / (2.0 * half_periods.mean())), float(ratios.mean()), ""


def decay_extrema(t, d):
    """``(times, sizes)`` of the first :data:`EXTREMA` extrema of alternating sign of the
    oscillation ``d`` (about its final course), each refined by a parabola, stopping at one
    smaller than :data:`SMALLEST_EXTREMUM` of the first."""
    times, sizes = [], []
    for i in _turning_points(d):
        ti, di = _parabola_peak(t[i - 1:i + 2], d[i - 1:i + 2])
        if sizes and (np.sign(di) == np.sign(sizes[-1])
                      or abs(di) < SMALLEST_EXTREMUM * abs(sizes[0])):
            break
        times.append(ti)
        sizes.append(di)
        if len(sizes) == EXTREMA:
            break
    return times, sizes


def oscillation(result, settle_from):
    """``(t, y)``: the sprung mass's displacement [m] above the drive axles from
    ``settle_from`` on (:func:`sprung_mass_above_drive_axles`)."""
    t = np.asarray(result.time, dtype=float)
    keep = t >= settle_from - 1e-12
    body = (np.asarray(result[f"truck.{n}"], dtype=float)[keep] for n in ("heave", "pitch", "roll"))
    return t[keep], sprung_mass_above_drive_axles(ride.truck_model(result), *body)


def final_course(t, y):
    """The course ``y`` settles along: ``c + b exp(-k (t - t_h) / (t_end - t_h))`` (a constant
    and one slow exponential creep, ``0 <= k <=`` :data:`SLOWEST`) least-squares fitted to the
    second half of the record (from ``t_h``), where the oscillation has died, and extended back
    over the whole record; the straight line through that half where the fit fails."""
    import warnings

    from scipy.optimize import OptimizeWarning, curve_fit
    tail = t >= t[0] + 0.5 * (t[-1] - t[0])
    start, span = t[tail][0], max(t[-1] - t[tail][0], 1e-12)

    def course(tt, c, b, k):
        return c + b * np.exp(-k * (tt - start) / span)

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", OptimizeWarning)
            fitted, _ = curve_fit(course, t[tail], y[tail], maxfev=5000,
                                  p0=(y[-1], y[tail][0] - y[-1], 1.0),
                                  bounds=([-np.inf, -np.inf, 0.0], [np.inf, np.inf, SLOWEST]))
        values = course(t, *fitted)
        if np.all(np.isfinite(values)):
            return values
    except (RuntimeError, ValueError):
        pass
    return np.polyval(np.polyfit(t[tail], y[tail], 1), t)


def _turning_points(d):
    """Indices of the samples where ``d`` turns (a local extremum, plateaus excluded)."""
    slope = np.sign(np.diff(d))
    return [i + 1 for i in range(len(slope) - 1)
            if slope[i] != 0 and slope[i + 1] != slope[i] and i + 2 < len(d)]


def _parabola_peak(t3, d3):
    """The vertex ``(t, d)`` of the parabola through three evenly spaced samples."""
    left, mid, right = d3
    curvature = left - 2 * mid + right
    shift = 0.0 if curvature == 0 else 0.5 * (left - right) / curvature
    shift = min(max(shift, -1.0), 1.0)
    dt = t3[1] - t3[0]
    return float(t3[1] + shift * dt), float(mid - 0.25 * (left - right) * shift)


def sprung_mass_above_drive_axles(model, heave, pitch, roll):
    """The body's vertical displacement [m] above the drive-axle group: the mean of the body
    attachment displacements ``z_b,i = -T_i q_body`` (docs/model.md 4.2) of the four drive
    corners."""
    q_body = np.vstack([heave, pitch, roll])
    return -np.mean(model.T[list(DRIVE), :3] @ q_body, axis=0)


def figures(result, settle_from, reasons):
    """The EU 96/53 figures (module docstring); undetermined ones are None with the reason in
    ``reasons``."""
    out = dict.fromkeys(EU_FIGURES)
    why = _not_applicable(result)
    if not why:
        frequency, damping, why = free_decay(*oscillation(result, settle_from))
        if not why:
            out.update(eu_natural_frequency_hz=frequency, eu_damping_ratio=damping,
                       eu_road_friendly=bool(frequency <= MAX_FREQUENCY
                                             and damping > MIN_DAMPING_RATIO))
    if why:
        reasons.update({name: why for name in EU_FIGURES})
    return out


def applies(result):
    """Whether the EU figures apply to ``result`` (a drop test's run of a free body)."""
    return not _not_applicable(result)


def _not_applicable(result):
    """Why the EU figures do not apply to ``result``, or ``""``."""
    if not result.metadata.get("drive_road_step"):
        return ("not applicable: no step of the drive axles' road before settle_from, still "
                "after it (the drop-test scenario)")
    if ride.truck_model(result) is None or any(
            f"truck.{n}" not in result for n in ("heave", "pitch", "roll")):
        return "the run has no truck parameters or body motion"
    if ride.truck_model(result).params.body_fixed:
        return "not applicable: the body is held fixed (truck.body_fixed)"
    return ""
