"""Plots of a sweep: chosen key figures against each swept parameter, one line per layout.

With more than one swept parameter, the bold line of a layout is the mean over the other
parameters and the thin lines of the same colour are the individual slices (each
combination of the other parameters), so that the spread the mean hides stays visible.  A
parameter with many distinct values (random sampling) is drawn as points with binned means.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .. import storage

COLOURS = {"oe": "tab:red", "balanced": "tab:blue"}
LABELS = {"oe": "OE", "balanced": "balanced"}
FIGURE_LABELS = {"peak_roll_deg": "peak roll [deg]", "roll_settling_time_s": "roll settling time [s]",
                 "peak_deflection_in": "peak deflection [in]", "air_used_kg": "air used [kg]",
                 "final_roll_deg": "final roll [deg]", "peak_pitch_deg": "peak pitch [deg]"}
MANY = 12


def _unit(dotted):
    from pneumaroll.parameters import PneumaticParams, TruckParams
    prefix, _, name = dotted.partition(".")
    cls = {"truck": TruckParams, "pneumatics": PneumaticParams}.get(prefix)
    if cls is None:
        return ""
    return next((row[2] for row in cls.table() if row[0] == name), "")


def _axis(ax, df, param, figure, others):
    for layout, group in df.groupby("suspension", sort=False):
        colour = COLOURS.get(layout)
        xs = np.sort(group[param].dropna().unique())
        if len(xs) > MANY:
            ax.plot(group[param], group[figure], ".", color=colour, alpha=0.5)
            edges = np.quantile(group[param], np.linspace(0, 1, 9))
            idx = np.clip(np.digitize(group[param], edges[1:-1]), 0, 7)
            means = group.groupby(idx)[[param, figure]].mean()
            ax.plot(means[param], means[figure], "-", color=colour, lw=2, label=LABELS.get(layout, layout))
            continue
        if others:
            for _, sl in group.groupby(others):
                sl = sl.sort_values(param)
                ax.plot(sl[param], sl[figure], "-", color=colour, lw=0.8, alpha=0.35)
        mean = group.groupby(param)[figure].mean()
        ax.plot(mean.index, mean.values, "o-", color=colour, lw=2, label=LABELS.get(layout, layout))
    unit = _unit(param)
    if unit == "m" and df[param].abs().max() < 0.1:  # hoses and dead bands read in mm
        ax.xaxis.set_major_formatter(lambda v, _pos: f"{v * 1e3:g}")
        unit = "mm"
    elif unit == "m3":  # airspring volumes read in litres
        ax.xaxis.set_major_formatter(lambda v, _pos: f"{v * 1e3:g}")
        unit = "L"
    elif df[param].abs().max() >= 1e4:  # stiffnesses: 1e5, not 100000 (labels collide)
        ax.ticklabel_format(axis="x", style="sci", scilimits=(-3, 4))
    ax.set_xlabel(f"{param} [{unit}]" if unit else param)
    ax.set_ylabel(FIGURE_LABELS.get(figure, figure))
    ax.grid(True, alpha=0.3)


def sweep_figures(df, swept, figures, out_dir, title=""):
    """Write one PNG per key figure into ``out_dir`` (a panel per swept parameter); returns
    the paths.  Only finished cases are drawn."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    done = df[df["status"] == "finished"]
    paths = []
    if done.empty or not swept:
        return paths
    for figure in figures:
        fig, axes = plt.subplots(1, len(swept), figsize=(4.6 * len(swept), 3.8), squeeze=False)
        for ax, param in zip(axes[0], swept):
            others = [p for p in swept if p != param and done[p].nunique() > 1]
            _axis(ax, done, param, figure, others)
        axes[0][0].legend()
        if title:
            fig.suptitle(title)
        fig.tight_layout()
        path = Path(out_dir) / f"{figure}.png"
        storage.write_figure(path, fig)
        plt.close(fig)
        paths.append(path)
    return paths
