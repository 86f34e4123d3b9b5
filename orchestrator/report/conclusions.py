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
    4: "Balanced has less suspension travel and responds faster.",
    5: "Balanced gives lower roll and pitch angles, peak and settling.",
}


def _verdict(checks):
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


def conclusion_4(so, sb):
    return [
        (sb["peak_deflection_in"] < so["peak_deflection_in"],
         f"peak deflection: balanced {sb['peak_deflection_in']:.3f} in vs OE {so['peak_deflection_in']:.3f} in"),
        (_lt(sb["deflection_settling_time_s"], so["deflection_settling_time_s"]),
         f"deflection settling: balanced {_fmt(sb, 'deflection_settling_time_s', ' s')} vs OE "
         f"{_fmt(so, 'deflection_settling_time_s', ' s')}"),
    ]


def conclusion_5(so, sb):
    return [
        (_lt(sb["peak_roll_deg"], so["peak_roll_deg"]),
         f"peak roll: balanced {_fmt(sb, 'peak_roll_deg', ' deg')} vs OE {_fmt(so, 'peak_roll_deg', ' deg')}"),
        (_lt(sb["peak_pitch_deg"], so["peak_pitch_deg"]),
         f"peak pitch: balanced {_fmt(sb, 'peak_pitch_deg', ' deg')} vs OE {_fmt(so, 'peak_pitch_deg', ' deg')}"),
        (_lt(sb["roll_settling_time_s"], so["roll_settling_time_s"]),
         f"roll settling: balanced {_fmt(sb, 'roll_settling_time_s', ' s')} vs OE {_fmt(so, 'roll_settling_time_s', ' s')}"),
    ]


_EVIDENCE = {True: "holds: ", False: "fails: ", None: "undetermined: "}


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
    for number in range(1, 6):
        per_scenario = {}
        all_checks = []
        for name, pair in runs.items():
            (oe, so), (bal, sb) = pair["oe"], pair["balanced"]
            checks = conclusion_1(oe, bal) if number == 1 else globals()[f"conclusion_{number}"](so, sb)
            checks = [(None if ok is None else bool(ok), text) for ok, text in checks]
            per_scenario[name] = {"verdict": _verdict(checks),
                                  "evidence": [_EVIDENCE[ok] + text for ok, text in checks]}
            all_checks += checks
        out.append({"number": number, "statement": STATEMENTS[number],
                    "verdict": _verdict(all_checks), "scenarios": per_scenario})
    return out
