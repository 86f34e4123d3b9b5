"""The truck's roll plane with load transfer through the axles against an independent static
roll-plane solution: the body on its roll axis and each axle on its tires, written here from
docs/model.md 4.2 (not from the truck's matrices)."""
import numpy as np
import pytest

from pneumaroll.constants import G
from pneumaroll.parameters import TruckParams
from pneumaroll.truck import TruckModel

K_AIR = 174.1e3  # a closed drive airspring's small-signal rate [N/m] (docs/model.md 2.1)


def _roll_plane(p, a_y, k_air, axle_gravity=True):
    """Body roll ``phi`` and the three axles' roll ``phi_axle`` (front, middle, rear) [rad] in
    steady lateral acceleration ``a_y`` (the tilt-table equivalent), from the moment balances

        body:  sum_j Ks_j (phi_j - phi) + m g r phi + m a_y r = 0
        axle:  -Ks_j (phi_j - phi) - Kt_j phi_j + W_j (a_y + g phi_j) = 0

    with the suspension and tire roll stiffnesses ``Ks = k t^2 / 2 (+ k_aux_roll)``,
    ``Kt = k_t t^2 / 2`` and ``W_j = m_s,j h_rc + m_u,j h_unsprung`` (the axle's share of the
    sprung mass by static load, the axle's two unsprung masses)."""
    loads = np.array([p.front_static_load, p.F0, p.F0])
    m_s = p.m * loads / loads.sum()
    m_u = 2 * np.array([p.m_uf, p.m_ur, p.m_ur])
    track = np.array([p.c, p.d, p.d])
    Ks = np.array([p.k_f, k_air, k_air]) * track**2 / 2 + np.array([0.0, 1.0, 1.0]) * p.k_aux_roll
    Kt = np.array([p.k_tf, p.k_tr, p.k_tr]) * track**2 / 2
    W = m_s * p.h_rc + m_u * p.h_unsprung
    Wg = W * G if axle_gravity else 0.0 * W
    # unknowns [phi, phi_front, phi_middle, phi_rear]; rows: body, then each axle
    A = np.zeros((4, 4))
    A[0, 0] = -Ks.sum() + p.m * G * p.r_phi
    A[0, 1:] = Ks
    A[1:, 0] = Ks
    A[1:, 1:] = np.diag(-Ks - Kt + Wg)
    rhs = -a_y * np.concatenate([[p.m * p.r_phi], W])
    return np.linalg.solve(A, rhs)


def _truck_static(p, a_y, k_air):
    """The truck's own static solution with the drive airsprings as linear springs."""
    model = TruckModel(p)
    K = model.K + model.T.T @ np.diag([0, 0, k_air, k_air, k_air, k_air]) @ model.T
    q = np.linalg.solve(K, model.M @ model.B[9:, 4] * a_y)
    axle_roll = [(q[3] - q[4]) / p.c, (q[5] - q[6]) / p.d, (q[7] - q[8]) / p.d]
    return np.array([q[2], *axle_roll])


@pytest.mark.parametrize("h_rc, h_unsprung, k_aux", [(0.7, 0.5, 0.0), (0.9, 0.0, 5e5),
                                                     (0.0, 0.5, 0.0), (0.0, 0.0, 0.0)])
def test_static_roll_is_the_independent_roll_plane_solution(h_rc, h_unsprung, k_aux):
    p = TruckParams(h_rc=h_rc, h_unsprung=h_unsprung, k_aux_roll=k_aux)
    a_y = -0.3 * G
    expected = _roll_plane(p, a_y, K_AIR)
    got = _truck_static(p, a_y, K_AIR)
    assert np.max(np.abs(got - expected)) <= 1e-6 * np.max(np.abs(expected))


def test_the_axles_weight_moment_matters_and_destabilises():
    """Without the axles' gravity moment ``W g phi_axle`` the roll-plane solution differs by
    more than the tolerance above: the test would see the term missing.  With it the vehicle
    rolls more (the moment adds to the overturning one)."""
    p = TruckParams(h_rc=0.7, h_unsprung=0.5)
    a_y = -0.3 * G
    with_term = _roll_plane(p, a_y, K_AIR)
    without = _roll_plane(p, a_y, K_AIR, axle_gravity=False)
    assert abs(with_term[0]) > abs(without[0])
    assert np.all(np.abs(with_term[1:]) > np.abs(without[1:]) * (1 + 1e-3))
    assert np.max(np.abs(_truck_static(p, a_y, K_AIR) - without)) > 1e-4 * np.max(np.abs(without))


def test_the_axles_weight_moment_is_part_of_the_energy():
    """The term is a symmetric stiffness: the model's energy (``q K q / 2``) holds it, so a
    tilt of an axle with the body held costs ``(Kt - W g) phi^2 / 2``."""
    p = TruckParams(h_rc=0.7, h_unsprung=0.5)
    model = TruckModel(p)
    assert np.allclose(model.K, model.K.T, rtol=0.0, atol=1e-12 * np.abs(model.K).max())
    phi = 0.01
    s = np.zeros(18)
    s[5], s[6] = p.d / 2 * phi, -p.d / 2 * phi  # the middle axle rolled on its tires
    W = p.m * p.F0 / (p.front_static_load + 2 * p.F0) * p.h_rc + 2 * p.m_ur * p.h_unsprung
    # the axle's own roll also compresses its airsprings, which the energy leaves to the air
    expected = (p.k_tr * p.d**2 / 2 - W * G) * phi**2 / 2
    assert model.energy(s) == pytest.approx(expected, rel=1e-12)


def test_roll_inertia_about_the_cg_adds_the_parallel_axis_term():
    """``truck.roll_inertia_about_cg``: the body rolls about the roll axis with
    ``I_r + m r_phi^2`` (30,719 kg m2 by default), the same model as setting that inertia
    directly; off (the default) ``I_r`` is used as it is."""
    p = TruckParams()
    assert TruckModel(p).M[2, 2] == p.I_r
    about_cg = TruckModel(TruckParams(roll_inertia_about_cg=True))
    direct = TruckModel(TruckParams(I_r=p.I_r + p.m * p.r_phi**2))
    assert about_cg.M[2, 2] == pytest.approx(30718.6, abs=0.1)
    assert np.array_equal(about_cg.A, direct.A) and np.array_equal(about_cg.B, direct.B)


def test_roll_frequency_of_either_reading():
    """With the closed airsprings' rate the roll mode is 0.99 Hz about the roll axis
    (docs/model.md 4.4) and falls with the square root of the inertia, to 0.75 Hz, when I_r
    is read about the CG (the wheel-hop modes, ten times faster, hardly couple)."""
    def roll_hz(params):
        return next(f for f, dof, _ in TruckModel(params).modes(K_AIR) if dof == "phi")

    p = TruckParams()
    axis, cg = roll_hz(p), roll_hz(TruckParams(roll_inertia_about_cg=True))
    assert axis == pytest.approx(0.99, abs=0.005)
    assert cg == pytest.approx(axis * np.sqrt(p.I_r / (p.I_r + p.m * p.r_phi**2)), rel=2e-3)
    assert cg == pytest.approx(0.75, abs=0.01)
