"""Figures of design studies: the Pareto front and the ranked sensitivity indices.

Every drawn element has a ``gid`` (``front``, ``evaluated``, ``invalid``, ``reference-oe``,
``reference-balanced``, ``chosen-A``...; ``S1``/``ST``/``mu_star``) so that tests can find it.
"""
from __future__ import annotations

import itertools
import textwrap
from pathlib import Path

import numpy as np

from ..report import figure_style as style
from ..report.figure_style import save_figure
from .display import figure_display, figure_words, parameter_label


def _shown(evaluation, ref):
    v = evaluation.value(ref)
    return None if v is None else v * figure_display(ref)[1]


def pareto_figure(spec, problem, archive, front, chosen, refs, path, dpi=200):
    """The front over each pair of objectives (one panel per pair); returns the path."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    objectives = spec.objectives
    pairs = list(itertools.combinations(range(len(objectives)), 2))
    fig, axes = plt.subplots(1, len(pairs), figsize=(5.6 * len(pairs) + 2.6, 4.8), squeeze=False)
    for ax, (i, j) in zip(axes[0], pairs):
        oi, oj = objectives[i].ref, objectives[j].ref

        def xy(designs):
            pts = [(_shown(archive[d][0], oi), _shown(archive[d][0], oj)) for d in designs]
            pts = [p for p in pts if None not in p]
            return np.array(pts).reshape(len(pts), 2)

        ok = [d for d in archive if not archive[d][3]]  # feasible
        bad = [d for d in archive if archive[d][3]]
        for designs, kw in ((ok, dict(color="0.65", s=14, label=f"feasible designs ({len(ok)})", gid="evaluated")),
                            (bad, dict(color=style.OKABE_ITO["vermillion"], marker="x", s=14, alpha=0.5,
                                       label=f"infeasible designs ({len(bad)})", gid="invalid"))):
            pts = xy(designs)
            if len(pts) < len(designs):  # an undetermined figure: say so rather than hide it
                kw["label"] += f",\n{len(designs) - len(pts)} not drawn: a figure undetermined"
            if len(designs):
                ax.scatter(pts[:, 0], pts[:, 1], zorder=1, **kw)
        pts = xy(front)
        if len(pts):
            order = np.argsort(pts[:, 0])
            ax.plot(pts[order, 0], pts[order, 1], "o-", color=style.OKABE_ITO["bluish green"],
                    markersize=5, zorder=3, label=f"Pareto front ({len(front)})", gid="front")
        for k, label in chosen.items():
            x, y = _shown(archive[front[k]][0], oi), _shown(archive[front[k]][0], oj)
            letter = chr(ord("A") + list(chosen).index(k))
            ax.annotate(letter, (x, y), xytext=(6, 6), textcoords="offset points", fontweight="bold",
                        zorder=5, gid=f"chosen-{letter}")
        shown = {name: (_shown(e, oi), _shown(e, oj)) for name, e in refs.items()}
        shown = {name: xy for name, xy in shown.items() if None not in xy}
        limits = _zoomed_limits(xy(list(archive)), shown)
        for name, (x, y) in shown.items():
            st = style.LAYOUT_STYLES[name]
            if limits is not None and not _inside((x, y), limits):
                x, y = _at_the_edge(ax, name, (x, y), limits, (figure_display(oi)[0], figure_display(oj)[0]))
            ax.scatter([x], [y], marker="s" if name == "oe" else "D", s=60, color=st["color"],
                       edgecolor="black", zorder=4, gid=f"reference-{name}", clip_on=False,
                       label=f"{st['label']} (paper's layout, defaults)" + ("" if refs[name].valid else ", invalid"))
        if limits is not None:
            ax.set_xlim(*limits[0])
            ax.set_ylim(*limits[1])
        ax.set_xlabel(figure_words(oi))
        ax.set_ylabel(figure_words(oj))
        ax.grid(True, alpha=0.3)
    style.legend_outside(axes[0][-1])
    text = "; ".join(f"{chr(ord('A') + n)}: {label}" for n, label in enumerate(chosen.values()))
    fig.suptitle(textwrap.fill(f"Pareto front of {len(archive)} designs ({', '.join(spec.layouts)}) over "
                               f"{', '.join(parameter_label(b.name) for b in spec.bounds)}", 90), fontsize=9)
    if text:
        fig.text(0.01, 0.01, text, fontsize=8)
    fig.tight_layout(rect=(0, 0.04, 1, 0.95))
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    save_figure(path, fig, dpi=dpi)
    plt.close(fig)
    return Path(path)


SQUEEZE = 1.0
"""A reference point farther outside the designs' range than this many times the range (on
either axis) would squeeze the designs into a sliver: it is drawn at the edge instead."""
MARGIN = 0.08   # of the designs' range, around them


def _zoomed_limits(points, refs):
    """``((x0, x1), (y0, y1))`` around the designs and the references near them, or None when
    every reference is near (the automatic limits then show everything)."""
    if len(points) < 2:
        return None
    lo, hi = points.min(axis=0), points.max(axis=0)
    span = np.where(hi > lo, hi - lo, np.maximum(np.abs(hi), 1.0) * 0.1)

    def far(p):
        return np.any((np.asarray(p) - hi > SQUEEZE * span) | (lo - np.asarray(p) > SQUEEZE * span))
    near = [p for p in refs.values() if not far(p)]
    if len(near) == len(refs):
        return None
    every = np.vstack([points] + [np.asarray(near).reshape(-1, 2)])
    lo, hi = every.min(axis=0), every.max(axis=0)
    pad = MARGIN * np.where(hi > lo, hi - lo, span)
    return tuple(zip(lo - pad, hi + pad))


def _inside(point, limits):
    return all(a <= v <= b for v, (a, b) in zip(point, limits))


def _at_the_edge(ax, name, point, limits, units):
    """Draw a reference point outside ``limits`` at the nearest edge, with an arrow pointing
    towards where it lies and its value; returns where its marker goes."""
    (x0, x1), (y0, y1) = limits
    x, y = point
    edge = (min(max(x, x0), x1), min(max(y, y0), y1))
    dx, dy = np.sign(x - edge[0]), np.sign(y - edge[1])
    label = style.LAYOUT_STYLES[name]["label"]
    text = f"{label} off scale:\n{x:.3g} {units[0]}, {y:.3g} {units[1]}"
    ax.annotate(text, xy=edge, xycoords="data", xytext=(-34 * dx - 4 * (dx == 0), -26 * dy - 4 * (dy == 0)),
                textcoords="offset points", ha="right" if dx > 0 else "left",
                va="top" if dy > 0 else "bottom", fontsize=8, gid=f"reference-{name}-offscale",
                arrowprops=dict(arrowstyle="->", color="black", lw=1.0, shrinkA=2, shrinkB=7),
                zorder=5, annotation_clip=False)
    return edge


def sensitivity_figure(frame, method, key, title, path, dpi=200):
    """Ranked horizontal bars of one key figure's indices with their confidence intervals."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    rows = frame[frame["figure"] == key]
    measures = (("ST", "total index ST"), ("S1", "first-order index S1")) if method == "sobol" \
        else (("mu_star", "mean |elementary effect| mu*"),)
    rank_by = measures[0][0]
    rows = rows.sort_values(rank_by, ascending=True, na_position="first")
    fig, ax = plt.subplots(figsize=(8.0, 1.6 + 0.5 * len(rows)), layout="constrained")
    y = np.arange(len(rows))
    height = 0.8 / len(measures)
    colors = (style.OKABE_ITO["blue"], style.OKABE_ITO["orange"])
    for n, (col, label) in enumerate(measures):
        ax.barh(y + (n - (len(measures) - 1) / 2) * height, rows[col].fillna(0.0), height,
                xerr=rows[f"{col}_conf"].fillna(0.0), color=colors[n], capsize=3, label=label,
                gid=col, error_kw={"elinewidth": 1})
    ax.set_yticks(y, [textwrap.fill(parameter_label(name), 32) for name in rows["parameter"]])
    ax.set_xlabel("Sobol index (bars: 95 % confidence interval)" if method == "sobol"
                  else "mu* in the figure's unit (bars: 95 % confidence interval)")
    ax.axvline(0, color="0.3", linewidth=0.8)
    fig.suptitle(textwrap.fill(title, 80), fontsize=10)
    ax.legend(fontsize=8, loc="lower right")
    ax.grid(True, axis="x", alpha=0.3)
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    save_figure(path, fig, dpi=dpi)
    plt.close(fig)
    return Path(path)
