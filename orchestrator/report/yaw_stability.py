"""The key figures of a steered run, from its yaw plane's signals (docs/model.md 10.7).

rearward_amplification
    The semitrailer's peak ``|a_y|`` over the tractor's (ISO 14791, SAE J2179; both at their
    CGs), of a run with a semitrailer.
understeer_gradient
    ``d delta / d a_y`` [deg/g] of a constant-radius run (the path driver of ``steady-circle``,
    ISO 14792: with the radius held, ``delta = L_eq / R + K a_y`` moves by ``K`` per ``a_y``),
    the slope of the front wheels' steer angle against the tractor's ``a_y`` fitted over
    :data:`LINEAR_RANGE_G`; ``None`` for a run whose path curvature changes.
yaw_rate_gain
    ``d r / d delta`` [1/s] of a constant-speed run whose steer sweeps the linear range
    (``ramp-steer``: a slow ramp of steer, so the yaw rate follows its steady state): the
    slope of the tractor's yaw rate against the front wheels' steer angle fitted over
    :data:`LINEAR_RANGE_G`, the steady-state yaw-rate gain ``u / (L_eq + K u^2)`` of the
    single-track model (docs/model.md 10.3); ``None`` for a run whose speed changes or whose
    steer does not sweep the range.
peak_articulation_deg
    Largest ``|articulation|`` (tractor yaw minus semitrailer yaw).
"""
from __future__ import annotations

import numpy as np

from pneumaroll.constants import G
from pneumaroll.units import DEG

LINEAR_RANGE_G = (0.05, 0.25)
"""The tractor's ``|a_y|`` [g] over which the understeer gradient is fitted: above the start of
the ramp, below where load transfer bends the axles' stiffnesses (docs/model.md 10.3)."""
CONSTANT_RADIUS = 0.01
"""Largest change of the path curvature over the fit, relative to it, of a constant-radius run."""
CONSTANT_SPEED = 0.01
"""Largest change of the speed over the fit, relative to it, of a constant-speed run."""
RAMPED = 0.9
"""Smallest share of the fit's samples over which the steer moves, of a ramp steer."""


def figures(result, reasons):
    """The steered run's figures (none for a run without a yaw plane)."""
    if "yaw.a_y_tractor" not in result:
        return {}
    tractor = np.asarray(result["yaw.a_y_tractor"])
    trailer = np.asarray(result["yaw.a_y_trailer"])
    out = {}
    peak_tractor, peak_trailer = float(np.max(np.abs(tractor))), float(np.max(np.abs(trailer)))
    if peak_trailer > 0.0 and peak_tractor > 0.0:
        out["rearward_amplification"] = peak_trailer / peak_tractor
    else:
        out["rearward_amplification"] = None
        reasons["rearward_amplification"] = ("not applicable: no semitrailer" if peak_trailer == 0
                                             else "the tractor never accelerated sideways")
    out["understeer_gradient"] = _understeer_gradient(result, tractor, reasons)
    out["yaw_rate_gain"] = _yaw_rate_gain(result, tractor, reasons)
    out["peak_articulation_deg"] = float(np.max(np.abs(result["yaw.articulation"])) / DEG)
    return out


def _linear_window(a_g):
    """The samples of the fit: ``|a_y|`` [g] in :data:`LINEAR_RANGE_G` after it last
    crossed into it (the start-up transient of the steer may pass it before the ramp does),
    and the samples a fit's applicability is judged on."""
    below = np.flatnonzero(a_g < LINEAR_RANGE_G[0])
    window = (a_g >= LINEAR_RANGE_G[0]) & (a_g <= LINEAR_RANGE_G[1])
    window[:below[-1] + 1 if len(below) else 0] = False
    judged = window if window.sum() >= 3 else a_g >= LINEAR_RANGE_G[0]
    return window, judged


def _sweeps(a_g, window, name, reasons):
    """Whether the window sweeps at least half of :data:`LINEAR_RANGE_G` (else the reason)."""
    if window.sum() < 3 or np.ptp(a_g[window]) < 0.5 * (LINEAR_RANGE_G[1] - LINEAR_RANGE_G[0]):
        reasons[name] = (f"the tractor's |a_y| does not sweep "
                         f"{LINEAR_RANGE_G[0]:g}-{LINEAR_RANGE_G[1]:g} g")
        return False
    return True


def _understeer_gradient(result, a_y, reasons):
    steer = np.asarray(result["input.steer"])
    curvature = np.asarray(result["yaw.yaw_rate_tractor"]) / np.asarray(result["input.speed"])
    a_g = np.abs(a_y) / G
    window, judged = _linear_window(a_g)
    if judged.any() and _radius_changes(curvature[judged]):
        reasons["understeer_gradient"] = ("not applicable: the path radius is not held (a "
                                          "constant-radius run measures it: steady-circle)")
        return None
    if not _sweeps(a_g, window, "understeer_gradient", reasons):
        return None
    slope = np.polyfit(a_y[window] / G, steer[window], 1)[0]
    return float(slope / DEG)


def _yaw_rate_gain(result, a_y, reasons):
    speed = np.asarray(result["input.speed"])
    a_g = np.abs(a_y) / G
    window, judged = _linear_window(a_g)
    if judged.any() and np.ptp(speed[judged]) > CONSTANT_SPEED * np.max(speed[judged]):
        reasons["yaw_rate_gain"] = ("not applicable: the speed is not held (a constant-speed "
                                    "run with a slow steer ramp measures it: ramp-steer)")
        return None
    if not _sweeps(a_g, window, "yaw_rate_gain", reasons):
        return None
    steer = np.asarray(result["input.steer"])[window]
    if np.mean(np.diff(steer) != 0.0) < RAMPED:
        reasons["yaw_rate_gain"] = ("not applicable: the steer is not ramped through the linear "
                                    "range (a step: the yaw rate catches up with a held steer)")
        return None
    return float(np.polyfit(steer, np.asarray(result["yaw.yaw_rate_tractor"])[window], 1)[0])


def _radius_changes(curvature):
    return np.ptp(curvature) > CONSTANT_RADIUS * np.max(np.abs(curvature))
