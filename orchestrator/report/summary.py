"""Key figures of a run, in the paper's units (computed from the recorded samples, so they can
be recomputed from ``result.csv``).

Definitions
-----------
peak_roll_deg, peak_pitch_deg
    Largest ``|roll|``, ``|pitch|``.
roll_settling_time_s
    Time after ``settle_from`` (the end of the manoeuvre, from the scenario) from which roll
    stays within 5 % of its peak of its steady state after the manoeuvre, with that steady
    state judged from the run (:mod:`.settling`); ``None`` with the reason when the run does
    not show it, or when the body is held fixed (not applicable).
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
    Air taken from the tank for the manoeuvre (``m_tank_used`` at the end); ``None`` when the
    valves are still drawing air over the last part of the run (the tail window of
    :mod:`.settling`).
air_per_100km_kg
    Air taken from the tank per 100 km driven [kg] on a run over a road at a speed (the
    scenario's ``road.speed``): the tank's air drawn from ``settle_from`` to the end over the
    distance driven meanwhile, times 100 km (so a ride scenario's lead-in is left out; from
    t = 0 and with the valves at rest at the end it is ``air_used_kg`` x 100 km / distance).
    A rate, so it is given while the valves still draw; ``None`` without a road speed.
energy_residual_J
    Sum over steps of the mismatch between the work the truck and the pneumatics see at the
    connections (coupling-error estimate; 0 for the monolithic reference).
final_roll_deg
    The roll angle the body settles to after the manoeuvre (the reference of the roll settling
    time); ``None`` when that is undetermined.

The roll-stability figures (``peak_ltr``, ``first_lift_off_g``, ``rollover_threshold_g``, ``tilt_angle_deg``,
``steady_roll_deg``, ``roll_gradient_deg_per_g``, ``final_stop_penetration_in``) are defined
in :mod:`.roll_stability`; a steered run's (``rearward_amplification``,
``understeer_gradient``, ``yaw_rate_gain``, ``peak_articulation_deg``) in :mod:`.yaw_stability`; the end-stop contact (``time_in_stop_s``, ``peak_stop_force_lbf``)
in :mod:`.stop_contact`; the deflections' response lags (``deflection_lag_*_s``) and their
settling in an absolute band (``deflection_settling_time_abs_s``) in :mod:`.response_lag`; the
ride figures (``ride_aw_vertical``, ``ride_vdv_vertical``, ``dlc_max``, suspension travel,
pitch and roll RMS), taken from ``settle_from`` on, in :mod:`.ride`; the EU 96/53 check of a
drop test (``eu_natural_frequency_hz``, ``eu_damping_ratio``, ``eu_road_friendly``) in
:mod:`.road_friendliness`.

A figure that is ``None`` has its reason in the second value :func:`evaluate` returns (and in
``summary.json`` under ``undetermined``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np

from pneumaroll.interface import ALL_CORNERS
from pneumaroll.layout import CORNERS
from pneumaroll.units import DEG, INCH, LBF, PSI

from ..inputs.quantities import quantity
from . import (response_lag, ride, road_friendliness, roll_stability, settling, stop_contact,
               yaw_stability)



@dataclass(frozen=True)
class KeyFigure:
    """One key figure and how each report shows it."""

    name: str
    """Its key in ``summary.json`` (SI or paper unit in the suffix)."""
    table: Optional[str]
    """Row label of the comparison table (``key_figures.md``); None: not in the table."""
    fmt: str = ".4g"
    """Format of its value in the table."""
    words: Optional[str] = None
    """Axis words of a sweep figure (None: the name with spaces)."""
    unit: str = ""
    """Display unit of the sweep figure's axis."""
    printed: bool = True
    """Printed by ``pneumaroll run``."""


KEY_FIGURES = (
    KeyFigure("peak_roll_deg", "peak roll [deg]", ".3f", "peak roll angle", "deg"),
    KeyFigure("roll_settling_time_s", "roll settling [s]", ".2f",
              "roll settling time after the manoeuvre", "s"),
    KeyFigure("peak_pitch_deg", "peak pitch [deg]", ".4f", "peak pitch angle", "deg"),
    KeyFigure("peak_side_to_side_pressure_difference_psi", "peak side-to-side dp [psi]", ".2f"),
    KeyFigure("peak_front_rear_pressure_difference_psi", "peak front-rear dp [psi]", ".3f"),
    KeyFigure("peak_side_to_side_force_difference_lbf", "peak side-to-side force [lbf]", ".0f"),
    KeyFigure("peak_deflection_in", "peak deflection [in]", ".3f", "peak suspension deflection",
              "in"),
    KeyFigure("deflection_settling_time_s", "deflection settling [s]", ".2f"),
    KeyFigure("air_used_kg", "air used [kg]", ".4f", "air used from the tank", "kg"),
    KeyFigure("air_per_100km_kg", "air per 100 km [kg]", ".3f",
              "air used from the tank per 100 km driven", "kg"),
    KeyFigure("energy_residual_J", "energy residual [J]", ".3g"),
    KeyFigure("final_roll_deg", None, words="roll angle at the end of the run", unit="deg"),
    # roll stability (report/roll_stability.py); the thresholds only where a wheel lifted or
    # the scenario looks for a rollover, the steady state only where a_y is held at the end
    KeyFigure("peak_ltr", "peak LTR (magnitude)", ".3f", "peak load transfer ratio |LTR|"),
    KeyFigure("first_lift_off_g", "first lift-off [g]", ".4f",
              "lateral acceleration at the first wheel lift-off", "g"),
    KeyFigure("rollover_threshold_g", "rollover threshold [g]", ".4f",
              "static rollover threshold", "g"),
    KeyFigure("tilt_angle_deg", "tilt angle at rollover [deg]", ".3f",
              "tilt table angle at rollover", "deg"),
    KeyFigure("steady_roll_deg", "steady roll [deg]", ".3f", "steady-state roll angle", "deg"),
    KeyFigure("roll_gradient_deg_per_g", "roll gradient [deg/g]", ".2f", "roll gradient",
              "deg/g"),
    KeyFigure("final_stop_penetration_in", None, words="end-stop penetration at the end",
              unit="in"),
    # a semitrailer's roll plane (report/roll_stability.py), against its own a_y
    KeyFigure("semitrailer_peak_ltr", "semitrailer peak LTR", ".3f",
              "semitrailer peak load transfer ratio |LTR|"),
    KeyFigure("semitrailer_first_lift_off_g", "semitrailer first lift-off [g]", ".4f",
              "semitrailer lateral acceleration at its first wheel lift-off", "g"),
    KeyFigure("semitrailer_rollover_threshold_g", "semitrailer rollover threshold [g]", ".4f",
              "semitrailer rollover threshold", "g"),
    KeyFigure("first_lift_off_at", None, words="unit and axle lifting a wheel first"),
    KeyFigure("first_rollover_unit", None, words="unit rolling over first"),
    # a steered run's yaw plane (report/yaw_stability.py)
    KeyFigure("rearward_amplification", "rearward amplification", ".3f",
              "rearward amplification (semitrailer over tractor peak a_y)"),
    KeyFigure("understeer_gradient", "understeer gradient [deg/g]", ".3f",
              "understeer gradient", "deg/g"),
    KeyFigure("yaw_rate_gain", "yaw-rate gain [1/s]", ".4f",
              "steady-state yaw-rate gain (yaw rate per steer angle)", "1/s"),
    KeyFigure("peak_articulation_deg", "peak articulation [deg]", ".3f",
              "peak articulation angle", "deg"),
    # end-stop contact (report/stop_contact.py): where a result leans on the assumed stops
    KeyFigure("time_in_stop_s", "time in end stops [s]", ".2f",
              "time with a drive-axle spring in its end stop", "s"),
    KeyFigure("peak_stop_force_lbf", "peak end-stop force [lbf]", ".0f", "peak end-stop force",
              "lbf"),
    # the deflections' response to the load (report/response_lag.py)
    *(KeyFigure(f"deflection_lag_{c}_s", None, words=f"response lag of x_{c} behind the load",
                unit="s", printed=False) for c in CORNERS),
    KeyFigure("deflection_settling_time_abs_s", None,
              words="deflection settling time in a 0.1 in band", unit="s"),
    # ride over a road (report/ride.py): ISO 2631-1 at the driver's seat, tire loads, travel
    KeyFigure("ride_aw_vertical", "ride a_w vertical [m/s2]", ".3f",
              "ISO 2631-1 weighted RMS vertical acceleration at the seat", "m/s2"),
    KeyFigure("ride_vdv_vertical", "ride VDV vertical [m/s1.75]", ".3f",
              "ISO 2631-1 vibration dose value at the seat", "m/s1.75"),
    KeyFigure("ride_aw_lateral", "ride a_w lateral [m/s2]", ".3f", "ISO 2631-1 weighted RMS "
              "lateral acceleration at the seat", "m/s2"),
    *(KeyFigure(f"dlc_{c}", None, words=f"dynamic load coefficient of tire {c}",
                printed=False) for c in ALL_CORNERS),
    KeyFigure("dlc_max", "dynamic load coefficient (largest)", ".3f",
              "largest dynamic load coefficient"),
    KeyFigure("suspension_travel_rms_in", "RMS suspension travel [in]", ".3f",
              "largest RMS suspension travel", "in"),
    KeyFigure("suspension_travel_peak_in", "peak suspension travel [in]", ".3f",
              "peak suspension travel", "in"),
    KeyFigure("pitch_rms_deg", "RMS pitch [deg]", ".3f", "RMS pitch angle", "deg"),
    KeyFigure("roll_rms_deg", "RMS roll [deg]", ".3f", "RMS roll angle", "deg"),
    # the EU 96/53 air-suspension equivalence (report/road_friendliness.py), from a drop test
    KeyFigure("eu_natural_frequency_hz", "EU 96/53 sprung-mass frequency [Hz]", ".3f",
              "sprung-mass frequency over the drive axles (EU 96/53)", "Hz"),
    KeyFigure("eu_damping_ratio", "EU 96/53 damping ratio", ".3f",
              "sprung-mass damping ratio over the drive axles (EU 96/53)"),
    KeyFigure("eu_road_friendly", "EU 96/53 road-friendly", "", "EU 96/53 air-suspension "
              "equivalence met"),
)
"""Every key figure, in the order of ``summary.json`` (:func:`key_figures` makes them; a test
ties the two): the one list the comparison table, the run's printout, the sweep's figures and
a sweep spec's ``figures`` read."""

KEY_FIGURE_NAMES = tuple(f.name for f in KEY_FIGURES)

PER_DISTANCE = 100e3
"""The distance air use is given per [m]: 100 km."""
AIR_STILL_DRAWN = 1e-3
"""Air use is undetermined when the tank gave more than this fraction of it over the tail."""


def _body_fixed(result):
    return bool(result.metadata.get("parameters", {}).get("truck", {}).get("body_fixed", False))


def key_figures(result, settle_from=0.0):
    """The summary numbers of a vehicle run (see the module docstring)."""
    return evaluate(result, settle_from)[0]


def evaluate(result, settle_from=0.0):
    """The key figures of a vehicle run and why any of them is ``None``.

    Returns
    -------
    figures : dict
        Name -> value (``None`` when undetermined or not applicable).
    undetermined : dict
        Name -> one-line reason, for every figure that is ``None``.
    """
    t = result.time
    if "truck.roll" not in result:
        return {}, {}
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

    reasons = {}
    roll_settle, roll_ref, why = settling.settling(t, roll, settle_from)
    if why:
        reasons["roll_settling_time_s"] = why
    x_settle, _, why = settling.settling(t, x_max, settle_from)
    if why:
        reasons["deflection_settling_time_s"] = why
    figures = {
        "peak_roll_deg": peak(roll, DEG),
        "roll_settling_time_s": roll_settle,
        "peak_pitch_deg": peak(pitch, DEG),
        "peak_side_to_side_pressure_difference_psi": peak(side, PSI),
        "peak_front_rear_pressure_difference_psi": peak(front_rear, PSI),
        "peak_side_to_side_force_difference_lbf": peak(force_pair, LBF),
        "peak_deflection_in": peak(x_max, INCH),
        "deflection_settling_time_s": x_settle,
        "air_used_kg": _air_used(t, used, settle_from, reasons),
        "air_per_100km_kg": _air_per_100km(result, t, used, settle_from, reasons),
        "energy_residual_J": float(result.metadata.get("energy_residual_J", 0.0)),
        "final_roll_deg": None if roll_ref is None else float(roll_ref / DEG),
    }
    if roll_ref is None:
        reasons["final_roll_deg"] = reasons["roll_settling_time_s"]
    figures.update(roll_stability.figures(result, reasons))
    figures.update(yaw_stability.figures(result, reasons))
    figures.update(stop_contact.figures(result))
    figures.update(response_lag.figures(result, settle_from, reasons))
    figures.update(ride.figures(result, settle_from, reasons))
    figures.update(road_friendliness.figures(result, settle_from, reasons))
    if _body_fixed(result):
        for name in ("peak_roll_deg", "roll_settling_time_s", "peak_pitch_deg", "final_roll_deg"):
            figures[name] = None
            reasons[name] = "not applicable: the body is held fixed (truck.body_fixed)"
    return figures, reasons


def _air_used(t, used, settle_from, reasons):
    """Air taken from the tank, or ``None`` (reason in ``reasons``) while the valves still draw."""
    if not len(used) or not np.all(np.isfinite(used)):
        return math.nan
    total = float(used[-1])
    T = float(t[-1])
    window = max(settling.TAIL_MIN, settling.TAIL_FRACTION * (T - settle_from))
    if T - settle_from < window:
        ends = (f"at {T:g} s, before the manoeuvre ends at {settle_from:g} s" if T <= settle_from
                else f"{T - settle_from:g} s after the manoeuvre")
        reasons["air_used_kg"] = (f"the run ends {ends}: run at least "
                                  f"{settling.suggest_stop_time(T, settle_from):g} s")
        return None
    recent = total - float(np.interp(T - window, t, used))
    if recent > AIR_STILL_DRAWN * max(total, 1e-12):
        reasons["air_used_kg"] = (f"the valves still draw air at the end of the run "
                                  f"({recent:.3g} kg in the last {window:g} s): run at least "
                                  f"{settling.suggest_stop_time(T, settle_from):g} s")
        return None
    return total


def road_speed(result):
    """The speed [m/s] a run drove its road at (its scenario's ``road.speed``), or None."""
    speed = (result.metadata.get("road") or {}).get("speed")
    if speed is None:
        return None
    return float(quantity(speed, "road.speed", "m/s"))


def _air_per_100km(result, t, used, settle_from, reasons):
    """Tank air per 100 km driven from ``settle_from`` on, or ``None`` (reason in ``reasons``)."""
    speed = road_speed(result)
    if speed is None:
        reasons["air_per_100km_kg"] = ("not applicable: the scenario drives no road at a speed "
                                       "(road.speed)")
        return None
    if not len(used) or not np.all(np.isfinite(used)):
        reasons["air_per_100km_kg"] = "the run has no tank air (pneumatics.m_tank_used)"
        return None
    T = float(t[-1])
    if T <= settle_from:
        reasons["air_per_100km_kg"] = (f"the run ends at {T:g} s, before the measures start at "
                                       f"{settle_from:g} s")
        return None
    drawn = float(used[-1]) - float(np.interp(settle_from, t, used))
    return drawn * PER_DISTANCE / (speed * (T - settle_from))
