"""The sine-dwell frequency response against plain runs of the same sine scenario."""
import math

import numpy as np
import pytest

from pneumaroll.constants import G
from pneumaroll.orchestrator.studies import frequency_response as fr
from pneumaroll.orchestrator import run
from pneumaroll.orchestrator.inputs.scenarios import from_dict


def _fitted_gain(result, frequency, signal, factor):
    """Independent check: least-squares fit of offset + sin + cos over the last period of the
    signal and of a_y; gain per g in display units and phase against a_y [deg]."""
    t = result.time
    last = t > t[-1] - 1.0 / frequency + 1e-9  # one period of samples, end excluded
    w = 2 * math.pi * frequency
    basis = np.column_stack([np.ones(last.sum()), np.sin(w * t[last]), np.cos(w * t[last])])

    def phasor(values):
        (_, s, c), *_ = np.linalg.lstsq(basis, values[last], rcond=None)
        return complex(s, c)

    ratio = phasor(np.asarray(result[signal])) / phasor(np.asarray(result["input.a_y"]) / G)
    return abs(ratio) / factor, math.degrees(math.atan2(ratio.imag, ratio.real))


@pytest.mark.parametrize("layout", ["oe", "balanced"])
def test_dwell_gains_agree_with_plain_runs_of_the_same_sine(layout):
    for frequency in (0.16, 0.64):
        row = fr.dwell(layout, frequency)
        assert row["periodic"]
        periods, period = row["periods"], 1.0 / frequency
        # the same sine as a scenario written by hand, run by the plain run()
        step = period / math.ceil(period / 0.01 - 1e-9)
        scenario = from_dict({"name": "sine", "stop_time": periods * period, "step": step,
                              "output_interval": step,
                              "inputs": {"a_y": {"type": "sine", "amplitude": "-0.15 g",
                                                 "frequency": frequency, "periods": periods}}})
        result = run(scenario, layout)
        for name, signal, factor, unit in fr.SIGNALS:
            if name == "pitch" and layout == "balanced":
                continue  # some 1e-8 deg/g: no phase to compare
            gain, phase = _fitted_gain(result, frequency, signal, factor)
            assert row[f"{name}_gain_{unit}_per_g"] == pytest.approx(gain, rel=2e-3), name
            assert abs((row[f"{name}_phase_deg"] - phase + 180) % 360 - 180) < 0.2, name


def test_a_quasi_static_dwell_is_the_steady_roll_gradient():
    """Far below the roll mode, with the airsprings closed (valves held shut by a dead band
    wider than the motion), roll follows a_y in phase at the closed-spring roll gradient."""
    from pneumaroll.parameters import TruckParams
    from pneumaroll.truck import TruckModel
    from pneumaroll.airspring import Airspring
    from pneumaroll.parameters import PneumaticParams

    row = fr.dwell("balanced", 0.05, overrides={"pneumatics.dead_band": 0.2})
    k_air = Airspring.from_params(PneumaticParams.for_layout("balanced")).small_signal_rate()
    model = TruckModel(TruckParams())
    # static roll per g: solve K q = B a_y with the drive springs as linear springs of the
    # closed-spring rate (hose volumes are lumped into the springs: a slightly softer spring)
    K = model.K + model.T.T @ np.diag([0, 0, k_air, k_air, k_air, k_air]) @ model.T
    q = np.linalg.solve(K, model.M @ (model.B[9:, 4] * G))
    expected = abs(q[2]) / math.radians(1.0)
    assert row["roll_gain_deg_per_g"] == pytest.approx(expected, rel=0.05)
    assert abs(row["roll_phase_deg"]) < 5.0


def test_bad_frequencies_are_refused():
    with pytest.raises(fr.FrequencyResponseError, match="positive"):
        fr.parse_frequencies("0.1,-2")
    with pytest.raises(fr.FrequencyResponseError, match="numbers"):
        fr.parse_frequencies("0.1,abc")
    assert fr.parse_frequencies("0.64, 0.16,0.16") == (0.16, 0.64)


@pytest.mark.parametrize("text, message", [
    ("1e-310", "--frequencies 1e-310 Hz: must be a number >= 0.001, got 1e-310"),
    ("0.1,20", "--frequencies 20 Hz: 20 is more than the limit of 10"),
    (",".join(f"{0.01 * (i + 1):g}" for i in range(201)),
     "the number of frequencies: 201 is more than the limit of 200"),
])
def test_frequencies_past_their_bounds_are_one_line_before_any_run(tmp_path, capsys, text, message):
    """The count and the range of the dwell frequencies are bounded (docs/cli.md): one line,
    exit 2, nothing started or written; --limit moves the bound."""
    from pneumaroll.orchestrator.cli import main
    from pneumaroll.orchestrator.inputs.limits import overridden
    out = tmp_path / "out"
    assert main(["frequency-response", "--frequencies", text, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1, err
    assert not out.exists()
    with overridden({"frequency": 100.0}):
        assert fr.parse_frequencies("0.1,20") == (0.1, 20.0)
