"""How every figure of pneumaroll looks: the conventions in one place.

- Each layout has a colour *and* a line style (Okabe-Ito colours, safe for colour-blind readers
  and legible in greyscale): balanced wide and solid underneath, OE narrower and dashed on top,
  so that where the two layouts coincide both stay visible (blue on either side of the orange
  dashes and in their gaps).
- Several signals of one layout in one panel are told apart by line style (solid, dashed,
  dotted ...), the layouts by colour, width and a marker every few points (OE crosses, balanced
  circles), so that no signal needs colour to be found.  Where a panel holds more lines than a
  legend can keep apart, each line is labelled at its end instead.
- Signals are named in words ("middle-left airspring"), never by variable name.
- Values are in each signal's display unit from the interface tables (:mod:`pneumaroll.interface`):
  the paper's psig, in, lbf and deg, and g/s for every mass flow.
- Legends sit outside the axes (to the right); the figure is made wide enough for them.
- Time plots shade the manoeuvre window (where a scenario input is non-zero), show the input
  in a panel of their own, and are zoomed to the manoeuvre and its settling.
- A run outside the model's validity says so in the title and hatches where.
- Titles say what was run: scenario, layout(s), algorithm, step and parameter overrides.
"""
from __future__ import annotations

import textwrap
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pneumaroll.errors import UserError

FORMATS = ("png", "svg", "pdf")
DEFAULT_DPI = 200.0

# Okabe & Ito (2008), "Color Universal Design".
OKABE_ITO = {"orange": "#E69F00", "sky blue": "#56B4E9", "bluish green": "#009E73",
             "yellow": "#F0E442", "blue": "#0072B2", "vermillion": "#D55E00",
             "reddish purple": "#CC79A7", "black": "#000000"}

LAYOUT_STYLES = {
    "oe": dict(label="OE", color=OKABE_ITO["vermillion"], linestyle=(0, (4, 2)), linewidth=1.8,
               zorder=3),
    "balanced": dict(label="balanced", color=OKABE_ITO["blue"], linestyle="-", linewidth=2.6,
                     zorder=2),
    "input": dict(label="input", color=OKABE_ITO["black"], linestyle="-", linewidth=1.2,
                  zorder=2),
}
"""Line properties per pneumatic layout (matplotlib ``plot`` keywords)."""

POINT_MARKERS = {"oe": "x", "balanced": "o"}
"""Markers per layout where cases are drawn as points (random samples in a sweep)."""

SIGNAL_LINESTYLES = ("-", (0, (5, 2)), (0, (1, 1.5)), (0, (6, 2, 1, 2)), (0, (2, 1, 2, 4)),
                     (0, (8, 2, 1, 2, 1, 2)))
"""Line styles telling apart several signals of one layout in one panel."""
LAYOUT_MARKERS = {"oe": "x", "balanced": "o", "input": "."}
"""Markers (every few points) telling the layouts apart where their line styles are the
signals'."""
DIRECT_LABELS_ABOVE = 4
"""More labelled lines than this in one panel: labels at the line ends instead of a legend."""
DIRECT_LABEL_GID = "direct-label"
INVALID_GID = "outside-validity"
"""The gid of every hatched span where a run is outside the model's validity."""
INVALID_STYLE = dict(facecolor="none", edgecolor=OKABE_ITO["vermillion"], hatch="////",
                     linewidth=0, alpha=0.5, zorder=0)
MARKERS_PER_LINE = 10

WINDOW_STYLE = dict(color="0.6", alpha=0.2, linewidth=0, zorder=0)
WINDOW_GID = "manoeuvre-window"
"""The gid of every shaded manoeuvre span (figure tests look for it)."""

CORNERS = {"fl": "front-left", "fr": "front-right", "ml": "middle-left", "mr": "middle-right",
           "rl": "rear-left", "rr": "rear-right"}
VALVES = {"valve": "leveling valve", "valve_left": "left-side leveling valve",
          "valve_right": "right-side leveling valve"}
ALGORITHMS = {"jacobi": "co-simulation, Jacobi", "gauss-seidel": "co-simulation, Gauss-Seidel",
              "monolithic": "monolithic reference (scipy, not co-simulation)"}


class FigureOptionsError(UserError):
    """A figure format or resolution that cannot be used."""


def check_dpi(dpi, where="figure dpi"):
    """``dpi`` if it is a resolution within the bound ``dpi`` (:mod:`..inputs.limits`), else a
    one-line :class:`FigureOptionsError`."""
    from ..inputs.limits import LimitError, check
    try:
        return check("dpi", dpi, where)
    except LimitError as exc:
        raise FigureOptionsError(str(exc)) from None


def save_figure(path, fig, dpi=DEFAULT_DPI, **options):
    """Write ``fig`` atomically (:func:`..records.storage.write_figure`, which takes
    ``options``) once its resolution and its pixels (width x height x dpi^2: a figure grows
    with what it shows) are within their bounds, before anything is rendered."""
    from ..inputs.limits import LimitError, check
    from ..records.storage import write_figure
    check_dpi(dpi)
    width, height = fig.get_size_inches()
    if Path(path).suffix.lower() not in (".svg", ".pdf"):
        try:
            check("figure_pixels", float(width * height * dpi * dpi),
                  f"figure {Path(path).name} ({width:.3g} x {height:.3g} in at {dpi:g} dpi)")
        except LimitError as exc:
            raise FigureOptionsError(str(exc)) from None
    write_figure(path, fig, dpi=dpi, **options)


@dataclass(frozen=True)
class FigureOptions:
    """File format and resolution of written figures.

    Parameters
    ----------
    format : {"png", "svg", "pdf"}
    dpi : float
        Resolution of raster output (and of raster parts of vector output).
    """

    format: str = "png"
    dpi: float = DEFAULT_DPI

    def __post_init__(self):
        if self.format not in FORMATS:
            raise FigureOptionsError(f"unknown figure format {self.format!r} (one of {', '.join(FORMATS)})")
        check_dpi(self.dpi)

    def path(self, folder, stem):
        return Path(folder) / f"{stem}.{self.format}"


def options_from(plots):
    """``None`` when no figures are wanted, else the :class:`FigureOptions` to use
    (``plots`` is a bool or a :class:`FigureOptions`)."""
    if isinstance(plots, FigureOptions):
        return plots
    return FigureOptions() if plots else None


def _bench_flow_words(var):
    port, pressure = var[len("mdot_"):].split("_", 1)
    path = "supply P\u2192A" if port == "P" else "exhaust A\u2192T"
    return f"{path}, A at {pressure.replace('psig', ' psig')}"


# Variable name (after the dot) -> words; first match wins.
_WORDS = (
    (lambda v: v == "roll", lambda v: "roll angle"),
    (lambda v: v == "pitch", lambda v: "pitch angle"),
    (lambda v: v == "heave", lambda v: "heave"),
    (lambda v: v == "a_y", lambda v: "lateral acceleration"),
    (lambda v: v.startswith("mdot_P_") or v.startswith("mdot_T_"), _bench_flow_words),
    (lambda v: v.startswith("mdot_"), lambda v: VALVES.get(v[5:], v[5:].replace("_", " "))),
    (lambda v: v[:2] in ("p_", "F_") and v[2:] in CORNERS, lambda v: f"{CORNERS[v[2:]]} airspring"),
    (lambda v: v[:2] in ("x_", "v_") and v[2:] in CORNERS, lambda v: f"{CORNERS[v[2:]]} corner"),
    (lambda v: v.startswith("z_r_"), lambda v: f"road under the {CORNERS.get(v[4:], v[4:])} wheel"),
)


def words(name):
    """A signal named in words: ``"pneumatics.p_ml"`` -> ``"middle-left airspring"``."""
    var = name.rsplit(".", 1)[-1]
    for matches, say in _WORDS:
        if matches(var):
            return say(var)
    return var.replace("_", " ")


def display(result, name):
    """A signal of ``result`` in its display unit, read from the interface tables (psig, in,
    lbf, deg, g/s ...): ``(values, unit)``."""
    return result.in_display_units(name)


def axis_label(quantity, unit):
    """``"airspring pressure [psig]"``: every axis names its quantity in words and its unit."""
    return f"{quantity} [{unit}]"


EXTRA_LAYOUT_STYLES = (
    dict(color=OKABE_ITO["bluish green"], linestyle="-.", linewidth=2.0),
    dict(color=OKABE_ITO["reddish purple"], linestyle=(0, (1, 1.5)), linewidth=2.2),
    dict(color=OKABE_ITO["orange"], linestyle=(0, (8, 2, 1, 2, 1, 2)), linewidth=1.8),
    dict(color=OKABE_ITO["sky blue"], linestyle=(0, (6, 3)), linewidth=2.2),
    dict(color=OKABE_ITO["black"], linestyle=":", linewidth=1.5),
)
"""Colours and line styles of the layouts beyond OE and balanced (layout files), given out in
the order the layouts are first drawn in a process and kept: a layout looks the same in
every figure of a comparison."""
_EXTRA_ASSIGNED = {}


def layout_style(layout):
    if layout in LAYOUT_STYLES:
        return LAYOUT_STYLES[layout]
    if layout not in _EXTRA_ASSIGNED:
        _EXTRA_ASSIGNED[layout] = EXTRA_LAYOUT_STYLES[len(_EXTRA_ASSIGNED) % len(EXTRA_LAYOUT_STYLES)]
    return dict(label=layout, zorder=1, **_EXTRA_ASSIGNED[layout])


def line_style(layout, signal_index, n_signals, n_points, layout_index=0, n_layouts=2):
    """``plot`` keywords for signal ``signal_index`` of ``n_signals`` of one layout: the
    layout's colour and width; with one signal the layout's line style, with several one line
    style per signal (:data:`SIGNAL_LINESTYLES`) and the layout's marker every few points.
    Every line's markers start at their own offset, so that markers of signals that coincide
    (the balanced layout's front and rear airsprings) do not hide one another."""
    kw = dict(layout_style(layout))
    kw.pop("label")
    if n_signals > 1:
        every = max(1, n_points // MARKERS_PER_LINE)
        slot = layout_index * n_signals + signal_index
        offset = (slot * every) // max(1, n_layouts * n_signals)
        kw.update(linestyle=SIGNAL_LINESTYLES[signal_index % len(SIGNAL_LINESTYLES)],
                  marker=LAYOUT_MARKERS.get(layout, "+"), markersize=5, markevery=(offset, every))
    return kw


def direct_labels(ax, min_gap=0.08):
    """Label every labelled line of ``ax`` at its right end, just outside the axes, the
    labels spread so that none overlaps the next; returns the texts."""
    x_end = ax.get_xlim()[1]
    y0, y1 = ax.get_ylim()
    ends = []
    for line in ax.get_lines():
        if line.get_label().startswith("_"):
            continue
        x, y = np.asarray(line.get_xdata(), float), np.asarray(line.get_ydata(), float)
        inside = x <= x_end
        value = y[inside][-1] if inside.any() else y[-1]
        ends.append([(value - y0) / (y1 - y0 or 1.0), line])
    ends.sort(key=lambda e: e[0])
    for below, above in zip(ends, ends[1:]):  # push up what would overlap
        above[0] = max(above[0], below[0] + min_gap)
    shift = max(0.0, (ends[-1][0] - 1.0) if ends else 0.0)
    texts = []
    for position, line in ends:
        text = ax.annotate(line.get_label(), xy=(1.0, position - shift), xycoords="axes fraction",
                           xytext=(6, 0), textcoords="offset points", va="center", fontsize=7,
                           color=line.get_color(), annotation_clip=False)
        text.set_gid(DIRECT_LABEL_GID)
        texts.append(text)
    return texts


def mark_invalid(ax, warnings):
    """Hatch each stretch of time where a run is outside the model's validity."""
    for warning in warnings:
        span = ax.axvspan(warning["from_s"], max(warning["to_s"], warning["from_s"]),
                          **INVALID_STYLE)
        span.set_gid(INVALID_GID)


def validity_line(invalid):
    """A title line naming the runs outside the model's validity (``{label: [warnings]}``)."""
    parts = [f"{label}: {len(found)} warning{'s' if len(found) > 1 else ''}, first: {found[0]['message']}"
             for label, found in invalid.items() if found]
    if not parts:
        return ""
    return textwrap.fill("OUTSIDE THE MODEL'S VALIDITY (hatched) \u2013 " + "; ".join(parts), width=110)


def view_window(time, spans, signals, band=0.05, margin=0.15):
    """The time range a time figure shows: from a little before the manoeuvre to a little after
    the last signal has settled (within ``band`` of its largest excursion from its final
    value); the whole run when there is no manoeuvre."""
    time = np.asarray(time, dtype=float)
    if not spans or len(time) < 2:
        return float(time[0]), float(time[-1])
    start, last = spans[0][0], spans[-1][1]
    for values in signals:
        values = np.asarray(values, dtype=float)
        deviation = np.abs(values - values[-1])
        scale = np.nanmax(deviation) if len(deviation) else 0.0
        if scale > 0:
            outside = np.nonzero(deviation > band * scale)[0]
            if len(outside):
                last = max(last, float(time[outside[-1]]))
    pad = margin * (last - start)
    return max(float(time[0]), start - pad), min(float(time[-1]), last + pad)


def same_y_range(axes):
    """Give ``axes`` (panels of one quantity, left and right) one y range, their union."""
    lows, highs = zip(*(ax.get_ylim() for ax in axes))
    for ax in axes:
        ax.set_ylim(min(lows), max(highs))


def legend_outside(ax, lines=True, **kwargs):
    """A legend to the right of the axes, clear of the data; ``None`` when nothing is labelled.
    ``lines=False``: the shaded spans only (the lines are labelled at their ends)."""
    from matplotlib.lines import Line2D
    handles, labels = ax.get_legend_handles_labels()
    if not lines:
        kept = [(h, lab) for h, lab in zip(handles, labels) if not isinstance(h, Line2D)]
        handles, labels = [h for h, _ in kept], [lab for _, lab in kept]
    if not handles:
        return None
    return ax.legend(handles, labels, loc="upper left", bbox_to_anchor=(1.01, 1.0),
                     borderaxespad=0.0, fontsize=8, frameon=False, **kwargs)


def windows(time, signals):
    """Manoeuvre windows ``[(t_start, t_end), ...]``: for each input signal, from the first to
    the last sample where it differs from zero (a sine's zero crossings do not split it)."""
    time = np.asarray(time, dtype=float)
    spans = []
    for values in signals:
        values = np.asarray(values, dtype=float)
        scale = np.max(np.abs(values)) if len(values) else 0.0
        if not scale > 0:
            continue
        active = np.nonzero(np.abs(values) > 1e-6 * scale)[0]
        first, last = active[0], active[-1]
        spans.append((float(time[max(first - 1, 0)]), float(time[min(last + 1, len(time) - 1)])))
    return sorted(set(spans))


def shade_windows(ax, spans, label="manoeuvre (input non-zero)"):
    """Shade each span behind the data; the first one carries the legend label."""
    for i, (t0, t1) in enumerate(spans):
        span = ax.axvspan(t0, t1, label=label if i == 0 else None, **WINDOW_STYLE)
        span.set_gid(WINDOW_GID)


def _format_value(value):
    return f"{value:g}" if isinstance(value, float) else str(value)


def overrides_text(overrides):
    if not overrides:
        return "default parameters"
    return "parameters set: " + ", ".join(f"{k} = {_format_value(v)}" for k, v in overrides.items())


def settings_line(results):
    """Second title line: layouts, algorithm, step, overrides (from the results' metadata)."""
    metas = [r.metadata for r in results.values()]
    layouts = " and ".join(layout_style(lay)["label"] for lay in results)
    algorithm = metas[0].get("algorithm", "")
    parts = [layouts]
    if metas[0].get("bench") is None:
        parts.append(ALGORITHMS.get(algorithm, algorithm))
        step = metas[0].get("step")
        from ..engine.registry import is_coupled
        if step and is_coupled(algorithm):
            parts.append(f"H = {step * 1e3:g} ms")
    overrides = {}
    for meta in metas:
        overrides.update(meta.get("overrides") or {})
    parts.append(overrides_text(overrides))
    return textwrap.fill(" \u00b7 ".join(parts), width=110)


def title(what, results):
    """The full title of a figure: what it shows, then what was run."""
    return f"{what}\n{settings_line(results)}"
