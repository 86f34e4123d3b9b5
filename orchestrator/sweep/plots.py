"""Plots of a sweep: chosen key figures against each swept parameter, one style per layout.

With more than one swept parameter, the bold line of a layout is the mean over the other
parameters and the thin lines of the same colour and style are the individual slices (each
combination of the other parameters), so that the spread the mean hides stays visible; the
legend says so.  A parameter with many distinct values (random sampling) is drawn as points
with binned means.  A case that finished with the key figure undetermined (a settling time the
run cannot show, the ``undetermined`` column of the table says why) is drawn as a hollow
marker on the lower edge of the panel, and no mean is drawn where one of its cases is
undetermined: a mean over the cases that are left would look like one over all.  Parameters are named in words and shown in the paper's display units
(in, in3, psi, lbf/in) on the lower axis, with the SI value the spec file uses (mm, L, kPa,
kN/m) on the upper axis.
"""
from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np
import pandas as pd

from ..report import figure_style as style
from ..report.figure_style import FigureOptions, save_figure
from ..engine.registry import ALGORITHMS
from ..engine.status import RunStatus
from ..report.summary import KEY_FIGURES
from pneumaroll.units import IN2, IN3, INCH, LBF, PSI

FIGURE_LABELS = {f.name: (f.words, f.unit) for f in KEY_FIGURES if f.words}
MANY = 12
PANEL_WIDTH, HEIGHT = 4.4, 4.2

# SI unit -> (display unit, SI per display unit, (upper-axis unit, SI per upper-axis unit)).
X_UNITS = {"m": ("in", INCH, ("mm", 1e-3)), "m3": ("in3", IN3, ("L", 1e-3)),
           "m2": ("in2", IN2, ("mm2", 1e-6)), "Pa": ("psi", PSI, ("kPa", 1e3)),
           "N/m": ("lbf/in", LBF / INCH, ("kN/m", 1e3)),
           "N.s/m": ("lbf.s/in", LBF / INCH, ("kN.s/m", 1e3)),
           "m/s": ("km/h", 1 / 3.6, ("m/s", 1.0))}
ROAD_AXES = {"scenario.road.class": ("ISO 8608 road class", ""),
             "scenario.road.speed": ("speed", "m/s"), "scenario.road.seed": ("road seed", "")}
"""The words and SI unit of a swept road field (a scenario's, not a parameter set's)."""


def _parameter_row(dotted):
    from pneumaroll.parameters import PneumaticParams, TruckParams
    prefix, _, name = dotted.partition(".")
    cls = {"truck": TruckParams, "pneumatics": PneumaticParams}.get(prefix)
    row = next((r for r in cls.table() if r[0] == name), None) if cls else None
    return row


def parameter_words(dotted):
    """A parameter in words, from its description: ``"pneumatics.hose_diameter"`` ->
    ``"hose inner diameter"`` (the description up to its first comma, semicolon or bracket)."""
    if dotted in ROAD_AXES:
        return ROAD_AXES[dotted][0]
    row = _parameter_row(dotted)
    if row is None or not row[3]:
        return dotted
    text = row[3]
    for stop in ("(", ";", ","):
        text = text.split(stop, 1)[0]
    text = text.strip().rstrip(":")
    return text[:1].lower() + text[1:] if text[1:2].islower() else text


def parameter_unit(dotted):
    """The SI unit of a parameter ('' when dimensionless or unknown)."""
    if dotted in ROAD_AXES:
        return ROAD_AXES[dotted][1]
    row = _parameter_row(dotted)
    return row[2] if row else ""


def figure_label(figure):
    words, unit = FIGURE_LABELS.get(figure, (figure.replace("_", " "), ""))
    return style.axis_label(words, unit) if unit else words


def _x_axis(ax, param, values):
    """Name the x axis in words and units; returns the factor SI -> plotted value."""
    si_unit = parameter_unit(param)
    if si_unit in X_UNITS:
        unit, factor, (upper, upper_factor) = X_UNITS[si_unit]
        if si_unit == "m" and np.nanmax(np.abs(values)) >= 0.1:  # lever arms read in m, not mm
            upper, upper_factor = "m", 1.0
        top = ax.secondary_xaxis("top", functions=(lambda v: v * factor / upper_factor,
                                                   lambda v: v * upper_factor / factor))
        top.set_xlabel(f"[{upper}]", fontsize=8)
        top.tick_params(labelsize=8)
    else:
        unit, factor = (si_unit or "-"), 1.0
        ax.ticklabel_format(axis="x", style="sci", scilimits=(-3, 4))
    ax.set_xlabel(textwrap.fill(style.axis_label(parameter_words(param), unit), 40))
    return 1.0 / factor


def _categories(df, param):
    """``(df, labels)``: a column of names (a road class) as the positions 0, 1, ... of its
    sorted values, and those values as tick labels; a numeric column as it is (no labels)."""
    if pd.api.types.is_numeric_dtype(df[param]):
        return df, None
    labels = sorted(str(v) for v in df[param].dropna().unique())
    positions = {label: float(i) for i, label in enumerate(labels)}
    return df.assign(**{param: df[param].map(lambda v: positions.get(str(v), np.nan))}), labels


def _axis(ax, df, param, figure, others):
    df, labels = _categories(df, param)
    scale = _x_axis(ax, param, df[param].to_numpy(dtype=float))
    if labels:
        ax.set_xticks(range(len(labels)), labels)
    for k, (layout, group) in enumerate(df.groupby("layout", sort=False)):
        kw = style.line_style(layout, 0, 1, 1)
        name = style.layout_style(layout)["label"]
        x = group[param] * scale
        if len(np.unique(x.dropna())) > MANY:
            ax.plot(x, group[figure], linestyle="none", marker=style.POINT_MARKERS.get(layout, "."),
                    markersize=4, color=kw["color"], alpha=0.6, label=f"{name}: one case")
            edges = np.quantile(x, np.linspace(0, 1, 9))
            idx = np.clip(np.digitize(x, edges[1:-1]), 0, 7)
            means = group.assign(_x=x).groupby(idx)[["_x", figure]].mean()
            ax.plot(means["_x"], means[figure], **kw,
                    label=f"{name}: mean over 8 bins of equal case counts")
            continue
        if others:
            thin = dict(kw, linewidth=0.8, alpha=0.45, zorder=1)
            for i, (_, sl) in enumerate(group.groupby(others)):
                sl = sl.sort_values(param)
                ax.plot(sl[param] * scale, sl[figure],
                        label=f"{name}: one combination of the other parameters" if i == 0 else None,
                        **thin)
        # A mean only where every case is determined (NaN breaks the line there).
        mean = group.groupby(param)[figure].agg(lambda v: v.mean() if v.notna().all() else np.nan)
        label = f"{name}: mean over the other parameters" if others else name
        ax.plot(mean.index * scale, mean.values, marker="o", markersize=4, label=label, **kw)
        _undetermined(ax, group, param, figure, scale, name, kw["color"],
                      style.POINT_MARKERS.get(layout, "o"))
    ax.set_ylabel(figure_label(figure))
    ax.grid(True, alpha=0.3)


UNDETERMINED_GID = "undetermined-case"


def _undetermined(ax, group, param, figure, scale, name, color, marker):
    """The cases whose key figure is undetermined, as hollow markers on the panel's lower
    edge (x in data, y in axes coordinates)."""
    missing = group[group[figure].isna()]
    if missing.empty:
        return
    x = np.unique(missing[param].to_numpy(dtype=float) * scale)
    line, = ax.plot(x, np.full(len(x), 0.03), transform=ax.get_xaxis_transform(), linestyle="none",
                    marker=marker, markersize=7, markerfacecolor="none", markeredgecolor=color,
                    clip_on=False, label=f"{name}: undetermined (reason in the table)")
    line.set_gid(UNDETERMINED_GID)


def settings_text(spec):
    """What every case of the sweep shares: layouts, algorithm, step and the parameters fixed
    by the scenario and by the spec's ``[fixed]`` table."""
    layouts = " and ".join(style.layout_style(s)["label"] for s in spec.layouts)
    parts = [f"{Path(spec.source).name}", layouts,
             style.ALGORITHMS.get(spec.algorithm, spec.algorithm)]
    if ALGORITHMS[spec.algorithm].coupled:
        parts.append(f"H = {spec.step * 1e3:g} ms")
    fixed = dict(spec.scenario.parameters)  # the scenario's own settings, then the spec's
    fixed.update(spec.raw.get("fixed", {}) if isinstance(spec.raw, dict) else {})
    parts.append("fixed: " + ", ".join(f"{k} = {v}" for k, v in fixed.items()) if fixed
                 else "other parameters: each layout's defaults")
    return " \u00b7 ".join(parts)


def sweep_figures(df, swept, figures, out_dir, title="", options=None, settings=""):
    """Write one figure per key figure into ``out_dir`` (a panel per swept parameter);
    returns the paths.  Only finished cases are drawn.

    Parameters
    ----------
    options : FigureOptions, optional
        File format and resolution (default png at 200 dpi).
    settings : str
        Second title line: what every case shares (see :func:`settings_text`).
    """
    from matplotlib.figure import Figure

    options = options or FigureOptions()
    done = df[df["status"] == RunStatus.FINISHED]
    paths = []
    if done.empty or not swept:
        return paths
    for figure in figures:
        fig = Figure(figsize=(max(PANEL_WIDTH * len(swept), 7.0), HEIGHT), layout="constrained")
        axes = fig.subplots(1, len(swept), squeeze=False)[0]
        for ax, param in zip(axes, swept):
            others = [p for p in swept if p != param and done[p].nunique() > 1]
            _axis(ax, done, param, figure, others)
        handles, labels = axes[0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="outside lower center", ncol=2, fontsize=8, frameon=False)
        words = FIGURE_LABELS.get(figure, (figure.replace("_", " "),))[0]
        heading = f"{title} sweep: {words} against each swept parameter" if title else words
        lines = [heading] + ([settings] if settings else [])
        fig.suptitle("\n".join(textwrap.fill(line, 140) for line in lines), fontsize=10)
        path = options.path(out_dir, figure)
        save_figure(path, fig, dpi=options.dpi)
        paths.append(path)
    return paths
