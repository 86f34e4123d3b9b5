"""Ride measures (orchestrator/report/ride.py, src/pneumaroll/ride_response.py; docs/model.md
9): the ISO 2631-1 weightings against the standard's table, RMS and VDV, the body's
accelerations from the equations of motion, and the linear truck's RMS response to a random
road against the analytic integral of |H|^2 S."""
from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from pneumaroll import road, ride_response
from pneumaroll.airspring import Airspring
from pneumaroll.interface import ALL_CORNERS
from pneumaroll.orchestrator.report import ride
from pneumaroll.parameters import PneumaticParams, TruckParams
from pneumaroll.truck import N_DOF, TruckModel

# ISO 2631-1:1997 Table 3: the weighting factors x 1000 at one-third-octave band centres
BANDS = (0.1, 0.2, 0.5, 1.0, 2.0, 4.0, 5.0, 6.3, 8.0, 10.0, 16.0, 31.5, 63.0, 80.0)
WK_TABLE = (31.2, 121, 418, 482, 531, 967, 1039, 1054, 1036, 988, 768, 405, 186, 132)
WD_TABLE = (62.4, 243, 853, 1011, 890, 512, 409, 323, 253, 202, 125, 63.2, 29.5, 21.1)
TABLE_TOLERANCE = 0.01
"""The table gives three significant figures (0.5 % at its coarsest here); the filters must
meet it to 1 %, well inside the +-1 dB (12 %) an instrument's weighting may deviate in ISO 8041."""


@pytest.mark.parametrize("weighting, table", [(ride.WK, WK_TABLE), (ride.WD, WD_TABLE)])
def test_weightings_match_the_standards_table(weighting, table):
    gain = np.abs(weighting.response(np.array(BANDS))) * 1000
    assert gain == pytest.approx(np.array(table, dtype=float), rel=TABLE_TOLERANCE)


def test_weighted_rms_and_vdv_of_a_sine_are_the_closed_forms():
    dt, T, f, amplitude = 0.002, 20.0, 4.0, 2.0
    t = np.arange(0.0, T, dt)
    a_w = ride.weighted(amplitude * np.sin(2 * np.pi * f * t), dt, ride.WK)
    gain = abs(ride.WK.response(f))
    assert ride.rms(a_w) == pytest.approx(amplitude * gain / np.sqrt(2), rel=1e-9)
    # VDV of a sine of amplitude A over T: (3/8 A^4 T)^(1/4)
    assert ride.vdv(a_w, dt) == pytest.approx((3 / 8 * (amplitude * gain) ** 4 * T) ** 0.25, rel=1e-6)


def test_body_accelerations_are_the_truck_equations_of_motion():
    """From compressions, rates, airspring forces and a_y alone: the body rows of A s + B u."""
    model = TruckModel(TruckParams())
    rng = np.random.default_rng(2)
    states = rng.normal(0.0, 0.01, (50, 2 * N_DOF))
    inputs = np.column_stack([rng.normal(0.0, 2000.0, (50, 4)), rng.normal(0.0, 1.0, 50),
                              rng.normal(0.0, 0.01, (50, 6))])
    x = model.T @ states[:, :N_DOF].T
    v = model.T @ states[:, N_DOF:].T
    got = ride.body_accelerations(model, states[:, :3].T, x, v, inputs[:, :4].T, inputs[:, 4])
    expected = (model.A @ states.T + model.B @ inputs.T)[N_DOF:N_DOF + 3]
    assert np.allclose(got, expected, rtol=1e-9, atol=1e-9)


def test_the_seat_is_above_the_front_axle_left_of_centre():
    p = TruckParams()
    assert ride.seat_position(p) == (-p.a, 0.5)


RESPONSE_TOLERANCE = 0.06
"""The time-domain RMS of one 300 s record scatters about the expected value by the
statistical error of a finite record (about 1 / sqrt(bandwidth x duration): 2-4 % here)."""


def test_linear_truck_rms_on_a_random_road_matches_the_transfer_function_integral():
    """The truck's own matrices, drive airsprings closed and linearised (their small-signal
    rate), simulated exactly (first-order hold) over a seeded class-C road at 80 km/h, against
    ``integral H S H^H df`` with the road's cross-spectra (coherence, axle delays)."""
    p, speed, duration, dt = TruckParams(), 80 / 3.6, 300.0, 0.002
    rate = Airspring.from_params(PneumaticParams()).small_signal_rate()
    seat = ride.seat_position(p)
    expected = ride_response.analytic_rms(p, rate, "C", speed, seat,
                                          {"seat_vertical_acceleration": ride.WK.response})
    model = TruckModel(p)
    A, B = ride_response.closed_spring_system(model, rate)
    C, D, names = ride_response.output_rows(model, A, B, seat)
    profile = road.generate("C", max(road.axle_offsets(p)) + speed * duration + 1.0, seed=7)
    tables = road.corner_tables(profile, speed, p, duration)
    t = np.arange(0.0, duration, dt)
    z_r = np.column_stack([np.interp(t, *tables[c]) for c in ALL_CORNERS])
    discrete = signal.cont2discrete((A, B, C, D), dt, method="foh")
    _, y, _ = signal.dlsim(signal.dlti(*discrete[:4], dt=dt), z_r, t=t)
    steady = t > 10.0
    for i, name in enumerate(names):
        assert np.std(y[steady, i]) == pytest.approx(expected[name], rel=RESPONSE_TOLERANCE), name
    a_w = ride.rms(ride.weighted(y[steady, 3], dt, ride.WK))
    assert a_w == pytest.approx(expected["seat_vertical_acceleration_weighted"], rel=RESPONSE_TOLERANCE)


TRANSMISSIBILITY_TOLERANCE = 0.15
"""The PSD ratio of one 120 s record averaged over a 1 Hz band scatters by a few per cent
(about 1 / sqrt(2 x segments x bins): 4 % here); 15 % leaves room for the leakage of a 4 s
segment where the transfer function falls steeply."""


def test_the_transmissibility_figures_estimate_is_the_transfer_functions():
    """The seat's acceleration over the front axle's road acceleration (ride_plots.psd_ratio),
    from the linear truck simulated on a class-C road at 80 km/h, against
    ``sqrt(H S H^H / ((2 pi f)^4 w S w^T))`` (``w``: the mean of the front wheels' heights)."""
    from pneumaroll.orchestrator.report.ride_plots import psd_ratio
    p, speed, duration, dt = TruckParams(), 80 / 3.6, 120.0, 0.002
    rate = Airspring.from_params(PneumaticParams()).small_signal_rate()
    model = TruckModel(p)
    A, B = ride_response.closed_spring_system(model, rate)
    C, D, _ = ride_response.output_rows(model, A, B, ride.seat_position(p))
    profile = road.generate("C", max(road.axle_offsets(p)) + speed * duration + 1.0, seed=3)
    tables = road.corner_tables(profile, speed, p, duration)
    t = np.arange(0.0, duration, dt)
    z_r = np.column_stack([np.interp(t, *tables[c]) for c in ALL_CORNERS])
    discrete = signal.cont2discrete((A, B, C[3:4], D[3:4]), dt, method="foh")
    _, seat, _ = signal.dlsim(signal.dlti(*discrete[:4], dt=dt), z_r, t=t)
    front = z_r[:, :2].mean(axis=1)
    road_accel = np.gradient(np.gradient(front, dt), dt)
    steady = t > 10.0
    f, T = psd_ratio(seat[steady, 0], road_accel[steady], dt)
    w = np.array([0.5, 0.5, 0, 0, 0, 0])
    for centre in (1.0, 2.0, 4.0, 8.0):
        band = np.linspace(centre - 0.5, centre + 0.5, 21)
        H = ride_response.frequency_response(A, B, C[3:4], D[3:4], band)
        S = ride_response.road_input_spectrum("C", speed, p, band)
        seat_power = np.real(np.einsum("fij,fjk,fik->fi", H, S, np.conj(H)))[:, 0]
        road_power = np.real(np.einsum("i,fij,j->f", w, S, w)) * (2 * np.pi * band) ** 4
        expected = np.sqrt(np.mean(seat_power) / np.mean(road_power))
        inside = np.abs(f - centre) <= 0.5
        got = np.sqrt(np.mean(T[inside] ** 2 * np.interp(f[inside], band, road_power))
                      / np.mean(road_power))
        assert got == pytest.approx(expected, rel=TRANSMISSIBILITY_TOLERANCE), centre


class _Result(dict):
    """The few attributes of a SimulationResult that the ride figures read."""

    def __init__(self, time, columns, metadata):
        super().__init__(columns)
        self.time, self.metadata = time, metadata


def test_dlc_is_rms_dynamic_load_over_static_and_a_held_body_has_no_comfort_figures():
    p = TruckParams(body_fixed=True)
    model = TruckModel(p)
    t = np.arange(0.0, 10.0, 0.01)
    columns = {name: np.zeros_like(t) for name in ("truck.heave", "truck.pitch", "truck.roll")}
    columns.update({f"truck.x_{c}": 0.01 * np.sin(t) for c in ALL_CORNERS})
    for i, c in enumerate(ALL_CORNERS):  # a dynamic load of RMS 0.1 x static on each tire
        columns[f"truck.F_tire_{c}"] = model.static_tire_loads[i] * (1 + 0.1 * np.sqrt(2) * np.sin(2 * np.pi * t))
    reasons = {}
    figures = ride.figures(_Result(t, columns, {"parameters": {"truck": p.as_dict()}}), 0.0, reasons)
    assert figures["dlc_max"] == pytest.approx(0.1, rel=1e-3)
    assert figures["suspension_travel_peak_in"] == pytest.approx(0.01 / 0.0254, rel=1e-3)
    assert figures["ride_aw_vertical"] is None and "held fixed" in reasons["ride_aw_vertical"]
    level = {"parameters": {"truck": p.as_dict()}, "road_driven": False}
    reasons = {}
    figures = ride.figures(_Result(t, columns, level), 0.0, reasons)
    assert figures["dlc_max"] is None and "no road heights" in reasons["dlc_max"]


@pytest.fixture(scope="module")
def fmu_dir(fmus):
    return str(next(iter(fmus.values())).parent)


@pytest.mark.parametrize("layout", ["oe", "balanced"])
def test_ride_scenario_gives_the_comfort_and_road_figures(layout, fmu_dir, tmp_path, capsys):
    """``pneumaroll run ride`` (shortened to 12 s): the co-simulated truck, airsprings and
    valves acting, against the linear closed-spring integral.  A short record and the valves'
    air flows keep them apart by tens of per cent, not by a factor: 0.6-1.6 x the prediction."""
    import json

    from pneumaroll.orchestrator.cli import main
    plots = ["--no-plots"] if layout == "balanced" else []  # one run draws its figures
    assert main(["run", "ride", "--layout", layout, "--stop-time", "12", "--fmu-dir", fmu_dir,
                 "--quiet", *plots, "--out", str(tmp_path / "ride")]) == 0
    for figure in ("ride", "ride_transmissibility", "ride_dlc"):
        assert (tmp_path / "ride" / f"{figure}.png").exists() == (layout == "oe")
    printed = capsys.readouterr().out
    assert "ride_aw_vertical" in printed and "dlc_max" in printed
    figures = json.loads((tmp_path / "ride" / "summary.json").read_text())
    p = TruckParams()
    rate = Airspring.from_params(PneumaticParams()).small_signal_rate()
    expected = ride_response.analytic_rms(p, rate, "C", 80 / 3.6, ride.seat_position(p),
                                          {"seat_vertical_acceleration": ride.WK.response})
    assert 0.6 < figures["ride_aw_vertical"] / expected["seat_vertical_acceleration_weighted"] < 1.6
    static = TruckModel(p).static_tire_loads
    for i, c in enumerate(ALL_CORNERS):
        assert 0.6 < figures[f"dlc_{c}"] / (expected[f"dF_tire_{c}"] / static[i]) < 1.6, c
    from fmpy.util import read_csv
    data = read_csv(str(tmp_path / "ride" / "result.csv"))
    used = data["pneumatics.m_tank_used"]
    drawn = used[-1] - np.interp(5.0, data["time"], used)  # from the scenario's settle_from
    assert figures["air_per_100km_kg"] == pytest.approx(drawn * 100e3 / (80 / 3.6 * 7.0), rel=1e-9)


def test_the_ride_figures_road_psd_lies_in_its_class_band():
    from pneumaroll.orchestrator.inputs import scenarios
    from pneumaroll.orchestrator.report.ride_plots import road_psd
    n, psd = road_psd(scenarios.load("ride"))
    near = (n > 0.08) & (n < 0.125)
    gd = road.ROAD_CLASSES["C"] * (n[near] / road.N0) ** -2
    ratio = np.exp(np.mean(np.log(psd[near] / gd)))
    assert 1 / road.CLASS_BAND < ratio < road.CLASS_BAND


def test_compare_on_a_ride_shows_roll_and_ride_side_by_side(fmu_dir, tmp_path, capsys):
    """``compare`` on a short ride (6 s, measured from 2 s): the table lists the roll and the
    ride figures of both layouts in display units, the values of the runs' summaries; figures
    that apply to neither run (the EU drop-test ones) are left out of the terminal's table."""
    import json
    import re

    from pneumaroll.orchestrator.cli import main
    from pneumaroll.orchestrator.inputs.scenarios import BUILTIN_DIR
    from pneumaroll.orchestrator.report.summary import KEY_FIGURES
    text = BUILTIN_DIR.joinpath("ride.toml").read_text()
    text = text.replace("stop_time = 65.0", "stop_time = 6.0").replace("settle_from = 5.0",
                                                                       "settle_from = 2.0")
    (tmp_path / "ride.toml").write_text(text)
    out = tmp_path / "cmp"
    assert main(["compare", str(tmp_path / "ride.toml"), "--quiet", "--no-plots", "--fmu-dir",
                 fmu_dir, "--out", str(out)]) == 0
    printed = capsys.readouterr().out.splitlines()
    start = printed.index("key figures (display units; the table in key_figures.md):")
    rows = {cells[0]: cells[1:] for cells in (re.split(r"\s{2,}", line.strip())
                                              for line in printed[start + 3:]) if len(cells) == 3}
    summaries = {layout: json.loads((out / "ride" / layout / "summary.json").read_text())
                 for layout in ("oe", "balanced")}
    shown = {"peak_roll_deg", "roll_rms_deg", "pitch_rms_deg", "ride_aw_vertical",
             "ride_vdv_vertical", "ride_aw_lateral", "dlc_max", "suspension_travel_rms_in",
             "air_per_100km_kg"}
    for figure in KEY_FIGURES:
        if figure.name in shown:
            assert re.search(r"\[.+\]$", figure.table) or figure.name == "dlc_max", figure.table
            assert rows[figure.table] == [format(summaries[l][figure.name], figure.fmt)
                                          for l in ("oe", "balanced")], figure.name
    assert not any(label.startswith("EU 96/53") for label in rows)
    table = (out / "key_figures.md").read_text()
    assert "| RMS roll [deg] |" in table and "| ride a_w vertical [m/s2] |" in table
