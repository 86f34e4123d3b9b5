"""``pneumaroll compare``: both layouts on each scenario, the paper's figures overlaid, a
table of key figures and a report on the paper's five conclusions."""
from __future__ import annotations

from pathlib import Path

from . import plots, storage
from .conclusions import evaluate
from .output import write_run
from .run import run
from .scenarios import load

TABLE_FIGURES = [
    ("peak_roll_deg", "peak roll [deg]", ".3f"), ("roll_settling_time_s", "roll settling [s]", ".2f"),
    ("peak_pitch_deg", "peak pitch [deg]", ".4f"),
    ("peak_side_to_side_pressure_difference_psi", "peak side-to-side dp [psi]", ".2f"),
    ("peak_front_rear_pressure_difference_psi", "peak front-rear dp [psi]", ".3f"),
    ("peak_side_to_side_force_difference_lbf", "peak side-to-side force [lbf]", ".0f"),
    ("peak_deflection_in", "peak deflection [in]", ".3f"),
    ("deflection_settling_time_s", "deflection settling [s]", ".2f"), ("air_used_kg", "air used [kg]", ".4f"),
    ("energy_residual_J", "energy residual [J]", ".3g"),
]
JUDGED = ("cornering", "s-turn")


def _cell(summary, key, fmt):
    value = summary.get(key)
    if value is not None:
        return format(value, fmt)
    reason = summary.get("undetermined", {}).get(key, "")
    return "n/a" if reason.startswith("not applicable") else "undetermined"


def _label(scenario, layout):
    return f"{scenario} {'OE' if layout == 'oe' else 'balanced'}"


def table(summaries):
    """Markdown table of key figures: rows are figures, columns scenario x layout; below it,
    why a figure is undetermined or not applicable."""
    cols = [(s, lay) for s in summaries for lay in ("oe", "balanced") if lay in summaries[s]]
    head = "| key figure | " + " | ".join(_label(s, l) for s, l in cols) + " |"
    lines = [head, "|" + "---|" * (len(cols) + 1)]
    for key, label, fmt in TABLE_FIGURES:
        cells = [_cell(summaries[s][l], key, fmt) for s, l in cols]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    notes = [f"- {_label(s, l)}, {label}: {summaries[s][l]['undetermined'][key]}"
             for s, l in cols for key, label, _ in TABLE_FIGURES
             if key in summaries[s][l].get("undetermined", {})]
    if notes:
        lines += ["", "Figures without a value:", ""] + notes
    return "\n".join(lines) + "\n"


def warnings_section(summaries):
    """Markdown list of every run's validity warnings (:mod:`.validity`)."""
    lines = ["## Validity warnings", ""]
    found = [(s, l, w) for s in summaries for l in ("oe", "balanced") if l in summaries[s]
             for w in summaries[s][l].get("warnings", [])]
    if not found:
        return lines + ["No run left the model's validity (stroke, tire load, pressures, volume).", ""]
    lines += ["States the model cannot represent; results after them are not physical.", ""]
    lines += [f"- {_label(s, l)}: {w['message']}" for s, l, w in found]
    return lines + [""]


def report(verdicts, summaries, settings):
    lines = ["# pneumaroll: the paper's conclusions, checked", "",
             f"Settings: algorithm `{settings['algorithm']}`, step {settings['step']}, "
             f"parameter overrides {settings['overrides'] or 'none'}. Verdicts are computed "
             "from the runs below by `pneumaroll.orchestrator.conclusions`.", ""]
    for v in verdicts:
        lines += [f"## {v['number']}. {v['statement']}", "", f"**Verdict: {v['verdict']}**", ""]
        for name, s in v["scenarios"].items():
            lines.append(f"- {name}: {s['verdict']}")
            lines += [f"  - {e}" for e in s["evidence"]]
        lines.append("")
    lines += warnings_section(summaries)
    lines += ["## Key figures", "", table(summaries)]
    return "\n".join(lines)


def compare(scenarios, out_dir, algorithm="jacobi", step=None, overrides=None, fmu_dir=None,
            progress_factory=None, log=print, output_interval=None):
    """Run both layouts on each scenario; write figures, table and ``report.md``.

    Returns
    -------
    dict
        ``{"summaries": ..., "verdicts": ..., "report": path}``.
    """
    out_dir = Path(out_dir)
    summaries, judged = {}, {}
    for name in scenarios:
        scenario = load(name)
        results = {}
        summaries[scenario.name] = {}
        for layout in ("oe", "balanced"):
            progress = progress_factory(f"{scenario.name} {layout}", scenario.stop_time) if progress_factory else None
            try:
                vehicle = scenario.kind == "vehicle"  # a bench has no step or output grid
                result = run(scenario, layout, algorithm=algorithm, step=step if vehicle else None,
                             overrides=overrides, fmu_dir=fmu_dir,
                             output_interval=output_interval if vehicle else None, progress=progress.update_to if progress else None)
            finally:
                if progress:
                    progress.close()
            summary = write_run(result, out_dir / scenario.name / layout, scenario.settle_from, plots=False)
            if not result.success:
                log(f"{scenario.name} {layout}: failed: {result.message}")
            for warning in summary.get("warnings", []):
                log(f"{scenario.name} {layout}: warning: {warning['message']}")
            results[layout] = result
            summaries[scenario.name][layout] = summary
        _figures(scenario, results, out_dir / scenario.name)
        if scenario.name in JUDGED and all(r.success for r in results.values()):
            judged[scenario.name] = {lay: (results[lay], summaries[scenario.name][lay]) for lay in results}
    vehicle = {s: v for s, v in summaries.items() if "peak_roll_deg" in v.get("oe", {})}
    verdicts = evaluate(judged) if judged else []
    settings = {"algorithm": algorithm, "step": step or "scenario default", "overrides": overrides}
    storage.write_text(out_dir / "key_figures.md", table(vehicle) if vehicle else "")
    storage.write_json(out_dir / "verdicts.json", verdicts)
    report_path = out_dir / "report.md"
    storage.write_text(report_path, report(verdicts, vehicle, settings))
    return {"summaries": summaries, "verdicts": verdicts, "report": report_path}


def _figures(scenario, results, folder):
    if scenario.kind == "airspring-bench":
        plots.airspring_bench_figure(results, folder / "fig06_airspring_bench.png")
    elif scenario.kind == "valve-bench":
        plots.valve_bench_figure(results, folder / "fig08_valve_bench.png")
    else:
        figures = plots.BUMP_FIGURES if scenario.name == "bump" else plots.VEHICLE_FIGURES
        for stem, paper, panels in figures:
            plots.overlay(results, panels, f"{scenario.name}: {paper}, OE against balanced",
                          folder / f"{stem}.png")
