"""How quickly the drive-axle springs answer the load: the paper's "quicker dynamic response"
(its conclusion 4; Fig 17: "faster dynamic response to the load input ... higher bandwidth").

The load that compresses a spring is ``-a_y`` for the left springs and ``a_y`` for the right
ones (a right-hand turn, ``a_y < 0``, compresses the left side), so a spring that followed the
load without delay would be in phase with it.

deflection_lag_{ml,mr,rl,rr}_s
    For an oscillating load (``a_y`` changes sign: the S-turn), the lag of the fundamental of
    the deflection behind that of its load over the manoeuvre, ``-phase / (360 f)`` [s], at the
    load's frequency ``f`` (from its sign changes); negative: the spring leads the load.  For
    a one-signed load (cornering), the delay from the instant the load first reaches half its
    peak to the instant the deflection first reaches half of its peak during the manoeuvre.
deflection_settling_time_abs_s
    The deflection settling time (:mod:`.settling`) of the largest drive-axle deflection in a
    band of :data:`ABSOLUTE_BAND` (the same for every layout) instead of 5 % of each run's own
    peak.
"""
from __future__ import annotations

import numpy as np

from pneumaroll.layout import CORNERS
from pneumaroll.units import INCH

from . import settling

ABSOLUTE_BAND = 0.1 * INCH
"""Half-width of the absolute settling band of the deflections [m] (0.1 in)."""
LEFT = ("ml", "rl")


def _window(t, load):
    on = np.nonzero(np.abs(load) > 1e-12 * np.max(np.abs(load)))[0]
    return (on[0], on[-1]) if len(on) else (None, None)


def lags(result):
    """``{corner: lag [s]}`` of the four drive-axle deflections (module docstring); empty
    when there is no load."""
    if "input.a_y" not in result:
        return {}
    t = result.time
    a_y = np.asarray(result["input.a_y"])
    i0, i1 = _window(t, a_y)
    if i0 is None:
        return {}
    out = {}
    active = a_y[i0:i1 + 1]
    changes = int(np.sum(np.diff(np.sign(active[np.abs(active) > 0])) != 0))
    for c in CORNERS:
        x = np.asarray(result[f"truck.x_{c}"])
        load = -a_y if c in LEFT else a_y
        if changes:
            duration = t[i1] - t[i0]
            f = (changes + 1) / (2.0 * duration)
            sel = slice(max(i0 - 1, 0), i1 + 2)
            ts, w = t[sel], 2j * np.pi * f
            ratio = (np.trapezoid(x[sel] * np.exp(-w * ts), ts)
                     / np.trapezoid(load[sel] * np.exp(-w * ts), ts))
            out[c] = float(-np.angle(ratio) / (2 * np.pi * f))
        else:
            peak_load = load[np.argmax(np.abs(load))]
            t_load = t[np.argmax(load / peak_load >= 0.5)]
            during = slice(i0, i1 + 1)
            xd = x[during] - x[max(i0 - 1, 0)]  # from the value before the load starts
            peak = xd[np.argmax(np.abs(xd))]
            if peak == 0.0:
                continue
            out[c] = float(t[during][np.argmax(xd / peak >= 0.5)] - t_load)
    return out


def figures(result, settle_from, reasons):
    """The figures of the module docstring for a vehicle run."""
    found = lags(result)
    out = {}
    for c in CORNERS:
        out[f"deflection_lag_{c}_s"] = found.get(c)
        if c not in found:
            reasons[f"deflection_lag_{c}_s"] = "not applicable: no lateral load (a_y) or no deflection"
    if all(f"truck.x_{c}" in result for c in CORNERS):
        x_max = np.max(np.abs(np.vstack([result[f"truck.x_{c}"] for c in CORNERS])), axis=0)
        time, _, why = settling.settling(result.time, x_max, settle_from, ABSOLUTE_BAND)
        out["deflection_settling_time_abs_s"] = time
        if why:
            reasons["deflection_settling_time_abs_s"] = why
    return out
