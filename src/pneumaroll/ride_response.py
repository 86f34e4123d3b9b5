"""The linear truck's response to a random road, from its transfer function and the road's
PSD (docs/model.md 9, "The check against the transfer function"): ``sigma^2 = integral H(f) S_u(f) H(f)^H df``.

The truck (``pneumaroll.truck``) is linear while every wheel stays on the ground, given the
airspring forces.  Here each drive airspring is held closed and linearised at design height: a
spring of its small-signal rate (:meth:`pneumaroll.airspring.Airspring.small_signal_rate`, as
docs/model.md 4.4) and no air flow (the leveling valves act over seconds, in their dead band
mostly).  The road heights under the six wheels are the two ISO 8608 tracks
(:mod:`pneumaroll.road`), each axle's delayed by its distance over the speed.
"""
from __future__ import annotations

import numpy as np

from . import road
from .interface import ALL_CORNERS
from .truck import DRIVE, N_DOF, N_STATE, TruckModel

ROAD_INPUTS = slice(5, 11)
"""Where the six road heights sit among the truck's inputs (:data:`pneumaroll.truck.INPUT_NAMES`)."""


def closed_spring_system(model, drive_rate):
    """``(A, B)`` of the truck with each drive airspring a linear spring of ``drive_rate``
    [N/m]: ``ds/dt = A s + B z_r`` with the six road heights ``z_r`` (fl..rr) as inputs."""
    k = np.zeros(6)
    k[list(DRIVE)] = drive_rate
    stiffness = model.T.T @ np.diag(k) @ model.T
    A = model.A.copy()
    A[N_DOF:, :N_DOF] -= np.diag(1.0 / np.diag(model.M)) @ stiffness
    return A, model.B[:, ROAD_INPUTS].copy()


def output_rows(model, A, B, seat):
    """``(C, D, names)``: outputs ``C s + D z_r`` of the state ``s`` and road ``z_r``: body
    heave, pitch, roll [m, rad], the vertical acceleration at ``seat`` = ``(s, y)`` [m/s^2]
    and each tire's dynamic load ``k_t (z_r - z_u)`` [N]."""
    s_seat, y_seat = seat
    accel = A[N_DOF:N_DOF + 3]  # heave, pitch, roll accelerations: rows of A (and of B)
    accel_road = B[N_DOF:N_DOF + 3]
    C = np.zeros((10, N_STATE))
    D = np.zeros((10, 6))
    C[0, 0] = C[1, 1] = C[2, 2] = 1.0
    C[3] = accel[0] + s_seat * accel[1] + y_seat * accel[2]
    D[3] = accel_road[0] + s_seat * accel_road[1] + y_seat * accel_road[2]
    C[4:, 3:N_DOF] = -np.diag(model.k_t)
    D[4:] = np.diag(model.k_t)
    names = ("heave", "pitch", "roll", "seat_vertical_acceleration",
             *(f"dF_tire_{c}" for c in ALL_CORNERS))
    return C, D, names


def frequency_response(A, B, C, D, f):
    """``H(f) = C (j 2 pi f I - A)^-1 B + D`` at frequencies ``f`` [Hz]: (len(f), outputs,
    inputs)."""
    eye = np.eye(A.shape[0])
    return np.array([C @ np.linalg.solve(2j * np.pi * fi * eye - A, B) + D for fi in f])


def road_input_spectrum(road_class, speed, truck_params, f, track=road.DEFAULT_TRACK):
    """The one-sided cross-spectral matrix ``S_u(f)`` (len(f), 6, 6) [m^2/Hz] of the road
    heights under the six wheels (fl..rr) at ``speed`` [m/s]: a track's temporal PSD
    ``Gd(f / v) / v``, between the tracks times the coherence ``gamma``, between axles the
    phase of their delay."""
    n = np.asarray(f, dtype=float) / speed
    psd = road.class_psd(road_class, n) / speed
    gamma = road.track_coherence(n, track)
    delays = np.asarray(road.axle_offsets(truck_params)) / speed
    left = np.array([c.endswith("l") for c in ALL_CORNERS])
    same_side = left[:, None] == left[None, :]
    coupling = np.where(same_side[None], 1.0, gamma[:, None, None])
    phase = np.exp(-2j * np.pi * np.asarray(f)[:, None, None]
                   * (delays[None, :, None] - delays[None, None, :]))
    return psd[:, None, None] * coupling * phase


def response_rms(H, S, f, weight=None):
    """RMS of each output: ``sqrt(integral diag(H S H^H) |weight|^2 df)`` (trapezoidal over
    ``f``; ``weight`` a per-frequency factor, e.g. an ISO 2631-1 weighting, or None)."""
    power = np.real(np.einsum("fij,fjk,fik->fi", H, S, np.conj(H)))
    if weight is not None:
        power = power * np.abs(np.asarray(weight))[:, None] ** 2
    return np.sqrt(np.trapezoid(power, f, axis=0))


def frequency_grid(speed, points=4000):
    """Frequencies [Hz] covering ISO 8608's band at ``speed`` (log-spaced)."""
    return np.geomspace(road.N_MIN * speed, road.N_MAX * speed, points)


def analytic_rms(model_params, drive_rate, road_class, speed, seat, weights=None):
    """``{output name: RMS}`` of the linear truck on a random road of ``road_class`` at
    ``speed`` (the module docstring); ``weights`` ``{name: callable(f) -> complex}`` weights
    an output's PSD (``seat_vertical_acceleration``: ISO 2631-1's Wk)."""
    model = TruckModel(model_params)
    A, B = closed_spring_system(model, drive_rate)
    C, D, names = output_rows(model, A, B, seat)
    f = frequency_grid(speed)
    H = frequency_response(A, B, C, D, f)
    S = road_input_spectrum(road_class, speed, model_params, f)
    out = dict(zip(names, response_rms(H, S, f)))
    for name, weight in (weights or {}).items():
        i = names.index(name)
        out[f"{name}_weighted"] = float(response_rms(H[:, i:i + 1], S, f, weight(f))[0])
    return out
