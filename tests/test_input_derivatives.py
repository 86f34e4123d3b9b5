"""Input and output derivatives: the truck's polynomial input hold, the pneumatic stepper's
quadratic spring path, the FMI calls that carry them (fmi2SetRealInputDerivatives,
fmi2GetRealOutputDerivatives) and the masters that use them."""
import ctypes
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from fmpy.fmi2 import fmi2Integer, fmi2Real, fmi2ValueReference

from pneumaroll import PneumaticNetwork, PneumaticParams, PneumaticStepper, PhysicsError, get_layout
from pneumaroll.interface import ALL_CORNERS, pneumatic_interface, truck_interface
from pneumaroll.orchestrator import run
from pneumaroll.parameters import TruckParams
from pneumaroll.truck_stepper import TruckStepper

from fmu_host import Instance

P = TruckParams()
F0 = P.F0


# ----------------------------------------------------------------------- the truck
def _truck_inputs(t):
    """Inputs (FMU order) and their first two derivatives of a smooth manoeuvre at ``t``."""
    u = [F0 + 3000.0 * math.sin(3.0 * t + i) for i in range(4)] + [2.0 * math.sin(2.0 * t)]
    du = [9000.0 * math.cos(3.0 * t + i) for i in range(4)] + [4.0 * math.cos(2.0 * t)]
    ddu = [-27000.0 * math.sin(3.0 * t + i) for i in range(4)] + [-8.0 * math.sin(2.0 * t)]
    return u + [0.0] * 6, du + [0.0] * 6, ddu + [0.0] * 6


def _derivatives(du, ddu=None):
    d = {(k, 1): v for k, v in enumerate(du)}
    if ddu is not None:
        d.update({(k, 2): v for k, v in enumerate(ddu)})
    return d


def _exact_step(model, state, u_of_t, H):
    """The truck's linear ODE driven by ``u_of_t`` (the model's input vector), DOP853 at
    rtol 1e-12: a reference independent of the matrix exponentials."""
    def rhs(t, s):
        return model.A @ s + model.B @ u_of_t(t)
    return solve_ivp(rhs, (0.0, H), state, method="DOP853", rtol=1e-12, atol=1e-14).y[:, -1]


@pytest.mark.parametrize("order", [1, 2])
def test_truck_step_is_exact_for_inputs_linear_or_quadratic_over_the_step(order):
    stepper = TruckStepper(P)
    start = stepper.state.copy()
    H = 0.05  # long: the hold error of a zero-order hold would show at 1e-2 here
    u, du, ddu = _truck_inputs(0.3)
    ddu = ddu if order == 2 else [0.0] * 11
    stepper.advance(H, u, _derivatives(du, ddu if order == 2 else None))
    model = stepper.model
    base = model.inputs(u[0:4], u[4], u[5:])

    def u_of_t(t):
        return base + np.array(du) * t + np.array(ddu) * (0.5 * t * t)
    exact = _exact_step(model, start, u_of_t, H)
    scale = np.max(np.abs(exact))
    assert np.max(np.abs(stepper.state - exact)) <= 1e-9 * scale
    # A zero-order hold of the same inputs' step mean misses by orders of magnitude more.
    held = TruckStepper(P)
    mean = np.asarray(u) + np.array(du) * H / 2 + np.array(ddu) * H * H / 6
    held.advance(H, mean.tolist())
    assert np.max(np.abs(held.state - exact)) > 1e3 * np.max(np.abs(stepper.state - exact))


def test_truck_without_derivatives_is_the_zero_order_hold_bit_for_bit():
    a, b, c = TruckStepper(P), TruckStepper(P), TruckStepper(P)
    for k in range(200):
        u, _, _ = _truck_inputs(k * 0.005)
        out_a = a.advance(0.005, u)
        out_b = b.advance(0.005, u, {})
        out_c = c.advance(0.005, u, {(0, 1): 0.0, (4, 2): 0.0})
        assert out_a == out_b == out_c
    assert a.state.tobytes() == b.state.tobytes() == c.state.tobytes()


def test_truck_polynomial_step_is_exact_across_a_lift_off():
    """A step whose inputs lift the rear-left wheel off and land it again (forces ramping
    far beyond the static load) equals the same polynomial input taken in 200 short steps,
    each given the polynomial's value and slope at its start."""
    H, n = 0.2, 200
    u0 = [F0, F0, F0 - 2.5e5, F0, 0.0] + [0.0] * 6
    du = [0.0, 0.0, 2.5e6, 0.0, 0.0] + [0.0] * 6  # the rear-left spring pulls the axle up, then not
    ddu = [0.0, 0.0, -2.5e7, 0.0, 0.0] + [0.0] * 6
    one = TruckStepper(P)
    one.advance(H, u0, _derivatives(du, ddu))
    fine = TruckStepper(P)
    lifted = False
    h = H / n
    for k in range(n):
        s = k * h
        u = [a + b * s + c * s * s / 2 for a, b, c in zip(u0, du, ddu)]
        slope = [b + c * s for b, c in zip(du, ddu)]
        fine.advance(h, u, _derivatives(slope, ddu))
        lifted = lifted or any(fine._airborne)
    assert lifted, "the test input must lift a wheel off"
    scale = np.max(np.abs(fine.state))
    assert np.max(np.abs(one.state - fine.state)) <= 1e-6 * scale


def test_truck_output_derivatives_are_the_state_derivatives():
    stepper = TruckStepper(P)
    H = 0.01
    for k in range(50):
        u, du, ddu = _truck_inputs(k * H)
        stepper.advance(H, u, _derivatives(du, ddu))
    u, du, ddu = _truck_inputs(50 * H)
    first, second = stepper.output_derivatives(u, _derivatives(du, ddu))
    y0 = stepper.outputs(u)
    names = list(truck_interface().output_names)
    # The compressions' first derivatives are the rates the truck outputs.
    for c in ALL_CORNERS:
        assert first[names.index(f"x_{c}")] == pytest.approx(y0[names.index(f"v_{c}")], rel=1e-12)
    # All of them against differences of the outputs along the exact polynomial steps.
    h = 1e-4
    ys = []
    for j in (1, 2):
        probe = TruckStepper(P)
        probe.set_state(stepper.get_state())
        s = j * h
        probe.advance(s, u, _derivatives(du, ddu))
        u_s = [a + b * s + c * s * s / 2 for a, b, c in zip(u, du, ddu)]
        ys.append(np.array(probe.outputs(u_s)))
    y0 = np.array(y0)
    d1 = (4.0 * (ys[0] - y0) - (ys[1] - y0)) / (2.0 * h)
    d2 = (ys[1] - 2.0 * ys[0] + y0) / (h * h)
    scale1, scale2 = np.abs(first) + 1e-9, np.abs(second) + 1e-6
    assert np.all(np.abs(d1 - first) <= 1e-5 * np.max(scale1) + 1e-4 * scale1)
    assert np.all(np.abs(d2 - second) <= 1e-3 * np.max(scale2) + 1e-2 * scale2)


# ------------------------------------------------------------------ the pneumatics
def _network(layout="oe"):
    return PneumaticNetwork(get_layout(layout), PneumaticParams.for_layout(layout))


def test_spring_path_is_quadratic_against_a_reference_integration():
    """One step of 20 ms with the springs on ``x + v s + a s^2 / 2`` (valves opening) against
    DOP853 (rtol 1e-12) on the network's right-hand side along that path; the straight path
    misses by far more."""
    H = 0.02
    x0, v, a = [0.01, -0.01, 0.005, -0.005], [0.3, -0.3, 0.2, -0.2], [-20.0, 20.0, -10.0, 10.0]
    net = _network()
    dy = [0.0] * net.n_state

    def rhs(t, y):
        net.rates(list(y), [x + r * t + c * t * t / 2 for x, r, c in zip(x0, v, a)], dy)
        return list(dy)
    y0 = net.initial_state()
    exact = solve_ivp(rhs, (0.0, H), y0, method="DOP853", rtol=1e-12, atol=1e-15).y[:4, -1]
    fine = PneumaticStepper(PneumaticNetwork(get_layout("oe"), PneumaticParams.for_layout(
        "oe", max_substep=H / 50)))
    fine.step(H, x0, v, a)
    straight = PneumaticStepper(PneumaticNetwork(get_layout("oe"), PneumaticParams.for_layout(
        "oe", max_substep=H / 50)))
    straight.step(H, x0, v)
    scale = max(y0[:4])
    err = max(abs(p - q) for p, q in zip(fine.y[:4], exact)) / scale
    assert err <= 1e-9
    assert max(abs(p - q) for p, q in zip(straight.y[:4], exact)) / scale > 100 * err


def test_zero_acceleration_is_the_straight_path_bit_for_bit():
    a, b = PneumaticStepper(_network("balanced")), PneumaticStepper(_network("balanced"))
    for k in range(100):
        t = k * 0.005
        x = [0.02 * math.sin(5 * t + i) for i in range(4)]
        v = [0.1 * math.cos(5 * t + i) for i in range(4)]
        a.step(0.005, x, v)
        b.step(0.005, x, v, [0.0] * 4)
    assert a.get_state() == b.get_state()


def test_quadratic_path_is_checked_where_it_turns():
    """A path that stays inside the stroke at both ends but leaves it in between is refused,
    the state kept."""
    stepper = PneumaticStepper(_network())
    before = stepper.get_state()
    stroke = stepper._safe_stroke[0][1]
    H = 0.1
    # From 0 back to 0 through 2.5 x the safe stroke at s = H / 2 ... past the spring's end.
    v = [8.0 * 4.0 * stroke / H] + [0.0] * 3
    acc = [-2.0 * v[0] / H] + [0.0] * 3
    with pytest.raises(PhysicsError, match="x_ml"):
        stepper.step(H, [0.0] * 4, v, acc)
    assert stepper.get_state() == before
    with pytest.raises(PhysicsError, match="not finite"):
        stepper.step(0.01, [0.0] * 4, [0.0] * 4, [math.nan, 0.0, 0.0, 0.0])


def test_interface_tables_say_which_derivatives_each_model_uses():
    pneu = pneumatic_interface(get_layout("oe"))
    assert {v.name: v.derivative_order for v in pneu.inputs} == {
        **{f"x_{c}": 2 for c in ("ml", "mr", "rl", "rr")}, **{f"v_{c}": 1 for c in ("ml", "mr", "rl", "rr")}}
    assert pneu.interpolates_inputs and pneu.output_derivative_order == 0
    tr = truck_interface()
    assert all(v.derivative_order == 2 for v in tr.inputs)
    assert tr.interpolates_inputs and tr.output_derivative_order == 2


# -------------------------------------------------------------------- through FMI
def _status(inst, function, vrs, orders, values):
    """The raw status of an input/output derivative call."""
    n = len(vrs)
    vr = (fmi2ValueReference * n)(*vrs)
    order = (fmi2Integer * n)(*orders)
    value = (fmi2Real * n)(*values)
    f = getattr(inst.fmu.dll, function)
    f.argtypes = [ctypes.c_void_p, ctypes.POINTER(fmi2ValueReference), ctypes.c_size_t,
                  ctypes.POINTER(fmi2Integer), ctypes.POINTER(fmi2Real)]
    f.restype = ctypes.c_int
    status = f(inst.fmu.component, vr, n, order, value)
    return status, list(value)


def test_fmus_declare_their_derivative_capabilities(fmus):
    from fmpy import read_model_description
    for name, path in fmus.items():
        cs = read_model_description(str(path)).coSimulation
        # The scenario player's and the yaw plane's inputs are held over a step.
        expected = {"TruckMultibody": (True, 2), "ScenarioPlayer": (False, 0),
                    "YawPlane": (False, 0), "Semitrailer": (True, 2)}.get(name, (True, 0))
        assert (cs.canInterpolateInputs, cs.maxOutputDerivativeOrder) == expected, name


def test_input_derivatives_hold_for_one_step_only(fmus):
    """After a doStep the derivatives are gone: a second step equals one from the same state
    with the derivatives set to zero, and differs from one with them set again."""
    inst = Instance(fmus["TruckMultibody"])
    try:
        vr = [inst.vr[f"F_{c}"] for c in ("ml", "mr", "rl", "rr")]
        state = inst.fmu.getFMUstate()
        rolls = {}
        for case in ("forgotten", "zeroed", "again"):
            inst.fmu.setFMUstate(state)
            inst.t = 0.0
            inst.set(F_ml=F0 + 500.0, F_mr=F0 - 500.0)
            assert _status(inst, "fmi2SetRealInputDerivatives", vr, [1] * 4, [4e4, -4e4, 0, 0])[0] == 0
            inst.step(0.01)
            if case == "zeroed":
                _status(inst, "fmi2SetRealInputDerivatives", vr, [1] * 4, [0.0] * 4)
            elif case == "again":
                _status(inst, "fmi2SetRealInputDerivatives", vr, [1] * 4, [4e4, -4e4, 0, 0])
            inst.step(0.01)
            rolls[case] = inst.get(["roll", "x_ml", "v_ml"])
        assert rolls["forgotten"] == rolls["zeroed"]
        assert rolls["again"] != rolls["forgotten"]
        inst.fmu.freeFMUstate(state)
    finally:
        inst.free()


def test_derivative_call_errors_return_error_with_a_reason(fmus):
    truck_fmu = Instance(fmus["TruckMultibody"])
    pneu = Instance(fmus["PneumaticSuspensionOE"])
    try:
        F, roll = truck_fmu.vr["F_ml"], truck_fmu.vr["roll"]
        cases = [
            (truck_fmu, "fmi2SetRealInputDerivatives", [F], [0], "must be 1 or more"),
            (truck_fmu, "fmi2SetRealInputDerivatives", [99999], [1], "no variable has value reference"),
            (truck_fmu, "fmi2SetRealInputDerivatives", [roll], [1], "is not a Real input"),
            (truck_fmu, "fmi2GetRealOutputDerivatives", [roll], [3], "outside 1 ... 2"),
            (truck_fmu, "fmi2GetRealOutputDerivatives", [F], [1], "is not a Real output"),
            (pneu, "fmi2GetRealOutputDerivatives", [pneu.vr["F_ml"]], [1], "maxOutputDerivativeOrder is 0"),
        ]
        for inst, function, vrs, orders, reason in cases:
            inst.messages.clear()
            status, _ = _status(inst, function, vrs, orders, [1.0])
            assert status == 3, (function, reason)
            assert any(reason in m for _, m in inst.messages), (reason, inst.messages)
        # An order the model does not use is ignored with a warning; the instance goes on.
        pneu.messages.clear()
        status, _ = _status(pneu, "fmi2SetRealInputDerivatives", [pneu.vr["v_ml"]], [2], [1.0])
        assert status == 1 and any("ignored" in m for _, m in pneu.messages)
        pneu.step(0.01)
        # The truck's output derivatives: x' is the rate it outputs.
        truck_fmu.set(F_ml=F0 + 2000.0)
        truck_fmu.step(0.01)
        status, values = _status(truck_fmu, "fmi2GetRealOutputDerivatives",
                                 [truck_fmu.vr["x_ml"]], [1], [0.0])
        assert status == 0 and values[0] == pytest.approx(truck_fmu.get(["v_ml"])[0], rel=1e-12)
        # The state machine: not after fmi2Terminate.
        truck_fmu.fmu.terminate()
        truck_fmu.messages.clear()
        status, _ = _status(truck_fmu, "fmi2SetRealInputDerivatives", [F], [1], [1.0])
        assert status == 3 and any("not allowed in state terminated" in m for _, m in truck_fmu.messages)
    finally:
        truck_fmu.fmu.freeInstance()
        pneu.free()


def test_fmus_given_zero_derivatives_step_as_without_bit_for_bit(fmus):
    """A host that never calls fmi2SetRealInputDerivatives and one that gives the derivatives
    of held inputs (zero) get the same results: the zero-order hold and the straight path."""
    results = []
    for give in (False, True):
        tr, pn = Instance(fmus["TruckMultibody"]), Instance(fmus["PneumaticSuspensionBalanced"])
        try:
            trv = [tr.vr[n] for n in truck_interface().input_names]
            pnv = [pn.vr[n] for n in pneumatic_interface(get_layout("balanced")).input_names]
            rows = []
            for k in range(100):
                t = k * 0.005
                tr.set(F_ml=F0 + 2e3 * math.sin(6 * t), a_y=-2.0 * math.sin(2 * t))
                pn.set(x_ml=0.02 * math.sin(6 * t), v_ml=0.12 * math.cos(6 * t))
                if give:
                    _status(tr, "fmi2SetRealInputDerivatives", trv * 2, [1] * 11 + [2] * 11, [0.0] * 22)
                    # Held: no acceleration (x'' and v' zero); x' is left out, as giving it
                    # says the compression moves (to x + x' H, where the outputs then see it).
                    _status(pn, "fmi2SetRealInputDerivatives", pnv, [2] * 4 + [1] * 4, [0.0] * 8)
                tr.step(0.005)
                pn.step(0.005)
                rows.append(tr.get(["roll", "x_ml"]) + pn.get(["F_ml", "p_mr"]))
            results.append(rows)
        finally:
            tr.free()
            pn.free()
    assert results[0] == results[1]


# ------------------------------------------------------------------------ masters
def test_masters_use_input_derivatives_only_when_asked_and_get_more_accurate(fmus):
    fmu_dir = next(iter(fmus.values())).parent
    ref = run("cornering", "balanced", algorithm="monolithic", stop_time=3.0)["truck.roll"]
    peak = np.max(np.abs(ref))
    errors = {}
    for algorithm in ("jacobi", "gauss-seidel"):
        for flag in (False, True):
            r = run("cornering", "balanced", algorithm=algorithm, step=0.01, stop_time=3.0,
                    extrapolation=2, fmu_dir=fmu_dir, input_derivatives=flag)
            assert r.success, r.message
            assert r.metadata["input_derivatives"] == (["truck", "pneumatics"] if flag else [])
            errors[algorithm, flag] = np.max(np.abs(r["truck.roll"] - ref)) / peak
        assert errors[algorithm, True] < 0.3 * errors[algorithm, False], errors
    # Hold (order 0) has no polynomial to give.
    r = run("cornering", "oe", step=0.01, stop_time=0.5, extrapolation=0, fmu_dir=fmu_dir,
            input_derivatives=True)
    assert r.metadata["input_derivatives"] == []


def test_after_a_step_an_input_is_where_its_polynomial_took_it(fmus):
    """The road under the front-left tire rising at 1 m/s over a 10 ms step ends 10 mm up:
    the input reads so after the step and the tire load sees it; an input given no
    derivative stays as set."""
    inst = Instance(fmus["TruckMultibody"])
    try:
        z = inst.vr["z_r_fl"]
        assert _status(inst, "fmi2SetRealInputDerivatives", [z], [1], [1.0])[0] == 0
        inst.step(0.01)
        z_now, F_ml = inst.get(["z_r_fl", "F_ml"])
        assert z_now == pytest.approx(0.01, rel=1e-12) and F_ml == F0
        # The tire load (static + k_t (z_r - z_u)) sees the road at 10 mm: setting it back to
        # 0 takes k_t x 10 mm off it.
        load = inst.get(["F_tire_fl"])[0]
        k_t = TruckStepper(P).model.k_t[0]
        inst.set(z_r_fl=0.0)
        assert inst.get(["F_tire_fl"])[0] == pytest.approx(load - k_t * 0.01, rel=1e-9)
    finally:
        inst.free()


def test_an_fmu_that_refuses_input_derivatives_gets_step_means(fmus, python_fmus, tmp_path, caplog):
    """The truck FMU with pythonfmu's own binary in place of ours: it declares
    canInterpolateInputs (the modelDescription is the slave's) but its binary answers "FMI
    function not supported"; the master warns once and gives it step means from then on."""
    import zipfile
    from importlib.metadata import distribution
    from pathlib import Path
    # The installed distribution's file (an FMU's bundled pythonfmu may be the one imported).
    lib = Path(distribution("pythonfmu").locate_file(
        "pythonfmu/resources/binaries/linux64/libpythonfmu-export.so"))
    if not lib.is_file():
        pytest.skip("pythonfmu ships no linux64 binary here")
    src, dst = Path(python_fmus["TruckMultibody"]), tmp_path / "TruckMultibody.fmu"
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            own = item.filename == "binaries/linux64/TruckMultibody.so"
            zout.writestr(item, lib.read_bytes() if own else zin.read(item.filename))
    fmu_dir = Path(fmus["TruckMultibody"]).parent
    with caplog.at_level("WARNING", logger="pneumaroll.run"):
        r = run("cornering", "oe", step=0.01, stop_time=0.5, fmu_dir=fmu_dir, truck_fmu=dst)
    assert r.success, r.message
    assert r.metadata["input_derivatives"] == ["pneumatics"]
    refused = [m for m in caplog.messages if "refused input derivatives" in m]
    assert len(refused) == 1 and "not supported" in refused[0]
