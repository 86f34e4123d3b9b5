"""The verdicts of conclusions 2-5 in every case of the two conclusion sweeps (docs/results.md).

    pneumaroll sweep examples/conclusions-cornering.toml --out results/sweep-conclusions-cornering
    pneumaroll sweep examples/conclusions-s-turn.toml --out results/sweep-conclusions-s-turn
    python examples/conclusion_flips.py results/sweep-conclusions-cornering results/sweep-conclusions-s-turn

Conclusion 1 needs the pressure time series, which a sweep's table does not keep.
"""
import csv
import math
import sys
from pathlib import Path

from pneumaroll.orchestrator import conclusions

PARAMETERS = ("pneumatics.x_ramp", "truck.k_aux_roll", "truck.r_phi", "pneumatics.hose_diameter")


def _value(text):
    try:
        v = float(text)
    except ValueError:
        return None
    return None if math.isnan(v) else v


DEFAULTS = {"pneumatics.x_ramp": 0.0127, "truck.k_aux_roll": 0.0, "truck.r_phi": 1.0}


def cases(folder):
    """``{case label: {layout: summary}}`` from a sweep's summary.csv (its rows come in pairs,
    OE and balanced of one case; the table shows each layout's own hose diameter where the
    case leaves it)."""
    with open(Path(folder) / "summary.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    out = {}
    for oe, bal in zip(rows[0::2], rows[1::2]):
        changed = [f"{p.split('.')[1]} = {float(oe[p]):.4g}" for p, d in DEFAULTS.items()
                   if abs(float(oe[p]) - d) > 1e-12]
        if oe["pneumatics.hose_diameter"] == bal["pneumatics.hose_diameter"]:
            changed.append(f"hose_diameter = {float(oe['pneumatics.hose_diameter']) * 1e3:.4g} mm (both)")
        pair = {}
        for row in (oe, bal):
            summary = {k: _value(v) for k, v in row.items()}
            summary["undetermined"] = {k: "undetermined" for k, v in summary.items() if v is None}
            pair[row["layout"]] = summary
        label = ", ".join(changed) or "defaults"
        out[label if label not in out else label + " (again)"] = pair
    return out


def main(folders):
    for folder in folders:
        scenario = "cornering" if "cornering" in str(folder) else "s-turn"
        print(f"\n{scenario}")
        print("| case | 2 | 3 | 4 | 5 | OE / balanced peak roll [deg] | lag right side OE / balanced [s] |")
        print("|---|---|---|---|---|---|---|")
        for label, pair in sorted(cases(folder).items()):
            so, sb = pair["oe"], pair["balanced"]
            verdicts = []
            for number in (2, 3, 4, 5):
                fn = getattr(conclusions, f"conclusion_{number}")
                checks = fn(so, sb, scenario) if number == 5 else fn(so, sb)
                checks = [(ok if ok is None or ok is conclusions.INFO else bool(ok), t) for ok, t in checks]
                verdicts.append(conclusions._verdict(checks))
            lag = lambda s: max(s["deflection_lag_mr_s"], s["deflection_lag_rr_s"])  # noqa: E731
            print(f"| {label} | " + " | ".join(verdicts)
                  + f" | {so['peak_roll_deg']:.2f} / {sb['peak_roll_deg']:.2f}"
                  + f" | {lag(so):.2f} / {lag(sb):.2f} |")


if __name__ == "__main__":
    main(sys.argv[1:])
