"""The semitrailer's roll plane (docs/model.md section 11) against independent roll-plane
solutions: its static state, its rollover threshold rigid and with compliance, the fifth
wheel's lash; its stepper is the tractor's (lift-off located within a step)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from pneumaroll.constants import G
from pneumaroll.errors import PhysicsError
from pneumaroll.semitrailer import OUTPUT_NAMES, SemitrailerModel
from pneumaroll.semitrailer_parameters import SemitrailerParams
from pneumaroll.semitrailer_stepper import SemitrailerStepper
from pneumaroll.yaw_parameters import YawPlaneParams

H = 0.005


def _out(values):
    return dict(zip(OUTPUT_NAMES, values))


def _inputs(p, a_y=0.0, roll_tractor=0.0):
    return [p.airspring_load] * 4 + [a_y] + [0.0] * 6 + [roll_tractor]


def test_at_rest_it_stays_there_with_the_yaw_planes_loads():
    p = SemitrailerParams()
    stepper = SemitrailerStepper(p)
    assert stepper._airborne == (False,) * 4 + (True, True)  # the lash's springs apart
    for _ in range(100):
        out = _out(stepper.advance(H, _inputs(p)))
    assert not any(stepper.state)
    yaw = YawPlaneParams()
    assert out["F_kingpin"] == pytest.approx(yaw.kingpin_mass * G, rel=1e-12)
    assert out["F_tire_t1l"] == pytest.approx(yaw.trailer_axle_side_load, rel=1e-12)
    assert out["M_fifth_wheel"] == 0.0 and out["ltr"] == 0.0


def _roll_plane(p):
    """Independent quasi-static roll plane of the semitrailer on its tandem (per unit a_y),
    no roll moment at the fifth wheel: body roll phi and tandem roll phi_a from the body's
    moment balance, ``K_s (phi - phi_a) = m r_phi (a_y + g phi)``, and the tires', ``K_t phi_a
    = m r_phi (a_y + g phi) + Q (a_y + g phi_a)``."""
    m, r = p.sprung_mass, p.r_phi
    K_s = 2 * p.k_aux_roll                    # both axles, body to axle
    K_t = 2 * p.k_t * p.track ** 2 / 2        # both axles' tires
    Q = (m - p.kingpin_load / G) * p.h_rc + 4 * p.m_u * p.h_unsprung
    A = np.array([[K_s - m * r * G, -K_s], [-m * r * G, K_t - Q * G]])
    phi, phi_a = np.linalg.solve(A, [m * r, m * r + Q])
    return phi, phi_a, K_t


def test_static_threshold_rigid_and_with_compliance():
    p = SemitrailerParams(k_roll_fifth_wheel=0.0)
    W = p.sprung_mass * G - p.kingpin_load + 4 * p.m_u * G  # on the tandem
    height = (p.sprung_mass * p.r_phi + (p.sprung_mass - p.kingpin_load / G) * p.h_rc
              + 4 * p.m_u * p.h_unsprung)
    rigid = W * p.track / 2 / (height * G)
    phi, phi_a, K_t = _roll_plane(p)
    compliant = W * p.track / 2 / (K_t * phi_a) / G
    # The model's own static solution: 0 = A s + B u at a unit a_y, tire loads linear in it.
    for params, expected in ((p, compliant),
                             (p.replace(k_aux_roll=1e13, k_t=1e13), rigid)):
        model = SemitrailerModel(params)
        u = model.inputs([params.airspring_load] * 4, a_y=1.0)
        s = -np.linalg.solve(model.A, model.B @ u)
        C = model.augmented_output_matrix()
        w = np.concatenate([s, u, [0.0]])  # the loads' change per m/s2
        loads = C[11:15] @ w
        a_star = -model.static_tire_loads[0] / loads[0] / G  # a left turn lifts the left
        assert a_star == pytest.approx(expected, rel=1e-6)
    assert (rigid, compliant) == pytest.approx((0.4089, 0.2847), abs=1e-4)
    # A slow ramp (right turn, 0.01 g/s) lifts the right wheels at the compliant threshold.
    stepper = SemitrailerStepper(p)
    for k in range(1, 20000):
        stepper.advance(H, _inputs(p, a_y=-G * 0.01 * k * H))
        if any(stepper._airborne[:4]):
            break
    assert stepper._airborne[:4] == (False, True, False, True)
    assert 0.01 * k * H == pytest.approx(compliant, rel=2e-3)


def test_fifth_wheel_lash_free_then_stiff():
    p = SemitrailerParams()
    half = p.lash_fifth_wheel / 2
    stepper = SemitrailerStepper(p)
    out = _out(stepper.advance(H, _inputs(p, roll_tractor=-0.9 * half)))
    assert out["M_fifth_wheel"] == 0.0 and stepper._airborne[4:] == (True, True)
    # The tractor rolled right past the lash: the trailer follows, against its tandem.
    roll_tractor = -0.08
    for _ in range(24000):  # 120 s: the roll on the fifth wheel's stiffness is lightly damped
        out = _out(stepper.advance(H, _inputs(p, roll_tractor=roll_tractor)))
    m, r, K_s = p.sprung_mass, p.r_phi, 2 * p.k_aux_roll
    K_t, k = p.k_t * p.track ** 2, p.k_roll_fifth_wheel
    Q = (m - p.kingpin_load / G) * p.h_rc + 4 * p.m_u * p.h_unsprung
    # body: K_s (phi - phi_a) - m g r phi + k (phi - roll_tractor - lash / 2) = 0; tandem on tires
    A = np.array([[K_s + k - m * r * G, -K_s], [-K_s, K_s + K_t - Q * G]])
    phi, phi_a = np.linalg.solve(A, [k * (roll_tractor + half), 0.0])
    assert out["roll"] == pytest.approx(phi, rel=1e-9)
    assert out["M_fifth_wheel"] == pytest.approx(k * (phi - roll_tractor - half), rel=1e-8)
    assert stepper._airborne[4:] == (False, True)


def test_a_bad_input_is_refused_by_name_and_the_state_kept():
    p = SemitrailerParams()
    stepper = SemitrailerStepper(p)
    stepper.advance(H, _inputs(p, a_y=-1.0))
    state = stepper.get_state()
    with pytest.raises(PhysicsError, match="semitrailer input roll_tractor = 2.0 is outside"):
        stepper.advance(H, _inputs(p, roll_tractor=2.0))
    with pytest.raises(PhysicsError, match="semitrailer input a_y is not finite"):
        stepper.advance(H, _inputs(p, a_y=math.nan))
    assert stepper.get_state() == state


def test_a_parameter_set_without_sprung_load_on_the_tandem_is_refused():
    with pytest.raises(ValueError, match="h_cg .* must lie above the roll axis"):
        SemitrailerParams(h_cg=0.7)


def test_input_derivatives_are_the_limit_of_held_sub_steps():
    """A step whose a_y and tractor roll move linearly (their first derivatives given) ends
    where many held sub-steps at the inputs' midpoints end (O(h^2) apart), and the outputs'
    first derivative is their rate."""
    p = SemitrailerParams(k_roll_fifth_wheel=2.0e6, lash_fifth_wheel=0.0)
    slope = {(4, 1): -3.0, (11, 1): -0.05}
    start = _inputs(p, a_y=-2.0, roll_tractor=-0.02)
    exact, held = SemitrailerStepper(p), SemitrailerStepper(p)
    for stepper in (exact, held):
        stepper.advance(0.1, start)
    step, n = 0.05, 500
    exact.advance(step, start, slope)
    for k in range(n):
        mid = (k + 0.5) * step / n
        held.advance(step / n, _inputs(p, a_y=-2.0 - 3.0 * mid, roll_tractor=-0.02 - 0.05 * mid))
    assert np.allclose(exact.state, held.state, rtol=1e-5, atol=1e-9)  # measured 3.3e-6
    end = exact.inputs_after(step, start, slope)
    first, _ = exact.output_derivatives(end, slope)
    before = exact.outputs(end)
    exact.advance(1e-6, end, slope)
    after = exact.outputs(exact.inputs_after(1e-6, end, slope))
    assert first[0] == pytest.approx((after[0] - before[0]) / 1e-6, rel=1e-4)


def test_undamped_it_keeps_its_energy():
    """Without dampers the model's stiffness is a potential (symmetric) and the exact step,
    switching the lash's sides as the roll passes the tractor's, keeps ``q'M q'/2 + q K q/2``
    over 2 s of free motion from a rolled, pitched, heaved state."""
    p = SemitrailerParams(c=0.0, c_fifth_wheel=0.0, lash_fifth_wheel=0.0)
    model = SemitrailerModel(p)
    assert np.max(np.abs(model.K - model.K.T)) <= 1e-14 * np.max(np.abs(model.K))
    stepper = SemitrailerStepper(p)
    stepper.set_state([0.002, 0.0004, 0.003, 0.001, -0.001, 0.0005, -0.0005] + [0.0] * 7)
    K = model.K.copy()
    K[2, 2] -= p.k_roll_fifth_wheel  # without lash one side's spring acts, never both

    def energy():
        q, qd = stepper.state[:7], stepper.state[7:]
        return 0.5 * qd @ model.M @ qd + 0.5 * q @ K @ q
    start = energy()
    for _ in range(400):
        stepper.advance(H, _inputs(p))
        assert stepper._airborne[4:] != (True, True)  # the lash (none) always engaged
    assert energy() == pytest.approx(start, rel=1e-9)
