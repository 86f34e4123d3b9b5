"""A linear vehicle model with unilateral elements: one exact zero-order-hold map per contact
mode (docs/model.md 4.2, "Wheel lift-off"; 11.3).

The tractor (:class:`~pneumaroll.truck.TruckModel`) and the semitrailer
(:class:`~pneumaroll.semitrailer.SemitrailerModel`) are each ``ds/dt = A s + B u`` while every
unilateral element is engaged (every tire on the ground).  An element is engaged while its
*gap*, a linear function of ``w = [s, u, 1]`` (a tire's would-be load), is not negative; a
contact mode is the tuple of the disengaged flags, and in each mode the model is linear again,
``ds/dt = A s + B u + c``.  This class holds what follows from that alone: the augmented step
and output matrices per mode, the first- and second-order holds of the inputs, the state
derivatives, the contact law for a monolithic integration.  A subclass gives the matrices, the
output matrix (:meth:`augmented_output_matrix`), the gap rows (:meth:`gap_matrix`) and what a
disengaged element changes (:meth:`_disengage`, :meth:`_output_rows_off`).
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np

from .linalg import expm

MODE_CACHE_SIZE = 256
"""Mode step matrices kept per model before the cache is cleared (steps of odd lengths, event
location, are not kept for long)."""


class ContactModel:
    """Base of the linear models with unilateral elements.

    Subclass attributes: ``n_state``, ``n_input``, ``n_linear_outputs``, ``n_contacts``; the
    instance's ``A`` (n_state x n_state) and ``B`` (n_state x n_input).
    """

    n_state: int
    n_input: int
    n_linear_outputs: int
    n_contacts: int

    @property
    def n_augmented(self):
        """Length of ``w = [state, u, 1]``."""
        return self.n_state + self.n_input + 1

    @property
    def engaged(self):
        """The contact mode with every element engaged (no flag set)."""
        return (False,) * self.n_contacts

    def initial_state(self):
        """The static equilibrium: every coordinate and rate zero."""
        return np.zeros(self.n_state)

    # ------------------------------------------------------------------ subclass hooks
    def augmented_output_matrix(self):
        """The linear outputs over ``w``, every element engaged."""
        raise NotImplementedError

    def gap_matrix(self):
        """``G`` (n_contacts x n_augmented): each element's gap ``G @ w``, whatever the mode."""
        raise NotImplementedError

    def _disengage(self, A, B, c, off):
        """Write what the disengaged elements ``off`` change into copies ``A``, ``B``, ``c``."""
        raise NotImplementedError

    def _output_rows_off(self, C, off):
        """Write what the disengaged elements change in the output matrix copy ``C``."""
        raise NotImplementedError

    # ------------------------------------------------------------------ per mode
    def discretise(self, h):
        """Exact zero-order-hold map over a step ``h``, every element engaged:
        ``s+ = Phi s + Gamma u``."""
        return _discretise(self.A.tobytes(), self.B.tobytes(), self.n_state, self.n_input,
                           float(h))

    def augmented_step_matrix(self, h):
        """``M`` with ``s(t + h) = M @ w``, every element engaged (the trailing 1 of ``w``
        meets a zero column)."""
        Phi, Gamma = self.discretise(h)
        n = self.n_state
        M = np.zeros((n, self.n_augmented))
        M[:, :n] = Phi
        M[:, n:n + self.n_input] = Gamma
        return M

    def mode_matrices(self, off):
        """``(A, B, c)`` of the contact mode ``off``: ``ds/dt = A s + B u + c``."""
        if not any(off):
            return self.A, self.B, np.zeros(self.n_state)
        A, B, c = self.A.copy(), self.B.copy(), np.zeros(self.n_state)
        self._disengage(A, B, c, off)
        return A, B, c

    def _mode_cache(self, name, key):
        return self.__dict__.setdefault(name, {}), key

    def mode_step_matrix(self, h, off):
        """``M`` with ``s(t + h) = M @ w`` in the contact mode ``off``: the exact
        zero-order-hold map of that mode, its constant term in the last column."""
        if not any(off):
            return self.augmented_step_matrix(h)
        cache, key = self._mode_cache("_mode_steps", (float(h), tuple(off)))
        M = cache.get(key)
        if M is None:
            A, B, c = self.mode_matrices(off)
            n, m = self.n_state, self.n_input
            aug = np.zeros((self.n_augmented, self.n_augmented))
            aug[:n, :n] = A * h
            aug[:n, n:n + m] = B * h
            aug[:n, -1] = c * h
            M = expm(aug)[:n, :].copy()
            if len(cache) > MODE_CACHE_SIZE:
                cache.clear()
            cache[key] = M
        return M

    def input_derivative_matrix(self, h, off):
        """``D`` (n_state x 2 n_input) with which a step of ``h`` whose inputs move along
        ``u + u' s + u'' s^2 / 2`` ends at ``M @ w + D @ [u', u'']``: from one augmented matrix
        exponential (the inputs and their derivatives as states), ``D = [int_0^h e^{A (h - r)}
        B r dr, int_0^h e^{A (h - r)} B r^2 / 2 dr]``; cached per step size and mode."""
        cache, key = self._mode_cache("_derivative_steps", (float(h), tuple(off)))
        D = cache.get(key)
        if D is None:
            A, B, _ = self.mode_matrices(off)
            n, m = self.n_state, self.n_input
            aug = np.zeros((n + 3 * m, n + 3 * m))
            aug[:n, :n] = A * h
            aug[:n, n:n + m] = B * h
            aug[n:n + m, n + m:n + 2 * m] = np.eye(m) * h
            aug[n + m:n + 2 * m, n + 2 * m:] = np.eye(m) * h
            D = expm(aug)[:n, n + m:].copy()
            if len(cache) > MODE_CACHE_SIZE:
                cache.clear()
            cache[key] = D
        return D

    def state_derivatives(self, state, u, du, off):
        """``(ds/dt, d2s/dt2)`` at ``state`` with inputs ``u`` (the model's input vector) and
        their rate ``du`` (None: held) in the contact mode ``off``."""
        A, B, c = self.mode_matrices(off)
        ds = A @ state + B @ u + c
        d2s = A @ ds + (B @ du if du is not None else 0.0)
        return ds, d2s

    def contact_correction(self, state, u):
        """What the unilateral elements add to ``A s + B u`` at ``state`` and inputs ``u``
        (for a monolithic integration of the same contact law): each element whose gap is
        negative is disengaged, its change to the rates ``[A_i - A, B_i - B, c_i] @ w`` (the
        elements' changes add: each has its own rows or adds to a shared one)."""
        w = np.concatenate([np.asarray(state, float), np.asarray(u, float), [1.0]])
        out = np.zeros(self.n_state)
        changes = self.__dict__.get("_element_changes")
        if changes is None:
            changes = []
            for i in range(self.n_contacts):
                A, B, c = self.mode_matrices(tuple(k == i for k in range(self.n_contacts)))
                changes.append(np.hstack([A - self.A, B - self.B, c[:, None]]))
            self._element_changes = changes
        for gap, change in zip(self.gap_matrix() @ w, changes):
            if gap < 0.0:
                out += change @ w
        return out

    def mode_output_matrix(self, off):
        """The output matrix over ``w`` in a contact mode (:meth:`_output_rows_off`)."""
        C = self.augmented_output_matrix()
        if not any(off):
            return C
        C = C.copy()
        self._output_rows_off(C, off)
        return C


def lift_wheels(A, B, c, off, wheel_rows, wheel_dofs, road_columns, k_t, m_u, static_loads):
    """What airborne wheels change in ``(A, B, c)`` (the tractor's and the semitrailer's one
    contact law): the tire spring of an airborne wheel no longer acts, nor the road under it,
    and its unsprung mass loses its static load (feels ``-L0``)."""
    for i, airborne in enumerate(off):
        if airborne:
            row, dof = wheel_rows[i], wheel_dofs[i]
            A[row, dof] += k_t[i] / m_u[i]
            B[row, road_columns[i]] = 0.0
            c[row] = -static_loads[i] / m_u[i]


@lru_cache(maxsize=32)
def _discretise(A_bytes, B_bytes, n_state, n_input, h):
    A = np.frombuffer(A_bytes).reshape(n_state, n_state)
    B = np.frombuffer(B_bytes).reshape(n_state, n_input)
    aug = np.zeros((n_state + n_input, n_state + n_input))
    aug[:n_state, :n_state] = A * h
    aug[:n_state, n_state:] = B * h
    E = expm(aug)
    return E[:n_state, :n_state].copy(), E[:n_state, n_state:].copy()
