"""``pneumaroll frequency-response``: sine-dwell roll, pitch and deflection response of each layout.

Each frequency is a run of its own (a sine dwell): ``a_y = -A sin(2 pi f t)`` from t = 0, a
right-hand turn first as in the S-turn, run for whole periods.  The response is the
fundamental of each signal over the last period, ``c = (2 / T) int s(t) exp(-i w t) dt``
(trapezoid on a grid that divides the period), against that of ``a_y``: a gain per g of
``a_y`` and a phase in degrees, in (-180, 180], of the signal against ``a_y`` itself (negative:
the signal lags).  Quasi-statically roll and the right-hand springs' deflections follow ``a_y``
(phase near 0: a right-hand turn, ``a_y < 0``, rolls the body to the left and extends the right
springs), the left-hand springs oppose it (near 180).

Periodic: the dwell is run until the gains (complex: gain and phase) of its last two periods
agree within :data:`PERIODIC_TOLERANCE`, relative to the larger of the two or to
:data:`NEGLIGIBLE_GAIN`, for every signal: it starts with
:func:`initial_periods` periods and doubles them until they agree or the run would pass
:data:`LONGEST_DWELL`; the ``periodic`` column says which.  Runs are distributed over a Dask
cluster, a local one unless ``--scheduler`` is given, as ``pneumaroll sweep`` does.
"""
from __future__ import annotations

import math

import numpy as np

from pneumaroll.constants import G
from pneumaroll.errors import UserError
from pneumaroll.units import DEG, INCH

from ..records import storage
from ..report.figure_style import save_figure

DEFAULT_FREQUENCIES = (0.05, 0.08, 0.1, 0.16, 0.25, 0.32, 0.5, 0.64, 1.0, 1.5, 2.0)
"""Frequencies of the dwell [Hz] when none are given: the S-turn's 0.16 Hz and its octaves."""
DEFAULT_AMPLITUDE = 0.15 * G
"""The paper's 0.15 g [m/s2]."""
PERIODIC_TOLERANCE = 1e-3
"""Largest change of a fundamental from one period to the next, relative to it, still periodic."""
SETTLE_TIME = 40.0
"""The dwell runs at least this long [s] before its last period is read (OE's slowest
leveling settles in some 15 s)."""
NEGLIGIBLE_GAIN = 0.01
"""A gain below this (deg/g or in/g) is judged periodic on this absolute scale instead (the
balanced layout's steady pitch is some 1e-8 deg/g: its phase is noise)."""
LONGEST_DWELL = 640.0
"""A dwell is not lengthened beyond this [s]; one still not periodic then is flagged."""
LARGEST_STEP = 0.01
"""Largest communication step [s]; the step used divides the period exactly."""
SIGNALS = (("roll", "truck.roll", DEG, "deg"), ("pitch", "truck.pitch", DEG, "deg"),
           ("x_ml", "truck.x_ml", INCH, "in"), ("x_mr", "truck.x_mr", INCH, "in"),
           ("x_rl", "truck.x_rl", INCH, "in"), ("x_rr", "truck.x_rr", INCH, "in"))
"""``(column prefix, signal, display factor, display unit)`` of every response."""


class FrequencyResponseError(UserError):
    """Frequencies or an amplitude that cannot be used."""


def columns():
    """The CSV columns: layout, frequency, one gain and one phase per signal, periodicity."""
    out = ["layout", "frequency_hz"]
    for name, _, _, unit in SIGNALS:
        out += [f"{name}_gain_{unit}_per_g", f"{name}_phase_deg"]
    return out + ["periods", "periodic", "largest_period_change"]


def initial_periods(frequency):
    """Periods of a dwell's first attempt: at least :data:`SETTLE_TIME` and at least four."""
    return max(4, math.ceil(SETTLE_TIME * frequency))


def dwell_scenario(frequency, amplitude, periods):
    """The sine-dwell scenario: ``a_y = -amplitude sin(2 pi f t)`` for ``periods`` periods,
    on a step that divides the period (at most :data:`LARGEST_STEP`)."""
    from ..inputs.scenarios import from_dict
    period = 1.0 / frequency
    per_period = math.ceil(period / LARGEST_STEP - 1e-9)
    step = period / per_period
    return from_dict({
        "name": f"sine-dwell-{frequency:g}Hz",
        "description": f"sine dwell at {frequency:g} Hz, {amplitude / G:g} g, {periods} periods",
        "stop_time": periods * period, "step": step, "output_interval": step,
        "inputs": {"a_y": {"type": "sine", "amplitude": -amplitude, "frequency": frequency,
                           "t_start": 0.0, "periods": periods}},
    })


def fundamental(t, values, frequency, start):
    """Complex amplitude of the fundamental of ``values`` over one period from ``start``
    (trapezoid over the samples of that period; the grid divides the period)."""
    period = 1.0 / frequency
    window = (t >= start - 1e-9 * period) & (t <= start + period * (1 + 1e-9))
    tw, vw = t[window], values[window]
    kernel = vw * np.exp(-2j * np.pi * frequency * tw)
    return 2.0 / period * np.trapezoid(kernel, tw)


def response(result, frequency):
    """Gains (per g), phases [deg] and the change of every fundamental over the last period
    pair, from a dwell's result."""
    t = result.time
    period = 1.0 / frequency
    last, previous = t[-1] - period, t[-1] - 2 * period
    a_y = np.asarray(result["input.a_y"])
    c_in = fundamental(t, a_y, frequency, last) / G
    out, change = {}, 0.0
    c_in_before = fundamental(t, a_y, frequency, previous) / G
    for name, signal, factor, unit in SIGNALS:
        s = np.asarray(result[signal])
        c, c_before = (fundamental(t, s, frequency, start) for start in (last, previous))
        ratio, ratio_before = c / c_in / factor, c_before / c_in_before / factor
        change = max(change, abs(ratio - ratio_before)
                     / max(abs(ratio), abs(ratio_before), NEGLIGIBLE_GAIN))
        ratio = ratio * factor
        out[f"{name}_gain_{unit}_per_g"] = float(abs(ratio) / factor)
        phase = math.degrees(math.atan2(ratio.imag, ratio.real))
        out[f"{name}_phase_deg"] = 180.0 if phase <= -180.0 else phase
    return out, change


def dwell(layout, frequency, amplitude=DEFAULT_AMPLITUDE, overrides=None, fmu_dir=None):
    """One frequency of one layout, run until periodic: a row of :func:`columns`."""
    from ..engine.single_run import run
    periods = initial_periods(frequency)
    while True:
        result = run(dwell_scenario(frequency, amplitude, periods), layout,
                     overrides=overrides, fmu_dir=fmu_dir)
        if not result.success:
            raise FrequencyResponseError(f"{layout} at {frequency:g} Hz: {result.message}")
        figures, change = response(result, frequency)
        periodic = change <= PERIODIC_TOLERANCE
        if periodic or 2 * periods / frequency > LONGEST_DWELL:
            return {"layout": layout, "frequency_hz": frequency, **figures, "periods": periods,
                    "periodic": periodic, "largest_period_change": change}
        periods *= 2


def study(layouts, frequencies, amplitude=DEFAULT_AMPLITUDE, overrides=None, fmu_dir=None,
          client=None, progress=None):
    """Every (layout, frequency) dwell, on ``client`` (a :class:`distributed.Client`) or, without
    one, in this process; rows sorted by layout and frequency."""
    cases = [(layout, f) for layout in layouts for f in frequencies]
    if client is None:
        rows = [dwell(layout, f, amplitude, overrides, fmu_dir) for layout, f in cases]
    else:
        from distributed import as_completed
        futures = [client.submit(dwell, layout, f, amplitude, overrides, fmu_dir, pure=False)
                   for layout, f in cases]
        rows = []
        for future in as_completed(futures):
            rows.append(future.result())
            if progress is not None:
                progress(len(rows), len(cases))
    order = {layout: i for i, layout in enumerate(layouts)}
    return sorted(rows, key=lambda r: (order[r["layout"]], r["frequency_hz"]))


def write_csv(path, rows):
    """``frequency_response.csv`` (atomically): one row per layout and frequency."""
    lines = [",".join(columns())]
    for row in rows:
        lines.append(",".join(str(row[c]).lower() if isinstance(row[c], bool)
                              else format(row[c], ".10g") if isinstance(row[c], float)
                              else str(row[c]) for c in columns()))
    storage.write_text(path, "\n".join(lines) + "\n")


def crossover(rows, signal="roll"):
    """The lowest frequency [Hz] from which balanced's gain of ``signal`` is above OE's, by
    linear interpolation of the gain difference between the dwell frequencies; ``None``
    when balanced's gain stays below OE's at every frequency (or a layout is missing)."""
    unit = dict((n, u) for n, _, _, u in SIGNALS)[signal]
    key = f"{signal}_gain_{unit}_per_g"
    by = {lay: {r["frequency_hz"]: r[key] for r in rows if r["layout"] == lay}
          for lay in ("oe", "balanced")}
    freqs = sorted(set(by["oe"]) & set(by["balanced"]))
    diff = [by["balanced"][f] - by["oe"][f] for f in freqs]
    for i, d in enumerate(diff):
        if d > 0:
            if i == 0:
                return freqs[0]
            f0, f1, d0 = freqs[i - 1], freqs[i], diff[i - 1]
            return f0 + (f1 - f0) * (-d0) / (d - d0)
    return None


def bode_figure(rows, path, options, amplitude):
    """Gain and phase of roll, pitch and the drive-axle deflections against frequency, both
    layouts."""
    from matplotlib.figure import Figure

    from ..report import figure_style as style
    panels = (("roll", ("roll",)), ("pitch", ("pitch",)),
              ("drive-axle deflections", ("x_ml", "x_mr", "x_rl", "x_rr")))
    fig = Figure(figsize=(11, 10), layout="constrained")
    axes = fig.subplots(2, 3, sharex=True)
    layouts = sorted({r["layout"] for r in rows}, key=lambda lay: lay != "oe")
    units = {n: u for n, _, _, u in SIGNALS}
    for col, (title, names) in enumerate(panels):
        for li, layout in enumerate(layouts):
            mine = [r for r in rows if r["layout"] == layout]
            f = [r["frequency_hz"] for r in mine]
            for si, name in enumerate(names):
                kw = style.line_style(layout, si, len(names), len(f), li, len(layouts))
                kw["markevery"] = 1
                kw.setdefault("marker", "o")
                label = f"{style.layout_style(layout)['label']}" + (f", {name}" if len(names) > 1 else "")
                axes[0, col].plot(f, [r[f"{name}_gain_{units[name]}_per_g"] for r in mine],
                                  label=label, **kw)
                axes[1, col].plot(f, [r[f"{name}_phase_deg"] for r in mine], label=label, **kw)
        unit = units[names[0]]
        axes[0, col].set_title(title)
        axes[0, col].set_ylabel(style.axis_label("gain", f"{unit}/g"))
        axes[1, col].set_ylabel(style.axis_label("phase against a_y", "deg"))
        axes[1, col].set_xlabel(style.axis_label("frequency", "Hz"))
        for ax in axes[:, col]:
            ax.set_xscale("log")
            ax.grid(True, which="both", alpha=0.3)
        axes[0, col].legend(fontsize=7)
    fig.suptitle(f"sine-dwell frequency response, a_y amplitude {amplitude / G:g} g "
                 "(gain per g of a_y, phase of the signal against a_y)", fontsize=10)
    save_figure(path, fig, dpi=options.dpi)
    return path


def parse_frequencies(text):
    """``"0.05,0.16,2"`` -> a sorted tuple of distinct positive frequencies [Hz], their number
    and each within its bound (:data:`..inputs.limits.LIMITS`: a dwell of 1e-310 Hz would be
    ~1e310 s long; above 10 Hz is beyond the 10 ms step and the model's roll dynamics)."""
    from ..inputs.limits import LimitError, check
    parts = [v for v in str(text).split(",") if v.strip()]
    try:
        check("frequencies", len(parts), "--frequencies: the number of frequencies")
        values = [float(v) for v in parts]
    except LimitError as exc:  # (a ValueError too)
        raise FrequencyResponseError(str(exc)) from None
    except ValueError:
        raise FrequencyResponseError(f"--frequencies must be numbers in Hz separated by commas, "
                                     f"got {text!r}") from None
    if not values or not all(math.isfinite(v) and v > 0 for v in values):
        raise FrequencyResponseError(f"--frequencies must be positive frequencies in Hz, got {text!r}")
    try:
        for v in values:
            check("frequency", v, f"--frequencies {v:g} Hz")
    except LimitError as exc:
        raise FrequencyResponseError(str(exc)) from None
    return tuple(sorted(set(values)))


def _overrides(items):
    """``--set NAME=VALUE`` items as ``{name: number or text}`` (a value with a unit stays text,
    converted where the parameter is resolved)."""
    out = {}
    for item in items:
        name, sep, value = (part.strip() for part in item.partition("="))
        if not (sep and name):
            raise FrequencyResponseError(f"--set expects NAME=VALUE, got {item!r}")
        try:
            out[name] = float(value)
        except ValueError:
            out[name] = value
    return out
