"""``pneumaroll compare``: the layouts on each scenario (both built-in ones, those a scenario
file's ``layouts`` names, or any list of names and layout files given as ``layouts``), the
paper's figures overlaid, a table of key figures and a report on the paper's five conclusions,
judged for each layout against OE (:mod:`.contrasts`)."""
from __future__ import annotations

import contextlib
from pathlib import Path

from ..report import plots, roll_stability
from ..records import storage
from ..report.conclusions import evaluate
from ..report.figure_style import options_from
from ..report.output import write_run
from ..engine.settings import RunSettings
from ..engine.single_run import run_with
from ..engine.registry import DEFAULT_ALGORITHM
from ..inputs.layout_names import LAYOUTS
from ..records.safe_names import distinct_folders, folder_name  # names are data, not paths
from ..inputs.layout_files import safe_stem
from .contrasts import contrast_sections, contrast_verdicts, ordered, resolve_all, verdict_sections
from ..inputs.scenarios import load
from ..engine.status import RunStatus
from ..report.summary import KEY_FIGURES

TABLE_FIGURES = [(f.name, f.table, f.fmt) for f in KEY_FIGURES if f.table]
JUDGED = ("cornering", "s-turn")


def _cell(summary, key, fmt):
    if key not in summary:
        return "-"  # not a figure of this scenario
    value = summary.get(key)
    if value is not None:
        return format(value, fmt)
    reason = summary.get("undetermined", {}).get(key, "")
    return "n/a" if reason.startswith("not applicable") else "undetermined"


def _label(scenario, layout):
    return f"{scenario} {'OE' if layout == 'oe' else layout}"


def table(summaries):
    """Markdown table of key figures: rows are figures, columns scenario x layout; below it,
    why a figure is undetermined or not applicable."""
    cols = [(s, lay) for s in summaries for lay in ordered(summaries[s])]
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


def text_table(summaries):
    """The key-figure table for a terminal: a row per figure (words and display unit) that
    applies to any of these scenarios' runs, a column per scenario and layout (two header lines: scenario,
    layout), numbers right-aligned; the same cells as :func:`table`."""
    cols = [(s, lay) for s in summaries for lay in ordered(summaries[s])]
    rows = [(label, [_cell(summaries[s][l], key, fmt) for s, l in cols])
            for key, label, fmt in TABLE_FIGURES]
    rows = [(label, cells) for label, cells in rows  # none of these, or applies to none
            if not set(cells) <= {"-", "n/a"}]
    heads = [(s, "OE" if l == "oe" else l) for s, l in cols]
    widths = [max(len(s), len(l), *(len(cells[k]) for _, cells in rows))
              for k, (s, l) in enumerate(heads)]
    first = max(len(label) for label, _ in rows)
    lines = [" " * first + "".join(f"  {s:>{w}}" for (s, _), w in zip(heads, widths)),
             " " * first + "".join(f"  {l:>{w}}" for (_, l), w in zip(heads, widths))]
    lines += [f"{label:<{first}}" + "".join(f"  {c:>{w}}" for c, w in zip(cells, widths))
              for label, cells in rows]
    return "\n".join(lines) + "\n"


def warnings_section(summaries):
    """Markdown list of every run's validity warnings (:mod:`.validity`)."""
    lines = ["## Validity warnings", ""]
    found = [(s, l, w) for s in summaries for l in ordered(summaries[s])
             for w in summaries[s][l].get("warnings", [])]
    if not found:
        return lines + ["No run left the model's validity (stroke, tire load, pressures, volume).", ""]
    lines += ["States the model cannot represent; results after them are not physical.", ""]
    lines += [f"- {_label(s, l)}: {w['message']}" for s, l, w in found]
    return lines + [""]


def report(verdicts, summaries, settings, notes=(), contrasts=None, drawings=()):
    """``report.md``: the verdicts, what could not be judged (``notes``), the key figures.

    ``contrasts`` (``{layout: verdicts}``, each layout judged against OE) replaces
    ``verdicts`` when it holds another layout than ``balanced``; ``drawings`` are the paths
    (relative to the report) of the compared layouts' schematics."""
    title = ("# pneumaroll: the paper's conclusions, checked" if verdicts
             else "# pneumaroll: comparison (no paper conclusion checked)")
    lines = [title, "",
             f"Settings: algorithm `{settings['algorithm']}`, step {settings['step']}, "
             f"parameter overrides {settings['overrides'] or 'none'}. Verdicts are computed "
             "from the runs below by `pneumaroll.orchestrator.report.conclusions`.", ""]
    lines += [f"**{note}**\n" for note in notes]
    if contrasts and set(contrasts) != {"balanced"}:
        lines += contrast_sections(contrasts)
    else:
        lines += verdict_sections(verdicts)
    lines += roll_stability.comparison_lines(summaries)
    if drawings:
        lines += ["## The layouts compared", ""]
        lines += [f"![{name}]({path})" for name, path in drawings] + [""]
    lines += warnings_section(summaries)
    lines += ["## Key figures", "", table(summaries)]
    return "\n".join(lines)


def _sources(names):
    """``[(scenario, {layout: package path or None})]``: built-in or file scenarios run their
    layouts (both, unless the scenario file's ``layouts`` names one) from the built FMUs; SSP
    packages (``.ssp``) are grouped by their scenario and must come as a pair, one per
    layout."""
    from ..ssp import SspError
    from ..ssp.execute import describe_package
    out, packages = [], {}
    for name in names:
        if str(name).endswith(".ssp"):
            scenario, layout = describe_package(name)
            entry = packages.get(scenario.name)
            if entry is None:
                entry = packages[scenario.name] = (scenario, {})
                out.append(entry)
            if layout in entry[1]:
                raise SspError(f"two packages of {scenario.name!r} with the {layout} layout: "
                               f"{entry[1][layout]} and {name}")
            entry[1][layout] = name
        else:
            scenario = load(name)
            out.append((scenario, {layout: None for layout in scenario.layouts}))
    for scenario, layouts in packages.values():
        if set(layouts) != set(LAYOUTS):
            raise SspError(f"compare needs both layouts of {scenario.name!r}: give its oe and "
                           "its balanced package")
    return out


class Comparison:
    """Both layouts on each scenario, written into ``out_dir`` as they come.

    :meth:`run_all` runs and records; :meth:`write_report` writes figures-independent
    outputs (table, verdicts, report) from whatever has been recorded, so that a comparison
    that is interrupted, times out or hangs still leaves a report saying what is missing.
    """

    def __init__(self, scenarios, out_dir, settings=None, progress_factory=None, log=print,
                 guard=None, layouts=None):
        self.names = list(scenarios)
        self.sources = _sources(self.names)  # bad names refused before any run
        # Layout files read and checked before any run; a run's layouts are named by their names.
        self.plumbing, self.sources = resolve_all(self.sources, layouts)
        self.scenarios = [scenario for scenario, _ in self.sources]
        # Names that would share a folder or a drawing are refused before anything is written.
        distinct_folders(self.plumbing, safe_stem, "layout")
        distinct_folders([s.name for s in self.scenarios], folder_name, "scenario")
        self.out_dir = Path(out_dir) if out_dir is not None else None  # or set before run_all
        self.settings = settings if settings is not None else RunSettings()
        self.options = options_from(self.settings.plots)
        self.progress_factory, self.log, self.guard = progress_factory, log, guard
        self.summaries, self.judged = {}, {}
        self.stopped = None  # (status, message) once a run was interrupted or timed out
        self.current = None  # (scenario, layout) of the run in progress

    def record(self, scenario, layout, result):
        summary = write_run(result, self.out_dir / folder_name(scenario.name) / safe_stem(layout),
                            scenario.settle_from,
                            plots=False)
        self.summaries.setdefault(scenario.name, {})[layout] = summary
        if summary["status"] in (RunStatus.INTERRUPTED, RunStatus.TIMEOUT):
            self.stopped = (summary["status"], f"{scenario.name} {layout}: {summary['message']}")
        elif not result.success:
            self.log(f"{scenario.name} {layout}: failed: {result.message}")
        for warning in summary.get("warnings", []):
            self.log(f"{scenario.name} {layout}: warning: {warning['message']}")
        return summary

    def run_all(self):
        from ..engine.guard import StopRequested
        from ..report.output import empty_result
        for scenario, packages in self.sources:
            results = {}
            for layout in ordered(packages):
                if self.guard is not None and self.guard.stop_status is not None:
                    # Stopped between two runs (e.g. the time limit passed while writing).
                    self.stopped = (self.guard.stop_status, self.guard.message(None))
                    return self.write_report()
                self.current = (scenario, layout)
                progress = (self.progress_factory(f"{scenario.name} {layout}", scenario.stop_time)
                            if self.progress_factory else None)
                update = progress.update_to if progress else None
                try:
                    if packages[layout] is not None:
                        from ..ssp.execute import run_package
                        result = run_package(packages[layout], progress=update,
                                             **_package_keywords(self.settings))
                    else:
                        # a built-in layout by its name, a file's by its Layout (read once)
                        plumbing = layout if layout in LAYOUTS else self.plumbing[layout]
                        result = run_with(self.settings.for_scenario(scenario).replace(
                            layout=plumbing), progress=update, guard=self.guard)
                except StopRequested as exc:
                    result = empty_result(exc.status, str(exc))
                finally:
                    if progress:
                        progress.close()
                self.record(scenario, layout, result)
                results[layout] = result
                if self.stopped:
                    return self.write_report()
            drawn = {lay: r for lay, r in results.items() if r.success and len(r)}
            if self.options and drawn:
                try:  # under the time limit too: the watchdog interrupts plain Python
                    with (self.guard.interruptible() if self.guard is not None
                          else contextlib.nullcontext()):
                        _figures(scenario, drawn, self.out_dir / folder_name(scenario.name),
                                 self.options)
                except StopRequested as exc:
                    self.stopped = (exc.status, f"{scenario.name}: {exc} while drawing the "
                                    "figures")
                    return self.write_report()
            if (scenario.name in JUDGED and "oe" in results and len(results) > 1
                    and all(r.success for r in results.values())):
                self.judged[scenario.name] = {lay: (results[lay], self.summaries[scenario.name][lay])
                                              for lay in results}
        return self.write_report()

    def notes(self):
        out = []
        if self.stopped:
            missing = [f"{s.name} {lay}" for s in self.scenarios for lay in s.layouts
                       if lay not in self.summaries.get(s.name, {})]
            out.append(f"Incomplete ({self.stopped[0]}): {self.stopped[1]}."
                       + (f" Not run: {', '.join(missing)}." if missing else ""))
        unjudged = [s.name for s in self.scenarios if s.name not in JUDGED]
        if not self.judged:
            out.append("No paper conclusion was checked: the conclusions are judged on "
                       f"{' and '.join(JUDGED)} (OE and another layout finished)"
                       + (f"; {' and '.join(unjudged)} {'is' if len(unjudged) == 1 else 'are'} "
                          "not judged." if unjudged else "."))
        return out

    def write_report(self):
        contrasts = contrast_verdicts(self.judged, evaluate) if self.judged else {}
        verdicts = contrasts.get("balanced", next(iter(contrasts.values()), []))
        vehicle = {s: v for s, v in self.summaries.items()
                   if any("peak_roll_deg" in summary for summary in v.values())}
        settings = {"algorithm": self.settings.algorithm,
                    "step": self.settings.step or "scenario default",
                    "overrides": self.settings.overrides, "exchange": self.settings.exchange}
        notes = self.notes()
        storage.write_text(self.out_dir / "key_figures.md", table(vehicle) if vehicle else "")
        storage.write_json(self.out_dir / "verdicts.json", verdicts)
        if set(contrasts) - {"balanced"}:
            storage.write_json(self.out_dir / "verdicts_by_layout.json", contrasts)
        report_path = self.out_dir / "report.md"
        storage.write_text(report_path, report(verdicts, vehicle, settings, notes, contrasts,
                                               self.drawings()))
        status = self.stopped[0] if self.stopped else RunStatus.FINISHED
        return {"summaries": self.summaries, "verdicts": verdicts, "report": report_path,
                "notes": notes, "status": status, "contrasts": contrasts,
                "key_figures": text_table(vehicle) if vehicle else ""}

    def drawings(self):
        """``[(layout, relative path)]`` of the compared layouts' schematics, drawn into
        ``layouts/`` (none without figures)."""
        if not self.options:
            return []
        from ..report.layout_drawing import draw_layout
        out = []
        for name, layout in self.plumbing.items():
            path = self.options.path(self.out_dir / "layouts", safe_stem(name))
            draw_layout(layout, path, dpi=self.options.dpi)
            out.append((name, path.relative_to(self.out_dir).as_posix()))
        return out


def compare(scenarios, out_dir, algorithm=DEFAULT_ALGORITHM, step=None, overrides=None,
            fmu_dir=None, progress_factory=None, log=print, guard=None, output_interval=None,
            master_options=None, exchange="consistent", plots=True, extrapolation=None,
            layouts=None):
    """Run the layouts on each scenario; write figures, table and ``report.md``.

    ``layouts`` (names, layout files or Layouts; default: each scenario's ``layouts``, both
    built-in ones unless its file names others) are run on every scenario and judged against
    OE.

    ``scenarios`` are names, scenario files, or SSP packages (``.ssp``, a pair per scenario:
    one per layout); ``exchange`` is the masters' exchange order.

    ``algorithm``, ``step``, ``extrapolation``, ``overrides`` and ``master_options`` are passed to
    :func:`.single_run.run` for every run; ``plots`` is a bool or a
    :class:`~.figure_style.FigureOptions` (format, dpi).  The keywords but
    ``progress_factory``, ``log`` and ``guard`` are the runs' settings
    (:class:`~..engine.settings.RunSettings`; :class:`Comparison` takes them as one).

    Returns
    -------
    dict
        ``summaries``, ``verdicts``, ``report`` (path), ``notes`` (what the report says could
        not be judged or was not run) and ``status`` (``finished``, or ``interrupted`` /
        ``timeout`` when the comparison was cut short).
    """
    settings = RunSettings(algorithm=algorithm, step=step, overrides=overrides, fmu_dir=fmu_dir,
                           output_interval=output_interval, master_options=master_options,
                           exchange=exchange, plots=plots, extrapolation=extrapolation,
                           out=out_dir)
    return Comparison(scenarios, out_dir, settings, progress_factory, log, guard,
                      layouts).run_all()


def _package_keywords(settings):
    """The settings an SSP package's run in a comparison takes (:func:`~..ssp.execute.run_package`:
    the package brings its own scenario, layout and FMUs)."""
    return dict(exchange=settings.exchange, algorithm=settings.algorithm, step=settings.step,
                extrapolation=settings.extrapolation, overrides=settings.overrides)


def _figures(scenario, results, folder, options):
    plots.COMPARISON_FIGURES[scenario.kind](results, folder, options, scenario)
