"""Unilateral tires (wheel lift-off), the load transfer ratio and the rollover threshold of the
truck model against analytic values and an independent integration."""
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pneumaroll import truck
from pneumaroll.constants import G
from pneumaroll.parameters import TruckParams
from pneumaroll.truck_stepper import TruckStepper

TRACK = 1.9304


def _ramp_thresholds(params, rate_g_per_s, H=0.005, limit_g=2.0):
    """Drive the truck alone (airspring forces held at F0) with a_y = -rate t; returns the
    lateral accelerations [g] of the first lift-off and of |LTR| = 1 of the vehicle."""
    stepper = TruckStepper(params)
    first = None
    for k in range(int(limit_g / rate_g_per_s / H)):
        a_y = -rate_g_per_s * G * k * H
        out = stepper.advance(H, [params.F0] * 4 + [a_y] + [0.0] * 6)
        if first is None and min(out[15:21]) <= 0.0:
            first = -a_y / G
        if abs(out[-1]) >= 1.0 - 1e-12:
            return first, -a_y / G
    raise AssertionError("no rollover within the ramp")


@pytest.mark.parametrize("h_rc", [0.0, 0.7])
def test_rigid_vehicle_rolls_over_at_track_over_twice_cg_height(h_rc):
    """Stiff suspensions and tires, equal tracks, unsprung mass negligible: the static rollover
    threshold is t / (2 h), h the CG height above the ground: the roll arm r_phi above the roll
    centre, which is h_rc above the ground."""
    p = TruckParams(k_aux_roll=5e7, k_f=5e7, k_tf=5e8, k_tr=5e8, m_uf=1.0, m_ur=1.0, c=TRACK,
                    c_f=5e4, c_r=5e4, h_rc=h_rc)
    _, threshold = _ramp_thresholds(p, 0.02)
    assert threshold == pytest.approx(TRACK / (2 * (p.r_phi + h_rc)), rel=3e-3)


def test_rigid_vehicle_threshold_with_unsprung_masses():
    """With the unsprung masses' weight and lateral inertia (at h_unsprung): the whole
    vehicle's t / (2 h_cg), W t / 2 = a_y (m (r_phi + h_rc) + m_u h_unsprung)."""
    p = TruckParams(k_aux_roll=5e7, k_f=5e7, k_tf=5e8, k_tr=5e8, c=TRACK, c_f=5e4, c_r=5e4,
                    h_rc=0.7, h_unsprung=0.5)
    model = truck.TruckModel(p)
    m_u = 2 * p.m_uf + 4 * p.m_ur
    W = model.static_tire_loads.sum()
    expected = W * TRACK / 2 / (G * (p.m * (p.r_phi + p.h_rc) + m_u * p.h_unsprung))
    _, threshold = _ramp_thresholds(p, 0.02)
    assert threshold == pytest.approx(expected, rel=3e-3)


@pytest.mark.parametrize("h_rc", [0.0, 0.5])
def test_threshold_follows_the_roll_plane_formula_with_compliance(h_rc):
    """Suspension and tire compliance in series, each axle's roll stiffness proportional to
    its static load (so every high-side wheel leaves together, and every axle rolls by the
    same phi_a on its tires).  The springs carry m a_y r + m g r phi = K_s (phi - phi_a), the
    tires M = K_t phi_a = m a_y (r + h_rc) + m g (r phi + h_rc phi_a) (the roll centre moves
    sideways with the axle); the threshold is where |M| = W t / 2, W the sum of the static
    tire loads (with h_rc = 0: a_y / g = (W t / 2) (K - m g r) / (m g r K), 1/K = 1/K_t +
    1/K_s).  First lift-off and rollover coincide."""
    base = TruckParams(m_uf=1.0, m_ur=1.0, c=TRACK)
    L_front = base.front_static_load + base.m_uf * G
    L_drive = base.F0 + base.m_ur * G
    k_aux, k_tr = 1.5e6, 3e6
    p = TruckParams(m_uf=1.0, m_ur=1.0, c=TRACK, k_aux_roll=k_aux, k_tr=k_tr, h_rc=h_rc,
                    k_tf=k_tr * L_front / L_drive, k_f=2 * k_aux * (L_front / L_drive) / TRACK**2)
    K_s = 2 * k_aux + p.k_f * TRACK**2 / 2
    K_t = (2 * k_tr + p.k_tf) * TRACK**2 / 2  # two tires per axle: k_t t^2 / 2 each axle
    K = 1.0 / (1.0 / K_s + 1.0 / K_t)
    W = 2 * L_front + 4 * L_drive
    mg, r = p.m * G, p.r_phi
    # body and axle roll per g of a_y
    _, axle_per_g = np.linalg.solve([[K_s - mg * r, -K_s], [-mg * r, K_t - mg * h_rc]],
                                    [mg * r, mg * (r + h_rc)])
    expected = W * TRACK / 2 / (K_t * axle_per_g)
    if h_rc == 0.0:
        assert expected == pytest.approx(W * TRACK / 2 * (K - mg * r) / (mg * r * K), rel=1e-12)
    assert 1 - mg * r / K < 0.97  # the compliance matters here
    first, threshold = _ramp_thresholds(p, 0.01)
    assert threshold == pytest.approx(expected, rel=1e-3)
    assert first == pytest.approx(expected, rel=1e-3)


def _lifting_params():
    return TruckParams(k_aux_roll=3e6)


def _reference_roll(params, a_y, stop):
    model = truck.TruckModel(params)
    u = model.inputs([params.F0] * 4, a_y)

    def rhs(t, s):
        return model.A @ s + model.B @ u + truck.contact_correction(model, s)

    sol = solve_ivp(rhs, (0.0, stop), model.initial_state(), method="DOP853", rtol=1e-11,
                    atol=1e-13, max_step=1e-3, dense_output=True)
    return model, sol


def test_lift_off_step_matches_an_independent_integration():
    """A sudden 0.6 g turn lifts the inner wheels and drops them again: the piecewise exact
    step (10 ms, inputs held) follows a tight explicit integration of the same contact law."""
    params = _lifting_params()
    a_y = -0.6 * G
    stepper = TruckStepper(params)
    H, stop = 0.01, 3.0
    rows = [stepper.advance(H, [params.F0] * 4 + [a_y] + [0.0] * 6) for _ in range(int(stop / H))]
    loads = np.array([r[15:21] for r in rows])
    assert (loads[:, 1::2] == 0.0).any(), "a right wheel should leave the ground"
    assert (loads >= 0.0).all()
    model, sol = _reference_roll(params, a_y, stop)
    times = H * np.arange(1, len(rows) + 1)
    ref = sol.sol(times)
    roll = np.array([r[0] for r in rows])
    assert np.max(np.abs(roll - ref[2])) < 1e-6 * np.max(np.abs(ref[2]))
    ref_loads = np.array([truck.contact_forces(model, s) for s in ref.T])
    assert np.max(np.abs(loads - ref_loads)) < 1e-5 * model.static_tire_loads.max()


def test_the_step_is_unchanged_while_every_wheel_is_on_the_ground():
    params = TruckParams()
    stepper = TruckStepper(params)
    model = stepper.model
    Phi, Gamma = model.discretise(0.01)
    u = model.inputs([params.F0 * 1.01, params.F0, params.F0, params.F0], -0.15 * G)
    s = model.initial_state()
    for _ in range(50):
        stepper.advance(0.01, list(u[:5] + np.r_[params.F0 * np.ones(4), 0.0]) + [0.0] * 6)
        s = Phi @ s + Gamma @ u
    assert np.array_equal(stepper.state, s) or np.allclose(stepper.state, s, rtol=1e-13, atol=1e-15)


def test_load_transfer_ratio_sign_and_limits():
    """Right minus left over the sum: a right-hand turn (a_y < 0) loads the left side."""
    params = TruckParams()
    stepper = TruckStepper(params)
    for _ in range(300):
        out = stepper.advance(0.01, [params.F0] * 4 + [-0.1 * G] + [0.0] * 6)
    names = truck.OUTPUT_NAMES
    ltr = dict(zip(names[-4:], out[-4:]))
    loads = out[15:21]
    assert ltr["ltr"] < 0.0
    assert ltr["ltr_front"] == pytest.approx((loads[1] - loads[0]) / (loads[1] + loads[0]))
    assert ltr["ltr"] == pytest.approx((sum(loads[1::2]) - sum(loads[0::2])) / sum(loads))
    assert truck.load_transfer_ratios([1.0, 0.0, 2.0, 0.0, 3.0, 0.0]) == [-1.0] * 4
