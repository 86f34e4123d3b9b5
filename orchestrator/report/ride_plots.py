"""The ride figure of a run over a road (docs/figures.md): the road's displacement PSD under
the front-left wheel against its ISO 8608 class band, and the vertical acceleration PSD at the
driver's seat, unweighted and ISO 2631-1 Wk-weighted, of each layout."""
from __future__ import annotations

import numpy as np
from scipy import signal

from pneumaroll import road

from . import figure_style as style
from . import ride

STEM = "ride"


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
