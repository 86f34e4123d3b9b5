"""9-DOF tri-axle tractor (paper eqs 12-14, Figure 4; docs/model.md section 4).

Degrees of freedom, all measured from static equilibrium (small angles, ISO 8855 axes):
``q = [z, theta, phi, z_u_fl, z_u_fr, z_u_ml, z_u_mr, z_u_rl, z_u_rr]``; the state is
``[q, dq/dt]``.  Roll ``phi > 0`` raises the left side, pitch ``theta > 0`` lowers the front.

Given the airspring forces the model is linear, so it is written once as matrices
``ds/dt = A s + B u`` with inputs ``u = [F_air - F0 (ml, mr, rl, rr), a_y, z_r (fl..rr)]``;
the fixed-step use (:meth:`TruckModel.discretise`) is the exact zero-order-hold map, cached per
step size.
"""
from __future__ import annotations

import numpy as np

from .constants import G
from .contact_model import ContactModel, lift_wheels
from .errors import PhysicsError
from .inline import Law
from .interface import ALL_CORNERS, TRUCK_OUTPUTS
from .parameters import TruckParams
DRIVE = (2, 3, 4, 5)  # indices of ml, mr, rl, rr in ALL_CORNERS
DOF_NAMES = ("z", "theta", "phi") + tuple(f"z_u_{c}" for c in ALL_CORNERS)
N_DOF = 9
N_STATE = 18
N_INPUT = 11  # 4 airspring force deviations, a_y, 6 road heights
INPUT_NAMES = ("dF_ml", "dF_mr", "dF_rl", "dF_rr", "a_y") + tuple(f"z_r_{c}" for c in ALL_CORNERS)


class TruckModel(ContactModel):
    """The truck's matrices for one parameter set (a :class:`~pneumaroll.contact_model.
    ContactModel` whose unilateral elements are its six tires).

    Attributes
    ----------
    A, B : ndarray
        ``ds/dt = A s + B u`` (18 x 18, 18 x 11).
    T : ndarray
        Compressions ``x = T q`` (6 x 9).
    """

    n_state, n_input, n_contacts = N_STATE, N_INPUT, 6
    n_linear_outputs = 21

    def __init__(self, params=None):
        self.params = p = params if params is not None else TruckParams()
        self.s = np.array([-p.a, -p.a, p.b1, p.b1, p.b2, p.b2])
        self.y = np.array([p.c / 2, -p.c / 2, p.d / 2, -p.d / 2, p.d / 2, -p.d / 2])
        T = np.zeros((6, N_DOF))
        T[:, 0] = -1.0
        T[:, 1] = -self.s
        T[:, 2] = -self.y
        T[:, 3:] = np.eye(6)
        self.T = T

        K_s = np.diag([p.k_f, p.k_f, 0.0, 0.0, 0.0, 0.0])
        # Roll stiffness between body and each drive axle: energy k (x_l - x_r)^2 / (2 d^2).
        # Added whatever its value (zero adds nothing, exactly): the formulas then do not
        # branch on a parameter's value, so the generated C has one path (pneumaroll.truck_c).
        add_pair_stiffness(K_s, ((2, 3), (4, 5)), p.k_aux_roll / p.d**2)
        self.K_s = K_s
        self.C_s = np.diag([p.c_f, p.c_f, p.c_r, p.c_r, p.c_r, p.c_r])
        E = np.zeros((6, 4))
        E[list(DRIVE), range(4)] = 1.0
        self.k_t = np.array([p.k_tf, p.k_tf, p.k_tr, p.k_tr, p.k_tr, p.k_tr])

        M = np.diag([p.m, p.I_p, p.roll_inertia, p.m_uf, p.m_uf, p.m_ur, p.m_ur, p.m_ur, p.m_ur])
        K_t = np.zeros((N_DOF, N_DOF))
        K_t[3:, 3:] = np.diag(self.k_t)
        K_g = np.zeros((N_DOF, N_DOF))  # destabilising gravity moments of the raised CG
        K_g[1, 1] = p.m * G * p.r_theta
        K_g[2, 2] = p.m * G * p.r_phi
        C = T.T @ self.C_s @ T
        Bq = np.zeros((N_DOF, N_INPUT))
        Bq[:, 0:4] = -T.T @ E          # the airspring pushes body up and axle down
        Bq[2, 4] = p.m * p.r_phi        # lateral load transfer: +m a_y r_phi (ISO a_y)
        Bq[3:, 5:] = np.diag(self.k_t)  # road through the tires
        _add_axle_load_transfer(p, Bq, K_g)  # nothing when h_rc and h_unsprung are zero
        K = T.T @ K_s @ T + K_t - K_g
        if p.body_fixed:
            K[:3, :] = 0.0
            C[:3, :] = 0.0
            Bq[:3, :] = 0.0
            M[:3, :3] = np.eye(3)
        self.M, self.K, self.C = M, K, C
        Minv = np.diag(1.0 / np.diag(M))
        self.A = np.block([[np.zeros((N_DOF, N_DOF)), np.eye(N_DOF)], [-Minv @ K, -Minv @ C]])
        self.B = np.vstack([np.zeros((N_DOF, N_INPUT)), Minv @ Bq])
        self.static_tire_loads = np.array(
            [p.front_static_load + p.m_uf * G] * 2 + [p.F0 + p.m_ur * G] * 4)

    # --------------------------------------------------------------------- evaluation
    @staticmethod
    def initial_state():
        return np.zeros(N_STATE)

    def inputs(self, F_air, a_y=0.0, z_r=None):
        """Input vector from absolute airspring forces (ml, mr, rl, rr), ``a_y`` and road."""
        u = np.zeros(N_INPUT)
        u[0:4] = np.asarray(F_air, dtype=float) - self.params.F0
        u[4] = a_y
        if z_r is not None:
            u[5:] = z_r
        return u

    # The linear small-angle model means nothing far outside these bounds; an input beyond
    # them is a caller's error, not a state to integrate (docs/model.md 4: small angles, deviations
    # from static equilibrium).
    INPUT_LIMITS = {"dF": 1e7, "a_y": 10 * G, "z_r": 1.0}

    def check_inputs(self, u):
        """Raise :class:`~pneumaroll.stepper.PhysicsError` naming the first input that is not
        finite or lies outside the model's domain (|F - F0| <= 1e7 N, |a_y| <= 10 g,
        |z_r| <= 1 m)."""
        for name, value in zip(INPUT_NAMES, u):
            if not np.isfinite(value):
                raise PhysicsError(f"truck input {name[1:] if name.startswith('dF') else name} is not finite ({value!r})")
            kind = "dF" if name.startswith("dF") else "z_r" if name.startswith("z_r") else "a_y"
            if abs(value) > self.INPUT_LIMITS[kind]:
                label = name[1:] if kind == "dF" else name
                shown = value + self.params.F0 if kind == "dF" else value
                raise PhysicsError(f"truck input {label} = {shown!r} is outside the model's domain "
                                   f"(|{'F - F0' if kind == 'dF' else kind}| <= {self.INPUT_LIMITS[kind]:g})")

    def derivatives(self, state, u):
        return self.A @ state + self.B @ u

    def compressions(self, state):
        """Suspension compressions of all six corners (fl..rr) [m]."""
        return self.T @ state[:N_DOF]

    def compression_rates(self, state):
        return self.T @ state[N_DOF:]

    def energy(self, state, airspring_energy=0.0):
        """Mechanical energy about static equilibrium [J]: kinetic, leaf and tire springs,
        auxiliary roll springs and the (negative) gravity term of the raised CG; add the
        airsprings' stored energy separately (it depends on the pneumatic model)."""
        q, qd = state[:N_DOF], state[N_DOF:]
        return 0.5 * qd @ self.M @ qd + 0.5 * q @ self.K @ q + airspring_energy

    # --------------------------------------------------------------- contact modes
    def output_map(self):
        return output_map(self)

    def augmented_output_matrix(self):
        return augmented_output_matrix(self)

    def gap_matrix(self):
        """The would-be tire loads (fl..rr) over ``w``: a wheel is off while its is negative."""
        return self.augmented_output_matrix()[TIRE_LOADS]

    def _disengage(self, A, B, c, off):
        p = self.params
        m_u = np.array([p.m_uf, p.m_uf, p.m_ur, p.m_ur, p.m_ur, p.m_ur])
        lift_wheels(A, B, c, off, range(N_DOF + 3, N_STATE), range(3, N_DOF), range(5, N_INPUT),
                    self.k_t, m_u, self.static_tire_loads)

    def _output_rows_off(self, C, off):
        for i, airborne in enumerate(off):
            if airborne:
                C[TIRE_LOADS.start + i, :] = 0.0

    def modes(self, drive_rate):
        """Undamped normal modes with each drive airspring replaced by a linear spring of rate
        ``drive_rate`` [N/m]: a list of ``(frequency_hz, dominant_dof_name, shape)``, sorted
        by frequency; ``shape`` is the 9-vector of the mode's displacements."""
        K_s = self.K_s.copy()
        drive = list(DRIVE)
        K_s[drive, drive] += drive_rate
        K = self.K + self.T.T @ (K_s - self.K_s) @ self.T
        # Generalised symmetric eigenproblem K v = w^2 M v through M^-1/2 K M^-1/2 (M diagonal).
        m_half = 1.0 / np.sqrt(np.diag(self.M))
        w2, vecs = np.linalg.eigh(m_half[:, None] * K * m_half[None, :])
        result = []
        for lam, vec in zip(w2, vecs.T):
            shape = m_half * vec
            energy = shape * (self.M @ shape)
            result.append((float(np.sqrt(max(lam, 0.0)) / (2 * np.pi)),
                           DOF_NAMES[int(np.argmax(np.abs(energy)))], shape))
        return result


def add_pair_stiffness(K, pairs, k):
    """A spring of rate ``k`` across each pair ``(left, right)`` of coordinates of ``K``:
    energy ``k (q_l - q_r)^2 / 2`` (a roll stiffness ``k_roll`` across a pair ``spacing``
    apart is ``k = k_roll / spacing^2``)."""
    for left, right in pairs:
        K[left, left] += k
        K[right, right] += k
        K[left, right] -= k
        K[right, left] -= k


def _add_axle_load_transfer(p, Bq, K_g):
    """The truck's load transfer through its axles (docs/model.md 4.2) into ``Bq`` and
    ``K_g``: each axle's share of the sprung mass by its static load
    (:func:`add_axle_load_transfer`)."""
    axle_loads = np.array([p.front_static_load, p.F0, p.F0])
    shares = p.m * axle_loads / axle_loads.sum()
    axles = zip(((3, 4), (5, 6), (7, 8)), shares, (p.m_uf, p.m_ur, p.m_ur), (p.c, p.d, p.d))
    add_axle_load_transfer(Bq, K_g, axles, p.h_rc, p.h_unsprung, 4)


def add_axle_load_transfer(Bq, K_g, axles, h_rc, h_unsprung, a_y_column):
    """The load transfer through the axles (docs/model.md 4.2) into the input matrix ``Bq``
    (its column ``a_y_column`` is ``a_y``'s) and the gravity stiffness ``K_g``; ``axles``:
    ``((left, right), sprung share, unsprung mass per side, track)`` per axle.

    Each axle's share of the sprung mass is accelerated through the roll centre, h_rc above
    the ground, and the axle's own mass at its centre, h_unsprung up: the couple (m_s h_rc +
    m_axle h_unsprung) a_y on the axle is a tire load difference of that over the track (a_y
    < 0, a right-hand turn, loads the left tires).  Body roll is unchanged: m a_y r_phi acts
    above the roll centre.  The same masses' weight, once the axle rolls by phi_axle = (z_u,l -
    z_u,r) / track (its tires deflect), stands sideways of the axle's ground contact: the
    destabilising moment (m_s h_rc + m_axle h_unsprung) g phi_axle, the same tire load
    difference with g phi_axle in place of a_y (symmetric, so an energy).
    """
    for (left, right), share, m_u, track in axles:
        couple = (share * h_rc + 2 * m_u * h_unsprung) / track
        Bq[left, a_y_column] = couple
        Bq[right, a_y_column] = -couple
        add_pair_stiffness(K_g, ((left, right),), couple * G / track)


OUTPUT_NAMES = TRUCK_OUTPUTS
N_LINEAR_OUTPUTS = 21
"""The outputs linear in ``[state, z_r]`` come first (angles to tire loads); the load
transfer ratios (:data:`LTR_NAMES`) follow, computed from the tire loads."""
"""The truck's outputs (:func:`pneumaroll.interface.truck_interface`): body angles [rad] and heave [m], compressions [m] and rates [m/s] of
all six corners, tire normal loads [N]."""


def output_map(model):
    """``(C, c0)`` with the outputs (:data:`OUTPUT_NAMES` order) ``= C @ [state, z_r] + c0``:
    body angles and heave, compressions ``T q``, rates ``T dq/dt`` and tire loads
    ``static + k_t (z_r - z_u)`` as one matrix (cached on the model)."""
    cached = getattr(model, "_output_map", None)
    if cached is not None:
        return cached
    C = np.zeros((N_LINEAR_OUTPUTS, N_STATE + 6))
    C[0, 2] = C[1, 1] = C[2, 0] = 1.0
    C[3:9, :N_DOF] = model.T
    C[9:15, N_DOF:N_STATE] = model.T
    C[15:21, 3:N_DOF] = -np.diag(model.k_t)
    C[15:21, N_STATE:] = np.diag(model.k_t)
    c0 = np.zeros(N_LINEAR_OUTPUTS)
    c0[15:21] = model.static_tire_loads
    model._output_map = (C, c0)
    return model._output_map


N_AUGMENTED = N_STATE + N_INPUT + 1
"""Length of the augmented vector ``w = [state, u, 1]`` (:func:`augmented_step_matrix`)."""


def augmented_step_matrix(model, h):
    """``M`` with ``s(t + h) = M @ w`` over the augmented vector ``w = [s, u, 1]``: the exact
    zero-order-hold map ``Phi s + Gamma u`` of :meth:`TruckModel.discretise` (the trailing 1
    meets a zero column).  With :func:`augmented_output_matrix` a fixed-step user pays one
    matrix-vector product per step and one per output evaluation instead of a handful of
    small-array operations."""
    return model.augmented_step_matrix(h)


def augmented_output_matrix(model):
    """``C`` with the outputs (:data:`OUTPUT_NAMES` order) ``= C @ w``, ``w = [s, u, 1]``: the
    columns of ``F - F0`` and ``a_y`` are zero, the road columns carry the tire stiffness and
    the last one the static loads (:func:`output_map` rearranged)."""
    C_sz, c0 = output_map(model)
    C = np.zeros((N_LINEAR_OUTPUTS, N_AUGMENTED))
    C[:, :N_STATE] = C_sz[:, :N_STATE]
    C[:, N_STATE + 5:N_STATE + N_INPUT] = C_sz[:, N_STATE:]
    C[:, -1] = c0
    return C


# ------------------------------------------------------------------ wheel lift-off
# A tire pushes but cannot pull: its normal load ``g = L0 + k_t (z_r - z_u)`` (static plus
# dynamic) is the contact force while ``g >= 0``; below, the wheel is off the ground and the
# tire carries nothing.  The model is then linear in each contact mode (which wheels are
# airborne), so every mode has its own exact step: the tire spring of an airborne wheel is
# gone and its unsprung mass feels the constant deviation ``-L0`` (no load instead of the
# static one).  ``g`` itself, the would-be load, says when a wheel lands again.
TIRE_LOADS = slice(15, 21)
"""Where the tire loads sit in the output vector (:data:`OUTPUT_NAMES`)."""
ALL_ON_GROUND = (False,) * 6
"""The contact mode with every wheel on the ground: the model of docs/model.md 4.2."""


def mode_matrices(model, airborne):
    """``(A, B, c)`` of the contact mode ``airborne`` (six flags, fl..rr):
    ``ds/dt = A s + B u + c``."""
    return model.mode_matrices(airborne)


def mode_step_matrix(model, h, airborne=ALL_ON_GROUND):
    """``M`` with ``s(t + h) = M @ w``, ``w = [s, u, 1]``, in the contact mode ``airborne``:
    the exact zero-order-hold map of that mode (its constant term in the last column).  All
    wheels on the ground gives :func:`augmented_step_matrix`."""
    return model.mode_step_matrix(h, airborne)


def input_derivative_matrix(model, h, airborne=ALL_ON_GROUND):
    """``D`` (18 x 22) with which a step of length ``h`` whose inputs move along the polynomial
    ``u(s) = u + u' s + u'' s^2 / 2`` ends at ``M @ w + D @ [u', u'']`` (``M``, ``w`` of
    :func:`mode_step_matrix`): a first-order (and second-order) hold of the inputs, exact for
    inputs linear (quadratic) over the step.

    From one augmented matrix exponential (the inputs and their derivatives as states with
    ``d(u)/ds = u'`` and ``d(u')/ds = u''``): ``D = [int_0^h e^{A (h - r)} B r dr,
    int_0^h e^{A (h - r)} B r^2 / 2 dr]``.  Cached per step size and contact mode, as the
    zero-order-hold matrices are."""
    return model.input_derivative_matrix(h, airborne)


def state_derivatives(model, state, u, du=None, airborne=ALL_ON_GROUND):
    """``(ds/dt, d2s/dt2)`` at ``state`` with inputs ``u`` (:meth:`TruckModel.inputs` form)
    and their rate ``du`` (None: held) in the contact mode ``airborne``."""
    return model.state_derivatives(state, u, du, airborne)


def mode_output_matrix(model, airborne=ALL_ON_GROUND):
    """The output matrix over ``w`` (:func:`augmented_output_matrix`) in a contact mode: an
    airborne wheel's tire load is zero."""
    return model.mode_output_matrix(airborne)


def contact_forces(model, state, z_r=None):
    """Tire normal loads [N] (fl..rr) of the unilateral tires at ``state``: ``max(g, 0)``."""
    g = model.static_tire_loads + model.k_t * ((0.0 if z_r is None else np.asarray(z_r))
                                               - np.asarray(state)[3:N_DOF])
    return np.maximum(g, 0.0)


def contact_correction(model, state, z_r=None):
    """What unilateral tires add to the linear model's ``ds/dt`` at ``state``: an airborne
    wheel's unsprung mass loses the pull ``-g`` of the linear tire (for a monolithic
    integration of the same contact law)."""
    g = model.static_tire_loads + model.k_t * ((0.0 if z_r is None else np.asarray(z_r))
                                               - np.asarray(state)[3:N_DOF])
    p = model.params
    m_u = np.array([p.m_uf, p.m_uf, p.m_ur, p.m_ur, p.m_ur, p.m_ur])
    out = np.zeros(N_STATE)
    out[N_DOF + 3:] = np.maximum(-g, 0.0) / m_u
    return out


LTR_NAMES = ("ltr_front", "ltr_middle", "ltr_rear", "ltr")
"""The load transfer ratios among the truck outputs: per axle and of the vehicle."""


LOAD_TRANSFER_LAW = Law("load_transfer_ratio", ("left", "right"), ("ratio",), """
total = left + right
ratio = (right - left) / total if total > 0.0 else 0.0
""", "(right - left) / (right + left), 0 when neither side carries any load.")
"""One axle's (or one side's) load transfer ratio; the native FMUs' C is translated from it."""
_ratio = LOAD_TRANSFER_LAW.function


def load_transfer_ratios(loads):
    """``LTR = (F_right - F_left) / (F_right + F_left)`` of the front, middle and rear axle
    and of the vehicle (all right against all left tires) from the six tire loads (fl..rr).
    Negative when the left side carries more (a right-hand turn); -1 or +1 when one side's
    wheels are all off the ground."""
    fl, fr, ml, mr, rl, rr = loads
    return [_ratio(fl, fr), _ratio(ml, mr), _ratio(rl, rr), _ratio(fl + ml + rl, fr + mr + rr)]


def truck_outputs(model, state, z_r=None):
    """Output values in :data:`OUTPUT_NAMES` order (plain floats), the tires unilateral."""
    C, c0 = output_map(model)
    sz = np.zeros(N_STATE + 6)
    sz[:N_STATE] = state
    if z_r is not None:
        sz[N_STATE:] = z_r
    out = (C @ sz + c0).tolist()
    loads = [max(v, 0.0) for v in out[TIRE_LOADS]]
    out[TIRE_LOADS] = loads
    return out + load_transfer_ratios(loads)
