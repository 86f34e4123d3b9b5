"""The example layout file (balanced with a 10 L reservoir on each valve's tee), checked like
the built-in layouts: static equilibrium at the design height, air-mass conservation, and the
closed-valve stiffness against its analytic value, with and without the reservoir's air."""
from __future__ import annotations

import math
import random

import pytest

from pneumaroll import CORNERS, Layout, PneumaticNetwork, PneumaticParams, PneumaticStepper
from pneumaroll.orchestrator.inputs.layout_files import read_layout

from conftest import EXAMPLE_LAYOUT


@pytest.fixture(scope="module")
def example():
    return read_layout(EXAMPLE_LAYOUT)


def test_design_state_is_static_equilibrium(example):
    net = PneumaticNetwork(example, PneumaticParams(**example.defaults))
    y0 = net.initial_state()
    dy, _ = net.derivatives(y0, [0.0] * 4)
    assert max(abs(v) for v in dy) == 0.0
    assert net.forces(y0, [0.0] * 4) == [pytest.approx(net.params.F0, rel=1e-15)] * 4


def test_closed_network_conserves_air_mass_reservoirs_included(example):
    closed = Layout("aux-closed", example.nodes, example.hoses, valves=(), defaults=example.defaults)
    stepper = PneumaticStepper(PneumaticNetwork(closed, PneumaticParams(**example.defaults)))
    m_start = stepper.total_air_mass()
    rng = random.Random(0)
    freq = [rng.uniform(0.3, 2.0) for _ in CORNERS]
    for k in range(3000):
        t = k * 1e-3
        x = [0.04 * math.sin(2 * math.pi * f * t) for f in freq]
        v = [0.04 * 2 * math.pi * f * math.cos(2 * math.pi * f * t) for f in freq]
        stepper.step(1e-3, x, v)
    n_springs = len(CORNERS)
    assert stepper.y[n_springs:n_springs + 2] != stepper.network.initial_state()[n_springs:n_springs + 2]
    assert abs(stepper.total_air_mass() - m_start) <= 1e-12 * m_start


def _force_after(example, d, seconds):
    """F_ml after holding both left springs at compression ``d`` for ``seconds``, valves
    closed (dead band wider than ``d``) and hose volumes not lumped into the nodes."""
    params = PneumaticParams(**{**example.defaults, "dead_band": 0.2, "lump_hose_volume": False})
    stepper = PneumaticStepper(PneumaticNetwork(example, params))
    x = [d, 0.0, d, 0.0]  # ml, mr, rl, rr
    for _ in range(int(round(seconds / 1e-3))):
        stepper.step(1e-3, x, [0.0] * 4)
    return stepper.outputs([*x, 0.0, 0.0, 0.0, 0.0], 4)[0], params


def test_closed_valve_stiffness_before_and_after_the_reservoir_takes_part(example):
    """At once (no air has moved yet) each spring is the closed spring of docs/model.md 2.1,
    k = n p0 A0^2 / V0 + (p0 - p_a) k A0 = 174.1 kN/m.  Held, air flows into the side's
    reservoir until the pressures are equal: the two springs and the reservoir then share one
    polytropic mass, k = n p0 A0^2 / (V0 + V_aux / 2) + (p0 - p_a) k A0."""
    d = 1e-4
    params = PneumaticParams(**example.defaults)
    n, p0, A0, V0, ka = params.n, params.p0, params.A0, params.V0, params.k_area
    v_aux = next(node.volume for node in example.nodes if node.name == "aux_left")
    at_once = n * p0 * A0 ** 2 / V0 + (p0 - params.p_atm) * ka * A0
    settled = n * p0 * A0 ** 2 / (V0 + v_aux / 2) + (p0 - params.p_atm) * ka * A0
    assert at_once == pytest.approx(174.1e3, rel=1e-3)
    F_plus, _ = _force_after(example, d, 0.0)
    F_minus, _ = _force_after(example, -d, 0.0)
    assert (F_plus - F_minus) / (2 * d) == pytest.approx(at_once, rel=1e-3)
    F_plus, _ = _force_after(example, d, 20.0)
    F_minus, _ = _force_after(example, -d, 20.0)
    assert (F_plus - F_minus) / (2 * d) == pytest.approx(settled, rel=2e-3)
    assert settled == pytest.approx(129.1e3, rel=1e-3)  # 74 % of the closed spring alone


def test_the_monolithic_reference_of_the_cross_member_example_is_a_one_line_refusal(tmp_path, capsys):
    """The shipped cross-member example has hoses with their own transport delay, a delay
    equation the monolithic reference cannot integrate: one line saying so, exit 2, nothing
    written."""
    from pathlib import Path

    from pneumaroll.orchestrator.cli import main
    example = Path(__file__).resolve().parent.parent / "examples" / "layouts" / "cross_member.toml"
    out = tmp_path / "out"
    assert main(["run", "bump", "--layout", str(example), "--algorithm", "monolithic",
                 "--out", str(out), "--no-plots"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "own transport delay" in err and "--algorithm jacobi" in err
    assert not out.exists()
