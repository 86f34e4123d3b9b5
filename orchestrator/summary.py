"""Key figures of a run, in the paper's units (computed from the recorded samples, so they can
be recomputed from ``result.csv``).

Definitions
-----------
peak_roll_deg, peak_pitch_deg
    Largest ``|roll|``, ``|pitch|``.
roll_settling_time_s
    Time from ``settle_from`` (the end of the manoeuvre, from the scenario) until roll stays
    within 5 % of its peak of its final value for the rest of the run (the usual definition:
    a leveling valve with a dead band may leave the body at a small angle); ``None`` if it is
    still outside the band at the end.
peak_side_to_side_pressure_difference_psi
    Largest ``|p_ml - p_mr|`` or ``|p_rl - p_rr|``.
peak_front_rear_pressure_difference_psi
    Largest ``|p_ml - p_rl|`` or ``|p_mr - p_rr|``.
peak_side_to_side_force_difference_lbf
    Largest ``|(F_ml + F_rl) - (F_mr + F_rr)|``: the drive axles' restoring force pair.
peak_deflection_in
    Largest ``|x|`` of the four drive-axle airsprings.
deflection_settling_time_s
    As the roll settling time, for the largest drive-axle deflection.
air_used_kg
    Air taken from the tank over the run (``m_tank_used`` at the end).
energy_residual_J
    Sum over steps of the mismatch between the work the truck and the pneumatics see at the
    connections (coupling-error estimate; 0 for the monolithic reference).
"""
from __future__ import annotations

import math

import numpy as np

from pneumaroll.layout import CORNERS
from pneumaroll.units import DEG, INCH, LBF, PSI

SETTLING_BAND = 0.05


def settling_time(t, signal, start, band=SETTLING_BAND):
    """Time after ``start`` until ``signal`` stays within ``band * max|signal|`` of its final
    value."""
    signal = np.asarray(signal)
    peak = np.max(np.abs(signal)) if len(signal) else 0.0
    if peak == 0.0:
        return 0.0
    outside = np.nonzero((np.abs(signal - signal[-1]) > band * peak) & (t >= start))[0]
    if len(outside) == 0:
        return 0.0
    last = outside[-1]
    if last == len(t) - 1:
        return None
    return float(t[last + 1] - start)


def key_figures(result, settle_from=0.0):
    """The summary numbers of a vehicle run (see the module docstring)."""
    t = result.time
    if "truck.roll" not in result:
        return {}
    def col(name):
        return result[name] if name in result else np.full(len(t), np.nan)
    roll, pitch = col("truck.roll"), col("truck.pitch")
    p = {c: col(f"pneumatics.p_{c}") for c in CORNERS}
    F = {c: col(f"pneumatics.F_{c}") for c in CORNERS}
    x = np.vstack([col(f"truck.x_{c}") for c in CORNERS])
    side = np.maximum(np.abs(p["ml"] - p["mr"]), np.abs(p["rl"] - p["rr"]))
    front_rear = np.maximum(np.abs(p["ml"] - p["rl"]), np.abs(p["mr"] - p["rr"]))
    force_pair = np.abs((F["ml"] + F["rl"]) - (F["mr"] + F["rr"]))
    x_max = np.max(np.abs(x), axis=0)
    used = col("pneumatics.m_tank_used")

    def peak(values, unit):
        v = np.nanmax(np.abs(values)) if len(values) and not np.all(np.isnan(values)) else math.nan
        return float(v / unit)

    return {
        "peak_roll_deg": peak(roll, DEG),
        "roll_settling_time_s": settling_time(t, roll, settle_from),
        "peak_pitch_deg": peak(pitch, DEG),
        "peak_side_to_side_pressure_difference_psi": peak(side, PSI),
        "peak_front_rear_pressure_difference_psi": peak(front_rear, PSI),
        "peak_side_to_side_force_difference_lbf": peak(force_pair, LBF),
        "peak_deflection_in": peak(x_max, INCH),
        "deflection_settling_time_s": settling_time(t, x_max, settle_from),
        "air_used_kg": float(used[-1]) if len(used) else math.nan,
        "energy_residual_J": float(result.metadata.get("energy_residual_J", 0.0)),
        "final_roll_deg": float(roll[-1] / DEG) if len(roll) else math.nan,
    }
