"""The ride figures of a run over a road (docs/figures.md): the road's displacement PSD under
the front-left wheel against its ISO 8608 class band and the vertical acceleration PSD at the
driver's seat, unweighted and ISO 2631-1 Wk-weighted (``ride``); the seat's acceleration
transmissibility from the road under the front axle, unweighted and Wk-weighted
(``ride_transmissibility``); the dynamic load coefficient of each tire by axle and side
(``ride_dlc``); each for every layout."""
from __future__ import annotations

import numpy as np
from scipy import signal

from pneumaroll import road

from . import figure_style as style
from . import ride

STEM = "ride"
TRANSMISSIBILITY_STEM = "ride_transmissibility"
DLC_STEM = "ride_dlc"
AXLES = (("front", "fl", "fr"), ("middle", "ml", "mr"), ("rear", "rl", "rr"))
"""The tires by axle, left and right (docs/model.md 4.1)."""
SEGMENT = 2048
"""Samples per Welch segment of the spectra (4 s at the ride scenario's 2 ms: 0.24 Hz bins)."""


def road_psd(scenario, corner="fl"):
    """``(n, G)``: the Welch PSD [m^3] over spatial frequency [cycles/m] of the road heights a
    scenario plays under ``corner``, or None without a road speed."""
    from ..inputs.quantities import quantity
    table = scenario.inputs.get(f"z_r_{corner}")
    if not scenario.road or table is None or "speed" not in scenario.road:
        return None
    speed = quantity(scenario.road["speed"], "road.speed", "m/s")
    dx = float(scenario.road.get("dx", road.DEFAULT_DX)) if not isinstance(
        scenario.road.get("dx"), str) else road.DEFAULT_DX
    x = np.arange(0.0, table.time[-1] * speed, dx)
    heights = np.interp(x / speed, table.time, table.value)
    return signal.welch(heights, fs=1.0 / dx, nperseg=min(4096, len(x)))


def ride_figure(results, path, options, scenario, settle_from):
    """Draw the ride figure of ``results`` (``{layout: result}``) into ``path``; returns it."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (ax_road, ax_seat) = plt.subplots(1, 2, figsize=(11.0, 4.2))
    spectrum = road_psd(scenario)
    if spectrum is not None:
        n, psd = spectrum
        inside = n > 0
        ax_road.loglog(n[inside], psd[inside], color="0.2", label="road under the front-left wheel")
        if "class" in scenario.road:
            gd = road.ROAD_CLASSES[str(scenario.road["class"]).upper()]
            band = np.geomspace(road.N_MIN, road.N_MAX, 50)
            shape = (band / road.N0) ** -road.WAVINESS
            ax_road.fill_between(band, gd / road.CLASS_BAND * shape, gd * road.CLASS_BAND * shape,
                                 color="0.8", label=f"ISO 8608 class {scenario.road['class']} band")
        ax_road.set_xlim(road.N_MIN / 2, road.N_MAX * 2)  # beyond ISO 8608's band: no road
        shown = psd[(n >= road.N_MIN) & (n <= road.N_MAX)]
        if shown.size:
            ax_road.set_ylim(shown.min() / 10, shown.max() * 10)
    ax_road.set_xlabel("spatial frequency [cycles/m]")
    ax_road.set_ylabel("displacement PSD [m^3]")
    for layout, result in results.items():
        seat = ride.seat_vertical_acceleration(result, settle_from)
        if seat is None:
            continue
        dt, accel = seat
        f, psd = signal.welch(accel, fs=1.0 / dt, nperseg=min(2048, len(accel)))
        color = style.layout_style(layout)["color"]
        label = style.layout_style(layout)["label"]
        ax_seat.loglog(f[1:], psd[1:], color=color, alpha=0.5, label=f"{label}: unweighted")
        ax_seat.loglog(f[1:], psd[1:] * np.abs(ride.WK.response(f[1:])) ** 2, color=color,
                       label=f"{label}: Wk-weighted")
    ax_seat.set_xlim(0.4, 80.0)  # the range ISO 2631-1 weights for comfort
    ax_seat.set_ylim(bottom=max(ax_seat.get_ylim()[1] * 1e-6, ax_seat.get_ylim()[0]))
    ax_seat.set_xlabel("frequency [Hz]")
    ax_seat.set_ylabel("seat vertical acceleration PSD [(m/s2)^2/Hz]")
    for ax in (ax_road, ax_seat):
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(f"{scenario.name}: the road and the driver's seat", fontsize=10)
    fig.tight_layout()
    style.save_figure(path, fig, dpi=options.dpi)
    plt.close(fig)
    return path


def road_acceleration_under_front_axle(scenario, time):
    """The vertical acceleration [m/s^2] of the road under the front axle (the mean of its two
    wheels' road heights, twice differentiated) at ``time``, or None without road tables."""
    tables = [scenario.inputs.get(f"z_r_{c}") for c in ("fl", "fr")]
    if any(table is None or not hasattr(table, "time") for table in tables):
        return None
    heights = np.mean([np.interp(time, table.time, table.value) for table in tables], axis=0)
    dt = float(np.mean(np.diff(time)))
    return np.gradient(np.gradient(heights, dt), dt)


def transmissibility(result, scenario, settle_from):
    """``(f, T)``: the seat's vertical acceleration transmissibility from the road under the
    front axle, ``T = sqrt(S_seat / S_road)`` of their Welch PSDs (all six wheels' roads act;
    the front axle's is the reference), or None when the run cannot give it."""
    seat = ride.seat_vertical_acceleration(result, settle_from)
    if seat is None:
        return None
    dt, accel = seat
    t = np.asarray(result.time, dtype=float)
    t = t[t >= settle_from - 1e-12]
    road_accel = road_acceleration_under_front_axle(scenario, t)
    if road_accel is None:
        return None
    return psd_ratio(accel, road_accel, dt)


def psd_ratio(output, reference, dt):
    """``(f, sqrt(S_output / S_reference))`` of two records sampled every ``dt`` s (Welch
    PSDs, :data:`SEGMENT` samples a segment), where the reference has power."""
    segment = min(SEGMENT, len(output))
    f, s_out = signal.welch(output, fs=1.0 / dt, nperseg=segment)
    _, s_ref = signal.welch(reference, fs=1.0 / dt, nperseg=segment)
    inside = (f > 0) & (s_ref > 0)
    return f[inside], np.sqrt(s_out[inside] / s_ref[inside])


def transmissibility_figure(results, path, options, scenario, settle_from):
    """Draw the seat's acceleration transmissibility of ``results`` (``{layout: result}``),
    unweighted (light) and Wk-weighted, into ``path``; returns it."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7.0, 4.4))
    for layout, result in results.items():
        curve = transmissibility(result, scenario, settle_from)
        if curve is None:
            continue
        f, T = curve
        look = style.layout_style(layout)
        ax.loglog(f, T, color=look["color"], alpha=0.5, label=f"{look['label']}: unweighted")
        ax.loglog(f, T * np.abs(ride.WK.response(f)), color=look["color"],
                  label=f"{look['label']}: seat Wk-weighted")
    ax.set_xlim(0.4, 80.0)  # the range ISO 2631-1 weights for comfort
    ax.set_ylim(bottom=max(ax.get_ylim()[1] * 1e-5, ax.get_ylim()[0]))
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel(style.axis_label("seat over road acceleration under the front axle", "-"))
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(f"{scenario.name}: acceleration transmissibility to the driver's seat",
                 fontsize=10)
    fig.tight_layout()
    style.save_figure(path, fig, dpi=options.dpi)
    plt.close(fig)
    return path


def dlc_figure(results, path, options, settle_from):
    """Draw the dynamic load coefficient of each tire, bars by axle and side, a group per
    layout, into ``path``; returns it."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7.0, 4.4))
    shown = {layout: ride.figures(result, settle_from, {}) for layout, result in results.items()}
    shown = {layout: figures for layout, figures in shown.items() if figures["dlc_max"] is not None}
    width = 0.8 / max(1, 2 * len(shown))
    for k, (layout, figures) in enumerate(shown.items()):
        look = style.layout_style(layout)
        for side, (hatch, name) in enumerate((("", "left"), ("//", "right"))):
            offset = (2 * k + side - len(shown) + 0.5) * width
            values = [figures[f"dlc_{axle[1 + side]}"] for axle in AXLES]
            ax.bar(np.arange(len(AXLES)) + offset, values, width, color=look["color"],
                   alpha=0.9 if side == 0 else 0.55, hatch=hatch, edgecolor="0.2",
                   label=f"{look['label']}: {name}")
    ax.set_xticks(np.arange(len(AXLES)), [f"{axle[0]} axle" for axle in AXLES])
    ax.set_ylabel(style.axis_label("dynamic load coefficient (RMS dynamic / static load)", "-"))
    ax.grid(True, axis="y", alpha=0.3)
    ax.legend(fontsize=8, ncol=2, loc="lower center")
    first = next(iter(results.values())) if results else None
    name = first.metadata.get("scenario", "") if first is not None else ""
    ax.set_title(f"{name}: dynamic tire loads by axle and side", fontsize=10)
    fig.tight_layout()
    style.save_figure(path, fig, dpi=options.dpi)
    plt.close(fig)
    return path


def ride_figures(results, folder, options, scenario):
    """Every ride figure of a run over a road; returns the paths written."""
    settle_from = scenario.settle_from
    return [ride_figure(results, options.path(folder, STEM), options, scenario, settle_from),
            transmissibility_figure(results, options.path(folder, TRANSMISSIBILITY_STEM),
                                    options, scenario, settle_from),
            dlc_figure(results, options.path(folder, DLC_STEM), options, settle_from)]
