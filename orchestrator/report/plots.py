"""Figures mirroring the paper's (OE against balanced), in the paper's units.

The look (colours, line styles, words, units, legends, titles) is :mod:`.figure_style`'s; this
module says which signals go into which figure.  Figures are drawn on a bare
:class:`matplotlib.figure.Figure` (no pyplot state: nothing to close, nothing kept), saved
atomically and then dropped.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np


from pneumaroll.results import SimulationResult

from . import figure_style as style

PANEL_HEIGHT = 2.6   # in, per time panel
WIDTH = 9.5          # in: axes plus the legend column on the right
AXES_WIDTH = 6.5     # in: the least width the data of a time figure gets
LEFT, BOTTOM, GAP = 0.95, 0.55, 0.55   # in: y labels, x label, a panel title between panels
TITLE_LINE, TITLE_PAD = 0.2, 0.4       # in: per 10 pt title line; above and below the title


@dataclass(frozen=True)
class Panel:
    """One axes of a time figure: its title, the quantity on the y axis in words, the signals
    drawn (a trailing ``*`` takes every signal with that prefix), and the limits drawn across
    it (rows of :data:`STROKE_LIMITS`)."""

    title: str
    quantity: str
    signals: tuple
    limits: tuple = ()


STROKE_LIMITS = (
    # (pneumatic parameter, sign on the deflection axis (compression positive), words)
    ("stroke_jounce", +1.0, "bump stop"),
    ("stroke_rebound", -1.0, "rebound limit"),
)
"""The end stops of an airspring's travel, drawn as dashed lines on the deflection panels."""


@dataclass(frozen=True)
class TimeFigure:
    """A figure against time: file stem, what it shows (first title line), its panels."""

    stem: str
    what: str
    panels: tuple


_LEFT, _RIGHT = ("pneumatics.p_ml", "pneumatics.p_rl"), ("pneumatics.p_mr", "pneumatics.p_rr")
VEHICLE_FIGURES = (
    TimeFigure("fig15_16_pressures", "airspring pressures (paper Fig 15/16 a, b)", (
        Panel("left side", "airspring pressure", _LEFT),
        Panel("right side", "airspring pressure", _RIGHT))),
    TimeFigure("fig15_16_forces", "airspring forces (paper Fig 15/16 c, d)", (
        Panel("left side", "airspring force", ("pneumatics.F_ml", "pneumatics.F_rl")),
        Panel("right side", "airspring force", ("pneumatics.F_mr", "pneumatics.F_rr")))),
    TimeFigure("fig17_deflections", "suspension deflections (paper Fig 17)", (
        Panel("left side", "deflection (compression)", ("truck.x_ml", "truck.x_rl"), STROKE_LIMITS),
        Panel("right side", "deflection (compression)", ("truck.x_mr", "truck.x_rr"), STROKE_LIMITS))),
    TimeFigure("fig18_valve_flows", "leveling-valve mass flows (paper Fig 18)", (
        Panel("net flow of each leveling valve: supply minus exhaust (negative: it exhausts air)",
              "flow into the airsprings",
              ("pneumatics.mdot_*",)),)),
    TimeFigure("fig19_roll_pitch", "roll and pitch angles (paper Fig 19)", (
        Panel("roll (positive: left side up)", "roll angle", ("truck.roll",)),
        Panel("pitch (positive: nose down)", "pitch angle", ("truck.pitch",)))),
)
BUMP_FIGURES = (
    TimeFigure("fig10_deflections", "suspension deflections over the bump (paper Fig 10)", (
        Panel("middle axle", "deflection (compression)", ("truck.x_ml", "truck.x_mr"), STROKE_LIMITS),
        Panel("rear axle", "deflection (compression)", ("truck.x_rl", "truck.x_rr"), STROKE_LIMITS))),
    TimeFigure("fig11_pressures", "airspring pressures over the bump (paper Fig 11)", (
        Panel("left side", "airspring pressure", _LEFT),)),
    TimeFigure("fig12_valve_flows", "leveling-valve mass flows over the bump (paper Fig 12)", (
        Panel("net flow of each leveling valve: supply minus exhaust (negative: it exhausts air)",
              "flow into the airsprings",
              ("pneumatics.mdot_*",)),)),
)
TIRE_LOAD_FIGURE = TimeFigure("tire_loads", "tire loads and load transfer ratio (0: a wheel off the ground)", (
    Panel("left tires", "tire load", ("truck.F_tire_fl", "truck.F_tire_ml", "truck.F_tire_rl")),
    Panel("right tires", "tire load", ("truck.F_tire_fr", "truck.F_tire_mr", "truck.F_tire_rr")),
    Panel("load transfer ratio (right - left) / (right + left)", "LTR",
          ("truck.ltr_front", "truck.ltr_middle", "truck.ltr_rear", "truck.ltr"))))
FIGURE_SETS = {"bump": BUMP_FIGURES,
               "rollover-threshold": VEHICLE_FIGURES + (TIRE_LOAD_FIGURE,),
               "sustained-turn": VEHICLE_FIGURES + (TIRE_LOAD_FIGURE,)}
"""Time figures per scenario name; every other vehicle scenario gets :data:`VEHICLE_FIGURES`."""


def _new_figure(width, height):
    from matplotlib.figure import Figure
    return Figure(figsize=(width, height), layout="constrained")


def _fit(fig, axes, legends, title):
    """Place the axes of a time figure by hand: a fixed margin on the left for the y labels,
    the widest legend on the right (the figure is widened when it needs more room), the title's
    lines on top.  Constrained layout gives the same picture at about a third more drawing
    time, since it lays out every tick label twice before the real draw."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    renderer = FigureCanvasAgg(fig).get_renderer()
    legend_width = max((leg.get_window_extent(renderer).width / fig.dpi for leg in legends if leg),
                       default=0.0)
    width = max(WIDTH, LEFT + AXES_WIDTH + legend_width + 0.3)
    height = fig.get_figheight()
    fig.set_figwidth(width)
    top = TITLE_PAD + TITLE_LINE * (title.count("\n") + 1)
    panel = (height - top - BOTTOM - GAP * (len(axes) - 1)) / len(axes)
    fig.subplots_adjust(left=LEFT / width, right=1 - (legend_width + 0.3) / width,
                        bottom=BOTTOM / height, top=1 - top / height, hspace=GAP / panel)


def _expand(result, names):
    out = []
    for n in names:
        if n.endswith("*"):
            out += [m for m in result.names if m.startswith(n[:-1])]
        elif n in result:
            out.append(n)
    return out


def _save(fig, title, path, options):
    fig.suptitle(title, fontsize=10)
    style.save_figure(path, fig, dpi=options.dpi)


def input_signals(result, scenario=None):
    """The scenario's inputs sampled on the result's time grid (recorded ``input.*`` columns
    when no scenario is given): what the manoeuvre window is derived from."""
    if scenario is not None and scenario.inputs:
        t = result.time
        return [np.array([sig(ti) for ti in t]) for sig in scenario.inputs.values()]
    return [result[n] for n in result.names if n.startswith("input.")]


def _scenario_of(result):
    """The scenario a result came from, reloaded from its metadata (``None`` if it cannot be)."""
    from ..inputs.scenarios import ScenarioError, load
    source = result.metadata.get("scenario_source") or result.metadata.get("scenario")
    try:
        return load(source) if source else None
    except (ScenarioError, OSError):
        return None


INPUT_WORDS = {"a_y": "lateral acceleration", "z_r": "road height"}
"""The input panel's quantity, by the kind of input the scenario drives."""


def input_columns(result, scenario=None):
    """The scenario's non-zero inputs on the result's time grid, as a result of ``input.*``
    columns (recorded ones when no scenario is given): what the input panel shows."""
    if scenario is not None and scenario.inputs:
        t = result.time
        cols = {f"input.{name}": np.array([sig(ti) for ti in t])
                for name, sig in scenario.inputs.items()}
    else:
        cols = {n: np.asarray(result[n]) for n in result.names if n.startswith("input.")}
    cols = {n: v for n, v in cols.items() if np.any(v != 0.0)}
    # One quantity per panel: the lateral acceleration if it drives the run, else the road.
    kind = "a_y" if "input.a_y" in cols else "z_r"
    cols = {n: v for n, v in cols.items() if n.split(".", 1)[1].startswith(kind)}
    return kind, SimulationResult.from_columns(result.time, cols) if cols else None


def _input_panel(ax, inputs, kind):
    names = [n for n in inputs.names if n.startswith("input.")]
    for i, name in enumerate(names):
        values, unit = style.display(inputs, name)
        ax.plot(inputs.time, values, label=f"input, {style.words(name)}",
                **style.line_style("input", i, len(names), len(inputs), 0, 1))
    ax.set_ylabel(style.axis_label(INPUT_WORDS[kind], unit))
    ax.set_title("input", fontsize=9, loc="left")
    ax.grid(True, alpha=0.3)


def time_figure(results, figure, path, options, scenario=None, prefix="", zoom=True):
    """Draw ``figure`` (a :class:`TimeFigure`) for every layout in ``results`` and save it:
    the scenario's input on top, then the figure's panels; zoomed to the manoeuvre and its
    settling unless ``zoom`` is False (the whole run)."""
    from matplotlib.figure import Figure

    from .validity import validity_warnings
    first = next(iter(results.values()))
    kind, inputs = input_columns(first, scenario)
    panels = figure.panels
    n_axes = len(panels) + (inputs is not None)
    fig = Figure(figsize=(WIDTH, PANEL_HEIGHT * n_axes + 0.8))
    axes = fig.subplots(n_axes, 1, squeeze=False, sharex=True)[:, 0]
    legends = []
    spans = style.windows(first.time, input_signals(first, scenario))
    invalid = {style.layout_style(layout)["label"]: validity_warnings(result)
               for layout, result in results.items()}
    if inputs is not None:
        _input_panel(axes[0], inputs, kind)
        style.shade_windows(axes[0], spans)
        legends.append(style.legend_outside(axes[0]))
    data_axes = axes[n_axes - len(panels):]
    drawn = []
    for ax, panel in zip(data_axes, panels):
        style.shade_windows(ax, spans)
        unit = ""
        for k, (layout, result) in enumerate(results.items()):
            names = _expand(result, panel.signals)
            for i, name in enumerate(names):
                values, unit = style.display(result, name)
                drawn.append(values)
                label = style.layout_style(layout)["label"]
                if len(names) > 1 or len(panel.signals) > 1 or panel.signals[0].endswith("*"):
                    label = f"{label}, {style.words(name)}"
                ax.plot(result.time, values, label=label,
                        **style.line_style(layout, i, len(names), len(result), k, len(results)))
        for found in invalid.values():
            style.mark_invalid(ax, found)
        _draw_limits(ax, panel.limits, results, unit)
        ax.set_ylabel(style.axis_label(panel.quantity, unit))
        ax.set_title(panel.title, fontsize=9, loc="left")
        ax.grid(True, alpha=0.3)
    for quantity in {panel.quantity for panel in panels}:  # left and right: one y range
        same = [ax for ax, panel in zip(data_axes, panels) if panel.quantity == quantity]
        if len(same) > 1:
            style.same_y_range(same)
    if zoom:
        axes[0].set_xlim(*style.view_window(first.time, spans, drawn))
    else:
        axes[0].set_xlim(float(first.time[0]), float(first.time[-1]))
    for ax in data_axes:
        labelled = [line for line in ax.get_lines() if not line.get_label().startswith("_")]
        if len(labelled) > style.DIRECT_LABELS_ABOVE:
            legends += style.direct_labels(ax)
            legends.append(style.legend_outside(ax, lines=False))
        else:
            legends.append(style.legend_outside(ax))
    axes[-1].set_xlabel(style.axis_label("time", "s"))
    title = style.title(f"{prefix}{figure.what}{'' if zoom else ' (whole run)'}", results)
    warning = style.validity_line(invalid)
    if warning:
        title = f"{title}\n{warning}"
    fig.suptitle(title, fontsize=10)
    _fit(fig, axes, legends, title)
    style.save_figure(path, fig, dpi=options.dpi)
    return path


def _draw_limits(ax, limits, results, unit):
    """Each limit of ``limits`` as a dashed line across ``ax`` in the panel's display ``unit``,
    labelled with its words and value; a limit that differs between the runs (an override)
    once per value.  The values are the runs' own parameters (their metadata)."""
    from pneumaroll.parameters import PneumaticParams
    from pneumaroll.units import display_unit
    if not limits or not unit:
        return
    to_display = display_unit("m", unit).from_si
    for name, sign, words in limits:
        values = sorted({float(r.metadata.get("parameters", {}).get("pneumatics", {}).get(
            name, getattr(PneumaticParams(), name))) for r in results.values()})
        for value in values:
            y = sign * float(to_display(value))
            ax.axhline(y, color="0.3", linestyle="--", linewidth=1.0, zorder=1.5,
                       gid=f"limit-{name}")
            ax.annotate(f"{words} {y:+.3g} {unit}", xy=(0.995, y),  # inside, beside the line
                        xycoords=("axes fraction", "data"), ha="right",
                        xytext=(0, -2 * sign), textcoords="offset points",
                        va="top" if sign > 0 else "bottom", fontsize=7, color="0.3")


def _prefix(results, scenario_name):
    """First words of a title: the scenario, and whether this is the (uncoupled) reference."""
    from ..engine.registry import is_coupled
    algorithm = next(iter(results.values())).metadata.get("algorithm")
    if algorithm is None or is_coupled(algorithm):
        return f"{scenario_name}: "
    return f"{scenario_name}, {algorithm} reference: "


def time_figures(results, folder, options, scenario=None):
    """Every time figure of a vehicle scenario; returns the paths written."""
    first = next(iter(results.values()))
    name = scenario.name if scenario is not None else first.metadata.get("scenario", "")
    head = _prefix(results, name)
    figures = FIGURE_SETS.get(name, VEHICLE_FIGURES)
    paths = [time_figure(results, figure, options.path(folder, figure.stem), options, scenario, head)
             for figure in figures]
    whole = figures[-1]  # the last figure once more over the whole run
    paths.append(time_figure(results, whole, options.path(folder, f"{whole.stem}{WHOLE_RUN}"),
                             options, scenario, head, zoom=False))
    if scenario is not None and scenario.road:  # a run over a road: the road and the seat
        from .ride_plots import ride_figures
        paths.extend(ride_figures(results, folder, options, scenario))
    if scenario is not None and scenario.drive_road_step():  # a drop test: the EU 96/53 decay
        from .drop_test_plots import STEM, drop_test_figure
        paths.append(drop_test_figure(results, options.path(folder, STEM), options,
                                      scenario.settle_from))
    return paths


WHOLE_RUN = "_whole_run"
"""Suffix of the one time figure drawn over the whole run (the others show the manoeuvre)."""


def airspring_bench_figure(results, path, options=None):
    """Paper Fig 6: volume, gauge pressure and force of a closed airspring against deflection."""
    options = options or style.FigureOptions()
    fig = _new_figure(13.0, 3.8)
    axes = fig.subplots(1, 3)
    quantities = (("volume", "bench.V"), ("pressure", "bench.p"), ("force", "bench.F"))
    for layout, r in results.items():
        x, x_unit = style.display(r, "bench.x")
        kw = style.line_style(layout, 0, 1, len(r))
        for ax, (_, name) in zip(axes, quantities):
            ax.plot(x, style.display(r, name)[0], label=style.layout_style(layout)["label"], **kw)
    any_result = next(iter(results.values()))
    for ax, (quantity, name) in zip(axes, quantities):
        ax.set_xlabel(style.axis_label("deflection (compression)", x_unit))
        ax.set_ylabel(style.axis_label(f"airspring {quantity}", style.display(any_result, name)[1]))
        ax.grid(True, alpha=0.3)
    style.legend_outside(axes[-1])
    _save(fig, style.title("Airspring bench (paper Fig 6): closed spring, 70 psig at 10 in", results),
          path, options)
    return path


def valve_bench_figure(results, path, options=None):
    """Paper Fig 8: mass flow through the supply and exhaust ports, and the flow areas,
    against the arm position; port A at each bench pressure in turn."""
    options = options or style.FigureOptions()
    fig = _new_figure(WIDTH, 3 * PANEL_HEIGHT + 0.8)
    axes = fig.subplots(3, 1, sharex=True)
    units = {}
    for k, (layout, r) in enumerate(results.items()):
        arm, units["arm"] = style.display(r, "bench.arm")
        name = style.layout_style(layout)["label"]
        for ax, port in zip(axes[:2], ("P", "T")):
            flows = [n for n in r.names if n.startswith(f"bench.mdot_{port}_")]
            for i, n in enumerate(flows):
                values, units["flow"] = style.display(r, n)
                ax.plot(arm, values, label=f"{name}, A at {n.rsplit('_', 1)[-1][:-4]} psig",
                        **style.line_style(layout, i, len(flows), len(r), k, len(results)))
        for i, (n, port) in enumerate((("bench.area_P", "supply P\u2192A"), ("bench.area_T", "exhaust A\u2192T"))):
            values, units["area"] = style.display(r, n)
            axes[2].plot(arm, values, label=f"{name}, {port}",
                         **style.line_style(layout, i, 2, len(r), k, len(results)))
    axes[0].set_title("supply port P (flow P\u2192A positive; P at atmosphere, so A\u2192P here)",
                      fontsize=9, loc="left")
    axes[1].set_title("exhaust port T (flow A\u2192T positive)", fontsize=9, loc="left")
    axes[2].set_title("flow areas", fontsize=9, loc="left")
    for ax, quantity, unit in zip(axes, ("mass flow", "mass flow", "flow area"),
                                  (units["flow"], units["flow"], units["area"])):
        ax.set_ylabel(style.axis_label(quantity, unit))
        ax.grid(True, alpha=0.3)
        style.legend_outside(ax)
    axes[-1].set_xlabel(style.axis_label("arm position (sensed compression)", units["arm"]))
    _save(fig, style.title("Leveling-valve bench (paper Fig 8): ports P and T at atmosphere", results),
          path, options)
    return path


def _bench(stem, draw):
    """A figure set of one bench figure named ``stem``."""
    def figures(results, folder, options, scenario=None):
        return [draw(results, options.path(folder, stem), options)]
    return figures


BENCH_FIGURES = {
    "airspring": (airspring_bench_figure, "airspring_bench", "fig06_airspring_bench"),
    "valve": (valve_bench_figure, "valve_bench", "fig08_valve_bench"),
}
"""The figure of each component bench (:attr:`.scenarios.ScenarioKind.bench`): how it is
drawn, its file name after ``pneumaroll run`` and after ``pneumaroll compare`` (named after
the paper's figure)."""


def _figures_by_kind(comparison):
    from ..inputs.scenarios import SCENARIO_KINDS
    out = {}
    for name, kind in SCENARIO_KINDS.items():
        if kind.co_simulated:
            out[name] = time_figures
        else:
            draw, run_stem, comparison_stem = BENCH_FIGURES[kind.bench]
            out[name] = _bench(comparison_stem if comparison else run_stem, draw)
    return out


RUN_FIGURES = _figures_by_kind(comparison=False)
"""The figures ``pneumaroll run`` draws, by scenario kind:
``figures(results, folder, options, scenario)`` returns the paths written."""

COMPARISON_FIGURES = _figures_by_kind(comparison=True)
"""The figures ``pneumaroll compare`` draws (OE against balanced), by scenario kind."""


def run_figures(result, out_dir, options=None, scenario=None):
    """The figures of a single run (``pneumaroll run``); returns the paths written."""
    options = options or style.FigureOptions()
    layout = result.metadata.get("layout", result.metadata.get("suspension", "balanced"))
    scenario = scenario or _scenario_of(result)
    kind = scenario.kind if scenario is not None else result.metadata.get("scenario_kind", "vehicle")
    return RUN_FIGURES[kind]({layout: result}, Path(out_dir), options, scenario)
