"""The compiled outputs (``pr_outputs`` of :mod:`pneumaroll.kernel_c`) against the Python
:func:`pneumaroll.network.outputs` with ``full=True``: both built-in layouts and the shipped
layout files, with valve lag, transport delay and the heat model, over random states,
compressions (end stops included), compression rates, junction guesses and air in transit.
On Linux they are the same bits (the same libm, no fused multiply-add); elsewhere they agree
to round-off."""
from __future__ import annotations

import ast
import math
import random
from pathlib import Path

import pytest

from pneumaroll import kernel_c, kernel_native
from pneumaroll.layout import Hose, Layout, Node, get_layout
from pneumaroll.network import PneumaticNetwork, output_names, outputs
from pneumaroll.parameters import PneumaticParams

from pneumaroll.orchestrator.inputs.layout_files import read_layout

LAYOUT_FILES = Path(__file__).resolve().parent.parent / "examples" / "layouts"
SAME_BITS = kernel_native.host_platform() == "linux64"


def _layout(name):
    if name in ("oe", "balanced"):
        return get_layout(name)
    return read_layout(LAYOUT_FILES / f"{name}.toml")


def _network(name, rng, lag=False, delay=False, heat=False):
    """A parameter set around the layout's defaults, the end stops damped (their damping
    branch runs too)."""
    layout = _layout(name)
    params = PneumaticParams.for_layout(layout)
    params = params.replace(dead_band=params.dead_band * rng.uniform(0.3, 2.0),
                            hose_diameter=params.hose_diameter * rng.uniform(0.6, 1.5),
                            tank_pressure_gauge=params.tank_pressure_gauge * rng.uniform(0.8, 1.2),
                            tau_valve=rng.uniform(0.005, 0.05) if lag else 0.0,
                            transport_delay=delay,
                            heat_transfer_coefficient=15.0 if heat else 0.0,
                            bump_stop_damping=rng.uniform(0.0, 2e4),
                            rebound_stop_damping=rng.uniform(0.0, 2e4))
    return PneumaticNetwork(layout, params)


def _random_state(net, rng):
    plan = net.plan
    y = net.initial_state()
    for i in range(plan.n_cap):
        y[i] *= rng.uniform(0.7, 1.3)
    if plan.has_lag:
        for i in range(plan.i_lag, plan.i_lag + plan.n_valves):
            y[i] = rng.uniform(-0.02, 0.02)
    if plan.has_heat:
        for i in range(plan.i_heat, plan.i_heat + 4):
            y[i] *= rng.uniform(0.9, 1.1)
    y[plan.i_tank] = rng.uniform(0.0, 0.5)
    y[plan.i_vent] = rng.uniform(0.0, 0.5)
    return y


def _compression(net, rng):
    """Mostly inside the stroke, now and then past a stop (the end stops' force)."""
    jounce, rebound = net.params.stroke_jounce, net.params.stroke_rebound
    return [rng.choice((rng.uniform(-0.04, 0.04), rng.uniform(jounce, jounce + 0.02),
                        rng.uniform(-rebound - 0.02, -rebound))) for _ in range(4)]


def _guess(net, rng, y, x):
    """None (a cold solve), the solution moved a little (a warm start), far off, or 0.0
    (no guess: the solve starts from the laminar balance)."""
    if not net.plan.junctions or rng.random() < 0.25:
        return None
    net.rates(y, x, [0.0] * net.n_state)
    spread = rng.choice((1e-9, 1e-3, 0.2))
    guess = [p * (1.0 + rng.uniform(-spread, spread)) for p in net.work.pj]
    if rng.random() < 0.2:
        guess[0] = 0.0
    return guess


def _assert_same(c, py):
    if SAME_BITS:  # the bits, -0.0 told from 0.0
        assert [v.hex() for v in c] == [v.hex() for v in py]
    else:
        assert c == pytest.approx(py, rel=1e-12, abs=1e-18)


CASES = [  # layout, valve lag, transport delay, heat model; fast or slow
    ("oe", False, False, False, False), ("oe", True, True, False, False),
    ("oe", False, False, True, False), ("oe", True, False, True, True),
    ("balanced", False, False, False, False), ("balanced", True, True, False, False),
    ("balanced", False, False, True, True), ("balanced", True, False, True, True),
    ("balanced_aux", False, False, False, False), ("balanced_aux", True, True, False, True),
    ("cross_member", False, False, False, False), ("cross_member", True, True, False, True),
]
"""The plans of the default suite are mostly those ``tests/test_kernel_c.py`` compiles too
(one compilation serves both); the others run with the slow tests."""


@pytest.mark.parametrize("name,lag,delay,heat", [
    pytest.param(*case[:4], marks=pytest.mark.slow if case[4] else ()) for case in CASES])
def test_the_compiled_outputs_are_the_python_outputs(name, lag, delay, heat):
    """Two parameter sets, twelve random points each: forces, pressures, masses, valve net
    flows and air totals of ``pr_outputs`` are those of ``outputs(..., full=True)``."""
    rng = random.Random(f"outputs{name}{lag}{delay}{heat}")
    for _ in range(2):
        net = _network(name, rng, lag, delay, heat)
        native = kernel_native.native_kernel(net.plan, net.kernel_constants())
        for _ in range(12):
            y, x = _random_state(net, rng), _compression(net, rng)
            v = None if rng.random() < 0.2 else [rng.uniform(-0.5, 0.5) for _ in range(4)]
            guess = _guess(net, rng, y, x)
            transit = rng.uniform(0.0, 1e-3) if net.delayed_hoses else 0.0
            py = outputs(net, y, x, guess=guess, full=True, v=v, mass_in_transit=transit)
            assert all(math.isfinite(value) for value in py)
            _assert_same(native.outputs(y, x, v, guess, transit), py)


@pytest.mark.parametrize("name", ["oe", "balanced", "balanced_aux", "cross_member"])
def test_the_compiled_outputs_follow_the_interface_table(name):
    """``pr_outputs`` writes the interface table's outputs in its order, whatever the plan
    (the order its C source is generated in; no generation or compilation needed)."""
    for lag, heat in ((False, False), (True, True)):
        net = _network(name, random.Random(name), lag=lag, heat=heat)
        assert list(kernel_c.output_order(net.plan)) == output_names(net)


def _valveless():
    """Four airsprings and two hoses between the sides, no valve: the outputs need no
    junction solve (``outputs`` reads the ``airsprings`` kernel)."""
    return Layout("no_valves", [Node(c, "airspring") for c in ("ml", "mr", "rl", "rr")],
                  [Hose("ml-rl", "ml", "rl", 1.4), Hose("mr-rr", "mr", "rr", 1.4)])


def test_a_layout_without_valves_and_the_exact_total_air_mass():
    """Without valves: forces, pressures and masses only.  The total air mass is Python's
    ``math.fsum`` (exactly rounded; the half-even case across partials too), not the plain
    left-to-right sum, which these masses tell apart."""
    layout = _valveless()
    net = PneumaticNetwork(layout, PneumaticParams.for_layout(layout))
    native = kernel_native.native_kernel(net.plan, net.kernel_constants())
    x, v = [0.01, -0.02, 0.03, 0.0], [0.1, 0.0, -0.1, 0.2]
    for masses in ([0.3, 0.2, 0.1, 0.7], [1e16, 1.0, 1e-16, 1.0], [1e16, 1.0, 1e-16, 0.0]):
        y = masses + [0.0, 0.0]
        py = outputs(net, y, x, full=True, v=v)
        plain = ((masses[0] + masses[1]) + masses[2]) + masses[3]
        assert py[12] == math.fsum(masses) != plain
        _assert_same(native.outputs(y, x, v), py)


def test_a_generated_function_that_returns_no_list_has_no_output_form():
    tree = ast.parse("q = 1.0\nreturn q")
    tr = kernel_c._Translator({"y": "array"}, (), {}, returns_into="out")
    with pytest.raises(kernel_c.KernelTranslationError, match="a return other than a list"):
        tr.infer(tree.body)
        tr.block(tree.body)
