"""Truck model and monolithic reference against analytic values (docs/model.md section 4)."""
import math

import numpy as np
import pytest

from pneumaroll import (CLOSED, G, Airspring, PneumaticParams, TruckModel, TruckParams,
                        simulate_reference)
from pneumaroll.reference import CoupledSystem
from pneumaroll.signals import Constant, Trapezoid

PNEU = PneumaticParams()
K_AIR = Airspring.from_params(PNEU).small_signal_rate()
UNDAMPED = TruckParams(c_f=0.0, c_r=0.0)


def _zero_crossing_frequency(t, signal):
    s = signal - signal.mean()
    idx = np.nonzero(np.diff(np.sign(s)) != 0)[0]
    crossings = t[idx] - s[idx] * (t[idx + 1] - t[idx]) / (s[idx + 1] - s[idx])
    return (len(crossings) - 1) / (2 * (crossings[-1] - crossings[0]))


def test_eigenfrequencies_match_model_md():
    modes = TruckModel().modes(K_AIR)
    freq = {name: f for f, name, _ in reversed(modes)}  # lowest frequency per dominant DOF
    assert freq["phi"] == pytest.approx(0.99, rel=0.02)
    assert freq["z"] == pytest.approx(1.29, rel=0.02)
    assert freq["theta"] == pytest.approx(1.36, rel=0.02)
    assert freq["z_u_fl"] == pytest.approx(9.1, rel=0.02)
    assert freq["z_u_rr"] == pytest.approx(10.6, rel=0.02)


@pytest.mark.parametrize("mode_index", [0, 1, 2, 3, 8])
def test_ring_down_frequency_matches_eigenvalue(mode_index):
    """Start the full nonlinear coupled model (closed airsprings, no damping) in one linear
    mode shape; its oscillation frequency must be the eigenfrequency within 2 %."""
    f_lin, dof, shape = TruckModel(UNDAMPED).modes(K_AIR)[mode_index]
    system = CoupledSystem(CLOSED, PNEU, UNDAMPED)
    Y0 = system.initial_state()
    Y0[:9] = 1e-3 * shape / np.max(np.abs(shape))
    periods = 12
    result = simulate_reference(CLOSED, PNEU, UNDAMPED, stop_time=periods / f_lin,
                                output_interval=1 / (f_lin * 200), initial_state=Y0, rtol=1e-10)
    assert result.success
    signal_name = {"phi": "truck.roll", "z": "truck.heave", "theta": "truck.pitch"}.get(dof, f"truck.x_{dof[-2:]}")
    f_sim = _zero_crossing_frequency(result.time, result[signal_name])
    assert f_sim == pytest.approx(f_lin, rel=0.02)


@pytest.mark.slow
def test_energy_is_conserved_without_damping():
    system = CoupledSystem(CLOSED, PNEU, UNDAMPED)
    Y0 = system.initial_state()
    Y0[:9] = [0.01, 0.004, 0.01, 0.002, -0.001, 0.003, 0.0, -0.002, 0.001]
    result = simulate_reference(CLOSED, PNEU, UNDAMPED, stop_time=10.0, output_interval=0.05,
                                initial_state=Y0, rtol=1e-11, atol_scale=1e-12, max_step=0.01)
    assert result.success
    truck, net = system.truck, system.network
    final = result.metadata["state"]

    def energy(Y):
        s, m = Y[:18], Y[18:22]
        x = truck.compressions(s)[2:6]
        return truck.energy(s) + sum(sp.stored_energy(mi, xi) for sp, mi, xi in zip(net.springs, m, x))

    e0, e1 = energy(Y0), energy(final)
    assert e0 > 100.0  # a real oscillation
    assert abs(e1 - e0) <= 1e-6 * e0


def _roll_stiffness(p, k_air):
    """Suspension and tire in series at each corner; moment arm half the track."""
    front = p.k_f * p.k_tf / (p.k_f + p.k_tf)
    drive = k_air * p.k_tr / (k_air + p.k_tr)
    return 2 * front * (p.c / 2) ** 2 + 4 * drive * (p.d / 2) ** 2


def _steady_roll(a_y, truck=None):
    result = simulate_reference(CLOSED, PNEU, truck or TruckParams(),
                                a_y=Trapezoid(a_y, 0.0, 100.0, 0.5), stop_time=12.0)
    return result["truck.roll"][-1]


def test_steady_roll_of_linearised_model_matches_closed_form():
    """The truck matrices with the airsprings as linear springs of rate k_air: the static
    solution at a_y = 0.15 g is the closed form (roll decouples from heave and pitch)."""
    p, a_y = TruckParams(), 0.15 * G
    model = TruckModel(p)
    K = model.K + model.T.T @ np.diag([0, 0, K_AIR, K_AIR, K_AIR, K_AIR]) @ model.T
    q = np.linalg.solve(K, model.M @ model.B[9:, 4] * a_y)
    expected = p.m * a_y * p.r_phi / (_roll_stiffness(p, K_AIR) - p.m * G * p.r_phi)
    assert q[2] == pytest.approx(expected, rel=1e-9)
    assert math.degrees(expected) == pytest.approx(1.6, abs=0.05)  # docs/model.md 4.4


def test_steady_roll_with_closed_airsprings_matches_closed_form():
    """The full nonlinear model at a small lateral acceleration: within 1 % of the closed form."""
    p, a_y = TruckParams(), 0.015 * G
    expected = p.m * a_y * p.r_phi / (_roll_stiffness(p, K_AIR) - p.m * G * p.r_phi)
    assert _steady_roll(a_y) == pytest.approx(expected, rel=0.01)


def test_steady_roll_at_015g_shows_airspring_nonlinearity():
    """At 0.15 g the nonlinear airsprings roll the body 1.4 % more than the linear closed form
    (measured): the even-order term of F(x) lifts the body ~2.8 mm under roll and the springs
    are softer in extension.  Bound: within 2 %, and on the soft side."""
    p, a_y = TruckParams(), 0.15 * G
    expected = p.m * a_y * p.r_phi / (_roll_stiffness(p, K_AIR) - p.m * G * p.r_phi)
    roll = _steady_roll(a_y)
    assert roll == pytest.approx(expected, rel=0.02)
    assert roll > expected


def test_auxiliary_roll_stiffness_reduces_roll_as_the_linear_model_says():
    """k_aux_roll acts across each drive axle's pair of airsprings; at a small a_y the
    nonlinear model's steady roll equals the static solution of the linear matrices."""
    p, a_y = TruckParams(k_aux_roll=200e3), 0.015 * G
    model = TruckModel(p)
    K = model.K + model.T.T @ np.diag([0, 0, K_AIR, K_AIR, K_AIR, K_AIR]) @ model.T
    q = np.linalg.solve(K, model.M @ model.B[9:, 4] * a_y)
    roll = _steady_roll(a_y, p)
    assert roll == pytest.approx(q[2], rel=0.01)
    assert roll < 0.95 * _steady_roll(a_y)


@pytest.mark.parametrize("layout", ["oe", "balanced"])
def test_static_run_stays_at_rest(layout):
    result = simulate_reference(layout, stop_time=10.0, output_interval=0.1)
    assert result.success
    assert np.max(np.abs(result["truck.roll"])) < 1e-9
    system = CoupledSystem(layout)
    assert np.max(np.abs(system.rhs(0.0, system.initial_state()))) == 0.0


def test_body_fixed_mode_holds_the_body():
    p = TruckParams(body_fixed=True)
    from pneumaroll.signals import HalfSineBump
    result = simulate_reference("balanced", truck=p, a_y=Constant(-0.15 * G),
                                road={"ml": HalfSineBump(0.0762, 0.5, 0.06)}, stop_time=1.5)
    for name in ("truck.roll", "truck.pitch", "truck.heave"):
        assert np.max(np.abs(result[name])) == 0.0
    assert np.max(result["truck.x_ml"]) > 0.03  # the wheel went over the bump


def test_mismatched_static_load_is_refused():
    with pytest.raises(ValueError, match="F0"):
        CoupledSystem("oe", truck=TruckParams(F0=20000.0))


@pytest.mark.parametrize("layout", ["oe", "balanced"])
def test_cornering_reference_accounts_for_all_air(layout):
    result = simulate_reference(layout, a_y=Trapezoid(-0.15 * G, 2.0, 7.0, 0.2), stop_time=15.0)
    assert result.success
    m = result["pneumatics.m_total"]
    booked = result["pneumatics.m_tank_used"] - result["pneumatics.m_vented"]
    assert np.max(np.abs((m - m[0]) - booked)) < 1e-8 * m[0]
    assert np.min(result["truck.roll"]) < 0  # right-hand turn: body rolls left (phi < 0)


def test_augmented_matrices_are_the_zoh_map_and_the_outputs():
    """One product M @ [s, u, 1] is Phi s + Gamma u, one product C @ [s, u, 1] the outputs of
    truck_outputs (the FMU's fast path uses these two)."""
    from pneumaroll.truck import (N_STATE, augmented_output_matrix, augmented_step_matrix,
                                  truck_outputs)

    model = TruckModel(TruckParams(k_aux_roll=2e5))
    rng = np.random.default_rng(3)
    Phi, Gamma = model.discretise(1e-3)
    M, C = augmented_step_matrix(model, 1e-3), augmented_output_matrix(model)
    for _ in range(20):
        s = rng.normal(scale=1e-2, size=N_STATE)
        u = np.concatenate([rng.normal(scale=1e3, size=4), [rng.normal()], rng.normal(scale=1e-2, size=6)])
        w = np.concatenate([s, u, [1.0]])
        expected = Phi @ s + Gamma @ u
        assert np.max(np.abs(M @ w - expected)) <= 1e-13 * np.max(np.abs(expected))
        outputs = np.array(truck_outputs(model, s, u[5:]))[:C.shape[0]]  # the linear ones
        linear = C @ w
        linear[15:21] = np.maximum(linear[15:21], 0.0)  # unilateral tires
        assert np.max(np.abs(linear - outputs) / np.maximum(np.abs(outputs), 1e-3)) < 1e-13


def test_truck_stepper_is_the_exact_zero_order_hold_map():
    """TruckStepper (what the truck FMU runs) against Phi s + Gamma u of the model's own
    discretisation and truck_outputs, over a held input; a non-finite input is refused with
    the state kept."""
    import numpy as np

    from pneumaroll import PhysicsError, TruckModel, TruckParams, TruckStepper
    from pneumaroll.truck import truck_outputs

    params = TruckParams()
    stepper, model = TruckStepper(params), TruckModel(params)
    F0, H = params.F0, 2e-3
    u = [F0 + 1000.0, F0 - 500.0, F0 + 200.0, F0, 1.5, 0.01, 0.0, 0.0, 0.02, 0.0, -0.01]
    Phi, Gamma = model.discretise(H)
    s = model.initial_state()
    for _ in range(50):
        out = stepper.advance(H, u)
        s = Phi @ s + Gamma @ model.inputs(u[:4], u[4], u[5:])
    np.testing.assert_allclose(stepper.state, s, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(out, truck_outputs(model, s, u[5:]), rtol=1e-12, atol=1e-9)
    before = stepper.state.copy()
    with pytest.raises(PhysicsError, match="a_y"):
        stepper.advance(H, u[:4] + [float("nan")] + u[5:])
    assert (stepper.state == before).all()
