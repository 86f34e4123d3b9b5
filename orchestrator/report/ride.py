"""Ride key figures (docs/model.md section 9): ISO 2631-1 whole-body vibration at the driver's
seat position, the dynamic load coefficient of each tire, suspension travel, pitch and roll.

ride_aw_vertical, ride_vdv_vertical (SI: m/s^2, m/s^1.75; the names as the standard's)
    The Wk-weighted RMS acceleration [m/s^2] and vibration dose value [m/s^1.75] of the
    vertical acceleration at the driver's seat position on the sprung body
    (:func:`seat_position`), from heave, pitch and roll.
ride_aw_lateral
    The Wd-weighted RMS of the lateral acceleration there from roll (the seat
    :data:`SEAT_ABOVE_ROLL_AXIS` above the roll axis).
dlc_<corner>, dlc_max
    The dynamic load coefficient of each tire: RMS of the tire load's deviation from its static
    value over the static value (OECD DIVINE); the largest of the six.
suspension_travel_rms_in, suspension_travel_peak_in
    The largest RMS and the largest magnitude of the six suspension compressions about
    static equilibrium.
pitch_rms_deg, roll_rms_deg
    RMS of the body's pitch and roll.

A run whose scenario drives no road height (``metadata["road_driven"]`` false: a manoeuvre
on a level road) has none of them.  All are taken over the samples from ``settle_from`` (the scenario's: a ride scenario's
lead-in is left out) to the end.  The body's accelerations are not differentiated from
samples: they are the truck's equations of motion (``pneumaroll.truck``) evaluated at the
recorded compressions, compression rates, airspring forces and lateral acceleration, exact at
every sample.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pneumaroll.interface import ALL_CORNERS
from pneumaroll.parameters import TruckParams
from pneumaroll.truck import DRIVE, N_DOF, TruckModel
from pneumaroll.units import DEG, INCH


@dataclass(frozen=True)
class Weighting:
    """An ISO 2631-1 frequency weighting (Annex A, Table A.2): band limiting (``f1``, ``f2``),
    acceleration-velocity transition (``f3``, ``f4``, ``q4``) and upward step (``f5``, ``q5``,
    ``f6``, ``q6``; none when ``f5`` is 0) [Hz]."""

    name: str
    f1: float
    f2: float
    f3: float
    f4: float
    q4: float
    f5: float = 0.0
    q5: float = 0.0
    f6: float = 0.0
    q6: float = 0.0

    def response(self, f):
        """The complex weighting ``H(j 2 pi f)`` at frequencies ``f`` [Hz]: the product of the
        standard's filters (high pass, low pass, transition, upward step)."""
        p = 2j * np.pi * np.asarray(f, dtype=float)
        w1, w2, w3, w4 = (2 * np.pi * v for v in (self.f1, self.f2, self.f3, self.f4))
        safe = np.where(p == 0, 1.0, p)
        high = np.where(p == 0, 0.0, 1.0 / (1.0 + math.sqrt(2.0) * w1 / safe + (w1 / safe) ** 2))
        low = 1.0 / (1.0 + math.sqrt(2.0) * p / w2 + (p / w2) ** 2)
        transition = (1.0 + p / w3) / (1.0 + p / (self.q4 * w4) + (p / w4) ** 2)
        h = high * low * transition
        if self.f5:
            w5, w6 = 2 * np.pi * self.f5, 2 * np.pi * self.f6
            h = h * ((1.0 + p / (self.q5 * w5) + (p / w5) ** 2)
                     / (1.0 + p / (self.q6 * w6) + (p / w6) ** 2) * (w5 / w6) ** 2)
        return h


WK = Weighting("Wk", f1=0.4, f2=100.0, f3=12.5, f4=12.5, q4=0.63,
               f5=2.37, q5=0.91, f6=3.35, q6=0.91)
"""ISO 2631-1's Wk: vertical (z) whole-body vibration, seated."""
WD = Weighting("Wd", f1=0.4, f2=100.0, f3=2.0, f4=2.0, q4=0.63)
"""ISO 2631-1's Wd: horizontal (x, y) whole-body vibration, seated."""

SEAT_AHEAD_OF_FRONT_AXLE = 0.0
SEAT_LEFT_OF_CENTRE = 0.5
"""The driver's seat position on the sprung body [m]: above the front axle (a cab-over
tractor's driver sits about there) and 0.5 m left of the centre line (left-hand drive).
Assumed; the cab and seat suspensions are not modelled, so this is the floor under the seat,
not the cushion."""
SEAT_ABOVE_ROLL_AXIS = 1.2
"""The seat's height above the roll axis [m] (assumed: a seat about 2 m above the ground, a
roll axis about 0.8 m up)."""

RIDE_FIGURES = ("ride_aw_vertical", "ride_vdv_vertical", "ride_aw_lateral",
                *(f"dlc_{c}" for c in ALL_CORNERS), "dlc_max", "suspension_travel_rms_in",
                "suspension_travel_peak_in", "pitch_rms_deg", "roll_rms_deg")
BODY_FIGURES = ("ride_aw_vertical", "ride_vdv_vertical", "ride_aw_lateral",
                "pitch_rms_deg", "roll_rms_deg")
"""The figures of the body's motion (not applicable when it is held fixed)."""
MIN_SAMPLES = 16


def weighted(signal, dt, weighting):
    """``signal`` (uniformly sampled every ``dt`` s, its mean removed) weighted by
    ``weighting`` in the frequency domain: the exact response of the standard's filters at each
    frequency of the record (taken as periodic)."""
    a = np.asarray(signal, dtype=float)
    a = a - a.mean()
    spectrum = np.fft.rfft(a) * weighting.response(np.fft.rfftfreq(len(a), dt))
    return np.fft.irfft(spectrum, len(a))


def rms(values):
    return float(np.sqrt(np.mean(np.square(values))))


def vdv(weighted_signal, dt):
    """The vibration dose value ``(integral a_w^4 dt)^(1/4)`` [m/s^1.75] (ISO 2631-1 6.3.2)."""
    return float(np.sum(np.asarray(weighted_signal) ** 4) * dt) ** 0.25


def truck_model(result):
    """The truck of a run (its recorded parameters), or None when the run lacks them."""
    params = result.metadata.get("parameters", {}).get("truck")
    return TruckModel(TruckParams(**params)) if params else None


def seat_position(params):
    """``(s, y)`` of the driver's seat [m] on a truck of ``params`` in the truck's coordinates
    (docs/model.md 4: ``s`` from the CG, negative ahead; ``y`` to the left)."""
    return -(params.a + SEAT_AHEAD_OF_FRONT_AXLE), SEAT_LEFT_OF_CENTRE


def body_accelerations(model, q_body, x, v, dF, a_y):
    """The body's heave, pitch and roll accelerations (3 x samples) from the truck's equations
    of motion (docs/model.md 4.2) at the recorded body motion ``q_body`` (heave, pitch, roll;
    3 x samples), compressions ``x`` and rates ``v`` (6 x samples), airspring force deviations
    ``dF`` (4 x samples: ml..rr) and lateral acceleration ``a_y``."""
    T_body = model.T[:, :3]
    q = np.vstack([q_body, x - T_body @ q_body])  # x = T q = T_body q_body + z_u
    mass = np.diag(model.M)[:3, None]
    inputs = model.B[N_DOF:N_DOF + 3, :5] * mass  # the body rows of the input forces
    force = (-model.K[:3, :] @ q - T_body.T @ (model.C_s @ v)
             + inputs[:, :4] @ dF + inputs[:, 4:5] @ np.atleast_2d(a_y))
    return force / mass


def seat_accelerations(model, accelerations, above_roll_axis=SEAT_ABOVE_ROLL_AXIS):
    """``(vertical, lateral)`` acceleration at the seat from the body's (heave, pitch, roll)
    accelerations: ``z'' + s theta'' + y phi''`` and ``h phi''`` (small angles)."""
    s, y = seat_position(model.params)
    heave, pitch, roll = accelerations
    return heave + s * pitch + y * roll, above_roll_axis * roll


def _unusable(result, model, t, settle_from):
    """Why the ride figures cannot be taken from ``result``, or ``""``."""
    needed = [f"truck.{n}_{c}" for n in ("x", "F_tire") for c in ALL_CORNERS]
    if model is None or any(n not in result for n in needed + ["truck.heave"]):
        return "the run has no truck parameters or compressions"
    if len(t) < MIN_SAMPLES:
        return f"fewer than {MIN_SAMPLES} samples after {settle_from:g} s"
    dt = np.diff(t)
    if np.ptp(dt) > 1e-6 * dt.mean():
        return "the samples are not evenly spaced"
    return ""


def figures(result, settle_from, reasons):
    """The ride key figures (module docstring); undetermined ones are None with the reason in
    ``reasons``."""
    out = dict.fromkeys(RIDE_FIGURES)
    t_all = np.asarray(result.time, dtype=float)
    keep = t_all >= settle_from - 1e-12
    t = t_all[keep]
    model = truck_model(result)
    why = ("not applicable: the scenario drives no road heights (z_r_*)"
           if result.metadata.get("road_driven", True) is False
           else _unusable(result, model, t, settle_from))
    if why:
        reasons.update({name: why for name in RIDE_FIGURES})
        return out

    def col(name):
        return np.asarray(result[name], dtype=float)[keep]

    x = np.vstack([col(f"truck.x_{c}") for c in ALL_CORNERS])
    static = model.static_tire_loads
    loads = np.vstack([col(f"truck.F_tire_{c}") for c in ALL_CORNERS])
    dlc = np.sqrt(np.mean((loads - static[:, None]) ** 2, axis=1)) / static
    out.update({f"dlc_{c}": float(d) for c, d in zip(ALL_CORNERS, dlc)})
    out["dlc_max"] = float(dlc.max())
    out["suspension_travel_rms_in"] = float(np.sqrt(np.mean(x**2, axis=1)).max() / INCH)
    out["suspension_travel_peak_in"] = float(np.abs(x).max() / INCH)
    if model.params.body_fixed:
        for name in BODY_FIGURES:
            reasons[name] = "not applicable: the body is held fixed (truck.body_fixed)"
        return out
    out["pitch_rms_deg"] = rms(col("truck.pitch")) / DEG
    out["roll_rms_deg"] = rms(col("truck.roll")) / DEG
    out.update(_comfort(result, col, x, model, float(np.mean(np.diff(t)))))
    return out


def _comfort(result, col, x, model, dt):
    """The ISO 2631-1 figures at the seat."""
    vertical, lateral = _seat(result, col, x, model)
    a_wk = weighted(vertical, dt, WK)
    return {"ride_aw_vertical": rms(a_wk), "ride_vdv_vertical": vdv(a_wk, dt),
            "ride_aw_lateral": rms(weighted(lateral, dt, WD))}


def _seat(result, col, x, model):
    """The vertical and lateral accelerations at the seat over the recorded samples ``col``
    reads."""
    samples = x.shape[1]

    def col_or_zero(name, offset=0.0):
        return col(name) - offset if name in result else np.zeros(samples)

    q_body = np.vstack([col("truck.heave"), col("truck.pitch"), col("truck.roll")])
    v = np.vstack([col_or_zero(f"truck.v_{c}") for c in ALL_CORNERS])
    dF = np.vstack([col_or_zero(f"pneumatics.F_{ALL_CORNERS[i]}", model.params.F0) for i in DRIVE])
    a_y = col_or_zero("input.a_y")
    return seat_accelerations(model, body_accelerations(model, q_body, x, v, dF, a_y))


def seat_vertical_acceleration(result, settle_from):
    """``(dt, a)``: the vertical acceleration at the seat [m/s^2] sampled every ``dt`` from
    ``settle_from`` on, or None when the run cannot give it (:func:`figures` says why)."""
    t_all = np.asarray(result.time, dtype=float)
    keep = t_all >= settle_from - 1e-12
    model = truck_model(result)
    if _unusable(result, model, t_all[keep], settle_from) or model.params.body_fixed:
        return None

    def col(name):
        return np.asarray(result[name], dtype=float)[keep]

    x = np.vstack([col(f"truck.x_{c}") for c in ALL_CORNERS])
    return float(np.mean(np.diff(t_all[keep]))), _seat(result, col, x, model)[0]
