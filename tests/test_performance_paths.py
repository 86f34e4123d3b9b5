"""The fast paths give the physics' answers: junction solves independent of their
start, cheap FMU reads equal to full ones, and a master that reads less records the same."""
from __future__ import annotations

import math
import random

import numpy as np
import pytest

import pneumaroll as P
from pneumaroll.hose import hose_coefficients, hose_flow_s
from pneumaroll.network import JUNCTION_RTOL
from pneumaroll.orifice import flow_function, flow_function_and_slope

from fmu_host import Instance


@pytest.mark.parametrize("layout", ["oe", "balanced"])
def test_junction_solution_does_not_depend_on_the_guess(layout):
    """Cold start, a good guess and a poor one give the same flows to the solver's tolerance,
    and every start books all air (node inflows = tank - vent)."""
    net = P.PneumaticNetwork(P.get_layout(layout))
    rng = random.Random(7)
    worst = 0.0
    for _ in range(300):
        y = net.initial_state()
        y[:4] = [m * rng.uniform(0.85, 1.2) for m in y[:4]]
        x = [rng.uniform(-0.04, 0.04) for _ in range(4)]
        cold = net.evaluate(y, x)
        for factor in (1.0 + 1e-6, 1.0 - 3e-3, 1.3):
            warm = net.evaluate(y, x, guess=[p * factor for p in cold["p_junction"]])
            scale = max(abs(q) for q in cold["hose"]) + 1e-12
            for a, b in zip(cold["hose"], warm["hose"]):
                worst = max(worst, abs(a - b) / scale)
            total = math.fsum(warm["dm"])
            assert abs(total - (warm["tank"] - warm["vent"])) <= 1e-12 * scale
    assert worst < 10 * JUNCTION_RTOL ** 2


def test_slopes_are_the_derivatives_of_the_laws():
    """The analytic slopes the Newton iteration uses match finite differences."""
    kl, qc, kt = hose_coefficients(1.5, 0.01016)
    for s in (1e5, 3e7, 4e8, 5e9, -2e9):
        q, g = hose_flow_s(s, kl, qc, kt)
        h = 1e-6 * abs(s)
        fd = (hose_flow_s(s + h, kl, qc, kt)[0] - hose_flow_s(s - h, kl, qc, kt)[0]) / (2 * h)
        assert g == pytest.approx(fd, rel=1e-5, abs=1e-30)
    for r in (0.3, 0.6, 0.9, 0.9995):
        psi, dpsi = flow_function_and_slope(r)
        assert psi == flow_function(r)
        fd = (flow_function(r + 1e-8) - flow_function(r - 1e-8)) / 2e-8
        assert dpsi == pytest.approx(fd, rel=1e-5, abs=1e-9)


@pytest.mark.parametrize("layout", ["PneumaticSuspensionOE", "PneumaticSuspensionBalanced"])
def test_partial_reads_equal_full_reads(fmus, layout):
    """Reading only the forces, only one output, or outputs out of order (each computed only
    as far as needed: forces, then pressures and masses, then the valve flows with their
    junction solves) gives the same bits as reading all, before or after the full read."""
    inst = Instance(fmus[layout])
    names = [n for n, v in inst.vars.items() if v.causality == "output"]
    forces = [n for n in names if n.startswith("F_")]
    rng = random.Random(5)
    for k in range(60):
        x = 0.02 * math.sin(0.1 * k)
        inst.set(x_ml=x, x_mr=-x, v_ml=0.2 * math.cos(0.1 * k))
        inst.step(1e-3)
        one = rng.choice(names)
        shuffled = rng.sample(names, len(names))
        only, single = inst.get(forces), inst.get([one])  # partial reads first
        full = inst.get(names)
        assert only == [full[names.index(n)] for n in forces]
        assert single == [full[names.index(one)]]
        assert inst.get(shuffled) == [full[names.index(n)] for n in shuffled]
    assert not any(math.isnan(v) for v in full)
    inst.free()


def test_master_reading_only_coupling_signals_records_the_same(fmus):
    """Recording instants read everything, the steps between only the coupling signals: the
    recorded result is bit-identical to a master that reads all outputs at every step."""
    from pneumaroll.orchestrator.engine.coupling import CoupledFMUs
    from pneumaroll.orchestrator.engine.masters import JacobiMaster
    from pneumaroll.orchestrator.inputs.overrides import resolve
    from pneumaroll.orchestrator.inputs.scenarios import load

    class ReadAll(JacobiMaster):
        recording = property(lambda self: True, lambda self, value: None)

    sc = load("cornering").replace(stop_time=2.5, output_interval=0.01)
    _, _, truck_start, pneu_start = resolve("balanced", dict(sc.parameters))
    results = []
    for cls in (JacobiMaster, ReadAll):
        system = CoupledFMUs(fmus["TruckMultibody"], fmus["PneumaticSuspensionBalanced"])
        try:
            results.append(cls(system, sc, 1e-3, 0, truck_start, pneu_start).run())
        finally:
            system.free()
    lean, full = results
    assert lean.success and full.success
    assert np.min(lean["truck.roll"]) < -1e-3  # it turned
    for name in lean.data.dtype.names:
        assert np.array_equal(lean[name], full[name]), name
