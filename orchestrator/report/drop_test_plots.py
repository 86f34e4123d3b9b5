"""The figure of a drop test (docs/figures.md): the sprung mass's displacement above the drive
axles after the step, the final course it is measured about and the extrema the EU 96/53
frequency and damping ratio are read from (:mod:`.road_friendliness`), of each layout."""
from __future__ import annotations

import numpy as np

from . import figure_style as style
from . import road_friendliness as eu

STEM = "eu_drop_test"
MM = 1e-3


def drop_test_figure(results, path, options, settle_from):
    """Draw the drop test of ``results`` (``{layout: result}``) into ``path``; returns it."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7.5, 4.4))
    for layout, result in results.items():
        if not eu.applies(result):
            continue
        t, y = eu.oscillation(result, settle_from)
        course = eu.final_course(t, y)
        look = style.layout_style(layout)
        frequency, damping, why = eu.free_decay(t, y)
        words = why or f"{frequency:.3f} Hz, damping ratio {damping:.3f}"
        ax.plot(t, y / MM, color=look["color"], label=f"{look['label']}: {words}")
        ax.plot(t, course / MM, color=look["color"], linestyle=":", linewidth=1.0,
                label=f"{look['label']}: final course")
        times, sizes = eu.decay_extrema(t, y - course)
        if times:
            ax.plot(times, (np.interp(times, t, course) + sizes) / MM, "o", color=look["color"],
                    markerfacecolor="none")
    ax.set_xlabel("time [s]")
    ax.set_ylabel(style.axis_label("sprung mass above the drive axles (up)", "mm"))
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    first = next(iter(results.values()), None)
    name = first.metadata.get("scenario", "") if first is not None else ""
    ax.set_title(f"{name}: EU 96/53 free oscillation (criteria: at most "
                 f"{eu.MAX_FREQUENCY:g} Hz, damping ratio above {eu.MIN_DAMPING_RATIO:g})",
                 fontsize=10)
    fig.tight_layout()
    style.save_figure(path, fig, dpi=options.dpi)
    plt.close(fig)
    return path
