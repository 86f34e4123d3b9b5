"""The native yaw plane (fmus/native/yaw_model.c over expm.c, its numbers traced from the
Python yaw plane, its held stiffness a law translated) against YawPlaneStepper, step for step:
the same outputs to the documented bound, the same refusals in the same words."""
import dataclasses
import math
import zipfile

import numpy as np
import pytest
from model_shim import D, load_shim

from pneumaroll import yaw_plane
from pneumaroll.errors import PhysicsError
from pneumaroll.fmus.builder import native_yaw
from pneumaroll.parameters import ParameterError
from pneumaroll.yaw_parameters import YawPlaneParams
from pneumaroll.yaw_stepper import YawPlaneStepper

N_PARAMETERS = len(dataclasses.fields(YawPlaneParams))
N_INPUTS = len(yaw_plane.INPUT_NAMES)
BOUND = 1e-11
"""Largest difference of an output over a run, relative to its largest magnitude (at least
1e-6 of its unit).  The arithmetic differs in the matrix exponential (Pade [13/13] in C, the
project's numpy one in Python), the mass matrix's inverse (Gauss-Jordan traced, LAPACK's in
Python) and numpy's order of summing the matrix-vector products: each a few units of the last
place, carried along the run.  Measured: 1e-13 (with trailer), 1e-14 (tractor)."""


@pytest.fixture(scope="module")
def native(fmus, tmp_path_factory):
    description = zipfile.ZipFile(fmus["YawPlane"]).read("modelDescription.xml").decode()
    return load_shim(tmp_path_factory.mktemp("native_yaw"), native_yaw.header_source(description),
                     ("yaw_model.c", "expm.c"))


class Native:
    """One native yaw-plane instance with its values[]."""

    def __init__(self, lib, params):
        self.lib = lib
        self.model = lib.shim_new()
        n = lib.shim_n_variables()
        self.values = (D * n)(*[lib.shim_start(k) for k in range(n)])
        for k, f in enumerate(dataclasses.fields(YawPlaneParams)):
            self.values[k] = float(getattr(params, f.name))
        self.status = lib.shim_initialize(self.model, self.values)

    def step(self, t, H, u):
        self.values[N_PARAMETERS:N_PARAMETERS + N_INPUTS] = list(u)
        status = self.lib.shim_step(self.model, self.values, None, t, H)
        return status, list(self.values[N_PARAMETERS + N_INPUTS:])

    def state(self):
        out = (D * self.lib.shim_state_size())()
        self.lib.shim_get_state(self.model, out)
        return list(out)

    def __del__(self):
        self.lib.shim_free(self.model)


def _inputs(t, static):
    """A manoeuvre that reaches every branch: steer up to the friction limit, the speed
    changing in steps (a new transition) and held (the cached one), loads shifted across the
    tires' peak load and off the ground."""
    steer = 0.08 * math.sin(2 * math.pi * 0.4 * t) if t < 5.0 else 0.15
    speed = 20.0 + 5.0 * math.sin(0.1 * t) if int(t / 0.25) % 2 else 25.0
    shift = 30000.0 * math.sin(0.5 * t)
    loads = [max(0.0, load + (shift if i % 2 else -shift) * (2.0 if i < 2 else 1.0))
             for i, load in enumerate(static)]
    return [steer, speed] + loads


@pytest.mark.parametrize("trailer", [True, False])
def test_native_steps_as_the_python_stepper(native, trailer):
    params = YawPlaneParams(trailer=trailer)
    model, stepper = Native(native, params), YawPlaneStepper(params)
    assert model.status == 0
    static, H = yaw_plane.static_tire_loads(params), 5e-3
    python, c = [], []
    for k in range(1600):
        u = _inputs(k * H, static)
        stepper.advance(H, u)
        status, out = model.step(k * H, H, u)
        assert status == 0, native.shim_last()
        python.append(stepper.outputs(u))
        c.append(out)
    python, c = np.array(python), np.array(c)
    scale = np.maximum(np.abs(python).max(axis=0), 1e-6)
    worst = np.abs(python - c).max(axis=0) / scale
    assert worst.max() <= BOUND, yaw_plane.OUTPUT_NAMES[int(worst.argmax())]
    # The run reached the friction cap and a tire off the ground: C below its load law's value.
    axles = yaw_plane.AXLES if trailer else yaw_plane.TRACTOR_AXLES
    held = python[:, [yaw_plane.OUTPUT_NAMES.index(f"C_{a}") for a in axles]]
    assert held.min() < 0.5 * held.max()
    assert model.state()[:stepper.model.n_state] == pytest.approx(stepper.get_state(), rel=1e-9, abs=1e-12)


@pytest.mark.parametrize("change, words", [
    (dict(friction=3.0), "yaw.friction must lie in [0.05, 2]"),
    (dict(trailer_mass=math.nan), "yaw.trailer_mass must be finite"),
    (dict(kingpin_to_cg=13.0), "must be less than kingpin_to_axles"),
    (dict(tractor_yaw_inertia=5001.0), "tractor_yaw_inertia is too small for the kingpin load"),
    (dict(b2=0.1), "the rear drive axle is behind the middle one"),
])
def test_a_parameter_set_the_python_refuses_is_refused_in_its_words(native, change, words):
    params = YawPlaneParams()
    with pytest.raises((ParameterError, PhysicsError)) as python:  # the Python's refusal
        yaw_plane.YawPlaneModel(params.replace(**change))
    assert words.removeprefix("yaw.") in str(python.value)
    model = Native(native, params)
    names = [f.name for f in dataclasses.fields(YawPlaneParams)]
    for name, value in change.items():
        model.values[names.index(name)] = value
    assert native.shim_initialize(model.model, model.values) == 3
    said = native.shim_last().decode()
    assert said.startswith("parameters refused: ") and words in said, said


@pytest.mark.parametrize("which, value, words", [
    (1, 0.5, "speed = 0.5 m/s is outside [1, 60] m/s"),
    (0, 0.7, "steer = 0.69999999999999996 rad is beyond +-0.6 rad"),
    (4, -1.0, "F_tire_ml = -1 N is not a tire load in [0, 1e+06] N"),
])
def test_an_input_outside_the_domain_discards_the_step_in_the_steppers_words(native, which, value,
                                                                              words):
    params = YawPlaneParams()
    model = Native(native, params)
    u = [0.01, 20.0] + yaw_plane.static_tire_loads(params)
    assert model.step(0.0, 0.01, u)[0] == 0
    before = model.state()
    u[which] = value
    with pytest.raises(PhysicsError) as python:
        YawPlaneStepper.check_inputs(u)
    assert model.step(0.01, 0.01, u)[0] == 2
    said = native.shim_last().decode()
    assert words in said and said.startswith("step from t = 0.01")
    assert str(python.value).split(" = ")[0] in said
    assert model.state() == before


def test_a_state_beyond_the_models_domain_is_refused(native):
    model = Native(native, YawPlaneParams())
    bad = model.state()
    bad[3] = math.inf
    assert native.shim_set_state(model.model, (D * len(bad))(*bad)) == 3
    assert b"yaw-plane state value 3 is inf: not finite or beyond 1e+07" in native.shim_last()


@pytest.mark.slow
@pytest.mark.parametrize("version", [2, 3])
def test_the_built_yaw_plane_fmus_of_both_runtimes_step_alike(tmp_path, version):
    """The whole FMU through fmpy, built with either runtime, FMI 2.0 and 3.0."""
    from fmu_host import play
    from pneumaroll.fmus.builder.build import build_fmu
    built = {runtime: build_fmu("YawPlane", tmp_path / runtime, fmi_version=version,
                                runtime=runtime) for runtime in ("native", "python")}
    with zipfile.ZipFile(built["native"]) as archive:
        assert 'needsExecutionTool="false"' in archive.read("modelDescription.xml").decode()
    static, H = yaw_plane.static_tire_loads(YawPlaneParams()), 5e-3
    native, python = (np.array(play(built[r], 1600, lambda t: _inputs(t, static), (H,)))
                      for r in ("native", "python"))
    scale = np.maximum(np.abs(python).max(axis=0), 1e-6)
    assert (np.abs(native - python).max(axis=0) / scale).max() <= BOUND
