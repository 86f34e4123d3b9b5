"""What can be checked of the figures without looking at them.

Every axis names a quantity in words with a unit in brackets; a legend is present and lies
clear of every axes' data area; each layout has one (colour, line style), distinct from the
other layout's; time figures shade the manoeuvre window where the scenario input is non-zero;
titles name scenario, layouts, algorithm, step and overrides; values are in the display units
(psig, in, lbf, deg, g/s); the file format and resolution follow the options.

The time figures are drawn from short synthetic results with known values (no FMUs), the bench
figures from the component benches (physics only), the sweep figures from a small table.
"""
from __future__ import annotations

import re

import numpy as np
import pandas as pd
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg

from pneumaroll.orchestrator import cli
from pneumaroll.orchestrator.report import figure_style, plots
from pneumaroll.orchestrator.records import storage
from pneumaroll.orchestrator.report.figure_style import FigureOptions
from pneumaroll.orchestrator import run
from pneumaroll.orchestrator.inputs.scenarios import load
from pneumaroll.orchestrator.sweep import plots as sweep_plots
from pneumaroll.orchestrator.sweep.spec import from_dict
from pneumaroll.results import SimulationResult
from pneumaroll.units import INCH, LBF, PSI

P_ATM = 101325.0
UNIT_LABEL = re.compile(r"^[a-z][^\[\]]*\S \[[^\[\]]+\]$")      # "airspring pressure [psig]"
RAW_NAME = re.compile(r"\b(?:[pFxv]|mdot)_[a-z]{2}\b|\b\w+\.\w+_\w+")  # p_ml, truck.x_rr


def _capturing(monkeypatch):
    written = []
    real = storage.write_figure

    def capture(path, fig, dpi=200):
        written.append((path, fig))
        real(path, fig, dpi=dpi)

    monkeypatch.setattr(storage, "write_figure", capture)
    return written


@pytest.fixture
def captured(monkeypatch):
    """Every figure written, as ``[(path, figure)]``, the files still written for real."""
    return _capturing(monkeypatch)


def synthetic(layout, scenario="cornering", algorithm="jacobi", overrides=None, stop=15.0, dt=0.05):
    """A result of the shape a run gives, with signals whose display values are known: the
    pressures sit at 70 psig, the flows at 10 g/s, roll follows the lateral input."""
    t = np.arange(0.0, stop + dt / 2, dt)
    a_y = np.array([load(scenario).input_signal("a_y")(ti) for ti in t])
    cols = {"truck.roll": 0.1 * a_y, "truck.pitch": 0.01 * a_y, "input.a_y": a_y}
    for c in ("ml", "mr", "rl", "rr"):
        cols[f"pneumatics.p_{c}"] = np.full_like(t, P_ATM + 70 * PSI)
        cols[f"pneumatics.F_{c}"] = np.full_like(t, 5000 * LBF)
        cols[f"truck.x_{c}"] = np.full_like(t, 0.5 * INCH)
    valves = ["valve"] if layout == "oe" else ["valve_left", "valve_right"]
    for v in valves:
        cols[f"pneumatics.mdot_{v}"] = np.full_like(t, 0.010)
    meta = {"scenario": scenario, "layout": layout, "algorithm": algorithm, "step": 0.001,
            "overrides": overrides or {}, "p_atm": P_ATM}
    return SimulationResult.from_columns(t, cols, metadata=meta)


def _drawn(fig):
    FigureCanvasAgg(fig)
    fig.canvas.draw()
    return fig.canvas.get_renderer()


def _legends(fig):
    return list(fig.legends) + [ax.get_legend() for ax in fig.axes if ax.get_legend()]


def check_figure(fig):
    """The checks every figure passes; returns ``{layout: (colour, linestyle)}``."""
    renderer = _drawn(fig)
    for ax in fig.axes:
        assert UNIT_LABEL.match(ax.get_ylabel()), ax.get_ylabel()
        if ax.get_xlabel():
            assert UNIT_LABEL.match(ax.get_xlabel().replace("\n", " ")), ax.get_xlabel()
    assert UNIT_LABEL.match(fig.axes[-1].get_xlabel().replace("\n", " "))
    page = fig.bbox
    texts = [fig._suptitle] + [t for ax in fig.axes for t in (ax.title, ax.xaxis.label, ax.yaxis.label)]
    for text in texts:  # nothing cut off at the edge of the page
        if text is not None and text.get_text():
            box = text.get_window_extent(renderer)
            assert page.x0 - 1 <= box.x0 and box.x1 <= page.x1 + 1 and box.y1 <= page.y1 + 1, text
    if fig._suptitle is not None:  # the title clear of the panels and their titles
        box = fig._suptitle.get_window_extent(renderer)
        for ax in fig.axes:
            assert not box.overlaps(ax.get_window_extent(renderer))
            assert not box.overlaps(ax.title.get_window_extent(renderer))
    legends = _legends(fig)
    assert legends, "no legend"
    for legend in legends:
        box = legend.get_window_extent(renderer)
        assert page.x0 <= box.x0 and box.x1 <= page.x1 + 1 and page.y0 <= box.y0, "legend cut off"
        for ax in fig.axes:
            assert not box.overlaps(ax.get_window_extent(renderer)), \
                f"legend {[t.get_text() for t in legend.get_texts()]} overlaps {ax.get_ylabel()!r}"
        for text in legend.get_texts():
            assert not RAW_NAME.search(text.get_text()), text.get_text()
    return check_line_styles(fig)


def _dashes(line):
    """A line's dash pattern (``get_linestyle`` names every custom pattern ``"--"``)."""
    offset, pattern = line._unscaled_dash_pattern
    return line.get_linestyle(), offset, tuple(pattern or ())


def check_line_styles(fig):
    """Every line can be told from every other of its panel without colour: the signals of one
    layout by line style, the layouts by width, marker or line style (and by colour too).
    Returns ``{layout: (colour, linestyle)}`` of the lines of one signal per layout."""
    styles, points, colours = {}, {}, {}
    for ax in fig.axes:
        lines = {}
        for line in ax.get_lines():
            label = line.get_label()
            if label.startswith("_"):
                continue
            layout = re.split(r"[,:]", label)[0]
            if line.get_linestyle() == "None":  # points only: told apart by colour and marker
                points.setdefault(layout, set()).add((line.get_color(), line.get_marker()))
                continue
            lines.setdefault(layout, []).append(line)
            colours.setdefault(layout, line.get_color())
        for layout, own in lines.items():
            assert len({line.get_color() for line in own}) == 1, f"{layout}: several colours"
            assert len({(_dashes(line), line.get_linewidth()) for line in own}) == len(own), \
                f"{layout}: signals share a line style in {ax.get_ylabel()!r}"
            if len(own) == 1:
                styles.setdefault(layout, set()).add((own[0].get_color(), own[0].get_linestyle()))
        looks = {layout: {(_dashes(line), line.get_linewidth(), line.get_marker()) for line in own}
                 for layout, own in lines.items()}
        for a in looks:
            for b in looks:
                assert a == b or not looks[a] & looks[b], f"{a} and {b} alike without colour"
        assert len({own[0].get_color() for own in lines.values()}) == len(lines)
    for kinds in (styles, points):
        for layout, seen in kinds.items():
            assert len(seen) == 1, f"{layout}: several styles {seen}"
        # The layouts told apart by colour *and* style (the input has a panel of its own)
        pairs = [next(iter(s)) for layout, s in kinds.items() if layout != "input"]
        assert len({c for c, _ in pairs}) == len({ls for _, ls in pairs}) == len(pairs), kinds
    return {layout: next(iter(styles[layout]))[1] if layout in styles else None
            for layout in colours}


def _title(fig):
    return fig._suptitle.get_text()


def _windows(ax):
    return sorted((round(p.get_x(), 6), round(p.get_x() + p.get_width(), 6)) for p in ax.patches
                  if p.get_gid() == figure_style.WINDOW_GID)


def _draw(tmp_path_factory, algorithm):
    results = {lay: synthetic(lay, algorithm=algorithm, overrides={"truck.r_phi": 1.2})
               for lay in ("oe", "balanced")}
    with pytest.MonkeyPatch.context() as mp:
        written = _capturing(mp)
        paths = plots.time_figures(results, tmp_path_factory.mktemp(algorithm), FigureOptions(dpi=30),
                                   load("cornering"))
    assert [p.name for p in paths] == [f"{f.stem}.png" for f in plots.VEHICLE_FIGURES] + [
        f"{plots.VEHICLE_FIGURES[-1].stem}{plots.WHOLE_RUN}.png"]
    return {path.stem: fig for path, fig in written}


@pytest.fixture(scope="module")
def cornering(tmp_path_factory):
    """The cornering figures of both layouts (co-simulation), by file stem."""
    return _draw(tmp_path_factory, "jacobi")


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The same figures from results marked as the monolithic reference."""
    return _draw(tmp_path_factory, "monolithic")


def test_time_figures_of_both_layouts(cornering):
    assert len(cornering) == len(plots.VEHICLE_FIGURES) + 1
    for path, fig in cornering.items():
        styles = check_figure(fig)
        assert {"OE", "balanced"} <= set(styles)
        title = _title(fig)
        for words in ("cornering", "OE and balanced", "co-simulation, Jacobi", "H = 1 ms",
                      "truck.r_phi = 1.2"):
            assert words in title, (path, title)
        for ax in fig.axes:  # the trapezoid is non-zero from 2 s to the end of its ramp at 7.2 s
            assert _windows(ax) == [(2.0, 7.2)], (path, ax.get_ylabel())


def test_values_are_in_display_units(cornering):
    expected = {"fig15_16_pressures": (70.0, "[psig]"), "fig15_16_forces": (5000.0, "[lbf]"),
                "fig17_deflections": (0.5, "[in]"), "fig18_valve_flows": (10.0, "[g/s]")}
    for stem, fig in cornering.items():
        if stem in expected:
            value, unit = expected[stem]
            for ax in fig.axes[1:]:  # below the input panel
                assert ax.get_ylabel().endswith(unit)
                for line in ax.get_lines():
                    if not (line.get_gid() or "").startswith("limit-"):  # the stroke limits
                        np.testing.assert_allclose(line.get_ydata(), value, rtol=1e-12)
    roll = cornering["fig19_roll_pitch"].axes[1]
    oe = next(line for line in roll.get_lines() if line.get_label() == "OE")
    np.testing.assert_allclose(oe.get_ydata().min(), np.degrees(0.1 * -0.15 * 9.80665), rtol=1e-9)


def _limits(ax):
    return {line.get_gid(): line.get_ydata()[0] for line in ax.get_lines()
            if (line.get_gid() or "").startswith("limit-")}


def test_the_deflection_panels_draw_the_stroke_limits(cornering, tmp_path, captured):
    """Dashed lines at the bump stop (+3.5 in) and the rebound limit (-4.5 in), in inches and
    labelled; a run's own stroke (an override, in its metadata) moves its line."""
    for ax in cornering["fig17_deflections"].axes[1:]:
        assert _limits(ax) == pytest.approx({"limit-stroke_jounce": 3.5, "limit-stroke_rebound": -4.5})
        assert {line.get_linestyle() for line in ax.get_lines() if line.get_gid()} == {"--"}
        assert {"bump stop +3.5 in", "rebound limit -4.5 in"} <= {t.get_text() for t in ax.texts}
        lo, hi = ax.get_ylim()
        assert lo < -4.5 and hi > 3.5
    assert all(not _limits(ax) for ax in cornering["fig19_roll_pitch"].axes)
    r = synthetic("oe")
    r.metadata["parameters"] = {"pneumatics": {"stroke_jounce": 2 * INCH, "stroke_rebound": 3 * INCH}}
    plots.time_figure({"oe": r}, plots.VEHICLE_FIGURES[2], tmp_path / "d.png", FigureOptions(dpi=30))
    (_, fig), = captured
    assert _limits(fig.axes[1]) == pytest.approx({"limit-stroke_jounce": 2.0, "limit-stroke_rebound": -3.0})


def test_legend_names_signals_in_words(cornering):
    fig = cornering["fig15_16_pressures"]
    texts = [t.get_text() for t in fig.axes[1].get_legend().get_texts()]
    assert texts == ["manoeuvre (input non-zero)", "OE, middle-left airspring",
                     "OE, rear-left airspring", "balanced, middle-left airspring",
                     "balanced, rear-left airspring"]
    flows = cornering["fig18_valve_flows"]
    texts = [t.get_text() for t in flows.axes[1].get_legend().get_texts()]
    assert "OE, leveling valve" in texts and "balanced, right-side leveling valve" in texts


def test_coinciding_signals_keep_distinct_markers(cornering):
    """The front and rear airsprings coincide here: their markers sit at different points."""
    lines = cornering["fig15_16_pressures"].axes[1].get_lines()
    assert len({line.get_marker() for line in lines}) == 2
    assert len({line.get_markevery()[0] for line in lines}) == len(lines) == 4


def test_window_from_recorded_input_without_scenario(tmp_path, captured):
    plots.time_figure({"oe": synthetic("oe")}, plots.VEHICLE_FIGURES[-1], tmp_path / "roll.png",
                      FigureOptions(dpi=30))
    (_, fig), = captured
    assert [_windows(ax) for ax in fig.axes] == [[(2.0, 7.2)]] * 3  # input, roll, pitch


def test_bump_windows_are_the_two_road_bumps(tmp_path, captured):
    results = {lay: synthetic(lay, scenario="bump", stop=3.0, dt=0.01) for lay in ("oe", "balanced")}
    plots.time_figures(results, tmp_path, FigureOptions(dpi=30), load("bump"))
    assert [p.stem for p, _ in captured] == [f.stem for f in plots.BUMP_FIGURES] + [
        f"{plots.BUMP_FIGURES[-1].stem}{plots.WHOLE_RUN}"]
    for _, fig in captured:
        check_figure(fig)
        for ax in fig.axes:  # half-sines at 0.5 s and 0.82 s, 0.06 s long
            assert _windows(ax) == [(0.5, 0.56), (0.82, 0.88)]


def test_reference_titled_as_reference(cornering, reference):
    for stem, c in cornering.items():
        r = reference[stem]
        assert "monolithic reference" in _title(r) and "co-simulation" not in _title(r).replace(
            "not co-simulation", "")
        assert "monolithic" not in _title(c)
        assert "H = " not in _title(r)
        assert _title(c) != _title(r)


@pytest.mark.parametrize("scenario, stem", [("airspring-bench", "fig06_airspring_bench"),
                                            ("valve-bench", "fig08_valve_bench")])
def test_bench_figures(tmp_path, captured, scenario, stem):
    results = {lay: run(scenario, lay) for lay in ("oe", "balanced")}
    paths = plots.COMPARISON_FIGURES[scenario](results, tmp_path, FigureOptions(dpi=30))
    assert [p.name for p in paths] == [f"{stem}.png"]
    (_, fig), = captured
    styles = check_figure(fig)
    assert set(styles) == {"OE", "balanced"}
    assert "paper Fig" in _title(fig) and "OE and balanced" in _title(fig)


def test_airspring_bench_is_at_70_psig_at_design_height(tmp_path, captured):
    plots.airspring_bench_figure({"oe": run("airspring-bench", "oe")}, tmp_path / "a.png",
                                 FigureOptions(dpi=30))
    (_, fig), = captured
    pressure = fig.axes[1].get_lines()[0]
    assert fig.axes[1].get_ylabel() == "airspring pressure [psig]"
    np.testing.assert_allclose(np.interp(0.0, pressure.get_xdata(), pressure.get_ydata()), 70.0,
                               rtol=1e-3)


@pytest.mark.parametrize("fmt, magic", [("png", b"\x89PNG"), ("svg", b"<?xml"), ("pdf", b"%PDF")])
def test_file_format_follows_the_option(tmp_path, fmt, magic):
    figure = plots.VEHICLE_FIGURES[-1]
    path = plots.time_figure({"oe": synthetic("oe")}, figure, FigureOptions(fmt).path(tmp_path, "roll"),
                             FigureOptions(fmt, dpi=40), load("cornering"))
    assert path.suffix == f".{fmt}" and path.read_bytes().startswith(magic)


def test_dpi_sets_the_png_size(tmp_path):
    from PIL import Image
    path, = plots.run_figures(run("airspring-bench", "oe"), tmp_path, FigureOptions(dpi=50))
    with Image.open(path) as image:
        assert image.size == (13.0 * 50, 3.8 * 50)


def test_cli_format_dpi_and_no_plots(tmp_path, capsys):
    out = tmp_path / "pdf"
    assert cli.main(["run", "airspring-bench", "--layout", "oe", "--out", str(out), "--quiet",
                     "--format", "pdf", "--dpi", "72"]) == 0
    assert (out / "airspring_bench.pdf").read_bytes().startswith(b"%PDF")
    assert not list(out.glob("*.png"))
    bare = tmp_path / "bare"
    assert cli.main(["compare", "valve-bench", "--out", str(bare), "--quiet", "--no-plots"]) == 0
    assert not [p for p in bare.rglob("*") if p.suffix in (".png", ".svg", ".pdf")]
    assert (bare / "valve-bench" / "oe" / "summary.json").is_file()
    assert cli.main(["compare", "valve-bench", "--out", str(bare), "--quiet", "--format", "svg"]) == 0
    assert (bare / "valve-bench" / "fig08_valve_bench.svg").is_file()
    capsys.readouterr()
    assert cli.main(["run", "airspring-bench", "--layout", "oe", "--format", "jpg"]) == 2
    assert "invalid choice: 'jpg'" in capsys.readouterr().err
    assert cli.main(["run", "airspring-bench", "--layout", "oe", "--dpi", "0"]) == 2


def test_figure_options_reject_bad_values():
    from pneumaroll.errors import UserError
    with pytest.raises(UserError, match="unknown figure format 'gif'"):
        FigureOptions("gif")
    with pytest.raises(UserError, match="figure dpi: must be a number >= 1, got 0"):
        FigureOptions("png", 0)


def _sweep_frame():
    rows = []
    for lay, base in (("oe", 4.0), ("balanced", 1.7)):
        for d in (0.004, 0.006, 0.008):
            for band in (0.002, 0.004):
                rows.append({"layout": lay, "pneumatics.hose_diameter": d,
                             "pneumatics.dead_band": band, "status": "finished",
                             "peak_roll_deg": base + 100 * d + 10 * band})
    return pd.DataFrame(rows)


def test_sweep_figures(tmp_path, captured):
    spec = from_dict({"scenario": "cornering", "step": 0.001, "fixed": {"truck.r_phi": 1.2},
                      "parameters": {"pneumatics.hose_diameter": [0.004, 0.006, 0.008],
                                     "pneumatics.dead_band": [0.002, 0.004]}}, source="hoses.toml")
    paths = sweep_plots.sweep_figures(_sweep_frame(), list(spec.swept), ["peak_roll_deg"], tmp_path,
                                      title="cornering", options=FigureOptions("svg", 40),
                                      settings=sweep_plots.settings_text(spec))
    assert [p.name for p in paths] == ["peak_roll_deg.svg"]
    (_, fig), = captured
    check_figure(fig)
    axes = [ax for ax in fig.axes if ax.get_ylabel()]
    assert [ax.get_xlabel() for ax in axes] == ["hose inner diameter [in]", "leveling-valve dead band [in]"]
    assert axes[0].get_ylabel() == "peak roll angle [deg]"
    # the x axis is in inches: 4 mm hoses at 0.157 in
    mean = next(line for line in axes[0].get_lines() if line.get_label() == "OE: mean over the other parameters")
    np.testing.assert_allclose(mean.get_xdata(), np.array([4, 6, 8]) / 25.4)
    np.testing.assert_allclose(mean.get_ydata(), 4.0 + 100 * np.array([0.004, 0.006, 0.008]) + 0.03)
    texts = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "OE: one combination of the other parameters" in texts
    assert "balanced: mean over the other parameters" in texts
    title = _title(fig)
    assert "hoses.toml" in title and "truck.r_phi = 1.2" in title and "H = 1 ms" in title


def test_sweep_figure_of_random_samples(tmp_path, captured):
    """Many distinct values: one point per case, and the binned means (V0 plotted in in3)."""
    rng = np.random.default_rng(1)
    v0 = rng.uniform(0.008, 0.016, 40)
    df = pd.DataFrame({"layout": ["oe", "balanced"] * 20, "pneumatics.V0": v0,
                       "status": "finished", "peak_roll_deg": 100 * v0})
    sweep_plots.sweep_figures(df, ["pneumatics.V0"], ["peak_roll_deg"], tmp_path, title="cornering",
                              options=FigureOptions(dpi=30))
    (_, fig), = captured
    check_figure(fig)
    ax = fig.axes[0]
    assert ax.get_xlabel() == "airspring volume at design height [in3]"
    points = next(line for line in ax.get_lines() if line.get_label() == "OE: one case")
    np.testing.assert_allclose(points.get_xdata(), v0[::2] / 0.0254**3)
    means = next(line for line in ax.get_lines()
                 if line.get_label() == "OE: mean over 8 bins of equal case counts")
    assert len(means.get_xdata()) == 8
    np.testing.assert_allclose(means.get_ydata(), 100 * means.get_xdata() * 0.0254**3)


# ------------------------------------------------------------- showing the manoeuvre
def _settling(layout, stop=60.0, dt=0.05, tau=1.0):
    """Cornering with a roll that follows the input and then decays with ``tau`` after 7.2 s."""
    r = synthetic(layout, stop=stop, dt=dt)
    t = r.time
    roll = np.where(t < 7.2, np.asarray(r["truck.roll"]),
                    0.1 * -0.15 * 9.80665 * np.exp(-(t - 7.2) / tau))
    cols = {n: np.asarray(r[n]) for n in r.names if n != "time"}
    cols["truck.roll"] = roll
    return SimulationResult.from_columns(t, cols, metadata=r.metadata)


def test_every_time_figure_has_the_input_on_top(cornering):
    for stem, fig in cornering.items():
        top = fig.axes[0]
        assert top.get_title(loc="left") == "input" and top.get_ylabel() == "lateral acceleration [g]"
        line, = [line for line in top.get_lines() if not line.get_label().startswith("_")]
        assert line.get_ydata().min() == pytest.approx(-0.15)  # the 0.15 g right-hand turn


def test_time_axis_shows_the_manoeuvre_and_its_settling(tmp_path, captured):
    results = {lay: _settling(lay) for lay in ("oe", "balanced")}
    plots.time_figures(results, tmp_path, FigureOptions(dpi=30), load("cornering"))
    figs = {p.stem: fig for p, fig in captured}
    lo, hi = figs["fig19_roll_pitch"].axes[0].get_xlim()
    # From before the turn (2 s) to after the roll is within 5 % of its excursion (7.2 s +
    # 3 tau): the 60 s run is not squeezed into a fifth of the width.
    assert 0.0 < lo < 2.0 and 7.2 + 3.0 < hi < 14.0
    assert figs[f"fig19_roll_pitch{plots.WHOLE_RUN}"].axes[0].get_xlim() == (0.0, 60.0)


def test_left_and_right_panels_share_a_y_range(tmp_path, captured):
    r = synthetic("oe")
    cols = {n: np.asarray(r[n]) for n in r.names if n != "time"}
    for c in ("mr", "rr"):
        cols[f"pneumatics.p_{c}"] = cols[f"pneumatics.p_{c}"] + 20 * PSI
    r = SimulationResult.from_columns(r.time, cols, metadata=r.metadata)
    plots.time_figure({"oe": r}, plots.VEHICLE_FIGURES[0], tmp_path / "p.png", FigureOptions(dpi=30))
    (_, fig), = captured
    left, right = fig.axes[1], fig.axes[2]
    assert left.get_ylim() == right.get_ylim()
    assert left.get_ylim()[0] < 70 and left.get_ylim()[1] > 90


def test_a_run_outside_the_validity_is_marked(tmp_path, captured):
    from pneumaroll.parameters import PneumaticParams
    r = synthetic("oe")
    cols = {n: np.asarray(r[n]) for n in r.names if n != "time"}
    beyond = (r.time >= 3.0) & (r.time <= 4.0)
    cols["truck.x_ml"] = np.where(beyond, PneumaticParams().stroke_jounce + 0.01, 0.5 * INCH)
    r = SimulationResult.from_columns(r.time, cols, metadata=r.metadata)
    plots.time_figure({"oe": r}, plots.VEHICLE_FIGURES[2], tmp_path / "x.png", FigureOptions(dpi=30))
    (_, fig), = captured
    check_figure(fig)
    assert "OUTSIDE THE MODEL'S VALIDITY" in _title(fig) and "x_ml" in _title(fig)
    hatched = [(round(p.get_x(), 6), round(p.get_x() + p.get_width(), 6)) for p in fig.axes[1].patches
               if p.get_gid() == figure_style.INVALID_GID]
    assert hatched == [(3.0, 4.0)]
    clean = synthetic("oe")
    captured.clear()
    plots.time_figure({"oe": clean}, plots.VEHICLE_FIGURES[2], tmp_path / "y.png", FigureOptions(dpi=30))
    (_, fig), = captured
    assert "VALIDITY" not in _title(fig)


def test_a_crowded_panel_labels_the_lines_at_their_ends(tmp_path, captured):
    crowded = plots.TimeFigure("all_pressures", "every airspring pressure", (
        plots.Panel("all four airsprings", "airspring pressure", ("pneumatics.p_*",)),))
    results = {lay: synthetic(lay) for lay in ("oe", "balanced")}
    plots.time_figure(results, crowded, tmp_path / "all.png", FigureOptions(dpi=60))
    (_, fig), = captured
    renderer = _drawn(fig)
    ax = fig.axes[1]
    labels = [t for t in ax.texts if t.get_gid() == figure_style.DIRECT_LABEL_GID]
    assert sorted(t.get_text() for t in labels) == sorted(
        line.get_label() for line in ax.get_lines() if not line.get_label().startswith("_"))
    assert len(labels) == 8
    boxes = [t.get_window_extent(renderer) for t in labels]
    assert not any(a.overlaps(b) for i, a in enumerate(boxes) for b in boxes[i + 1:])
    assert all(box.x0 >= ax.get_window_extent(renderer).x1 for box in boxes)  # outside the data
    legend = ax.get_legend()
    assert [t.get_text() for t in legend.get_texts()] == ["manoeuvre (input non-zero)"]
    check_line_styles(fig)


def test_a_negative_flow_says_what_it_means(cornering):
    assert "negative: it exhausts" in cornering["fig18_valve_flows"].axes[1].get_title(loc="left")


def test_undetermined_sweep_points_are_drawn_as_such(tmp_path, captured):
    df = _sweep_frame()
    gone = (df["layout"] == "oe") & (df["pneumatics.hose_diameter"] == 0.006) & (
        df["pneumatics.dead_band"] == 0.002)
    df.loc[gone, "peak_roll_deg"] = np.nan
    sweep_plots.sweep_figures(df, ["pneumatics.hose_diameter", "pneumatics.dead_band"],
                              ["peak_roll_deg"], tmp_path, options=FigureOptions(dpi=30))
    (_, fig), = captured
    ax = fig.axes[0]
    marked = [line for line in ax.get_lines() if line.get_gid() == sweep_plots.UNDETERMINED_GID]
    assert len(marked) == 1 and marked[0].get_label() == "OE: undetermined (reason in the table)"
    np.testing.assert_allclose(marked[0].get_xdata(), [0.006 / 0.0254])
    mean = next(line for line in ax.get_lines() if line.get_label() == "OE: mean over the other parameters")
    assert np.isnan(mean.get_ydata()[1]) and not np.isnan(mean.get_ydata()[[0, 2]]).any()


def test_work_precision_has_one_line_per_configuration_and_the_legend_outside(tmp_path, captured,
                                                                             monkeypatch):
    from pneumaroll.orchestrator.studies import convergence
    monkeypatch.setattr(convergence, "write_figure", lambda path, fig: captured.append((path, fig)),
                        raising=False)
    from pneumaroll.orchestrator.records import storage as st
    monkeypatch.setattr(st, "write_figure", lambda path, fig, dpi=200: captured.append((path, fig)))
    points = [{"configuration": f"config {c}", "max_substep_s": 0.001, "substep_tolerance": 0.0,
               "success": True, "error": 1e-3 / (k + 1) / (c + 1), "extrapolation": c % 3,
               "wall_s": 0.1 * (k + 1), "cpu_s": 0.1 * (k + 1), "tolerance": None,
               "step_s": 0.01 / (k + 1)} for c in range(25) for k in range(3)]
    res = {"points": points, "clock": "wall", "scenario": "cornering", "layout": "oe",
           "stop_time_s": 10.0, "reference": {"wall_s": 1.0}}
    convergence.work_precision_figure(res, tmp_path / "wp.png")
    (_, fig), = captured
    renderer = _drawn(fig)
    ax = fig.axes[0]
    lines = [line for line in ax.get_lines() if not line.get_label().startswith("_")]
    assert len(lines) == 25 and all(len(line.get_xdata()) == 3 for line in lines)  # joined
    looks = {(line.get_color(), line.get_marker(), _dashes(line)) for line in lines}
    assert len(looks) == 25  # no two configurations alike
    legend = ax.get_legend()
    assert not legend.get_window_extent(renderer).overlaps(ax.get_window_extent(renderer))
    assert legend.get_window_extent(renderer).x1 <= fig.bbox.x1 + 1


@pytest.mark.parametrize("algorithm, reference", [("monolithic", True), ("jacobi", False),
                                                  ("adaptive", False), ("a-future-master", False)])
def test_titles_name_the_reference_by_the_algorithms_capability(algorithm, reference):
    """The title says "reference" and leaves the step out for an algorithm the registry says is
    not coupled, whatever its name."""
    from pneumaroll.orchestrator.engine.registry import ALGORITHMS
    from pneumaroll.results import SimulationResult
    if algorithm in ALGORITHMS:
        assert ALGORITHMS[algorithm].coupled is not reference
    data = np.zeros(2, dtype=[("time", float), ("truck.roll", float)])
    result = SimulationResult(data, metadata={"algorithm": algorithm, "step": 0.002})
    prefix = plots._prefix({"oe": result}, "cornering")
    assert prefix == ("cornering, monolithic reference: " if reference else "cornering: ")
    assert ("H = 2 ms" in figure_style.settings_line({"oe": result})) is not reference


def test_a_far_reference_point_is_drawn_at_the_edge_with_its_value():
    """OE far from the designs (as in the shipped optimisation: 4.34 deg, 54 g against a front
    within 1.5-1.75 deg) would squeeze them into 15 % of the width: the axes zoom to the
    designs and balanced, OE sits at the edge with an arrow and its value."""
    from matplotlib.figure import Figure
    from pneumaroll.orchestrator.design import plots as design_plots
    rng = np.random.default_rng(0)
    designs = np.column_stack([rng.uniform(1.5, 1.75, 40), rng.uniform(14, 42, 40)])
    refs = {"oe": (4.34, 54.1), "balanced": (1.68, 29.6)}
    limits = design_plots._zoomed_limits(designs, refs)
    (x0, x1), (y0, y1) = limits
    assert x0 < 1.5 and 1.75 < x1 < 1.8 and y1 < 45  # the designs fill the axes
    assert (1.75 - 1.5) / (x1 - x0) > 0.8
    assert design_plots._inside(refs["balanced"], limits) and not design_plots._inside(refs["oe"], limits)
    ax = Figure().add_subplot()
    edge = design_plots._at_the_edge(ax, "oe", refs["oe"], limits, ("deg", "g"))
    assert edge == (x1, y1)
    note, = [t for t in ax.texts if t.get_gid() == "reference-oe-offscale"]
    assert "OE off scale" in note.get_text() and "4.34 deg, 54.1 g" in note.get_text()
    assert note.arrow_patch is not None
    near = {"oe": (1.9, 45.0), "balanced": (1.68, 29.6)}  # near: the automatic limits show all
    assert design_plots._zoomed_limits(designs, near) is None


@pytest.mark.parametrize("layout", ["oe", "balanced", "examples/layouts/balanced_aux.toml"])
def test_hose_labels_lie_clear_of_the_node_markers(layout):
    """Every hose has its label (name, diameter, length) on a white box drawn above the nodes,
    and no label box overlaps an airspring's, volume's, valve's or tank's marker or another
    label (the short hoses beside an airspring were hidden under its circle)."""
    from pathlib import Path
    from pneumaroll.orchestrator.inputs.layout_files import resolve_layout
    from pneumaroll.orchestrator.report.layout_drawing import layout_figure
    spec = str(Path(__file__).resolve().parent.parent / layout) if layout.endswith(".toml") else layout
    plumbing = resolve_layout(spec)
    fig = layout_figure(plumbing)
    ax = fig.axes[0]
    fig.canvas.draw()  # as it is saved
    renderer = fig.canvas.get_renderer()
    labels = [t for t in ax.texts if (t.get_gid() or "").startswith("hose-label-")]
    assert sorted(t.get_gid() for t in labels) == sorted(f"hose-label-{h.name}" for h in plumbing.hoses)
    markers = []
    for collection in ax.collections:
        if collection.get_label() in ("airspring", "volume", "leveling valve", "tank (check valve)"):
            half = np.sqrt(collection.get_sizes()[0]) / 2 * fig.dpi / 72
            for x, y in ax.transData.transform(collection.get_offsets()):
                markers.append((x - half, y - half, x + half, y + half))
    assert len(markers) >= 6
    boxes = [label.get_bbox_patch().get_window_extent(renderer).extents for label in labels]

    def overlap(a, b):
        return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]
    for k, (label, box) in enumerate(zip(labels, boxes)):
        assert label.get_zorder() > max(c.get_zorder() for c in ax.collections)
        assert label.get_bbox_patch().get_facecolor()[:3] == (1.0, 1.0, 1.0)
        assert not any(overlap(box, m) for m in markers), label.get_text()
        assert not any(overlap(box, other) for other in boxes[k + 1:]), label.get_text()
