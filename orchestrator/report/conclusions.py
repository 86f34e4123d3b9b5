"""The paper's five conclusions (docs/model.md section 8), evaluated from results, never assumed.

Each check compares an OE run with a balanced run of the same scenario and returns a verdict
(``"reproduced"``, ``"partly"``, ``"not reproduced"``) with the numbers that decided it.  A
check that needs a figure the runs leave undetermined (a settling time of a run too short to
show it, see :mod:`.settling`) is itself undetermined, and so is the verdict of its conclusion:
``"undetermined"``, with the reason in the evidence, never a guess.
"""
from __future__ import annotations

import numpy as np

from pneumaroll.constants import P_ATM
from pneumaroll.layout import CORNERS
from pneumaroll.units import PSI

STATEMENTS = {
    1: "Under roll, balanced airsprings reach higher pressure on the jounce side and lower on "
       "the rebound side than OE ones (except OE's sensed middle-left spring).",
    2: "Balanced keeps a larger side-to-side pressure difference and equal front/rear pressure per side.",
    3: "Balanced gives a larger restoring (side-to-side) force difference.",
    4: "Balanced has less suspension travel and quicker dynamic response.",
    5: "Balanced gives lower roll and pitch angles (and, in cornering, a shorter roll settling time).",
}


INFO = "info"
"""A check's outcome for a figure shown beside the judged ones but deciding nothing."""


def _verdict(checks):
    checks = [(ok, text) for ok, text in checks if ok is not INFO]
    if any(ok is None for ok, _ in checks):
        return "undetermined"
    passed = sum(ok for ok, _ in checks)
    if checks and passed == len(checks):
        return "reproduced"
    return "partly" if passed else "not reproduced"


def _lt(a, b):
    """``a < b``; ``None`` (undetermined) when either is ``None``."""
    if a is None or b is None:
        return None
    return a < b or (a == b == 0.0)


def _fmt(summary, key, unit=""):
    value = summary.get(key)
    if value is None:
        return f"undetermined ({summary.get('undetermined', {}).get(key, 'not computed')})"
    return f"{value:.3g}{unit}"


ROLLED = 0.5  # "during body roll": samples where |roll| is at least half its peak
LEFT = ("ml", "rl")


def _during_roll(result, corner, p_atm):
    """Gauge pressures [psig] of ``corner`` while its side is down (jounce) and while it is up
    (rebound), over the samples where the body is rolled (roll > 0 raises the left side)."""
    roll = result["truck.roll"]
    rolled = np.abs(roll) >= ROLLED * np.max(np.abs(roll))
    side_down = (roll < 0) if corner in LEFT else (roll > 0)
    p = (result[f"pneumatics.p_{corner}"] - p_atm) / PSI
    return p[rolled & side_down], p[rolled & ~side_down]


def conclusion_1(oe, bal):
    checks = []
    for c in CORNERS:
        if c == "ml":
            continue  # the paper's own exception: OE's sensed spring behaves like balanced
        j_b, r_b = _during_roll(bal, c, bal.metadata.get("p_atm", P_ATM))
        j_o, r_o = _during_roll(oe, c, oe.metadata.get("p_atm", P_ATM))
        if len(j_b) and len(j_o):
            checks.append((j_b.max() > j_o.max(),
                           f"jounce {c}: balanced max {j_b.max():.2f} psig vs OE {j_o.max():.2f} psig"))
        if len(r_b) and len(r_o):
            checks.append((r_b.min() < r_o.min(),
                           f"rebound {c}: balanced min {r_b.min():.2f} psig vs OE {r_o.min():.2f} psig"))
    return checks


def conclusion_2(so, sb):
    return [
        (sb["peak_side_to_side_pressure_difference_psi"] > so["peak_side_to_side_pressure_difference_psi"],
         f"side-to-side dp: balanced {sb['peak_side_to_side_pressure_difference_psi']:.2f} psi vs OE "
         f"{so['peak_side_to_side_pressure_difference_psi']:.2f} psi"),
        (sb["peak_front_rear_pressure_difference_psi"] < so["peak_front_rear_pressure_difference_psi"],
         f"front-rear dp: balanced {sb['peak_front_rear_pressure_difference_psi']:.3g} psi vs OE "
         f"{so['peak_front_rear_pressure_difference_psi']:.3g} psi"),
    ]


def conclusion_3(so, sb):
    return [(sb["peak_side_to_side_force_difference_lbf"] > so["peak_side_to_side_force_difference_lbf"],
             f"side-to-side force: balanced {sb['peak_side_to_side_force_difference_lbf']:.0f} lbf vs OE "
             f"{so['peak_side_to_side_force_difference_lbf']:.0f} lbf")]


def _side_lag(summary, side):
    values = [summary.get(f"deflection_lag_{c}_s") for c in side]
    return None if any(v is None for v in values) else max(values)


def conclusion_4(so, sb):
    """The paper's words: "less suspension travel and quicker dynamic response" (Fig 17:
    "faster dynamic response to the load input"): travel by the peak deflection, response by
    the lag of each side's slower spring behind its load (:mod:`.response_lag`).  The
    deflection settling times, in each run's own 5 % band and in the absolute 0.1 in band,
    are shown beside them; the paper speaks of no settling time of the deflections."""
    checks = [(sb["peak_deflection_in"] < so["peak_deflection_in"],
               f"peak deflection: balanced {sb['peak_deflection_in']:.3f} in vs OE {so['peak_deflection_in']:.3f} in")]
    for label, side in (("left", ("ml", "rl")), ("right", ("mr", "rr"))):
        lo, lb = _side_lag(so, side), _side_lag(sb, side)
        springs = ", ".join(f"{c} {_fmt(sb, f'deflection_lag_{c}_s', ' s')} vs "
                            f"{_fmt(so, f'deflection_lag_{c}_s', ' s')}" for c in side)
        checks.append((_lt(lb, lo), f"response lag behind the load, {label} side (slower spring): "
                                    f"balanced {lb if lb is None else round(lb, 3)} s vs OE "
                                    f"{lo if lo is None else round(lo, 3)} s ({springs})"))
    for key, band in (("deflection_settling_time_s", "5 % of each run's peak"),
                      ("deflection_settling_time_abs_s", "absolute 0.1 in")):
        if key in so or key in sb:
            checks.append((INFO, f"deflection settling ({band} band, not judged): balanced "
                                 f"{_fmt(sb, key, ' s')} vs OE {_fmt(so, key, ' s')}"))
    return checks


def conclusion_5(so, sb, scenario=None):
    """Peak roll and pitch; the roll settling time is judged in cornering only (the paper
    claims it for cornering, Fig 19a: "a shorter settling time"), shown for the others."""
    settling_check = (_lt(sb["roll_settling_time_s"], so["roll_settling_time_s"]),
                      f"roll settling: balanced {_fmt(sb, 'roll_settling_time_s', ' s')} vs OE {_fmt(so, 'roll_settling_time_s', ' s')}")
    if scenario not in (None, "cornering"):
        settling_check = (INFO, settling_check[1] + " (not judged: the paper claims it for cornering)")
    return [
        (_lt(sb["peak_roll_deg"], so["peak_roll_deg"]),
         f"peak roll: balanced {_fmt(sb, 'peak_roll_deg', ' deg')} vs OE {_fmt(so, 'peak_roll_deg', ' deg')}"),
        (_lt(sb["peak_pitch_deg"], so["peak_pitch_deg"]),
         f"peak pitch: balanced {_fmt(sb, 'peak_pitch_deg', ' deg')} vs OE {_fmt(so, 'peak_pitch_deg', ' deg')}"),
        settling_check,
    ]


_EVIDENCE = {True: "holds: ", False: "fails: ", None: "undetermined: ", INFO: "also: "}

CHECKS = {
    1: lambda oe, so, bal, sb, scenario: conclusion_1(oe, bal),  # reads the recorded pressures
    2: lambda oe, so, bal, sb, scenario: conclusion_2(so, sb),   # the others the key figures
    3: lambda oe, so, bal, sb, scenario: conclusion_3(so, sb),
    4: lambda oe, so, bal, sb, scenario: conclusion_4(so, sb),
    5: lambda oe, so, bal, sb, scenario: conclusion_5(so, sb, scenario),  # cornering only
}
"""The check of each conclusion, called as ``check(oe result, oe summary, balanced result,
balanced summary, scenario name)``; its numbers are those of :data:`STATEMENTS`."""


def evaluate(runs):
    """Verdicts for the five conclusions.

    Parameters
    ----------
    runs : dict
        ``{scenario_name: {"oe": (result, summary), "balanced": (result, summary)}}`` for the
        vehicle scenarios to judge (the paper used cornering and s-turn).

    Returns
    -------
    list of dict
        ``{"number", "statement", "verdict", "scenarios": {name: {"verdict", "evidence"}}}``.
    """
    out = []
    for number, check in CHECKS.items():
        per_scenario = {}
        all_checks = []
        for name, pair in runs.items():
            (oe, so), (bal, sb) = pair["oe"], pair["balanced"]
            checks = check(oe, so, bal, sb, name)
            checks = [(ok if ok is None or ok is INFO else bool(ok), text) for ok, text in checks]
            per_scenario[name] = {"verdict": _verdict(checks),
                                  "evidence": [_EVIDENCE[ok] + text for ok, text in checks]}
            all_checks += checks
        out.append({"number": number, "statement": STATEMENTS[number],
                    "verdict": _verdict(all_checks), "scenarios": per_scenario})
    return out
