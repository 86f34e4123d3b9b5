"""The yaw plane of the tractor-semitrailer: a linear single-track ("bicycle") model
(docs/model.md section 10).

States: the tractor's lateral velocity ``v`` at its CG and yaw rate ``r``, the articulation
angle ``theta = psi_tractor - psi_trailer`` and the trailer's yaw rate ``r_t``, and each axle's
lateral force ``F_y`` (a first-order lag behind its slip, over the tires' relaxation length).
Inputs: the front wheels' steer angle, the forward speed and the tire loads (each axle's
cornering stiffness follows its two sides' loads).  Axes and signs are ISO 8855 (x forward, y
left, yaw counter-clockwise seen from above): a left turn has ``r > 0``, ``a_y > 0`` and
``theta > 0``; a slip angle is ``alpha = v_y / u - delta`` of the axle and its force
``F_y = -C alpha``.

Over a communication step the speed, the steer angle and the cornering stiffnesses are held
(the stiffnesses from the loads and, past friction, the slip at the step's start), so the
model is linear and a step is its exact zero-order hold, ``x <- Phi x + Gamma delta``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import constants
from .errors import PhysicsError
from .inline import Law
from .parameters import TruckParams

TRACTOR_AXLES = ("front", "middle", "rear")
TRAILER_AXLES = ("trailer1", "trailer2")
AXLES = TRACTOR_AXLES + TRAILER_AXLES
"""The axles in state and output order; the trailer's tandem is two axles."""

AXLE_CORNERS = {"front": ("fl", "fr"), "middle": ("ml", "mr"), "rear": ("rl", "rr"),
                "trailer1": ("t1l", "t1r"), "trailer2": ("t2l", "t2r")}
"""Each axle's left and right wheel corners, whose tire loads are inputs ``F_tire_<corner>``."""

LOAD_CORNERS = tuple(c for axle in AXLES for c in AXLE_CORNERS[axle])
INPUT_NAMES = ("steer", "speed") + tuple(f"F_tire_{c}" for c in LOAD_CORNERS)
OUTPUT_NAMES = (("a_y_tractor", "a_y_trailer", "yaw_rate_tractor", "yaw_rate_trailer",
                 "articulation", "side_slip_tractor", "side_slip_trailer")
                + tuple(f"alpha_{a}" for a in AXLES) + tuple(f"F_y_{a}" for a in AXLES)
                + tuple(f"C_{a}" for a in AXLES))

INPUT_LIMITS = {"speed": (1.0, 60.0), "steer": 0.6, "load": 1.0e6}
"""The inputs' domain: the speed [m/s] (the slip angles divide by it; 60 m/s is beyond any
truck), the steer angle's magnitude [rad] (small angles) and a tire load [N]."""


TIRE_STIFFNESS_LAW = Law("tire_cornering_stiffness", ("load", "coefficient", "peak_load"), ("C",), """
if load <= 0.0:
    C = 0.0
elif load >= peak_load:
    C = 0.5 * coefficient * peak_load
else:
    C = coefficient * load * (1.0 - 0.5 * load / peak_load)
""", """One tire's cornering stiffness [N/rad] at vertical load ``load`` [N]:
``k Fz (1 - Fz / (2 Fz_peak))`` up to ``Fz_peak``, its maximum ``k Fz_peak / 2`` beyond
(the saturation with load: the load a tire loses to load transfer costs its axle less
stiffness than the other side gains, and an overloaded tire gains none); 0 off the
ground.""")
tire_cornering_stiffness = TIRE_STIFFNESS_LAW.function

AXLE_STIFFNESS_LAW = Law("axle_cornering_stiffness", ("left", "right", "tires_per_side", "coefficient", "peak_load"), ("C",), """
left_C = tire_cornering_stiffness(left / tires_per_side, coefficient, peak_load)
right_C = tire_cornering_stiffness(right / tires_per_side, coefficient, peak_load)
C = tires_per_side * (left_C + right_C)
""", """An axle's cornering stiffness [N/rad] from its two sides' loads [N], each side's
``tires_per_side`` tires sharing it equally.""", uses=(TIRE_STIFFNESS_LAW,))
axle_cornering_stiffness = AXLE_STIFFNESS_LAW.function

HELD_STIFFNESS_LAW = Law("held_cornering_stiffness", ("left", "right", "tires_per_side", "coefficient", "peak_load", "friction", "alpha"), ("C",), """
C = axle_cornering_stiffness(left, right, tires_per_side, coefficient, peak_load)
limit = friction * (left + right)
if C * abs(alpha) > limit:
    C = limit / abs(alpha)
""", """The cornering stiffness [N/rad] an axle holds over a step: from its sides' loads
(:data:`AXLE_STIFFNESS_LAW`), capped where ``C |alpha|`` at the step's start would exceed
``friction`` times the axle's load (the secant through the friction limit: the force
saturates).  The native FMU's C is translated from it.""", uses=(AXLE_STIFFNESS_LAW,))
_held_stiffness = HELD_STIFFNESS_LAW.function


@dataclass(frozen=True)
class Geometry:
    """The units' masses, inertias and axle positions the equations use.

    ``x`` maps each axle to its position [m] ahead of its own unit's CG (negative behind);
    ``hitch`` is the fifth wheel's distance behind the tractor's CG and ``kingpin_to_cg`` the
    trailer CG's behind the kingpin.  With a trailer the tractor is the truck's loaded tractor
    less the kingpin's share of the trailer (a point mass at the fifth wheel): its own mass,
    CG (ahead of the loaded one) and yaw inertia (parallel axes)."""

    tractor_mass: float
    tractor_inertia: float
    x: dict
    trailer_mass: float = 0.0
    trailer_inertia: float = 0.0
    hitch: float = 0.0
    kingpin_to_cg: float = 0.0

    @classmethod
    def of(cls, p):
        x = {"front": p.a, "middle": -p.b1, "rear": -p.b2}
        if not p.trailer:
            return cls(p.tractor_mass_total, p.tractor_yaw_inertia, x)
        kingpin = p.kingpin_mass
        own = p.tractor_mass_total - kingpin
        x_hitch = -(0.5 * (p.b1 + p.b2) - p.fifth_wheel_offset)
        shift = -kingpin * x_hitch / own  # the tractor's own CG, ahead of the loaded CG
        inertia = p.tractor_yaw_inertia - kingpin * x_hitch ** 2 - own * shift ** 2
        if inertia <= 0.0:
            raise PhysicsError("the tractor's own yaw inertia (the loaded tractor's less the "
                               f"kingpin's share) is {inertia:.4g} kg m2: tractor_yaw_inertia "
                               "is too small for the kingpin load")
        x = {axle: pos - shift for axle, pos in x.items()}
        behind = p.kingpin_to_axles - p.kingpin_to_cg
        x["trailer1"] = -behind + 0.5 * p.trailer_axle_spread
        x["trailer2"] = -behind - 0.5 * p.trailer_axle_spread
        return cls(own, inertia, x, p.trailer_mass, p.trailer_yaw_inertia,
                   shift - x_hitch, p.kingpin_to_cg)


def static_tire_loads(p):
    """The tire loads at rest, in :data:`LOAD_CORNERS` order [N]: the tractor's as the
    levelled truck carries them (:meth:`~pneumaroll.parameters.TruckParams.
    levelled_airspring_load`), the trailer's its axles' share of its weight (0 without
    trailer)."""
    truck = TruckParams(**{k: getattr(p, k) for k in ("a", "b1", "b2", "m", "m_uf", "m_ur")})
    drive = truck.levelled_airspring_load()
    front = drive * (truck.b1 + truck.b2) / truck.a
    g = constants.G
    tractor = [front + p.m_uf * g] * 2 + [drive + p.m_ur * g] * 4
    trailer = [p.trailer_axle_side_load if p.trailer else 0.0] * 4
    return tractor + trailer


class YawPlaneModel:
    """The linear equations ``x' = A(u, C) x + B(u, C) delta`` of one parameter set.

    State order: ``v, r`` (tractor), then with a trailer ``theta, r_t``, then the axles'
    lateral forces in :data:`AXLES` order (the tractor's only, without trailer)."""

    def __init__(self, params):
        self.params = params
        self.geometry = Geometry.of(params)
        self.axles = AXLES if params.trailer else TRACTOR_AXLES
        self.n_motion = 4 if params.trailer else 2
        self.n_state = self.n_motion + len(self.axles)
        self._mass_inverse = np.linalg.inv(self._mass_matrix())
        self._tires = {axle: getattr(params, "tires_per_side_" + (
            "front" if axle == "front" else "trailer" if axle.startswith("trailer") else "drive"))
            for axle in AXLES}

    def _mass_matrix(self):
        g = self.geometry
        if not self.params.trailer:
            return np.diag([g.tractor_mass, g.tractor_inertia])
        m2, e, d = g.trailer_mass, g.hitch, g.kingpin_to_cg
        # Newton-Euler of both units, the hitch force eliminated through the hitch's velocity
        # constraint (docs/model.md 10.2): rows v', r', r_t'.
        return np.array([[g.tractor_mass + m2, -m2 * e, -m2 * d],
                         [-m2 * e, g.tractor_inertia + m2 * e * e, m2 * e * d],
                         [-m2 * d, m2 * e * d, g.trailer_inertia + m2 * d * d]])

    def force_index(self, axle):
        return self.n_motion + self.axles.index(axle)

    def _motion_rhs(self, u):
        """``G``: the generalised forces of the rows of the mass matrix, linear in the state."""
        g, n = self.geometry, self.n_state
        G = np.zeros((self.n_motion - (1 if self.params.trailer else 0), n))
        m_all = g.tractor_mass + g.trailer_mass
        G[0, 1] = -m_all * u  # the centripetal part of both units' lateral acceleration
        for axle in self.axles:
            k = self.force_index(axle)
            G[0, k] = 1.0
            if axle in TRACTOR_AXLES:
                G[1, k] = g.x[axle]
            else:
                G[1, k] = -g.hitch
                G[2, k] = g.x[axle] - g.kingpin_to_cg
        if self.params.trailer:
            G[1, 1] = g.trailer_mass * g.hitch * u
            G[2, 1] = g.trailer_mass * g.kingpin_to_cg * u
        return G

    def slip_rows(self, u):
        """``S`` with the axles' slip angles ``alpha = S x - delta e_front``."""
        g = self.geometry
        S = np.zeros((len(self.axles), self.n_state))
        for i, axle in enumerate(self.axles):
            S[i, 0] = 1.0 / u
            if axle in TRACTOR_AXLES:
                S[i, 1] = g.x[axle] / u
            else:  # the trailer's lateral velocity there: v - e r + u theta + (x - d) r_t
                S[i, 1] = -g.hitch / u
                S[i, 2] = 1.0
                S[i, 3] = (g.x[axle] - g.kingpin_to_cg) / u
        return S

    def matrices(self, u, stiffness):
        """``(A, B)`` at speed ``u`` [m/s] and axle cornering stiffnesses ``stiffness``
        [N/rad, :attr:`axles` order]."""
        n, nm = self.n_state, self.n_motion
        A = np.zeros((n, n))
        B = np.zeros(n)
        accelerations = self._mass_inverse @ self._motion_rhs(u)
        if self.params.trailer:
            A[[0, 1, 3]] = accelerations
            A[2, 1], A[2, 3] = 1.0, -1.0  # theta' = r - r_t
        else:
            A[:2] = accelerations
        rate = u / self.params.relaxation_length
        S = self.slip_rows(u)
        for i, C in enumerate(stiffness):
            A[nm + i] = -rate * C * S[i]
            A[nm + i, nm + i] -= rate
        B[nm] = rate * stiffness[0]  # the steer angle enters the front slip: alpha = ... - delta
        return A, B

    def stiffness(self, loads, slips):
        """The axles' cornering stiffnesses held over a step [N/rad]: each from its sides'
        loads (:func:`axle_cornering_stiffness`), capped where ``C |alpha|`` at the step's start
        would exceed ``friction`` times the axle's load (the secant through the friction
        limit: the force saturates)."""
        p = self.params
        out = []
        for axle, alpha in zip(self.axles, slips):
            k = AXLES.index(axle)
            out.append(_held_stiffness(loads[2 * k], loads[2 * k + 1], self._tires[axle],
                                       p.cornering_coefficient, p.cornering_peak_load,
                                       p.friction, alpha))
        return out

    def accelerations(self, x, u):
        """``(v', r', r_t')`` at state ``x`` and speed ``u`` (``r_t'`` 0 without trailer)."""
        q = self._mass_inverse @ (self._motion_rhs(u) @ x)
        return (q[0], q[1], q[2] if self.params.trailer else 0.0)

    def initial_state(self):
        return np.zeros(self.n_state)
