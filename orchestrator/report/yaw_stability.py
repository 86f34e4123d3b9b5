"""The key figures of a steered run, from its yaw plane's signals (docs/model.md 10.7).

rearward_amplification
    The semitrailer's peak ``|a_y|`` over the tractor's (ISO 14791, SAE J2179; both at their
    CGs), of a run with a semitrailer.
understeer_gradient
    ``d delta / d a_y`` [deg/g] of a constant-radius run (the path driver of ``steady-circle``,
    ISO 14792: with the radius held, ``delta = L_eq / R + K a_y`` moves by ``K`` per ``a_y``),
    the slope of the front wheels' steer angle against the tractor's ``a_y`` fitted over
    :data:`LINEAR_RANGE_G`; ``None`` for a run whose path curvature changes.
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
    out["peak_articulation_deg"] = float(np.max(np.abs(result["yaw.articulation"])) / DEG)
    return out


def _understeer_gradient(result, a_y, reasons):
    steer = np.asarray(result["input.steer"])
    curvature = np.asarray(result["yaw.yaw_rate_tractor"]) / np.asarray(result["input.speed"])
    a_g = np.abs(a_y) / G
    # The fit starts where a_y last crossed into the range (the start-up transient of the
    # steer may pass it before the ramp does).
    below = np.flatnonzero(a_g < LINEAR_RANGE_G[0])
    window = (a_g >= LINEAR_RANGE_G[0]) & (a_g <= LINEAR_RANGE_G[1])
    window[:below[-1] + 1 if len(below) else 0] = False
    judged = window if window.sum() >= 3 else a_g >= LINEAR_RANGE_G[0]
    if judged.any() and _radius_changes(curvature[judged]):
        reasons["understeer_gradient"] = ("not applicable: the path radius is not held (a "
                                          "constant-radius run measures it: steady-circle)")
        return None
    if window.sum() < 3 or np.ptp(a_g[window]) < 0.5 * (LINEAR_RANGE_G[1] - LINEAR_RANGE_G[0]):
        reasons["understeer_gradient"] = (f"the tractor's |a_y| does not sweep "
                                          f"{LINEAR_RANGE_G[0]:g}-{LINEAR_RANGE_G[1]:g} g")
        return None
    slope = np.polyfit(a_y[window] / G, steer[window], 1)[0]
    return float(slope / DEG)


def _radius_changes(curvature):
    return np.ptp(curvature) > CONSTANT_RADIUS * np.max(np.abs(curvature))
