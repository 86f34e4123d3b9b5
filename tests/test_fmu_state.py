"""Instances, reset and FMU state: independence and bit-identical continuations."""
from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

import pneumaroll as P

from fmu_host import PNEU_F, Instance, coupled_run

H = 1e-3
# Outside the OE dead band (8 mm) on ml, so the valve supplies and the crossover carries flow;
# with transport_delay=True the OE's airspring-to-airspring hoses hold air in transit, which
# the FMU state must carry too.
OE_PARAMS = {"transport_delay": True}


def drive(inst, k):
    """A deterministic input pattern (compressions in m) for step ``k``."""
    t = k * H
    x = 0.015 * math.sin(2 * math.pi * 1.5 * t)
    v = 0.015 * 2 * math.pi * 1.5 * math.cos(2 * math.pi * 1.5 * t)
    inst.set(x_ml=x, v_ml=v, x_mr=-x, v_mr=-v, x_rl=0.5 * x, v_rl=0.5 * v)


def run(inst, k0, k1, names):
    out = []
    for k in range(k0, k1):
        drive(inst, k)
        inst.step(H)
        out.append(inst.get(names))
    return out


NAMES = PNEU_F + ["m_ml", "m_total", "mdot_valve"]


@pytest.mark.parametrize("substep_tolerance", [0.0, 1e-10], ids=["fixed", "controlled"])
def test_rollback_and_serialised_state_continue_bit_identically(python_fmus, substep_tolerance):
    # Error-controlled sub-steps exclude transport delay.
    params = {"substep_tolerance": substep_tolerance} if substep_tolerance else OE_PARAMS
    a = Instance(python_fmus["PneumaticSuspensionOE"], "a", params=params)
    run(a, 0, 150, NAMES)
    state = a.fmu.getFMUstate()
    t_saved = a.t
    first = run(a, 150, 300, NAMES)
    assert a.get(["m_total"])[0] != a.get(["m_ml"])[0] * 4  # the springs really differ
    a.fmu.setFMUstate(state)
    a.t = t_saved
    assert run(a, 150, 300, NAMES) == first
    # Restoring twice from the same state works (the saved state is not consumed).
    a.fmu.setFMUstate(state)
    a.t = t_saved
    assert run(a, 150, 300, NAMES) == first
    blob = a.fmu.serializeFMUstate(state)
    core = json.loads(bytes(blob))["core"]
    if substep_tolerance:  # the controller's next sub-step is saved
        assert 0.0 < core["h_next"] <= H
    else:  # air in the hoses is saved
        assert sum(len(packets) for packets in core["transit"].values()) > 0
    a.fmu.freeFMUstate(state)
    b = Instance(python_fmus["PneumaticSuspensionOE"], "b")  # default parameters: state carries them
    restored = b.fmu.deSerializeFMUstate(blob)
    b.fmu.setFMUstate(restored)
    b.fmu.freeFMUstate(restored)
    b.t = t_saved
    assert run(b, 150, 300, NAMES) == first
    assert b.fmu.getBoolean([b.vr["transport_delay"]]) == [not substep_tolerance]
    assert b.fmu.getReal([b.vr["substep_tolerance"]]) == [substep_tolerance]
    a.free()
    b.free()


def test_truck_state_rollback_bit_identical(fmus):
    t = Instance(fmus["TruckMultibody"], "truck", start={"a_y": -0.15 * P.G})
    for _ in range(100):
        t.step(H)
    state = t.fmu.getFMUstate()
    blob = t.fmu.serializeFMUstate(state)
    names = ["roll", "pitch", "x_ml", "v_rr", "F_tire_fl"]

    def go(inst):
        out = []
        for k in range(100):
            inst.set(F_ml=P.TruckParams().F0 + 50.0 * k, z_r_rl=1e-4 * k)
            inst.step(H)
            out.append(inst.get(names))
        return out

    t0 = t.t
    first = go(t)
    assert first[-1][0] < -1e-4  # it rolls to the left in a right-hand turn
    t.fmu.setFMUstate(state)
    t.t = t0
    assert go(t) == first
    other = Instance(fmus["TruckMultibody"], "other")
    other.fmu.setFMUstate(other.fmu.deSerializeFMUstate(blob))
    other.t = t0
    assert go(other) == first
    t.free()
    other.free()


def test_reset_returns_to_start(fmus):
    a = Instance(fmus["PneumaticSuspensionBalanced"], "a", params={"dead_band": 0.002})
    first = run(a, 0, 200, NAMES[:5] + ["mdot_valve_left"])
    a.fmu.reset()
    a.initialise(params={"dead_band": 0.002})
    assert run(a, 0, 200, NAMES[:5] + ["mdot_valve_left"]) == first
    # After a reset without the parameter the defaults apply again: a different trajectory.
    a.fmu.reset()
    a.initialise()
    assert run(a, 0, 200, NAMES[:5] + ["mdot_valve_left"]) != first
    a.free()


def test_two_instances_and_all_three_fmus_are_independent(fmus):
    """Interleaved instances give exactly what each gives alone."""
    solo = Instance(fmus["PneumaticSuspensionOE"], "solo")
    alone = run(solo, 0, 100, NAMES)
    solo.free()
    a = Instance(fmus["PneumaticSuspensionOE"], "a")
    b = Instance(fmus["PneumaticSuspensionOE"], "b", params={"V0": 0.009})
    bal = Instance(fmus["PneumaticSuspensionBalanced"], "bal")
    truck = Instance(fmus["TruckMultibody"], "truck", start={"a_y": -1.0})
    got_a, got_b = [], []
    for k in range(100):
        drive(a, k)
        drive(b, k)
        drive(bal, k)
        for inst in (b, truck, bal, a):
            inst.step(H)
        got_a.append(a.get(NAMES))
        got_b.append(b.get(NAMES))
    assert got_a == alone
    assert got_b != alone  # the other instance's parameters stayed its own
    assert truck.get(["roll"])[0] < 0.0
    for inst in (a, b, bal, truck):
        inst.free()


def test_coupled_cornering_rolls_left_and_is_deterministic(fmus):
    """Truck + balanced pneumatics, a_y = -0.15 g from t = 0: the body rolls outward
    (phi < 0, docs/model.md 1) and two identical coupled runs agree bit for bit."""
    results = []
    for _ in range(2):
        truck = Instance(fmus["TruckMultibody"], "truck", start={"a_y": -0.15 * P.G})
        pneu = Instance(fmus["PneumaticSuspensionBalanced"], "pneu")
        results.append(coupled_run(truck, pneu, 300, H)["roll"])
        truck.free()
        pneu.free()
    assert results[0] == results[1]
    assert -0.1 < min(results[0]) < -0.005


def _tampered(blob, change):
    doc = json.loads(bytes(blob))
    change(doc)
    return json.dumps(doc).encode()


def _set(doc, path, value):
    target = doc
    for key in path[:-1]:
        target = target[key]
    target[path[-1]] = value


TAMPERED = {
    "a parameter -1": (("params", "V0"), -1.0, "params differ"),
    "both parameter sets -1": (None, None, "V0"),
    "params and params_used differ": (("params", "dead_band"), 0.001, "params differ"),
    "time NaN": (("t",), float("nan"), "non-finite"),
    "time 1e300": (("t",), 1e300, "time t"),
    "grid [0, 0, 0]": (("grid",), [0, 0, 0], "grid"),
    "negative grid step": (("grid", 1), -1e-3, "grid"),
    "wrapper time inf": (("__fmi2_machine__", 1), float("inf"), "wrapper"),
    "an input NaN": (("inputs", 0), float("nan"), "non-finite"),
    "inputs too short": (("inputs",), [0.0], "inputs"),
    "core too short": (("core", "y"), [1.0], "core.y has 1 values"),
    "core NaN": (("core", "y", 0), float("nan"), "non-finite"),
    "core a string": (("core", "h_next"), "x", "core.h_next"),
    "a parameter unknown": (("params", "warp"), 9.0, "parameters"),
    "not initialized, as bool": (("initialized",), 3, "initialized"),
    # of the right form, without physical sense
    "air mass 0": (("core", "y", 0), 0.0, "air mass m_ml = 0.0 kg is not in (0,"),
    "air mass 1e6 kg": (("core", "y", 0), 1e6, "air mass m_ml = 1000000.0 kg is not in (0,"),
    "air mass negative": (("core", "y", 3), -0.01, "air mass m_rr"),
    "junction pressure negative": (("core", "p_junction", 0), -5e5, "junction pressures"),
    "state-machine code 12345": (("__fmi2_machine__", 0), 12345, "state-machine state 12345"),
    "state-machine code 64": (("__fmi2_machine__", 0), 64, "state-machine state 64"),
}


@pytest.mark.parametrize("case", list(TAMPERED))
def test_a_tampered_state_is_refused_with_a_logged_reason(python_fmus, case):
    from fmpy.fmi1 import FMICallException
    path, value, reason = TAMPERED[case]
    a = Instance(python_fmus["PneumaticSuspensionOE"], "a")
    run(a, 0, 20, NAMES)
    state = a.fmu.getFMUstate()
    blob = a.fmu.serializeFMUstate(state)
    before = run(a, 20, 30, NAMES)
    a.fmu.setFMUstate(state)  # the honest state restores
    a.t = 20 * H

    def change(doc):
        if path is None:
            doc["params"]["V0"] = doc["params_used"]["V0"] = -1.0
        else:
            _set(doc, path, value)
    a.messages.clear()
    with pytest.raises(FMICallException):
        restored = a.fmu.deSerializeFMUstate(_tampered(blob, change))
        a.fmu.setFMUstate(restored)
    assert any(status == 3 and reason in message for status, message in a.messages), a.messages
    # Nothing changed: the instance continues as it would have, and reads its own parameters.
    assert run(a, 20, 30, NAMES) == before
    assert a.fmu.getReal([a.vr["V0"]])[0] > 0
    a.free()


@pytest.mark.parametrize("index, value", [(0, 1e9), (2, float("inf")), (17, -5e3)])
def test_a_truck_state_without_physical_sense_is_refused(index, value):
    """The truck's restored displacements and rates must be finite and within
    ``MAX_STATE_MAGNITUDE``; a refused state leaves the stepper as it was."""
    from pneumaroll.errors import PhysicsError
    from pneumaroll.parameters import TruckParams
    from pneumaroll.truck_stepper import TruckStepper
    stepper = TruckStepper(TruckParams())
    before = stepper.get_state()
    state = [0.0] * 18
    state[index] = value
    with pytest.raises(PhysicsError, match=f"truck state value {index} is"):
        stepper.set_state(state)
    assert stepper.get_state() == before


def test_a_bad_kernel_choice_is_a_one_line_reason_from_the_fmu_and_the_cli(python_fmus, monkeypatch, capsys, tmp_path):
    """``PNEUMAROLL_KERNEL=rust``: the FMU refuses to instantiate and its logged message leads
    with the reason (not "Traceback (most recent call last):"); the command line refuses it in
    one line before any FMU is loaded."""
    from pneumaroll.orchestrator.cli import main
    monkeypatch.setenv("PNEUMAROLL_KERNEL", "rust")
    inst = Instance.__new__(Instance)
    with pytest.raises(Exception):
        inst.__init__(python_fmus["PneumaticSuspensionOE"], "rust")
    first_lines = [m.splitlines()[0] for _, m in inst.messages]
    assert any("UserError: PNEUMAROLL_KERNEL='rust' is not a kernel" in line
               for line in first_lines), first_lines
    out = tmp_path / "out"
    assert main(["run", "bump", "--layout", "oe", "--out", str(out), "--no-plots",
                 "--fmu-dir", str(Path(python_fmus["PneumaticSuspensionOE"]).parent)]) == 2
    err = capsys.readouterr().err.strip()
    assert err == "PNEUMAROLL_KERNEL='rust' is not a kernel; use one of c, python"
    assert not out.exists()
