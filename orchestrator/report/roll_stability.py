"""Roll-stability key figures in the heavy-vehicle industry's measures (docs/model.md 4.2, 6).

peak_ltr
    Largest ``|LTR|`` of the vehicle (``truck.ltr``: right minus left tire load over their sum;
    1 means every high-side wheel is off the ground).
first_lift_off_g
    ``|a_y|`` [g] at the first sample where a tire carries no load; reported when a wheel
    left the ground or the scenario looks for a rollover (``stop_at_rollover``).
rollover_threshold_g
    ``|a_y|`` [g] at the first sample with ``|LTR| = 1`` of the vehicle: the static rollover
    threshold when ``a_y`` grows slowly (the ``rollover-threshold`` scenario, the dynamic
    equivalent of an SAE J2180 / ISO 16333 tilt table).
tilt_angle_deg
    The tilt table's platform angle [deg] at ``|LTR| = 1`` (a ``tilt`` scenario, SAE J2180 /
    ISO 16333), ``atan`` of ``rollover_threshold_g``: J2180's static rollover threshold is
    the tangent of this angle.
steady_roll_deg, roll_gradient_deg_per_g
    Roll while ``a_y`` is held constant over the last part of the run (the
    ``sustained-turn`` scenario, after ISO 14792) and that roll per g of ``a_y`` (positive:
    the body rolls out of the turn); ``None`` while the roll still moves by more than
    :data:`STEADY_TOLERANCE` of itself over the last :data:`STEADY_WINDOW` seconds.
final_stop_penetration_in
    Largest penetration of a drive-axle airspring past its jounce or rebound stroke, into its
    end stop, at the end of a run with ``a_y`` held (0 inside the stroke).
semitrailer_peak_ltr, semitrailer_first_lift_off_g, semitrailer_rollover_threshold_g
    The same of the semitrailer's roll plane (``semitrailer.ltr``, its tires), against its own
    lateral acceleration ``input.a_y_trailer`` (a run whose vehicle's semitrailer has a roll
    plane, docs/model.md 11.6); the tractor's keep their names.
first_lift_off_at, first_rollover_unit
    Which unit and axle lifts a wheel first (``"semitrailer axle 2"``, ``"tractor rear
    axle"``; units in the order of the vehicle where two lift at the same sample) and which
    unit reaches ``|LTR| = 1`` first; a run with a semitrailer roll plane only.
"""
from __future__ import annotations

import numpy as np

from pneumaroll.constants import G
from pneumaroll.interface import TRAILER_CORNERS
from pneumaroll.layout import CORNERS
from pneumaroll.truck import ALL_CORNERS
from pneumaroll.units import DEG, INCH

STEADY_WINDOW = 10.0
"""Seconds at the end of a run over which a_y must be constant and roll steady [s]."""
STEADY_TOLERANCE = 0.01
"""Largest change of the roll over :data:`STEADY_WINDOW`, relative to the roll, still steady."""


def figures(result, reasons):
    """The roll-stability figures of a vehicle run; the reason of any ``None`` goes into
    ``reasons``."""
    t = result.time
    out = {}
    if "truck.ltr" not in result or not len(t):
        return out
    ltr = np.asarray(result["truck.ltr"])
    a_g = np.abs(np.asarray(result["input.a_y"])) / G if "input.a_y" in result else None
    out["peak_ltr"] = float(np.nanmax(np.abs(ltr)))
    loads = [result[f"truck.F_tire_{c}"] for c in ALL_CORNERS if f"truck.F_tire_{c}" in result]
    lifted = np.any(np.vstack(loads) <= 0.0, axis=0) if loads else np.zeros(len(t), bool)
    rollover = bool(result.metadata.get("stop_at_rollover"))
    if a_g is not None and (rollover or lifted.any()):
        if lifted.any():
            out["first_lift_off_g"] = float(a_g[np.argmax(lifted)])
        else:
            out["first_lift_off_g"] = None
            reasons["first_lift_off_g"] = "no wheel left the ground"
        over = np.abs(ltr) >= 1.0
        if over.any():
            out["rollover_threshold_g"] = float(a_g[np.argmax(over)])
        else:
            out["rollover_threshold_g"] = None
            reasons["rollover_threshold_g"] = (f"the vehicle did not roll over (peak |LTR| = "
                                               f"{out['peak_ltr']:.3g}, at most {np.max(a_g):.3g} g)")
        if result.metadata.get("tilt_table"):
            out["tilt_angle_deg"] = _tilt_angle(out["rollover_threshold_g"], reasons)
    out.update(_steady_state(result, reasons))
    if "semitrailer.ltr" in result:
        out.update(_semitrailer(result, reasons, rollover or lifted.any()))
    return out


UNIT_AXLES = (
    # (unit, column prefix, its axles by the corners of their tires)
    ("tractor", "truck", (("front axle", ("fl", "fr")), ("middle axle", ("ml", "mr")),
                          ("rear axle", ("rl", "rr")))),
    ("semitrailer", "semitrailer", (("axle 1", TRAILER_CORNERS[0:2]),
                                    ("axle 2", TRAILER_CORNERS[2:4]))),
)
"""The units of a combination in the vehicle's order, each with its axles' tires."""


def _first(mask):
    """The index of the first true sample, or None."""
    return int(np.argmax(mask)) if mask.any() else None


def _semitrailer(result, reasons, thresholds):
    """The semitrailer's figures (its own a_y) and which unit and axle goes first."""
    ltr = np.asarray(result["semitrailer.ltr"])
    out = {"semitrailer_peak_ltr": float(np.nanmax(np.abs(ltr)))}
    lift = {}  # (unit, axle) -> its first sample with a tire off the ground
    for unit, prefix, axles in UNIT_AXLES:
        for axle, corners in axles:
            loads = np.vstack([result[f"{prefix}.F_tire_{c}"] for c in corners])
            first = _first(np.any(loads <= 0.0, axis=0))
            if first is not None:
                lift[(unit, axle)] = first
    if not thresholds or "input.a_y_trailer" not in result:
        return out
    a_g = np.abs(np.asarray(result["input.a_y_trailer"])) / G
    own = min((i for (unit, _), i in lift.items() if unit == "semitrailer"), default=None)
    out["semitrailer_first_lift_off_g"] = None if own is None else float(a_g[own])
    if own is None:
        reasons["semitrailer_first_lift_off_g"] = "no wheel of the semitrailer left the ground"
    over = _first(np.abs(ltr) >= 1.0)
    out["semitrailer_rollover_threshold_g"] = None if over is None else float(a_g[over])
    if over is None:
        reasons["semitrailer_rollover_threshold_g"] = (
            f"the semitrailer did not roll over (peak |LTR| = {out['semitrailer_peak_ltr']:.3g}, "
            f"at most {np.max(a_g):.3g} g)")
    order = [(unit, axle) for unit, _, axles in UNIT_AXLES for axle, _ in axles]
    first = min(lift, key=lambda k: (lift[k], order.index(k)), default=None)
    out["first_lift_off_at"] = None if first is None else " ".join(first)
    if first is None:
        reasons["first_lift_off_at"] = "no wheel left the ground"
    rolled = {unit: _first(np.abs(np.asarray(result[f"{prefix}.ltr"])) >= 1.0)
              for unit, prefix, _ in UNIT_AXLES}
    rolled = {unit: i for unit, i in rolled.items() if i is not None}
    out["first_rollover_unit"] = min(rolled, key=rolled.get) if rolled else None
    if not rolled:
        reasons["first_rollover_unit"] = "no unit rolled over"
    return out


def _tilt_angle(threshold_g, reasons):
    """The platform angle [deg] whose tangent is ``threshold_g`` (the tilt table's a_y is
    ``g tan`` of its angle, so this is the angle it had), or None with the reason."""
    if threshold_g is None:
        reasons["tilt_angle_deg"] = reasons["rollover_threshold_g"]
        return None
    return float(np.arctan(threshold_g) / DEG)


def _steady_state(result, reasons):
    t = result.time
    if "input.a_y" not in result or t[-1] - t[0] < 2 * STEADY_WINDOW:
        return {}
    a_y = np.asarray(result["input.a_y"])
    tail = t >= t[-1] - STEADY_WINDOW
    held = a_y[tail]
    if not (abs(held[-1]) > 0.0 and np.ptp(held) <= 1e-9 * abs(held[-1])):
        return {}
    out = {}
    roll = np.asarray(result["truck.roll"])[tail]
    moved = float(np.ptp(roll))
    if moved <= STEADY_TOLERANCE * abs(roll[-1]):
        out["steady_roll_deg"] = float(roll[-1] / DEG)
        out["roll_gradient_deg_per_g"] = float(roll[-1] / DEG / (held[-1] / G))
    else:
        why = (f"roll still moves by {moved / DEG:.3g} deg over the last {STEADY_WINDOW:g} s "
               f"with a_y held: run longer")
        out["steady_roll_deg"] = out["roll_gradient_deg_per_g"] = None
        reasons["steady_roll_deg"] = reasons["roll_gradient_deg_per_g"] = why
    strokes = result.metadata.get("parameters", {}).get("pneumatics", {})
    jounce, rebound = strokes.get("stroke_jounce"), strokes.get("stroke_rebound")
    if jounce is not None and rebound is not None:
        x_end = [float(result[f"truck.x_{c}"][-1]) for c in CORNERS if f"truck.x_{c}" in result]
        beyond = max([0.0] + [max(x - jounce, -rebound - x) for x in x_end])
        out["final_stop_penetration_in"] = beyond / INCH
    return out


COMPARED = (("rollover_threshold_g", "rollover threshold"), ("first_lift_off_g", "first lift-off"),
            ("peak_ltr", "peak LTR (magnitude)"), ("roll_gradient_deg_per_g", "roll gradient [deg/g]"),
            # a semitrailer's roll plane, against its own a_y
            ("semitrailer_rollover_threshold_g", "semitrailer rollover threshold"),
            ("semitrailer_first_lift_off_g", "semitrailer first lift-off"),
            # a steered run's (report/yaw_stability.py)
            ("rearward_amplification", "rearward amplification"),
            ("understeer_gradient", "understeer gradient [deg/g]"),
            ("peak_articulation_deg", "peak articulation [deg]"))
"""The figures ``compare`` sets side by side, layout against layout."""


def comparison_lines(summaries):
    """Markdown lines of ``compare``'s report: for each scenario with both layouts, balanced
    against OE on each figure of :data:`COMPARED` both runs determined."""
    lines = []
    for scenario, by_layout in summaries.items():
        oe, bal = by_layout.get("oe"), by_layout.get("balanced")
        if oe is None or bal is None:
            continue
        for key, label in COMPARED:
            a, b = oe.get(key), bal.get(key)
            if a is None or b is None:
                continue
            diff = b - a
            rel = f" ({diff / a * 100:+.1f} %)" if a else ""
            lines.append(f"- {scenario}, {label}: OE {a:.4g}, balanced {b:.4g}: balanced - OE = "
                         f"{diff:+.4g}{rel}")
    if not lines:
        return []
    return ["## Roll stability", "",
            "Load transfer ratio LTR = (F_right - F_left) / (F_right + F_left) of the tire loads; "
            "thresholds in g of lateral acceleration (docs/model.md 4.2, 6).", ""] + lines + [""]
