"""The master's per-step work, made cheaper, computes what it did: the FMI calls bound without
ctypes' argument conversion (:func:`~pneumaroll.orchestrator.engine.fmu.unconverted`) pass
exactly the C types fmpy declared for them, and whole co-simulations through them equal the
same runs through fmpy's declared callables bit for bit; the one-pass extrapolation
polynomial equals the formula term by term; the step extremes' shortcut keeps what the walk
keeps."""
from __future__ import annotations

import ctypes
import random
from types import SimpleNamespace

import pytest

from pneumaroll.orchestrator.engine import fmu as fmu_module
from pneumaroll.orchestrator.engine.extrapolation import polynomial_derivatives
from pneumaroll.orchestrator.engine.extremes import StepExtremes
from pneumaroll.orchestrator.engine.single_run import run


def _declared_call(function):
    """In place of :func:`fmu.unconverted`: fmpy's own declared callable, after checking that
    each argument already is the C type fmpy declared (what the unconverted call relies on)."""
    declared = function.argtypes

    def call(*args):
        assert len(args) == len(declared), (function.__name__, args)
        for arg, kind in zip(args, declared):
            if isinstance(arg, ctypes.Array):  # an array is passed as a pointer to its items
                assert issubclass(kind, ctypes._Pointer) and arg._type_ is kind._type_, (
                    function.__name__, kind, arg)
            else:
                assert type(arg) is kind, (function.__name__, kind, type(arg))
        return function(*args)

    return call


def _columns(result):
    return {name: result[name].tobytes() for name in result.data.dtype.names}


@pytest.mark.parametrize("algorithm, layout", [("jacobi", "oe"), ("gauss-seidel", "balanced"),
                                               ("adaptive", "oe")])
def test_unconverted_calls_pass_the_declared_types_and_change_no_bit(fmus, monkeypatch,
                                                                      algorithm, layout):
    """Input derivatives, recording and a changing step (adaptive) all on the fast calls."""
    options = {"master_options": {"tolerance": 1e-5}, "step": 0.02,
               "output_interval": 0.02} if algorithm == "adaptive" else {}
    fast = run("cornering", layout, algorithm=algorithm, stop_time=3.0, **options)
    monkeypatch.setattr(fmu_module, "unconverted", _declared_call)
    declared = run("cornering", layout, algorithm=algorithm, stop_time=3.0, **options)
    assert fast.success and declared.success
    assert fast.metadata["input_derivatives"] == ["truck", "pneumatics"] or algorithm == "adaptive"
    assert _columns(fast) == _columns(declared)
    assert fast.metadata["energy_residual_J"] == declared.metadata["energy_residual_J"]
    assert fast.metadata["step_extremes"] == declared.metadata["step_extremes"]


def _formula(times, history, order):
    """The extrapolation polynomial's value and derivatives at ``times[0]`` as the Newton form
    writes them, one signal at a time (the reference of the one-pass loop)."""
    F, F1, F2 = history
    n = min(order, len(times) - 1)
    if n <= 0 or F1 is None:
        return list(F), [0.0] * len(F), [0.0] * len(F)
    h1 = times[0] - times[1]
    slopes = [(f - f1) / h1 for f, f1 in zip(F, F1)]
    if n == 1 or F2 is None:
        return list(F), slopes, [0.0] * len(F)
    h2 = times[1] - times[2]
    d2 = [(d1 - (f1 - f2) / h2) / (h1 + h2) for d1, f1, f2 in zip(slopes, F1, F2)]
    return list(F), [d1 + c * h1 for d1, c in zip(slopes, d2)], [2.0 * c for c in d2]


def test_one_pass_polynomial_equals_the_formula_bit_for_bit():
    rng = random.Random(3)
    for _ in range(2000):
        t = rng.uniform(0.0, 100.0)
        h1, h2 = rng.choice([0.005, 1e-3, rng.uniform(1e-4, 0.02)]), rng.uniform(1e-4, 0.02)
        times = (t, t - h1, t - h1 - h2)[:rng.choice([1, 2, 3])]
        history = tuple([rng.uniform(-3e4, 3e4) for _ in range(4)] for _ in range(3))
        history = history[:len(times)] + (None,) * (3 - len(times))
        order = rng.choice([0, 1, 2])
        assert polynomial_derivatives(times, history, order) == _formula(times, history, order)
    # and a quadratic is differentiated exactly (to rounding)
    q = lambda s: 2.0 + 3.0 * s - 5.0 * s * s  # noqa: E731
    F, dF, ddF = polynomial_derivatives((1.0, 0.99, 0.97), ([q(1.0)], [q(0.99)], [q(0.97)]), 2)
    assert dF[0] == pytest.approx(3.0 - 10.0, rel=1e-9) and ddF[0] == pytest.approx(-10.0, rel=1e-9)


class _Instance:
    """A stand-in FMU for the extremes observer: ``get`` returns its next row."""

    def __init__(self, rows, names):
        self.rows, self.variables = iter(rows), dict.fromkeys(names)

    def port(self, names):
        return names

    def get(self, port):
        return next(self.rows)


def test_step_extremes_shortcut_keeps_every_extreme_and_its_state():
    rng = random.Random(5)
    rows = [[rng.gauss(0.0, 1.0) * (1.0 + 0.01 * k), rng.gauss(0.0, 1.0)] for k in range(400)]
    rows[200] = list(rows[199])  # a repeated state moves nothing
    master = SimpleNamespace(system=SimpleNamespace(truck=_Instance(rows, ["x_ml", "x_mr"]),
                                                    pneumatics=_Instance([], [])))
    extremes = StepExtremes()
    for k in range(len(rows)):
        extremes.observe(master, 0.01 * k)
    out = extremes.as_metadata()
    for j, name in enumerate(["truck.x_ml", "truck.x_mr"]):
        column = [row[j] for row in rows]
        for extreme in (min(column), max(column)):  # kept, at the first step that reached it
            assert out[name][out["time"].index(0.01 * column.index(extreme))] == extreme
    for i, t in enumerate(out["time"]):  # each kept state is the whole row of its step
        assert [out["truck.x_ml"][i], out["truck.x_mr"][i]] == rows[round(t / 0.01)]


def test_the_master_bench_steps_the_default_configuration_over_null_fmus():
    """``pneumaroll bench``'s ``master``: the run over null FMUs takes the default
    configuration's path (input derivatives to both) and records every output instant."""
    from pneumaroll.orchestrator.engine.masters import JacobiMaster
    from pneumaroll.orchestrator.inputs.scenarios import load
    from pneumaroll.orchestrator.studies.bench_master import null_system, time_master
    scenario = load("cornering").replace(stop_time=0.5)
    result = JacobiMaster(null_system("balanced"), scenario, scenario.step, 2).run()
    assert result.success and result.metadata["input_derivatives"] == ["truck", "pneumatics"]
    assert len(result) == round(0.5 / scenario.output_interval) + 1
    assert float(abs(result["truck.roll"]).max()) == 0.0  # null FMUs: nothing moves
    wall, cpu = time_master(scenario, "oe", scenario.step, 2, repeat=1)
    assert 0.0 < cpu < 1e-3 and 0.0 < wall


def _rewritten(source, target, old, new):
    """``source`` copied to ``target`` with ``old`` replaced by ``new`` in its
    modelDescription.xml (every other entry as it was)."""
    import zipfile
    with zipfile.ZipFile(source) as src, zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as dst:
        for info in src.infolist():
            data = src.read(info)
            if info.filename == "modelDescription.xml":
                assert old.encode() in data
                data = data.replace(old.encode(), new.encode())
            dst.writestr(info, data)


def test_a_changed_fmu_file_is_extracted_again_not_served_from_the_process_cache(fmus, tmp_path):
    """Runs of one process share one extraction per FMU (a sweep worker's runs, a bench's), keyed
    by the file's SHA-256, not its path: a file rewritten in place is read afresh."""
    source = fmus["TruckMultibody"]
    path = tmp_path / "TruckMultibody.fmu"
    _rewritten(source, path, 'description="9-DOF', 'description="first 9-DOF')
    first_dir, first_md, first_sha = fmu_module.extract_once(path)
    assert fmu_module.extract_once(path)[0] == first_dir  # unchanged: the same folder again
    _rewritten(source, path, 'description="9-DOF', 'description="second 9-DOF')
    second_dir, second_md, second_sha = fmu_module.extract_once(path)
    assert second_sha != first_sha and second_dir != first_dir
    assert first_md.description.startswith("first") and second_md.description.startswith("second")
