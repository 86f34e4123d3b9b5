"""The native semitrailer (fmus/native/lti_model.c over the LTI runtime, its numbers traced from
the Python semitrailer) against SemitrailerStepper, step for step: the same outputs to the
documented bound through a wheel's lift-off and the fifth wheel's lash, the same refusals in the
same words; and the generated change tables give every contact mode's matrices."""
import dataclasses
import itertools
import math
import zipfile

import numpy as np
import pytest
from model_shim import D, load_shim

from pneumaroll import semitrailer, semitrailer_c
from pneumaroll.constants import G
from pneumaroll.contact_c import WHICH
from pneumaroll.fmus.builder import native_semitrailer
from pneumaroll.parameters import ParameterError
from pneumaroll.semitrailer_parameters import SemitrailerParams
from pneumaroll.semitrailer_stepper import SemitrailerStepper
from pneumaroll.tracing import Traced

N_PARAMETERS = len(dataclasses.fields(SemitrailerParams))
FIRST_INPUT, FIRST_OUTPUT = N_PARAMETERS, N_PARAMETERS + semitrailer.N_INPUT
BOUND = 1e-8
"""Relative difference (to the output's size, at least 1e-3 of its unit) allowed between the
native and the Python semitrailer over a run, the truck's bound: without a contact switch they
differ by the matrix exponentials' rounding (Pade [13/13] in C against the Python's own); across
a lift-off or the lash taken up by where each bisection lands within its tolerance (1e-9 of the
step)."""
F0 = SemitrailerParams().airspring_load


@pytest.fixture(scope="module")
def native(fmus, tmp_path_factory):
    description = zipfile.ZipFile(fmus["Semitrailer"]).read("modelDescription.xml").decode()
    return load_shim(tmp_path_factory.mktemp("native_semitrailer"),
                     native_semitrailer.header_source(description),
                     ("lti_model.c", "lti.c", "expm.c"))


class Native:
    """One native semitrailer instance with its values[]."""

    def __init__(self, lib, params, **raw):
        self.lib = lib
        self.model = lib.shim_new()
        n = lib.shim_n_variables()
        self.values = (D * n)(*[lib.shim_start(k) for k in range(n)])
        for k, f in enumerate(dataclasses.fields(SemitrailerParams)):
            self.values[k] = float(raw.get(f.name, getattr(params, f.name)))
        self.status = lib.shim_initialize(self.model, self.values)

    def step(self, t, H, u):
        self.values[FIRST_INPUT:FIRST_OUTPUT] = list(u)
        status = self.lib.shim_step(self.model, self.values, None, t, H)
        return status, list(self.values[FIRST_OUTPUT:])

    def __del__(self):
        self.lib.shim_free(self.model)


def _difference(got, want):
    got, want = np.array(got), np.array(want)
    return float(np.max(np.abs(got - want) / np.maximum(np.abs(want), 1e-3)))


def _run(lib, params, inputs, T, H=0.005):
    native, python = Native(lib, params), SemitrailerStepper(params)
    assert native.status == 0, lib.shim_last()
    worst, modes = 0.0, {python._airborne}
    for k in range(round(T / H)):
        u = inputs(k * H)
        status, got = native.step(k * H, H, u)
        assert status == 0, lib.shim_last()
        worst = max(worst, _difference(got, python.advance(H, u)))
        modes.add(python._airborne)
    return worst, modes


def _inputs(a_y=0.0, road=(0.0,) * 4, roll_tractor=0.0):
    return [F0] * 4 + [a_y] + list(road) + [0.0, 0.0, roll_tractor]


WITHIN_LASH = (False,) * 4 + (True, True)


def test_within_the_lash_the_native_steps_as_the_python_one(native):
    worst, modes = _run(native, SemitrailerParams(),
                        lambda t: _inputs(-0.02 * G * math.sin(2.0 * t)), 1.0)
    assert modes == {WITHIN_LASH}  # no contact switch
    assert worst <= 1e-10


PARAMETER_SETS = [SemitrailerParams(), SemitrailerParams(lash_fifth_wheel=0.0, k_aux_roll=0.0),
                  SemitrailerParams(k_roll_fifth_wheel=0.0, c_fifth_wheel=0.0, h_cg=2.4, c=0.0)]


@pytest.mark.parametrize("params", PARAMETER_SETS, ids=range(len(PARAMETER_SETS)))
def test_across_the_lash_taken_up(native, params):
    worst, modes = _run(native, params, lambda t: _inputs(
        -0.3 * G * math.sin(math.pi * t), roll_tractor=0.01 * math.sin(3.0 * t)), 2.0)
    engaged = {side for mode in modes for side in (4, 5) if not mode[side]}
    # both sides by default; the set without roll coupling rolls one way onto its wheels
    assert engaged == {4, 5} if params == PARAMETER_SETS[0] else engaged
    assert worst <= BOUND


def test_across_a_lift_off_and_landing(native):
    # a 5 cm pothole under the first axle's left tire: its wheel leaves the ground and lands
    pothole = lambda t: _inputs(road=(-0.05 if 0.2 <= t < 0.3 else 0.0, 0.0, 0.0, 0.0))
    worst, modes = _run(native, SemitrailerParams(), pothole, 0.8)
    assert any(mode[0] for mode in modes)
    assert worst <= BOUND


def test_a_refused_parameter_is_named(native):
    with pytest.raises(ParameterError, match="semitrailer.m_u must be > 0"):
        SemitrailerParams(m_u=-3.0)
    bad = Native(native, SemitrailerParams(), m_u=-3.0)
    assert bad.status == 3
    assert native.shim_last().decode() == "parameters refused: semitrailer.m_u must be > 0"


def test_a_refused_cross_check_says_the_pythons_words(native):
    with pytest.raises(ParameterError, match="kingpin_to_cg too small"):
        SemitrailerParams(kingpin_to_cg=0.1)
    bad = Native(native, SemitrailerParams(), kingpin_to_cg=0.1)
    assert bad.status == 3
    assert native.shim_last().decode() == (
        "parameters refused: the kingpin would carry the whole sprung weight (airspring load "
        "... N): kingpin_to_cg too small")


def test_an_input_outside_the_domain_discards_and_keeps_the_state(native):
    params = SemitrailerParams()
    n, python = Native(native, params), SemitrailerStepper(params)
    status, _ = n.step(0.0, 0.01, _inputs(roll_tractor=2.0))
    assert status == 2
    assert "semitrailer input roll_tractor = 2 is outside the model's domain " \
           "(|roll_tractor| <= 1)" in native.shim_last().decode()
    _, got = n.step(0.0, 0.01, _inputs(-2.0))
    assert _difference(got, python.advance(0.01, _inputs(-2.0))) <= 1e-12


def _value(x):
    return x.value if isinstance(x, Traced) else float(x)


def test_the_change_tables_give_every_contact_mode():
    """Sets and adds applied in element order (as lti.c does) give the Python model's matrices
    in each of the 64 modes: the lash's two sides add on the roll row, both open within it."""
    params = SemitrailerParams(lash_fifth_wheel=0.05, k_aux_roll=2e5)
    traced = semitrailer_c.trace_semitrailer(params)
    model = semitrailer.SemitrailerModel(params)
    n, m, rows = traced.sizes
    N = n + m + 1
    values = [_value(v) for v in traced.values]
    sizes = {"A": (n, n), "B": (n, m), "c": (n, 1), "C": (rows, N)}
    ground, at = {}, 0
    for which in ("A", "B", "C"):
        ground[which] = np.array(values[at:at + sizes[which][0] * sizes[which][1]]).reshape(
            sizes[which])
        at += sizes[which][0] * sizes[which][1]
    ground["c"] = np.zeros((n, 1))
    changes = []
    for positions in traced.assignments:
        changes.append([(w, r, c, values[at + k]) for k, (w, r, c) in enumerate(positions)])
        at += len(positions)
    assert values[at] == pytest.approx(params.airspring_load, rel=1e-15)
    for off in itertools.product((False, True), repeat=6):
        mats = {w: g.copy() for w, g in ground.items()}
        for element in itertools.compress(changes, off):
            for w, r, c, value in element:
                target = mats[w.rstrip("+")]
                target[r, c] = target[r, c] + value if w.endswith("+") else value
        A, B, c = model.mode_matrices(off)
        C = model.mode_output_matrix(off)
        for got, want in ((mats["A"], A), (mats["B"], B), (mats["c"][:, 0], c),
                          (mats["C"][:semitrailer.N_LINEAR_OUTPUTS], C)):
            assert np.abs(got - want).max() <= 1e-12 * max(np.abs(want).max(), 1.0), off
    assert set(WHICH) >= {w.rstrip("+") for p in traced.assignments for w, _, _ in p}


@pytest.mark.slow
@pytest.mark.parametrize("version", [2, 3])
def test_the_built_semitrailer_fmus_of_both_runtimes_step_alike(tmp_path, version):
    """The whole FMU through fmpy, built with either runtime, FMI 2.0 and 3.0: a right turn to
    0.6 g with the tractor rolling (the lash taken up, the right wheels lifting) and a pothole
    under the first left tire.  Measured (FMI 2.0): 2e-12 of each output's largest magnitude."""
    from fmu_host import play
    from pneumaroll.fmus.builder.build import build_fmu
    built = {runtime: build_fmu("Semitrailer", tmp_path / runtime, fmi_version=version,
                                runtime=runtime) for runtime in ("native", "python")}
    with zipfile.ZipFile(built["native"]) as archive:
        assert 'needsExecutionTool="false"' in archive.read("modelDescription.xml").decode()

    def inputs(t):
        a_y = -0.15 * G * t
        return _inputs(a_y, road=(-0.05 if 0.5 <= t < 0.6 else 0.0, 0.0, 0.0, 0.0),
                       roll_tractor=0.01 * a_y)
    native, python = (np.array(play(built[r], 800, inputs, (5e-3,))) for r in built)
    assert python[:, 11:15].min() == 0.0  # a wheel off the ground
    scale = np.maximum(np.abs(python).max(axis=0), 1e-6)
    assert (np.abs(native - python).max(axis=0) / scale).max() <= BOUND
