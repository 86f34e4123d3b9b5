"""``pneumaroll compare``: both layouts on each scenario, the paper's figures overlaid, a
table of key figures and a report on the paper's five conclusions."""
from __future__ import annotations

from pathlib import Path

from . import plots, storage
from .conclusions import evaluate
from .figure_style import options_from
from .output import write_run
from .run import run
from .scenarios import load

TABLE_FIGURES = [
    ("peak_roll_deg", "peak roll [deg]", ".3f"), ("roll_settling_time_s", "roll settling [s]", ".2f"),
    ("peak_pitch_deg", "peak pitch [deg]", ".4f"),
    ("peak_side_to_side_pressure_difference_psi", "peak side-to-side dp [psi]", ".2f"),
    ("peak_front_rear_pressure_difference_psi", "peak front-rear dp [psi]", ".3f"),
    ("peak_side_to_side_force_difference_lbf", "peak side-to-side force [lbf]", ".0f"),
    ("peak_deflection_in", "peak deflection [in]", ".3f"), ("air_used_kg", "air used [kg]", ".4f"),
    ("energy_residual_J", "energy residual [J]", ".3g"),
]
JUDGED = ("cornering", "s-turn")


def _cell(value, fmt):
    return "never" if value is None else format(value, fmt)


def table(summaries):
    """Markdown table of key figures: rows are figures, columns scenario x layout."""
    cols = [(s, lay) for s in summaries for lay in ("oe", "balanced") if lay in summaries[s]]
    head = "| key figure | " + " | ".join(f"{s} {'OE' if l == 'oe' else 'balanced'}" for s, l in cols) + " |"
    lines = [head, "|" + "---|" * (len(cols) + 1)]
    for key, label, fmt in TABLE_FIGURES:
        cells = [_cell(summaries[s][l].get(key), fmt) for s, l in cols]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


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
    lines += ["## Key figures", "", table(summaries)]
    return "\n".join(lines)


def compare(scenarios, out_dir, algorithm="jacobi", step=None, overrides=None, fmu_dir=None,
            progress_factory=None, log=print, plots=True):
    """Run both layouts on each scenario; write figures, table and ``report.md``.

    ``plots`` is a bool or a :class:`~.figure_style.FigureOptions` (format, dpi).

    Returns
    -------
    dict
        ``{"summaries": ..., "verdicts": ..., "report": path}``.
    """
    out_dir = Path(out_dir)
    options = options_from(plots)
    summaries, judged = {}, {}
    for name in scenarios:
        scenario = load(name)
        results = {}
        summaries[scenario.name] = {}
        for layout in ("oe", "balanced"):
            progress = progress_factory(f"{scenario.name} {layout}", scenario.stop_time) if progress_factory else None
            try:
                result = run(scenario, layout, algorithm=algorithm, step=step, overrides=overrides,
                             fmu_dir=fmu_dir, progress=progress.update_to if progress else None)
            finally:
                if progress:
                    progress.close()
            summary = write_run(result, out_dir / scenario.name / layout, scenario.settle_from, plots=False)
            if not result.success:
                log(f"{scenario.name} {layout}: failed: {result.message}")
            results[layout] = result
            summaries[scenario.name][layout] = summary
        drawn = {lay: r for lay, r in results.items() if r.success and len(r)}
        if options and drawn:
            _figures(scenario, drawn, out_dir / scenario.name, options)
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


BENCH_FIGURES = {"airspring-bench": ("fig06_airspring_bench", plots.airspring_bench_figure),
                 "valve-bench": ("fig08_valve_bench", plots.valve_bench_figure)}


def _figures(scenario, results, folder, options):
    if scenario.kind in BENCH_FIGURES:
        stem, draw = BENCH_FIGURES[scenario.kind]
        draw(results, options.path(folder, stem), options)
    else:
        plots.time_figures(results, folder, options, scenario)
