"""The native scenario player (fmus/native/scenario_model.c over the signals that
fmus/builder/native_scenario.py writes as C data) against the Python signals: every kind of
signal, bit for bit, on the Python slave's time grid; what it refuses to build."""
import math
import zipfile

import pytest
from model_shim import D, load_shim

from pneumaroll import signal_data, signals
from pneumaroll.fmus.builder import native_scenario
from pneumaroll.fmus.runtime.scenario_slave import OUTPUTS

SIGNALS = {
    "a_y": signals.Sum((signals.Trapezoid(-1.471, 0.5, 1.7, 0.3),
                        signals.Sine(0.8, 0.4, 2.0, 1.5),
                        signals.Constant(-0.25),
                        signals.TiltLateral(signals.Table((0.0, 4.0), (0.0, 0.3))))),
    "z_r_fl": signals.HalfSineBump(0.05, 0.4, 0.25),
    "z_r_fr": signals.Table((0.0, 0.5, 0.5, 1.0, 3.0), (0.0, 0.01, -0.02, 0.03, 0.0)),
    "z_r_ml": signals.Table((1.0,), (0.02,)),
    "z_r_mr": signals.Sum((signals.HalfSineBump(0.03, 0.9, 0.2),
                           signals.Sum((signals.Sine(0.01, 3.0, 0.1, 2.0),
                                        signals.Table((0.0, 2.0), (0.0, 0.04)))))),
    # z_r_rl not given: 0, as the Python slave plays it
    "z_r_rr": signals.Trapezoid(0.02, 1.0, 1.0, 0.5),
}
"""One signal of each kind (a tilt table's lateral load of a table), nested sums, a table with a repeated time and a one-point table."""


def scenario_document(inputs):
    return {"format": 1, "name": "every-kind",
            "inputs": {name: signal_data.to_data(s) for name, s in inputs.items()}}


@pytest.fixture(scope="module")
def player(fmus, tmp_path_factory):
    """The native model of SIGNALS compiled with the test shim (ctypes)."""
    description = zipfile.ZipFile(fmus["ScenarioPlayer"]).read("modelDescription.xml").decode()
    header = native_scenario.header_source(description, scenario=scenario_document(SIGNALS))
    return load_shim(tmp_path_factory.mktemp("native_scenario"), header, ("scenario_model.c",))


def _python_outputs(t):
    return [float(SIGNALS.get(name, signals.Constant(0.0))(t)) for name in OUTPUTS]


def _same(a, b):
    return all(x == y and math.copysign(1.0, x) == math.copysign(1.0, y) for x, y in zip(a, b))


def test_every_kind_of_signal_plays_bit_for_bit_on_the_slaves_time_grid(player):
    model, values = player.shim_new(), (D * len(OUTPUTS))()
    assert player.shim_initialize(model, values) == 0
    assert _same(list(values), _python_outputs(0.0))
    # The grid of PneumarollSlave.do_step: origin + (k + 1) H, a new origin at a new H.
    origin, H, k, t = 0.0, 0.0, 0, 0.0
    for h, count in ((1e-3, 1500), (7e-3, 200), (1e-3, 800)):
        for _ in range(count):
            assert player.shim_step(model, values, None, t, h) == 0
            if h != H:
                origin, H, k = t, h, 0
            t = origin + (k + 1) * H
            k += 1
            expected = _python_outputs(t)
            assert _same(list(values), expected), (t, list(values), expected)
    assert t > 3.0  # past every signal's end: the tables held, the shapes back to 0
    state = (D * 4)()
    player.shim_get_state(model, state)
    assert list(state) == [t, origin, H, float(k)]
    player.shim_free(model)


def test_a_restored_state_plays_on_from_its_time_and_a_damaged_one_is_refused(player):
    model, values = player.shim_new(), (D * len(OUTPUTS))()
    player.shim_initialize(model, values)
    assert player.shim_set_state(model, (D * 4)(0.5, 0.4, 0.01, 10.0)) == 0
    assert player.shim_step(model, values, None, 0.5, 0.01) == 0
    assert _same(list(values), _python_outputs(0.4 + 11 * 0.01))
    for bad, words in (((math.nan, 0.0, 0.01, 1.0), b"not finite"),
                       ((0.5, 0.4, 0.01, 1.5), b"step count"), ((0.5, 0.4, -1.0, 1.0), b"step size")):
        assert player.shim_set_state(model, (D * 4)(*bad)) == 3
        assert words in player.shim_last()
    player.shim_free(model)


def test_a_host_time_off_the_grid_is_said_and_followed(player):
    model, values = player.shim_new(), (D * len(OUTPUTS))()
    player.shim_initialize(model, values)
    assert player.shim_step(model, values, None, 2.0, 0.01) == 0
    assert b"doStep at t = 2 but the FMU is at t = 0" in player.shim_last()
    assert _same(list(values), _python_outputs(2.01))
    player.shim_free(model)


@pytest.mark.parametrize("document, words", [
    ({"inputs": {"a_y": {"type": "table", "time": [0.0, 1.0], "value": [0.0, math.inf]}}},
     "inputs.a_y: inf is not a finite number"),
    ({"inputs": {"z_r_fl": {"type": "sum", "terms": [
        {"type": "half-sine", "height": math.nan, "t_start": 0.0, "duration": 1.0}]}}},
     "inputs.z_r_fl.terms[0]: nan is not a finite number"),
    ({"inputs": {"z_r_zz": {"type": "constant", "value": 1.0}}}, "unknown input 'z_r_zz'"),
])
def test_a_scenario_the_c_cannot_hold_is_refused_in_one_line(fmus, document, words):
    description = zipfile.ZipFile(fmus["ScenarioPlayer"]).read("modelDescription.xml").decode()
    with pytest.raises(signal_data.SignalDataError, match=words.replace("[", r"\[").replace("]", r"\]")):
        native_scenario.header_source(description, scenario=document)


@pytest.mark.slow
@pytest.mark.parametrize("version", [2, 3])
def test_the_built_scenario_fmus_of_both_runtimes_play_the_same_bits(tmp_path, version):
    """The whole FMU (the FMI layer and its time grid), built with either runtime, through fmpy:
    bit for bit with steps of two sizes."""
    import json
    from fmu_host import play
    from pneumaroll.fmus.builder.build import build_fmu
    from pneumaroll.fmus.runtime.scenario_slave import SCENARIO_FILE
    resources = {SCENARIO_FILE: json.dumps(scenario_document(SIGNALS)).encode()}
    built = {runtime: build_fmu("ScenarioPlayer", tmp_path / runtime, resources=resources,
                                fmi_version=version, runtime=runtime)
             for runtime in ("native", "python")}
    with zipfile.ZipFile(built["native"]) as archive:
        assert 'needsExecutionTool="false"' in archive.read("modelDescription.xml").decode()
        assert archive.read(f"resources/{SCENARIO_FILE}") == resources[SCENARIO_FILE]
        assert not [n for n in archive.namelist() if n.endswith(".py")]
    native, python = (play(built[r], 3000, step_sizes=(1e-3, 2e-3)) for r in ("native", "python"))
    assert sum(v != 0.0 for row in python for v in row) > 10000
    assert native == python
