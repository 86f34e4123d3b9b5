"""Settling time as a property of the response, not of where the run stops.

Definition
----------
The response of a signal ``s(t)`` to a manoeuvre that ends at ``t0`` (the scenario's
``settle_from``) settles to its **steady state after the manoeuvre** ``s_inf``.  A leveling
valve with a dead band may leave the body at a small offset, so ``s_inf`` is not the initial
equilibrium in general; it is estimated as the last sample, ``s(T)``, and accepted only when the
run shows the response settled (below).  The **band** is ``5 %`` of the response's size,
``max |s - s(0)|``.  The **settling time** is the time after ``t0`` from which ``s`` stays within
the band around ``s_inf``.

The run shows the response settled when, over the **tail window** (the last
``max(2 s, 25 % of T - t0)`` of the run):

1. ``s`` stayed inside the band the whole time, and
2. the settling time does not change by more than one output interval when ``s_inf`` is moved by
   the **reference uncertainty** ``delta``, how far ``s`` may still move after ``T``.  It is
   judged from the drift rates ``a1, a2`` of the two halves of the tail window: a creep that
   slows down (same sign, ``|a2| < |a1|``) is taken as exponential with ``tau = (W/2) /
   ln(a1/a2)`` and may still move ``|a2| tau``; a tail that turned round (a decaying swing)
   may still move as far as it is from ``s(T)`` within the window; a drift that does not slow
   down is assumed to go on for as long again as the response has lasted (``|a2| (T - t0)``).

A response no larger than :data:`NO_RESPONSE` (round-off: a static run's roll of 1e-20 rad)
never left its band: it settled at once, the settling time is 0.

Otherwise the settling time is undetermined: ``None`` with the reason, e.g. ``"still moving at
the end of the run: run at least 30 s"`` (the suggestion doubles the time after the manoeuvre).
"""
from __future__ import annotations

import math

import numpy as np

BAND = 0.05
TAIL_FRACTION = 0.25
TAIL_MIN = 2.0
NO_RESPONSE = 1e-9
"""Largest response [SI: rad, m] taken as none at all (a nanoradian, a nanometre: far below
what any figure shows, far above the round-off of a run at rest)."""


def suggest_stop_time(T, t0):
    """A stop time that doubles the time after the manoeuvre, rounded up to 5 s."""
    return 5.0 * math.ceil((t0 + 2.0 * max(T - t0, TAIL_MIN + 1.0)) / 5.0)


def _last_exit(t, s, ref, band, t0):
    """Time after ``t0`` from which ``|s - ref| <= band``; ``None`` if outside at the end."""
    outside = np.nonzero((np.abs(s - ref) > band) & (t >= t0))[0]
    if len(outside) == 0:
        return 0.0
    last = outside[-1]
    if last == len(t) - 1:
        return None
    return float(t[last + 1] - t0)


def _remaining_drift(t, s, response_time):
    """How far ``s`` may still move after the end of the tail ``t, s`` (see the module
    docstring): the drift rates of the two halves of the tail decide."""
    half = len(t) // 2
    if half < 3:
        return float(np.max(np.abs(s - s[-1])))
    a1 = float(np.polyfit(t[:half] - t[0], s[:half], 1)[0])
    a2 = float(np.polyfit(t[half:] - t[half], s[half:], 1)[0])
    scale = max(float(np.max(np.abs(s))), 1e-300)
    if abs(a2) * response_time <= 1e-12 * scale:
        return 0.0  # at rest to rounding
    if a1 * a2 > 0 and abs(a2) < abs(a1):
        # An exponential creep: rate a2 decaying with tau = (W/2) / ln(a1/a2) leaves a2 tau.
        tau = (t[half] - t[0]) / math.log(abs(a1) / abs(a2))
        return abs(a2) * min(tau, response_time)
    if a1 * a2 <= 0:
        return float(np.max(np.abs(s - s[-1])))  # turned round: a decaying swing
    return abs(a2) * response_time  # not slowing down: assume it goes on as long again


def settling(t, signal, t0, absolute_band=None):
    """Settling time of ``signal`` after ``t0`` (see the module docstring); with
    ``absolute_band`` the band is that half-width (in the signal's unit, the same for every
    run) instead of 5 % of the response's size.

    Returns
    -------
    time : float or None
        Seconds after ``t0``; ``None`` when undetermined.
    reference : float or None
        The steady state ``s_inf`` it settles to (``None`` when undetermined).
    reason : str
        Why it is undetermined (``""`` when it is not).
    """
    t = np.asarray(t, dtype=float)
    s = np.asarray(signal, dtype=float)
    if len(t) < 2 or not np.all(np.isfinite(s)):
        return None, None, "no complete response recorded"
    T = float(t[-1])
    size = float(np.max(np.abs(s - s[0])))
    if size <= NO_RESPONSE:  # no response: it never left its band
        return 0.0, float(s[-1]), ""
    if T <= t0:
        return None, None, (f"the run ends at {T:g} s, before the manoeuvre ends at {t0:g} s: "
                            f"run at least {suggest_stop_time(T, t0):g} s")
    band = BAND * size if absolute_band is None else float(absolute_band)
    window = max(TAIL_MIN, TAIL_FRACTION * (T - t0))
    if T - t0 < window:
        return None, None, (f"only {T - t0:g} s recorded after the manoeuvre: run at least "
                            f"{suggest_stop_time(T, t0):g} s")
    ref = float(s[-1])
    tail = t >= T - window
    if np.any(np.abs(s[tail] - ref) > band):
        return None, None, f"still moving at the end of the run: run at least {suggest_stop_time(T, t0):g} s"
    delta = _remaining_drift(t[tail], s[tail], T - t0)
    times = [_last_exit(t, s, r, band, t0) for r in (ref, ref - delta, ref + delta)]
    dt = float(np.min(np.diff(t)))
    if any(x is None for x in times) or max(times) - min(times) > dt * (1.0 + 1e-9):
        return None, None, (f"still moving at the end of the run (steady state known only to "
                            f"+-{delta:.3g}): run at least {suggest_stop_time(T, t0):g} s")
    return times[0], ref, ""
