"""The semitrailer's roll plane: sprung mass on a tandem of two axles, coupled at the fifth
wheel (docs/model.md section 11).

Degrees of freedom, measured from static equilibrium as the tractor's (small angles, ISO 8855
axes): ``q = [z, theta, phi, z_u_t1l, z_u_t1r, z_u_t2l, z_u_t2r]``, the sprung mass's heave,
pitch (> 0 lowers the front) and roll (> 0 raises the left side) and the four wheel ends of
the tandem at its tires (each axle's heave and roll).  The state is ``[q, dq/dt]``.

Inputs ``u = [F_air - F0 (t1l, t1r, t2l, t2r), a_y, z_r (t1l..t2r), z_5, v_5, phi_tractor]``:
the four airsprings' forces (the pneumatic network's four corners), the semitrailer's lateral
acceleration, the road, and the tractor's fifth wheel: its height, its rate and the tractor's
roll.  The kingpin hangs on the fifth wheel through a stiff vertical spring and damper; the
units' roll is coupled through the fifth wheel's roll stiffness past its lash.  The tires and
the lash are the model's unilateral elements (:class:`~pneumaroll.contact_model.ContactModel`):
a wheel leaves the ground as the tractor's do, and each side of the lash is a spring that acts
only once the lash is taken up.  So the semitrailer is stepped exactly, piecewise across its
contact switches, by the tractor's stepper (:mod:`pneumaroll.semitrailer_stepper`).
"""
from __future__ import annotations

import numpy as np

from .constants import G
from .contact_model import ContactModel, lift_wheels
from .errors import PhysicsError
from .interface import SEMITRAILER_OUTPUTS, TRAILER_CORNERS
from .semitrailer_parameters import SemitrailerParams
from .truck import LOAD_TRANSFER_LAW, add_axle_load_transfer, add_pair_stiffness

TRAILER_AXLES = ("trailer1", "trailer2")
N_DOF = 7
N_STATE = 14
N_INPUT = 12
INPUT_NAMES = (tuple(f"F_{c}" for c in TRAILER_CORNERS) + ("a_y",)
               + tuple(f"z_r_{c}" for c in TRAILER_CORNERS)
               + ("z_fifth_wheel", "v_fifth_wheel", "roll_tractor"))
A_Y, ROAD, FIFTH_HEIGHT, FIFTH_RATE, ROLL_TRACTOR = 4, slice(5, 9), 9, 10, 11
OUTPUT_NAMES = SEMITRAILER_OUTPUTS
N_LINEAR_OUTPUTS = 18
TIRE_LOADS = slice(11, 15)
KINGPIN_LOAD, FIFTH_WHEEL_MOMENT, KINGPIN_LATERAL = 15, 16, 17
LASH_POSITIVE, LASH_NEGATIVE = 4, 5
"""The lash's two one-sided springs among the unilateral elements (after the four tires):
one acts while the trailer rolls more than the tractor by over half the lash, the other while
it rolls less by over half the lash."""


class SemitrailerModel(ContactModel):
    """The semitrailer's matrices for one parameter set.

    Attributes
    ----------
    A, B : ndarray
        ``ds/dt = A s + B u`` with every unilateral element engaged (14 x 14, 14 x 12).
    T : ndarray
        Airspring compressions ``x = T q`` (4 x 7).
    """

    n_state, n_input, n_contacts, n_linear_outputs = N_STATE, N_INPUT, 6, N_LINEAR_OUTPUTS
    INPUT_LIMITS = {"dF": 1e7, "a_y": 10 * G, "z_r": 1.0, "z_fifth_wheel": 1.0,
                    "v_fifth_wheel": 100.0, "roll_tractor": 1.0}

    def __init__(self, params=None):
        self.params = p = params if params is not None else SemitrailerParams()
        l, d_s = p.kingpin_to_axles, p.sprung_cg_behind_kingpin
        behind = l - d_s  # the tandem's centre behind the sprung CG
        self.s = np.array([behind - p.trailer_axle_spread / 2] * 2
                          + [behind + p.trailer_axle_spread / 2] * 2)
        self.s_kingpin = -d_s
        self.T = _spring_compressions(self.s, p.spring_track, p.track)
        self.kingpin_row = np.array([1.0, self.s_kingpin] + [0.0] * (N_DOF - 2))
        self.k_t = np.full(4, p.k_t)
        self.m_u = np.full(4, p.m_u)
        m = p.sprung_mass
        self.roll_inertia = p.roll_inertia + m * p.r_phi**2  # about the roll axis
        M = np.diag([m, p.pitch_inertia, self.roll_inertia] + [p.m_u] * 4)
        K_s = np.zeros((4, 4))
        add_pair_stiffness(K_s, ((0, 1), (2, 3)), p.k_aux_roll / p.spring_track**2)
        K = self.T.T @ K_s @ self.T
        C = self.T.T @ np.diag([p.c] * 4) @ self.T
        Bq = np.zeros((N_DOF, N_INPUT))
        Bq[:, 0:4] = -self.T.T             # the airspring pushes body up and axle down
        K[3:, 3:] += np.diag(self.k_t)
        Bq[3:, ROAD] = np.diag(self.k_t)   # road through the tires
        K += p.k_fifth_wheel * np.outer(self.kingpin_row, self.kingpin_row)
        C += p.c_fifth_wheel * np.outer(self.kingpin_row, self.kingpin_row)
        Bq[:, FIFTH_HEIGHT] = p.k_fifth_wheel * self.kingpin_row
        Bq[:, FIFTH_RATE] = p.c_fifth_wheel * self.kingpin_row
        k_lash = p.k_roll_fifth_wheel
        K[2, 2] += 2 * k_lash               # both sides of the lash engaged (see _disengage)
        Bq[2, ROLL_TRACTOR] = 2 * k_lash
        K_g = np.zeros((N_DOF, N_DOF))
        K_g[2, 2] = m * G * p.r_phi         # the raised CG's weight as the body rolls
        Bq[2, A_Y] = m * p.r_phi            # lateral load transfer: +m a_y r_phi (ISO a_y)
        tandem_share = m * (1.0 - p.kingpin_load / (m * G)) / 2  # per axle
        axles = (((3, 4), tandem_share, p.m_u, p.track), ((5, 6), tandem_share, p.m_u, p.track))
        add_axle_load_transfer(Bq, K_g, axles, p.h_rc, p.h_unsprung, A_Y)
        K = K - K_g
        self.M, self.K, self.C = M, K, C
        Minv = np.diag(1.0 / np.diag(M))
        self.A = np.block([[np.zeros((N_DOF, N_DOF)), np.eye(N_DOF)], [-Minv @ K, -Minv @ C]])
        self.B = np.vstack([np.zeros((N_DOF, N_INPUT)), Minv @ Bq])
        self.static_tire_loads = np.full(4, p.airspring_load + p.m_u * G)
        self._C = self._output_matrix()

    def inputs(self, F_air, a_y=0.0, z_r=None, z_5=0.0, v_5=0.0, roll_tractor=0.0):
        """Input vector from absolute airspring forces (t1l..t2r), ``a_y``, the road and the
        fifth wheel."""
        u = np.zeros(N_INPUT)
        u[0:4] = np.asarray(F_air, dtype=float) - self.params.airspring_load
        u[A_Y] = a_y
        if z_r is not None:
            u[ROAD] = z_r
        u[FIFTH_HEIGHT], u[FIFTH_RATE], u[ROLL_TRACTOR] = z_5, v_5, roll_tractor
        return u

    def check_inputs(self, u):
        """Raise :class:`PhysicsError` naming the first input of the model's vector ``u``
        (forces as ``F - F0``) that is not finite or outside the model's domain."""
        for name, value in zip(INPUT_NAMES, [float(v) for v in u]):
            kind = ("dF" if name.startswith("F_") else "z_r" if name.startswith("z_r")
                    else name)
            shown = value + self.params.airspring_load if kind == "dF" else value
            if not np.isfinite(value):
                raise PhysicsError(f"semitrailer input {name} is not finite ({shown!r})")
            if abs(value) > self.INPUT_LIMITS[kind]:
                what = "F - F0" if kind == "dF" else kind
                raise PhysicsError(f"semitrailer input {name} = {shown!r} is outside the "
                                   f"model's domain (|{what}| <= {self.INPUT_LIMITS[kind]:g})")

    # --------------------------------------------------------------- contact modes
    def _output_matrix(self):
        n, p = N_STATE, self.params
        C = np.zeros((N_LINEAR_OUTPUTS, self.n_augmented))
        C[0, 2] = C[1, 1] = C[2, 0] = 1.0
        C[3:7, :N_DOF] = self.T
        C[7:11, N_DOF:n] = self.T
        C[TIRE_LOADS, 3:N_DOF] = -np.diag(self.k_t)
        C[TIRE_LOADS, n + ROAD.start:n + ROAD.stop] = np.diag(self.k_t)
        C[TIRE_LOADS, -1] = self.static_tire_loads
        # The kingpin's load on the tractor (down): static, then its spring's and damper's.
        C[KINGPIN_LOAD, :N_DOF] = -p.k_fifth_wheel * self.kingpin_row
        C[KINGPIN_LOAD, N_DOF:n] = -p.c_fifth_wheel * self.kingpin_row
        C[KINGPIN_LOAD, n + FIFTH_HEIGHT] = p.k_fifth_wheel
        C[KINGPIN_LOAD, n + FIFTH_RATE] = p.c_fifth_wheel
        C[KINGPIN_LOAD, -1] = p.kingpin_load
        gaps = self._lash_gaps()
        C[FIFTH_WHEEL_MOMENT] = p.k_roll_fifth_wheel * (gaps[0] - gaps[1])
        # The kingpin's share of the sprung mass's lateral inertia force, on the tractor.
        C[KINGPIN_LATERAL, n + A_Y] = -p.kingpin_load / G
        return C

    def _lash_gaps(self):
        """The lash's two gaps over ``w``: ``phi - phi_tractor - lash / 2`` and
        ``phi_tractor - phi - lash / 2`` (a side's spring acts while its gap is >= 0)."""
        G_lash = np.zeros((2, self.n_augmented))
        half = self.params.lash_fifth_wheel / 2
        G_lash[0, 2], G_lash[0, N_STATE + ROLL_TRACTOR], G_lash[0, -1] = 1.0, -1.0, -half
        G_lash[1, 2], G_lash[1, N_STATE + ROLL_TRACTOR], G_lash[1, -1] = -1.0, 1.0, -half
        return G_lash

    def augmented_output_matrix(self):
        return self._C

    def gap_matrix(self):
        """The four would-be tire loads, then the lash's two gaps."""
        return np.vstack([self._C[TIRE_LOADS], self._lash_gaps()])

    def _disengage(self, A, B, c, off):
        # The tires: the tractor's contact law; the tandem's airsprings are the pneumatic
        # network's corners in TRAILER_CORNERS order (interface.TRAILER_NETWORK_CORNERS).
        lift_wheels(A, B, c, off[:4], range(N_DOF + 3, N_STATE), range(3, N_DOF),
                    range(ROAD.start, ROAD.stop), self.k_t, self.m_u, self.static_tire_loads)
        k, half = self.params.k_roll_fifth_wheel, self.params.lash_fifth_wheel / 2
        row, inertia = N_DOF + 2, self.roll_inertia
        # A side's spring, engaged, puts -k (phi - phi_tractor) -+ k lash / 2 on the body's
        # roll: disengaged, its stiffness, its input and its constant go.
        for side, sign in ((LASH_POSITIVE, 1.0), (LASH_NEGATIVE, -1.0)):
            if off[side]:
                A[row, 2] += k / inertia
                B[row, ROLL_TRACTOR] -= k / inertia
                c[row] -= sign * k * half / inertia

    def _output_rows_off(self, C, off):
        for i in range(4):
            if off[i]:
                C[TIRE_LOADS.start + i, :] = 0.0
        gaps, k = self._lash_gaps(), self.params.k_roll_fifth_wheel
        if off[LASH_POSITIVE]:
            C[FIFTH_WHEEL_MOMENT] -= k * gaps[0]
        if off[LASH_NEGATIVE]:
            C[FIFTH_WHEEL_MOMENT] += k * gaps[1]


def _spring_compressions(s, spring_track, track):
    """``T`` (4 x 7) with the airsprings' compressions ``x = T q``: the axle beam's height at
    the spring (``+-spring_track / 2``, its wheel ends at ``+-track / 2``) less the body's
    there (``z + s theta + y phi``)."""
    T = np.zeros((4, N_DOF))
    inner, outer = 0.5 * (1 - spring_track / track), 0.5 * (1 + spring_track / track)
    for i, y in enumerate((spring_track / 2, -spring_track / 2) * 2):
        T[i, 0], T[i, 1], T[i, 2] = -1.0, -s[i], -y
        axle = 3 + 2 * (i // 2)
        near, far = (axle, axle + 1) if i % 2 == 0 else (axle + 1, axle)
        T[i, near], T[i, far] = outer, inner
    return T


LTR_NAMES = ("ltr_trailer1", "ltr_trailer2", "ltr")


def load_transfer_ratios(loads):
    """Each tandem axle's load transfer ratio and the semitrailer's (its right tires against
    its left), from the four tire loads (t1l..t2r); the tractor's law."""
    ratio = LOAD_TRANSFER_LAW.function
    l1, r1, l2, r2 = loads
    return [ratio(l1, r1), ratio(l2, r2), ratio(l1 + l2, r1 + r2)]
