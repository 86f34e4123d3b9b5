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
from .display import figure_display, figure_words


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
        for name, e in refs.items():
            x, y = _shown(e, oi), _shown(e, oj)
            if x is None or y is None:
                continue
            st = style.LAYOUT_STYLES[name]
            ax.scatter([x], [y], marker="s" if name == "oe" else "D", s=60, color=st["color"],
                       edgecolor="black", zorder=4, gid=f"reference-{name}",
                       label=f"{st['label']} (paper's layout, defaults)" + ("" if e.valid else ", invalid"))
        ax.set_xlabel(figure_words(oi))
        ax.set_ylabel(figure_words(oj))
        ax.grid(True, alpha=0.3)
    style.legend_outside(axes[0][-1])
    text = "; ".join(f"{chr(ord('A') + n)}: {label}" for n, label in enumerate(chosen.values()))
    fig.suptitle(textwrap.fill(f"Pareto front of {len(archive)} designs ({', '.join(spec.layouts)}) over "
                               f"{', '.join(b.name for b in spec.bounds)}", 90), fontsize=9)
    if text:
        fig.text(0.01, 0.01, text, fontsize=8)
    fig.tight_layout(rect=(0, 0.04, 1, 0.95))
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    save_figure(path, fig, dpi=dpi)
    plt.close(fig)
    return Path(path)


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
    fig, ax = plt.subplots(figsize=(6.4, 1.2 + 0.45 * len(rows)))
    y = np.arange(len(rows))
    height = 0.8 / len(measures)
    colors = (style.OKABE_ITO["blue"], style.OKABE_ITO["orange"])
    for n, (col, label) in enumerate(measures):
        ax.barh(y + (n - (len(measures) - 1) / 2) * height, rows[col].fillna(0.0), height,
                xerr=rows[f"{col}_conf"].fillna(0.0), color=colors[n], capsize=3, label=label,
                gid=col, error_kw={"elinewidth": 1})
    ax.set_yticks(y, rows["parameter"])
    ax.set_xlabel("Sobol index (bars: 95 % confidence interval)" if method == "sobol"
                  else "mu* in the figure's unit (bars: 95 % confidence interval)")
    ax.axvline(0, color="0.3", linewidth=0.8)
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=8, loc="lower right")
    ax.grid(True, axis="x", alpha=0.3)
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    save_figure(path, fig, dpi=dpi)
    plt.close(fig)
    return Path(path)
