"""One value for a run's settings: the API's keywords, the CLI's options and a comparison's runs
all come down to the same :class:`RunSettings`."""
import numpy as np
import pytest

from pneumaroll.orchestrator import run
from pneumaroll.orchestrator.cli import build_parser, run_settings
from pneumaroll.orchestrator.engine.settings import RunSettings
from pneumaroll.orchestrator.engine.single_run import run_with
from pneumaroll.orchestrator.inputs.scenarios import load
from pneumaroll.orchestrator.studies import compare as compare_module


def test_settings_are_frozen_and_own_their_dicts():
    given = {"truck.r_phi": 1.2}
    settings = RunSettings(scenario="cornering", layout="oe", overrides=given)
    given["truck.r_phi"] = 3.0
    assert settings.overrides == {"truck.r_phi": 1.2}
    with pytest.raises(AttributeError):
        settings.layout = "balanced"
    changed = settings.replace(layout="balanced", step=0.002)
    assert (changed.layout, changed.step, settings.layout, settings.step) == ("balanced", 0.002, "oe", None)


def test_a_bench_scenario_takes_no_grid_options():
    settings = RunSettings(step=0.002, output_interval=0.01, extrapolation=1, algorithm="gauss-seidel")
    bench = settings.for_scenario(load("valve-bench"))
    assert (bench.step, bench.output_interval, bench.extrapolation) == (None, None, None)
    assert bench.algorithm == "gauss-seidel"
    vehicle = settings.for_scenario(load("cornering"))
    assert (vehicle.step, vehicle.output_interval, vehicle.extrapolation) == (0.002, 0.01, 1)


def test_the_cli_options_become_the_settings():
    args = build_parser().parse_args(
        ["run", "cornering", "--layout", "oe", "--algorithm", "adaptive", "--tolerance", "1e-4",
         "--step", "0.01", "--stop-time", "2", "--set", "truck.r_phi=1.5", "--set", "truck.note=x",
         "--extrapolation", "1", "--exchange", "standard", "--time-limit", "30", "--no-plots",
         "--out", "somewhere"])
    s = run_settings(args, layout=args.layout)
    assert (s.algorithm, s.master_options, s.step, s.stop_time, s.extrapolation, s.exchange) == \
        ("adaptive", {"tolerance": 1e-4}, 0.01, 2.0, 1, "standard")
    assert s.overrides == {"truck.r_phi": 1.5, "truck.note": "x"}
    assert (s.time_limit, s.out, s.plots, s.layout) == (30.0, "somewhere", False, "oe")


def test_run_keywords_and_settings_give_the_same_result(fmus):
    fmu_dir = str(next(iter(fmus.values())).parent)
    keywords = dict(layout="oe", algorithm="gauss-seidel", step=0.01, stop_time=0.5,
                    extrapolation=1, overrides={"truck.r_phi": 1.1}, fmu_dir=fmu_dir)
    by_keywords = run("cornering", **keywords)
    by_settings = run_with(RunSettings(scenario="cornering", **keywords))
    assert by_keywords.success and by_settings.success
    for name in by_keywords.names:
        assert np.array_equal(by_keywords[name], by_settings[name]), name
    assert by_settings.metadata["overrides"]["truck.r_phi"] == 1.1
    assert by_settings.metadata["extrapolation"] == 1 and by_settings.metadata["step"] == 0.01


def test_a_comparison_passes_its_settings_to_every_run(monkeypatch, tmp_path):
    seen = []

    def fake_run_with(settings, progress=None, guard=None):
        seen.append(settings)
        raise KeyboardInterrupt  # stop at the first run: the settings are what is checked

    monkeypatch.setattr(compare_module, "run_with", fake_run_with)
    settings = RunSettings(algorithm="gauss-seidel", step=0.002, output_interval=0.01,
                           overrides={"truck.r_phi": 1.1}, exchange="standard", plots=False)
    comparison = compare_module.Comparison(["valve-bench", "cornering"], tmp_path, settings,
                                           log=lambda line: None)
    with pytest.raises(KeyboardInterrupt):
        comparison.run_all()
    (bench,) = seen
    assert bench == settings.replace(scenario=comparison.scenarios[0], layout="oe", step=None,
                                     output_interval=None, extrapolation=None)
