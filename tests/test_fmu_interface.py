"""The FMUs' description and physics, one FMU at a time (fmpy as the host)."""
from __future__ import annotations

import math
import zipfile

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu

import pneumaroll as P
from pneumaroll.end_stops import end_stop_force
from pneumaroll.network import output_names
from pneumaroll.truck import OUTPUT_NAMES

from fmu_host import PNEU_F, Instance

PNEUMATIC = {"PneumaticSuspensionOE": "oe", "PneumaticSuspensionBalanced": "balanced"}
ALL = list(PNEUMATIC) + ["TruckMultibody"]


@pytest.mark.parametrize("name", ALL)
def test_validate_reports_no_problem(fmus, name):
    assert validate_fmu(str(fmus[name])) == []


@pytest.mark.parametrize("name", ALL)
def test_variables_units_and_structure(fmus, name):
    from fmu_host import unpacked
    md, _ = unpacked(fmus[name])
    by_name = {v.name: v for v in md.modelVariables}
    units = {u.name: u for u in md.unitDefinitions}
    assert all(v.description for v in md.modelVariables)
    if name in PNEUMATIC:
        params_cls = P.PneumaticParams
        defaults = P.PneumaticParams.for_layout(PNEUMATIC[name])
        network = P.PneumaticNetwork(P.get_layout(PNEUMATIC[name]), defaults)
        outputs = output_names(network)
        inputs = [f"{q}_{c}" for q in "xv" for c in P.CORNERS]
        feedthrough = {f"F_{c}": {f"x_{c}"} for c in P.CORNERS}
    else:
        params_cls = P.TruckParams
        defaults = P.TruckParams()
        outputs = list(OUTPUT_NAMES)
        inputs = PNEU_F + ["a_y"] + [f"z_r_{c}" for c in P.ALL_CORNERS]
        feedthrough = {f"F_tire_{c}": {f"z_r_{c}"} for c in P.ALL_CORNERS}
        feedthrough.update({"roll": set(), "x_ml": set(), "v_rr": set()})
    assert [v.name for v in md.modelVariables if v.causality == "output"] == outputs
    assert [v.name for v in md.modelVariables if v.causality == "input"] == inputs
    # Every parameter field with its default as start value and its SI unit.
    for field, default, unit, _, _ in params_cls.table():
        var = by_name[field]
        assert var.causality == "parameter" and var.variability == "fixed"
        expected = getattr(defaults, field)
        if isinstance(default, bool):
            assert var.type == "Boolean" and var.start in (expected, str(expected).lower())
        else:
            assert float(var.start) == expected
            assert (var.unit or "") == (unit or "")
    # Display units in the paper's units, psi absolute-scale (factor only).
    if "Pa" in units:
        psi = units["Pa"].displayUnits[0]
        assert psi.name == "psi" and psi.offset == 0.0
        assert psi.factor == pytest.approx(1 / 6894.757293168361, rel=1e-15)
    assert units["m"].displayUnits[0].name == "in"
    # Direct feedthrough declared in ModelStructure, and only where it exists.
    deps = {u.variable.name: {d.name for d in (u.dependencies or [])} for u in md.outputs}
    for out, ins in feedthrough.items():
        assert deps[out] == ins, out
    with zipfile.ZipFile(fmus[name]) as z:
        xml = z.read("modelDescription.xml").decode()
    assert 'canGetAndSetFMUstate="true"' in xml and 'canSerializeFMUstate="true"' in xml
    assert "<InitialUnknowns>" in xml and 'stopTime="15.0"' in xml


@pytest.mark.parametrize("name", list(PNEUMATIC))
def test_pneumatic_reproduces_closed_airspring_bench(fmus, name):
    """The paper's airspring bench (Fig 5-6): one closed spring swept over +-4 in.

    The FMU holds four airsprings with hoses and valves; they behave as closed springs when
    (a) the dead band (set to 0.2 m) is wider than the sweep, so no valve opens, and (b) the four
    springs are identical (no half-hose volumes lumped into them) and deflected alike, so every
    hose sees zero pressure difference.  Then each force must be the physics library's
    ``Airspring.force(m0, x)`` to round-off, during the sweep and at inputs set after a step.
    """
    params = {"dead_band": 0.2, "lump_hose_volume": False}
    inst = Instance(fmus[name], params=params)
    pp = P.PneumaticParams.for_layout(PNEUMATIC[name], **params)
    spring = P.Airspring.from_params(pp)
    H, n, amp = 2e-3, 1000, 4 * 0.0254
    worst = 0.0
    for k in range(n):
        t = k * H
        x = amp * math.sin(2 * math.pi * t / (n * H))
        v = amp * 2 * math.pi / (n * H) * math.cos(2 * math.pi * t / (n * H))
        inst.set(**{f"{q}_{c}": val for c in P.CORNERS for q, val in (("x", x), ("v", v))})
        F = inst.get(PNEU_F)  # feedthrough: the input just set, before the step
        expected = spring.force(spring.m0, x) + end_stop_force(x, pp)
        worst = max(worst, max(abs(f - expected) for f in F) / expected)
        inst.step(H)
    assert worst < 1e-12
    m = inst.get([f"m_{c}" for c in P.CORNERS])
    assert m == pytest.approx([spring.m0] * 4, rel=1e-14)
    # Small-signal rate: 174.1 kN/m (docs/model.md 2.1).
    d = 1e-5
    inst.set(x_ml=d)
    Fp = inst.get(["F_ml"])[0]
    inst.set(x_ml=-d)
    Fm = inst.get(["F_ml"])[0]
    assert (Fp - Fm) / (2 * d) == pytest.approx(174.1e3, rel=1e-3)
    inst.free()


def test_simulate_fmu_runs_each_and_truck_stays_at_rest(fmus):
    truck = simulate_fmu(str(fmus["TruckMultibody"]), stop_time=2.0, step_size=1e-3,
                         output_interval=1e-3)
    assert len(truck) == 2001
    assert np.max(np.abs(truck["roll"])) < 1e-12
    assert np.max(np.abs(truck["heave"])) < 1e-12
    # Static tire loads: front F0 (b1 + b2) / a + unsprung weight.
    tp = P.TruckParams()
    assert truck["F_tire_fl"][-1] == pytest.approx(tp.front_static_load + tp.m_uf * P.G, rel=1e-12)
    for name, layout in PNEUMATIC.items():
        res = simulate_fmu(str(fmus[name]), stop_time=1.0, step_size=1e-3)
        F0 = P.PneumaticParams.for_layout(layout).F0
        # At rest with half-hose volumes lumped in: still the static force (same p0, x = 0).
        assert np.max(np.abs(res["F_ml"] - F0)) < 1e-6 * F0
        assert res["m_tank_used"][-1] == 0.0 and res["m_vented"][-1] == 0.0


def test_valve_flow_follows_physics_when_body_is_low(fmus):
    """Compression beyond the dead band opens the supply: the FMU's net valve flow output is the
    physics network's, and air is taken from the tank."""
    pp = P.PneumaticParams.for_layout("balanced")
    net = P.PneumaticNetwork(P.BALANCED, pp)
    stepper = P.PneumaticStepper(net)
    inst = Instance(fmus["PneumaticSuspensionBalanced"])
    x = [0.02, 0.02, 0.0, 0.0]
    inst.set(x_ml=x[0], x_mr=x[1])
    for _ in range(100):
        inst.step(1e-3)
        stepper.step(1e-3, x, [0.0] * 4)
    # The FMU warm-starts the junction solves from its stepper state, as the library does.
    expected = P.network.outputs(net, stepper.y, x, guess=stepper.junction_guess())
    got = inst.get(output_names(net))
    assert got == expected  # same code, same arithmetic: bit-identical
    assert got[output_names(net).index("mdot_valve_left")] > 0.0


def test_invalid_parameter_fails_initialisation_with_reason(fmus):
    inst = Instance(fmus["PneumaticSuspensionOE"], initialise=False)
    with pytest.raises(FMICallException):
        inst.initialise(params={"V0": -1.0})
    assert any("V0 must be > 0" in msg for _, msg in inst.messages)


def test_step_outside_stroke_is_discarded_and_state_kept(fmus):
    inst = Instance(fmus["PneumaticSuspensionOE"])
    inst.step(1e-3)
    before = inst.get(["m_ml", "m_total"])
    inst.set(x_ml=0.5)  # volume < 0: outside the airspring's stroke
    with pytest.raises(FMICallException, match="discard"):
        inst.fmu.doStep(currentCommunicationPoint=inst.t, communicationStepSize=1e-3)
    assert any(status == 2 and "outside the airspring's stroke" in msg
               for status, msg in inst.messages)
    inst.set(x_ml=0.0)
    assert inst.get(["m_ml", "m_total"]) == before
    inst.step(1e-3)  # the instance is still usable
    assert inst.get(["m_total"])[0] == pytest.approx(before[1], rel=1e-12)
    inst.free()


@pytest.mark.parametrize("name", ["TruckMultibody", "PneumaticSuspensionOE", "PneumaticSuspensionBalanced"])
def test_bundled_bytecode_is_checked_against_its_source(python_fmus, name):
    """Every Python file in resources/ has this interpreter's bytecode beside it, in checked-hash
    form (PEP 552: flags 0b11) with the hash of exactly that source, so an importer can never
    run bytecode that differs from the source it sits next to."""
    import importlib.util
    import zipfile
    from pathlib import PurePosixPath

    with zipfile.ZipFile(python_fmus[name]) as archive:
        names = set(archive.namelist())
        sources = [n for n in names if n.startswith("resources/") and n.endswith(".py")]
        assert len(sources) > 20  # physics, glue, pythonfmu's helpers and the slave script
        for source in sources:
            cached = PurePosixPath(importlib.util.cache_from_source(source)).as_posix()
            assert cached in names, source
            pyc = archive.read(cached)
            assert pyc[:4] == importlib.util.MAGIC_NUMBER
            assert int.from_bytes(pyc[4:8], "little") == 0b11  # hash-based, checked
            assert pyc[8:16] == importlib.util.source_hash(archive.read(source)), source


def test_built_fmus_are_readable_like_any_new_file(fmus):
    """The atomic write goes through a private temporary file; the FMU itself gets the mode an
    ordinary new file gets (0666 less the umask), so other users and tools can read it."""
    import os
    import stat

    mask = os.umask(0)
    os.umask(mask)
    for path in fmus.values():
        assert stat.S_IMODE(os.stat(path).st_mode) == 0o666 & ~mask, path


def test_passing_the_stroke_is_logged_once_and_the_step_goes_on(fmus):
    inst = Instance(fmus["PneumaticSuspensionBalanced"])
    jounce = P.PneumaticParams().stroke_jounce
    inst.set(x_ml=jounce + 0.005, x_rr=-0.01)  # ml past its bump stop; rr well inside
    inst.step(1e-3)
    inst.step(1e-3)
    warned = [msg for status, msg in inst.messages if "stroke" in msg]
    assert len(warned) == 1, warned
    assert all(status == 1 for status, msg in inst.messages if "stroke" in msg)  # fmi2Warning
    assert "x_ml" in warned[0] and "jounce" in warned[0]
    inst.set(x_ml=0.0, x_rr=-P.PneumaticParams().stroke_rebound - 0.001)
    inst.step(1e-3)
    warned = [msg for status, msg in inst.messages if "stroke" in msg]
    assert len(warned) == 2 and "x_rr" in warned[1] and "rebound" in warned[1]
    inst.free()


def test_a_slave_missing_a_required_hook_cannot_be_instantiated():
    """The hooks a slave must define are abstract: one left out is a TypeError naming it when
    the slave is made (fmi2Instantiate), not a failure deep inside a later FMI call."""
    from pneumaroll.fmus.runtime.slave_support import StepperSlave
    from pneumaroll.parameters import TruckParams

    class HalfASlave(StepperSlave):
        def _param_class(self):
            return TruckParams

        def _interface(self):
            raise AssertionError("never reached")

    with pytest.raises(TypeError, match="_make_stepper"):
        HalfASlave(instance_name="half", resources=".")
