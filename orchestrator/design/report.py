"""``report.md`` of a design study: what the front and the ranking say, in sentences."""
from __future__ import annotations

import math

MATTERS = 0.05
"""A parameter whose total Sobol index is below this explains less than 5 % of a figure's
variance, alone and with every interaction: it does not matter for that figure."""


def _num(v):
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "undetermined"
    return f"{v:.4g}"


def _table(frame, columns):
    head = "| " + " | ".join(columns) + " |\n|" + "---|" * len(columns) + "\n"
    body = "".join("| " + " | ".join(_num(r[c]) if isinstance(r[c], float) else str(r[c])
                                     for c in columns) + " |\n" for _, r in frame.iterrows())
    return head + body


def _settings(spec):
    lines = [f"- spec: `{spec.source}`, seed {spec.seed}",
             f"- scenarios: {', '.join(f'{n} (stop {r.stop_time:g} s, step {r.step:g} s, {r.algorithm})' for n, r in spec.runs.items())}",
             f"- layouts: {', '.join(spec.layouts)}",
             "- design variables [SI]: " + ", ".join(f"{b.name} in [{b.low:g}, {b.high:g}]"
                                                     for b in spec.bounds)]
    if spec.fixed:
        lines.append("- fixed: " + ", ".join(f"{k} = {v:g}" if not isinstance(v, bool) else f"{k} = {v}"
                                             for k, v in spec.fixed.items()))
    return "\n".join(lines) + "\n"


def optimize_report(spec, document, pareto):
    out = ["# Pareto front\n", _settings(spec)]
    out.append(f"\nNSGA-II (pymoo), population {document['population']}, "
               f"{document['generations']} generations: {document['evaluations']} designs evaluated, "
               f"{document['valid']} feasible (every run finished without a validity warning, every "
               f"figure determined, every constraint met); "
               f"{len(document['front'])} on the front.\n")
    out.append("\nObjectives: " + ", ".join(f"{o['sense']} {o['figure']} [{o['unit']}]"
                                            for o in document["objectives"]) + ".\n")
    if spec.constraints:
        out.append("Constraints: " + ", ".join(
            f"{c.ref.key}" + (f" >= {c.min:g}" if c.min is not None else "")
            + (f" <= {c.max:g}" if c.max is not None else "") for c in spec.constraints) + ".\n")
    out.append("\n## The paper's designs against the front\n\n")
    for name, ref in document["references"].items():
        values = ", ".join(f"{k} = {_num(v)}" for k, v in ref["objectives"].items())
        if not ref["valid"]:
            out.append(f"- **{name}** (layout defaults): {values}; infeasible ({'; '.join(ref['problems'][:2])})\n")
            continue
        d = ref["distance_to_front"]
        if d is None:
            out.append(f"- **{name}**: {values}; no valid front to compare with\n")
            continue
        where = (f"dominated by {d['dominated_by']} front design(s)" if d["dominated_by"]
                 else "not dominated by any front design")
        out.append(f"- **{name}** (layout defaults): {values}; {where}; distance to the nearest "
                   f"front design {d['distance']:.3g} (each objective scaled by the front's range)\n")
    out.append("\n## Chosen designs\n\n")
    chosen = pareto[pareto["label"] != ""] if len(pareto) else pareto
    if len(chosen):
        cols = [c for c in chosen.columns if c not in ("valid", "problems", "case_ids")]
        out.append(_table(chosen, cols))
    else:
        out.append("No valid design: the front is empty.\n")
    out.append("\nThe whole front is in `pareto.csv` (parameters in display units), every design "
               "in `evaluations.csv`, the figure in `plots/`.\n")
    return "".join(out)


def _with_intervals(part, measures):
    """``part`` with a column ``"<measure> (95 % CI)"`` per measure: ``"0.312 ± 0.041"``."""
    part = part.copy()
    for m in measures:
        part[f"{m} (95 % CI)"] = [f"{_num(v)} ± {_num(c)}" if not math.isnan(v) else _num(v)
                                  for v, c in zip(part[m], part[f"{m}_conf"])]
    return part


def sensitivity_report(spec, document, frame):
    s = spec.sensitivity
    out = ["# Global sensitivity\n", _settings(spec)]
    if s["method"] == "sobol":
        out.append(f"\nSobol indices (SALib, Saltelli sampling, N = {s['samples']}, "
                   f"{document['evaluations_per_layout']} runs per layout; 95 % bootstrap "
                   f"confidence intervals from {s['resamples']} resamples). A parameter **matters** "
                   f"for a figure when its total index ST is at least {MATTERS:g} "
                   "(it explains at least 5 % of the variance, with its interactions). Indices "
                   "outside [0, 1], or an S1 above its ST by more than its interval, are sampling "
                   "noise and flagged: increase N.\n")
        rank_by = "ST"
    else:
        out.append(f"\nMorris screening (SALib, {s['samples']} trajectories, {s['levels']} levels, "
                   f"{document['evaluations_per_layout']} runs per layout). Parameters are ranked by "
                   "mu*, the mean absolute elementary effect over the range, in the figure's unit, "
                   "with its 95 % bootstrap confidence interval.\n")
        rank_by = "mu_star"
    for (layout, figure), part in frame.groupby(["layout", "figure"], sort=False):
        out.append(f"\n## {figure}, {layout}\n\n")
        why = part["why"].iloc[0]
        if why:
            out.append(f"No indices: {why}.\n")
            continue
        part = part.sort_values(rank_by, ascending=False)
        invalid = int(part["invalid_samples"].iloc[0])
        problems = document["figures"].get(f"{layout} {figure}", {}).get("problems", [])
        if problems:
            out.append(f"**Unreliable at N = {s['samples']}: increase N.** "
                       + "; ".join(problems) + ".\n\n")
        if s["method"] == "sobol":
            matters = part[part["ST"] >= MATTERS]["parameter"].tolist()
            out.append(("Matters: " + ", ".join(f"`{p}`" for p in matters) if matters
                        else "No parameter reaches ST = 0.05") + ".\n\n")
            out.append(_table(_with_intervals(part, ("S1", "ST")),
                              ["parameter", "rank", "S1 (95 % CI)", "ST (95 % CI)"]))
        else:
            out.append(_table(_with_intervals(part, ("mu_star",)),
                              ["parameter", "rank", "mu_star (95 % CI)", "sigma"]))
        if invalid:
            out.append(f"\n{invalid} of {int(part['samples'].iloc[0])} samples had validity "
                       "warnings (included above).\n")
    out.append("\nAll indices are in `sensitivity.csv` / `sensitivity.json`, the ranked bar "
               "charts in `plots/`.\n")
    return "".join(out)
