"""The yaw plane (docs/model.md section 10) against the single-track analytics: the tractor's
steady yaw-rate gain and understeer gradient with its tandem's equivalent wheelbase, the
combination's steady circle from the units' free-body equilibrium, the critical speed of an
oversteering tractor, the exact step against a fine integration, friction saturation."""
from __future__ import annotations

import math

import numpy as np
import pytest

from pneumaroll.errors import PhysicsError
from pneumaroll.yaw_parameters import YawPlaneParams
from pneumaroll.yaw_plane import (OUTPUT_NAMES, YawPlaneModel, axle_cornering_stiffness,
                                  static_tire_loads, tire_cornering_stiffness)
from pneumaroll.yaw_stepper import YawPlaneStepper


def _steady(params, steer, speed, H=0.5, seconds=200.0, loads=None):
    """The outputs after ``seconds`` of constant steer and speed (long past every transient:
    the slowest mode of the defaults, at 8 m/s, decays at 0.68 1/s); the step is exact for
    held inputs, whatever its length."""
    stepper = YawPlaneStepper(params)
    u = [steer, speed] + (loads or static_tire_loads(params))
    for _ in range(round(seconds / H)):
        stepper.advance(H, u)
    return dict(zip(OUTPUT_NAMES, stepper.outputs(u))), stepper


def _tractor_analytic(params, speed):
    """``(L_eq, K, r/delta)``: the tandem as one axle at its stiffness centroid ``b_R`` with
    ``s^2 = C_m C_r (b2 - b1)^2 / C_R^2``, ``L_eq = L + s^2 (C_f + C_R) / (C_f L)``,
    ``K = (m / L) (b_R / C_f - a / C_R)``, ``r / delta = u / (L_eq + K u^2)``
    (docs/model.md 10.3)."""
    C_f, C_m, C_r = YawPlaneModel(params).stiffness(static_tire_loads(params), [0.0] * 3)
    C_R = C_m + C_r
    b_R = (C_m * params.b1 + C_r * params.b2) / C_R
    L = params.a + b_R
    s2 = C_m * C_r * (params.b2 - params.b1) ** 2 / C_R ** 2
    L_eq = L + s2 * (C_f + C_R) / (C_f * L)
    K = params.tractor_mass_total / L * (b_R / C_f - params.a / C_R)
    return L_eq, K, speed / (L_eq + K * speed ** 2)


@pytest.mark.parametrize("speed", [8.0, 20.0, 27.0])
def test_tractor_steady_yaw_rate_gain_is_the_single_track_formula(speed):
    params = YawPlaneParams(trailer=False)
    steer = 0.01
    out, _ = _steady(params, steer, speed)
    L_eq, K, gain = _tractor_analytic(params, speed)
    assert out["yaw_rate_tractor"] / steer == pytest.approx(gain, rel=1e-7)
    # The understeer gradient as a manoeuvre measures it: delta = L_eq / R + K a_y.
    curvature = out["yaw_rate_tractor"] / speed
    assert (steer - L_eq * curvature) / out["a_y_tractor"] == pytest.approx(K, rel=1e-6)
    assert out["a_y_tractor"] == pytest.approx(speed * out["yaw_rate_tractor"], rel=1e-9)
    assert K > 0.0  # the paper's tractor understeers


def _combination_equilibrium(params, steer, speed):
    """The steady circle of the combination from each unit's free-body equilibrium, with the
    hitch force ``F_h`` (on the tractor, leftward) as an unknown: unknowns ``v, r, theta,
    v_t, F_h``; the lateral force and yaw moment of each unit and the hitch's common
    velocity.  Independent of the model's mass-matrix elimination."""
    model = YawPlaneModel(params)
    g = model.geometry
    C = dict(zip(model.axles, model.stiffness(static_tire_loads(params), [0.0] * 5)))
    u, e, d = speed, g.hitch, g.kingpin_to_cg
    # F_axle = -C alpha: tractor alpha = (v + x r) / u - delta_front; trailer (v_t + x r) / u.
    rows, rhs = [], []
    def force(axle):  # coefficients of F_axle in (v, r, theta, v_t, F_h), and its constant
        x = g.x[axle]
        if axle.startswith("trailer"):
            return np.array([0.0, -C[axle] * x / u, 0.0, -C[axle] / u, 0.0]), 0.0
        const = C[axle] * steer if axle == "front" else 0.0
        return np.array([-C[axle] / u, -C[axle] * x / u, 0.0, 0.0, 0.0]), const
    tractor, trailer = ("front", "middle", "rear"), ("trailer1", "trailer2")
    hitch = np.array([0.0, 0.0, 0.0, 0.0, 1.0])
    centripetal = np.array([0.0, 1.0, 0.0, 0.0, 0.0]) * u
    # tractor lateral: sum F + F_h = m1 u r
    row = sum(force(a)[0] for a in tractor) + hitch - g.tractor_mass * centripetal
    rows.append(row); rhs.append(-sum(force(a)[1] for a in tractor))
    # tractor yaw: sum x F - e F_h = 0
    row = sum(g.x[a] * force(a)[0] for a in tractor) - e * hitch
    rows.append(row); rhs.append(-sum(g.x[a] * force(a)[1] for a in tractor))
    # trailer lateral: sum F - F_h = m2 u r; trailer yaw about its CG: sum x F - d F_h = 0
    rows.append(sum(force(a)[0] for a in trailer) - hitch - g.trailer_mass * centripetal)
    rhs.append(0.0)
    rows.append(sum(g.x[a] * force(a)[0] for a in trailer) - d * hitch)
    rhs.append(0.0)
    # the hitch's lateral velocity in the trailer's axes: v - e r + u theta = v_t + d r
    rows.append(np.array([1.0, -e - d, u, -1.0, 0.0]))
    rhs.append(0.0)
    v, r, theta, v_t, F_h = np.linalg.solve(np.array(rows), np.array(rhs))
    return {"yaw_rate": r, "articulation": theta, "side_slip_trailer": v_t / u,
            "side_slip_tractor": v / u}


@pytest.mark.parametrize("speed", [10.0, 22.0])
def test_combination_steady_circle_matches_the_free_body_equilibrium(speed):
    params = YawPlaneParams()
    steer = 0.01
    out, _ = _steady(params, steer, speed)
    expected = _combination_equilibrium(params, steer, speed)
    assert out["yaw_rate_tractor"] == pytest.approx(expected["yaw_rate"], rel=1e-7)
    assert out["yaw_rate_trailer"] == pytest.approx(expected["yaw_rate"], rel=1e-7)
    assert out["articulation"] == pytest.approx(expected["articulation"], rel=1e-7)
    assert out["side_slip_trailer"] == pytest.approx(expected["side_slip_trailer"], rel=1e-6)
    assert out["side_slip_tractor"] == pytest.approx(expected["side_slip_tractor"], rel=1e-6)
    # In a steady circle both units turn at one rate: equal lateral accelerations at the CGs.
    assert out["a_y_trailer"] == pytest.approx(out["a_y_tractor"], rel=1e-7)


def test_left_turn_is_positive_and_right_turn_negative_iso_8855():
    left, _ = _steady(YawPlaneParams(), 0.01, 15.0, seconds=20.0)
    right, _ = _steady(YawPlaneParams(), -0.01, 15.0, seconds=20.0)
    assert left["a_y_tractor"] > 0 and left["yaw_rate_tractor"] > 0 and left["articulation"] > 0
    assert right["a_y_tractor"] == pytest.approx(-left["a_y_tractor"], rel=1e-12)
    assert left["F_y_front"] > 0 and left["alpha_front"] < 0  # F_y = -C alpha


def _max_real_eigenvalue(params, speed):
    model = YawPlaneModel(params)
    stiffness = model.stiffness(static_tire_loads(params), [0.0] * len(model.axles))
    A, _ = model.matrices(speed, stiffness)
    return max(np.linalg.eigvals(A).real)


def test_default_combination_is_stable_over_the_speed_range():
    for speed in (2.0, 10.0, 20.0, 30.0, 40.0):
        assert _max_real_eigenvalue(YawPlaneParams(), speed) < 0.0


def test_oversteering_tractor_loses_stability_at_the_critical_speed():
    # The CG moved back (a long a, short b): the rear axles' share of the load saturates their
    # stiffness, the front's grows, K < 0; u_crit = sqrt(-L_eq / K) (docs/model.md 10.3).
    params = YawPlaneParams(trailer=False, a=5.5, b1=0.2, b2=1.5, cornering_peak_load=20000.0)
    L_eq, K, _ = _tractor_analytic(params, 1.0)
    assert K < 0.0
    critical = math.sqrt(-L_eq / K)
    assert _max_real_eigenvalue(params, 0.99 * critical) < 0.0
    assert _max_real_eigenvalue(params, 1.01 * critical) > 0.0


def test_exact_step_matches_a_fine_integration_of_the_same_equations():
    from scipy.integrate import solve_ivp
    params = YawPlaneParams()
    stepper = YawPlaneStepper(params)
    loads, speed, H = static_tire_loads(params), 18.0, 0.02
    model = stepper.model
    A, B = model.matrices(speed, model.stiffness(loads, [0.0] * 5))
    x = np.zeros(model.n_state)
    for k in range(150):
        steer = 0.02 * math.sin(2 * math.pi * 0.4 * k * H)
        stepper.advance(H, [steer, speed] + loads)
        x = solve_ivp(lambda t, y: A @ y + B * steer, (0.0, H), x, method="DOP853",
                      rtol=1e-12, atol=1e-14).y[:, -1]
    assert np.allclose(stepper.state, x, rtol=1e-8, atol=1e-9)


def test_axle_force_saturates_at_friction_times_load():
    # A demand far beyond friction (0.25 rad at 15 m/s, 0.5 g available): every axle slides.
    # The stiffness is held over a step from the slip at its start, so a force passes its
    # limit by at most the slip's growth over one step (2.7e-4 of it measured at 10 ms).
    params = YawPlaneParams(friction=0.5)
    out, stepper = _steady(params, 0.25, 15.0, H=0.01, seconds=10.0)
    loads = static_tire_loads(params)
    for k, axle in enumerate(("front", "middle", "rear", "trailer1", "trailer2")):
        limit = params.friction * (loads[2 * k] + loads[2 * k + 1])
        assert abs(out[f"F_y_{axle}"]) == pytest.approx(limit, rel=1e-3)
    assert abs(out["a_y_tractor"]) < params.friction * 9.80665 * 1.001


def test_cornering_stiffness_saturates_with_load():
    k, peak = 9.0, 45000.0
    assert tire_cornering_stiffness(20000.0, k, peak) == pytest.approx(
        9.0 * 20000.0 * (1 - 20000.0 / 90000.0))
    assert tire_cornering_stiffness(60000.0, k, peak) == tire_cornering_stiffness(peak, k, peak)
    assert tire_cornering_stiffness(-5.0, k, peak) == 0.0
    # Load transfer across an axle costs it stiffness: 30/10 kN has less than 20/20 kN.
    assert (axle_cornering_stiffness(30000.0, 10000.0, 1, k, peak)
            < axle_cornering_stiffness(20000.0, 20000.0, 1, k, peak))


def test_a_bad_input_is_refused_naming_it_and_the_state_is_kept():
    stepper = YawPlaneStepper(YawPlaneParams())
    loads = static_tire_loads(stepper.model.params)
    stepper.advance(0.01, [0.01, 20.0] + loads)
    before = stepper.get_state()
    with pytest.raises(PhysicsError, match="speed = 0.0 m/s"):
        stepper.advance(0.01, [0.01, 0.0] + loads)
    with pytest.raises(PhysicsError, match="F_tire_t1l"):
        stepper.advance(0.01, [0.01, 20.0] + loads[:6] + [math.nan] + loads[7:])
    assert stepper.get_state() == before


def test_state_round_trip_and_restore():
    params = YawPlaneParams()
    stepper = YawPlaneStepper(params)
    u = [0.02, 20.0] + static_tire_loads(params)
    stepper.advance(0.01, u)
    saved, snap = stepper.get_state(), stepper.snapshot()
    stepper.advance(0.01, u)
    after = stepper.get_state()
    stepper.restore(snap)
    assert stepper.get_state() == saved
    other = YawPlaneStepper(params)
    other.set_state(saved)
    other.advance(0.01, u)
    assert other.get_state() == after
    with pytest.raises(PhysicsError, match="needs 9"):
        other.set_state([0.0] * 3)


def _understeer_and_wheelbase(params):
    """``(L_eq, K)`` of the tractor in the linear model, from its steady curvature per steer
    at two speeds (``delta / kappa = L_eq + K u^2``)."""
    model = YawPlaneModel(params)
    C = model.stiffness(static_tire_loads(params), [0.0] * len(model.axles))
    def steer_per_curvature(u):
        A, B = model.matrices(u, C)
        return u / np.linalg.solve(A, -B)[1]
    low, high = 5.0, 25.0
    K = (steer_per_curvature(high) - steer_per_curvature(low)) / (high ** 2 - low ** 2)
    return steer_per_curvature(low) - K * low ** 2, K


def test_the_semitrailer_acts_on_the_tractors_understeer_as_its_kingpin_load():
    # In a steady turn the trailer's hitch force is its kingpin share times a_y plus a term in
    # the curvature alone (its tandem's scrub): the tractor's understeer gradient is the loaded
    # tractor's (the kingpin share a mass at the fifth wheel, as the truck's m has it), and
    # only the equivalent wheelbase moves.  A slip in the tractor's own mass, CG or inertia
    # (docs/model.md 10.2) breaks the first equality.
    L_alone, K_alone = _understeer_and_wheelbase(YawPlaneParams(trailer=False))
    L_comb, K_comb = _understeer_and_wheelbase(YawPlaneParams())
    assert K_comb == pytest.approx(K_alone, rel=1e-9)
    assert K_alone == pytest.approx(_tractor_analytic(YawPlaneParams(trailer=False), 1.0)[1],
                                    rel=1e-9)
    assert L_comb != pytest.approx(L_alone, rel=1e-3)
