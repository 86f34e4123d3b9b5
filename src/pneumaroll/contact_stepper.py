"""Fixed-step integration of a linear model with unilateral elements over communication steps
(exact zero-order hold, piecewise across a contact switch): the tractor's and the
semitrailer's one stepper.

The model is linear given its inputs in each contact mode, so a step of length ``H`` with the
inputs held is the exact map ``s <- Phi s + Gamma u``
(:meth:`~pneumaroll.contact_model.ContactModel.augmented_step_matrix`).  Both it and the
outputs are one matrix-vector product each over the augmented vector ``w = [state, u, 1]``;
``ndarray.dot`` is about twice as fast as ``@`` on arrays this small (no ufunc machinery).
Implements :class:`~pneumaroll.stepping.Stepper`.

Contact switches (a wheel's lift-off or landing, a lash taken up): while every element stays
in its mode a step is the one product above.  When a step would end with an element's gap of
the other sign than its mode says, the step is taken again as a piecewise-linear exact step:
the instant of the first switch is located by bisection on the exact map of the current mode,
and the rest of the step continues in the new mode from there.  So the step stays exact in
every mode and the contact switches within ``EVENT_TOLERANCE`` of a step of its true instant.

Input derivatives (a host's ``fmi2SetRealInputDerivatives``): given the inputs' first and
second time derivatives at the step's start, the inputs move over the step along
``u + u' s + u'' s^2 / 2`` and the step adds ``D @ [u', u'']``
(:meth:`~pneumaroll.contact_model.ContactModel.input_derivative_matrix`): exact for inputs
linear or quadratic over the step, piecewise across a switch as above (each piece starts from
the polynomial's value and slope at its start).  Without derivatives nothing of this runs: the
step is the zero-order hold above, bit for bit.
"""
from __future__ import annotations

import math

import numpy as np

from .errors import PhysicsError

MAX_STATE_MAGNITUDE = 1e3
"""A restored state's displacements, angles and their rates (m, rad, m/s, rad/s, from static
equilibrium) are at most this in magnitude: far beyond any motion the models describe, small
enough that their forces stay finite."""


class ContactStepper:
    """Integrator of one :class:`~pneumaroll.contact_model.ContactModel`.

    Parameters
    ----------
    model : ContactModel
    t0 : float
        Start time [s].

    A subclass gives the input vector's place in ``w`` (:meth:`_write_inputs`; by default the
    inputs less :attr:`input_offsets`), the domain test (:meth:`_check_inputs`), the outputs
    computed from the linear ones (:meth:`_derived_outputs`, :meth:`_derived_derivatives`) and
    :attr:`label`, :attr:`input_names`, :attr:`fed_inputs` (the inputs whose columns of the
    output matrix are not zero), :attr:`gap_outputs` (where the gaps sit among the linear
    outputs while every element is engaged, or None).
    """

    label = "model"
    input_names = ()
    fed_inputs = slice(0, 0)
    gap_outputs = None

    output_levels = ()
    EVENT_TOLERANCE = 1e-9
    """Relative width [of the step] to which the instant of a lift-off or landing is located."""
    MAX_EVENTS = 64
    """Contact switches handled within one step; past them the step ends in the mode its end
    state gives (a wheel chattering on the ground faster than this)."""

    def __init__(self, model, t0=0.0):
        self.model = model
        self.t = float(t0)
        self.state = self.model.initial_state()
        self._step_matrix = (None, None)  # (H, M): the augmented step matrix, cached per H
        self._C_ground = self.model.augmented_output_matrix()
        self._C = self._C_ground
        self._G = model.gap_matrix()  # each element's gap (a would-be tire load), in any mode
        self._airborne = self.model.engaged
        # w = [state, inputs (less their offsets), 1], preallocated: a step is the one product
        # M @ w and the outputs the one product C @ w.  w[:n] always equals self.state (every
        # path that replaces the state writes it there too).
        self._n = self.model.n_state
        self._w = np.zeros(model.n_augmented)
        self._w[-1] = 1.0
        self._wd = np.zeros(model.n_augmented + 2 * model.n_input)  # [w, u', u''] of a polynomial
        # The mode of the state at rest (the truck's: every wheel on the ground; a lash's
        # springs start apart).
        self._set_mode(self._mode_of(self._w))

    def _step_matrix_for(self, H):
        h, M = self._step_matrix
        if h != H:
            M = self.model.augmented_step_matrix(H)
            self._step_matrix = (H, M)
        return M

    def _matrix(self, h, airborne):
        if not any(airborne):
            return self._step_matrix_for(h)
        return self.model.mode_step_matrix(h, airborne)

    def _set_mode(self, airborne):
        airborne = tuple(bool(a) for a in airborne)
        if airborne != self._airborne:
            self._airborne = airborne
            self._C = self.model.mode_output_matrix(airborne)

    def _mode_of(self, w):
        """The contact mode a state (in ``w``) is in: an element is disengaged (a wheel off the
        ground) while its gap (its would-be load) is negative."""
        return tuple(g < 0.0 for g in self._G.dot(w))

    def _input_derivatives(self, derivatives):
        """``[u', u'']`` (a list of twice the inputs, the model's order) from ``{(input position,
        order): value}``, or None when every derivative is zero."""
        if not derivatives or not any(derivatives.values()):
            return None
        n = self.model.n_input
        d = [0.0] * (2 * n)
        for (k, order), value in derivatives.items():
            if 1 <= order <= 2 and 0 <= k < n:
                d[(order - 1) * n + k] = value
        if not math.isfinite(sum(d)):
            bad = next(k for k in range(2 * n) if not math.isfinite(d[k]))
            name = self.input_names[bad % self.model.n_input]
            raise PhysicsError(f"the derivative of order {bad // self.model.n_input + 1} of "
                               f"{self.label} input {name} is not finite")
        return d

    def _check_inputs(self, u):
        """Raise :class:`PhysicsError` naming the first input outside the model's domain."""
        raise NotImplementedError

    input_offsets = ()
    """What :meth:`_write_inputs` subtracts from each input (a static value, so that the
    model's inputs are deviations); empty: nothing."""

    def _write_inputs(self, w, u):
        """Put the input vector ``u`` into ``w``'s input slots."""
        n = self._n
        if self.input_offsets:
            w[n:-1] = [a - b for a, b in zip(u, self.input_offsets)]
        else:
            w[n:-1] = u

    def _model_inputs(self, u):
        """The model's input vector (an array) of the input vector ``u``."""
        w = np.zeros(self.model.n_augmented)
        self._write_inputs(w, u)
        return w[self._n:-1]

    def _derived_outputs(self, out):
        """The outputs that follow the linear ones (load transfer ratios)."""
        return []

    def _derived_derivatives(self, loads, first, second):
        """The first and second time derivatives of :meth:`_derived_outputs` from those of
        the linear outputs (all of them: value, first, second)."""
        return [], []

    def advance(self, H, u, derivatives=None):
        """One exact step of length ``H``; returns the outputs at the new state (they cost
        one more product, and a master reads them next).  ``derivatives``: ``{(input
        position, order): value}`` of the inputs' time derivatives at the step's start (orders
        1 and 2; see the module docstring)."""
        d = self._input_derivatives(derivatives)
        if d is not None:
            return self._advance_polynomial(H, u, d)
        self._check_inputs(u)
        w = self._w
        self._write_inputs(w, u)
        airborne = self._airborne
        # dot returns a new array, so a snapshot of the old state stays valid.
        new = self._matrix(H, airborne).dot(w)
        w[:self._n] = new
        out = self._C.dot(w).tolist()
        loads = self._gaps(out, w, airborne)
        if any((g < 0.0) != off for g, off in zip(loads, airborne)):
            w[:self._n] = self.state
            new = self._advance_with_contact_events(H)
            out = self._C.dot(w).tolist()
        # Every state component enters some output with a non-zero weight, so a state that
        # is no longer finite shows in their sum.
        if not math.isfinite(sum(out)):
            w[:self._n] = self.state
            raise PhysicsError(f"{self.label} state is no longer finite")
        self.state = new
        self.t += H
        return out + self._derived_outputs(out)

    def _polynomial_matrix(self, H, airborne):
        """``[M | D]`` over ``[w, u', u'']``: the polynomial step as one product (cached for
        the last step size on the ground, as :meth:`_step_matrix_for`)."""
        if not any(airborne):
            h, MD = self._polynomial_step
            if h == H:
                return MD
        MD = np.hstack([self._matrix(H, airborne),
                        self.model.input_derivative_matrix(H, airborne)])
        if not any(airborne):
            self._polynomial_step = (H, MD)
        return MD

    _polynomial_step = (None, None)

    def _advance_polynomial(self, H, u, d):
        """:meth:`advance` with inputs moving along their polynomial (``d = [u', u'']``)."""
        n, m = self._n, self.model.n_input
        self._check_inputs(u)
        # The inputs at the step's end along their polynomial, in the model's domain too.
        hh = 0.5 * H * H
        self._check_inputs([a + b * H + c * hh for a, b, c in zip(u, d[:m], d[m:])])
        w = self._w
        self._write_inputs(w, u)
        airborne = self._airborne
        wd = self._wd
        wd[:n + m + 1] = w
        wd[n + m + 1:] = d
        new = self._polynomial_matrix(H, airborne).dot(wd)
        w[:n] = new
        fed = self.fed_inputs
        road_moves = any(d[fed]) or any(d[m + fed.start:m + fed.stop])
        out = self._C.dot(w).tolist()
        if road_moves:
            events = self._mode_after(H, np.array(d)) != airborne
        else:
            loads = self._gaps(out, w, airborne)
            events = any((g < 0.0) != off for g, off in zip(loads, airborne))
        if events:
            w[:n] = self.state
            new = self._advance_with_contact_events(H, np.array(d))
        # The outputs at the new state see the inputs where their polynomial took them (only
        # the road's columns of C are not zero: the road heights at the step's end).
        end = self.inputs_after(H, u, d)
        self._write_inputs(w, end)
        if events or road_moves:
            out = self._C.dot(w).tolist()
        if not math.isfinite(sum(out)):
            w[:n] = self.state
            raise PhysicsError(f"{self.label} state is no longer finite")
        self.state = new
        self.t += H
        return out + self._derived_outputs(out)

    def inputs_after(self, H, u, derivatives):
        """The inputs at the end of a step of ``H`` along their polynomial (``derivatives``:
        the mapping :meth:`advance` takes, or the list ``[u', u'']``)."""
        d = derivatives if isinstance(derivatives, list) else self._input_derivatives(derivatives)
        if d is None:
            return list(u)
        m, hh = self.model.n_input, 0.5 * H * H
        return [a + b * H + c * hh for a, b, c in zip(u, d[:m], d[m:])]

    def _piece(self, h, airborne, d):
        """The state after ``h`` from ``w`` in mode ``airborne`` (inputs along their
        polynomial ``d`` from ``w``'s inputs, or held for ``d`` None)."""
        new = self._matrix(h, airborne).dot(self._w)
        if d is not None:
            new += self.model.input_derivative_matrix(h, airborne).dot(d)
        return new

    def _mode_after(self, s, d):
        """:meth:`_mode_of` ``w`` with its inputs moved ``s`` along their polynomial ``d``
        (the road heights under the tires then; held inputs for ``d`` None)."""
        if d is None:
            return self._mode_of(self._w)
        n, m = self._n, self.model.n_input
        loads = self._G.dot(self._w) + self._G[:, n:n + m].dot(d[:m] * s + d[m:] * (0.5 * s * s))
        return tuple(g < 0.0 for g in loads)

    def _shift_inputs(self, s, d):
        """Move ``w``'s inputs and ``d`` along the polynomial by ``s`` (a piece's start)."""
        n, m = self._n, self.model.n_input
        w = self._w
        w[n:-1] += d[:m] * s + d[m:] * (0.5 * s * s)
        d[:m] += d[m:] * s

    def _advance_with_contact_events(self, H, d=None):
        """The step as a sequence of exact steps between contact switches (``w`` holds the
        state at the step's start and the inputs; ``d`` their derivatives, moved along with
        each piece); leaves the end state in ``w`` and the mode in ``self._airborne``,
        returns the end state."""
        w, n = self._w, self._n
        done = 0.0
        airborne = self._airborne
        if d is not None:
            d = d.copy()
        for _ in range(self.MAX_EVENTS):
            rest = H - done
            start = w[:n].copy()
            new = self._piece(rest, airborne, d)
            w[:n] = new
            if self._mode_after(rest, d) == airborne:
                return new
            # Bisect the first instant the mode differs from ``airborne`` in (0, rest].
            lo, hi, s_hi = 0.0, rest, new
            while hi - lo > self.EVENT_TOLERANCE * H:
                mid = 0.5 * (lo + hi)
                w[:n] = start
                s_mid = self.model.mode_step_matrix(mid, airborne).dot(w)
                if d is not None:
                    s_mid += self.model.input_derivative_matrix(mid, airborne).dot(d)
                w[:n] = s_mid
                if self._mode_after(mid, d) == airborne:
                    lo = mid
                else:
                    hi, s_hi = mid, s_mid
            w[:n] = s_hi
            done += hi
            if d is not None:
                self._shift_inputs(hi, d)
            airborne = self._mode_of(w)
            self._set_mode(airborne)
            if H - done <= self.EVENT_TOLERANCE * H:
                return s_hi
        # Still switching: finish the step in the mode the state has now.
        rest = H - done
        new = self._piece(rest, airborne, d)
        w[:n] = new
        self._set_mode(self._mode_after(rest, d))
        return new

    def _gaps(self, out, w, airborne):
        """Each element's gap after a step: read from the outputs while every element is
        engaged where they are among them (:attr:`gap_outputs`), else one product."""
        sl = self.gap_outputs
        if sl is not None and not any(airborne):
            return out[sl]
        return self._G.dot(w).tolist()

    def outputs(self, u, count=None):
        C, w, n = self._C, self._w, self._n  # w[:n] is the state already
        # Only the fed inputs (the road heights) reach the outputs.  The other slots keep the
        # values of the last accepted step (always finite; their columns of C are zero): a
        # force set to inf since then must not turn the outputs into 0 * inf = NaN.
        fed = self.fed_inputs
        zr = u[fed]
        w[n + fed.start:n + fed.stop] = zr
        if math.isfinite(sum(zr)):
            out = C.dot(w).tolist()
        else:
            with np.errstate(invalid="ignore", over="ignore"):  # 0 * inf in the product: NaN out
                out = C.dot(w).tolist()
        if count is not None and count <= self.model.n_linear_outputs:
            return out
        return out + self._derived_outputs(out)

    def output_derivatives(self, u, derivatives=None):
        """``(first, second)``: the time derivatives of every output (the :meth:`outputs`
        order) at the current state and contact mode, the inputs ``u`` and their derivatives
        (``{(input position, order): value}``; none: held).  Exact: the linear outputs'
        follow from ``ds/dt = A s + B u + c`` and its derivative, the load transfer ratios'
        from theirs by the quotient rule."""
        n, m = self._n, self.model.n_input
        d = np.asarray(self._input_derivatives(derivatives) or [0.0] * (2 * m))
        uv = self._model_inputs(u)
        ds, d2s = self.model.state_derivatives(self.state, uv, d[:m], self._airborne)
        C = self._C
        first = C[:, :n].dot(ds) + C[:, n:n + m].dot(d[:m])
        second = C[:, :n].dot(d2s) + C[:, n:n + m].dot(d[m:])
        linear = self.outputs(u, self.model.n_linear_outputs)
        ltr1, ltr2 = self._derived_derivatives(linear, first, second)
        return first.tolist() + ltr1, second.tolist() + ltr2

    EVENT_TIME_TOLERANCE = 1e-10
    """How closely [s] :meth:`first_event` locates a wheel's lift-off or landing."""

    def first_event(self, H, u):
        """The time from the current state to the first wheel lift-off or landing within the
        next ``H`` with the inputs ``u`` held, or None.  Found by bisection on trial steps from
        the current state (each undone) to :data:`EVENT_TIME_TOLERANCE`; only a step that
        holds a switch pays for it (one trial step of the whole length tells)."""
        now = self._airborne
        after = self._mode_after_trial(H, u)
        if after is None or after == now:
            return None
        lo, hi = 0.0, H
        while hi - lo > self.EVENT_TIME_TOLERANCE:
            mid = 0.5 * (lo + hi)
            if self._mode_after_trial(mid, u) == now:
                lo = mid
            else:
                hi = mid
        return hi if hi < H else None

    def _mode_after_trial(self, s, u):
        """The contact mode after a trial step of ``s`` (undone), or None when the step leaves
        the model's domain."""
        saved, t = self.snapshot(), self.t
        try:
            self.advance(s, u)
            return self._airborne
        except PhysicsError:
            return None
        finally:
            self.restore(saved)
            self.t = t

    def get_state(self):
        return self.state.tolist()

    def check_restorable(self, state):
        """Refuse (:class:`PhysicsError`) a state whose displacements, angles or rates are not
        finite or beyond :data:`MAX_STATE_MAGNITUDE`."""
        for i, value in enumerate(state):
            if (isinstance(value, bool) or not isinstance(value, (int, float))
                    or not (math.isfinite(value) and abs(value) <= MAX_STATE_MAGNITUDE)):
                raise PhysicsError(f"{self.label} state value {i} is {value!r}: not a finite "
                                   f"displacement or velocity within {MAX_STATE_MAGNITUDE:g} "
                                   "(m, rad, m/s, rad/s)")

    def set_state(self, state):
        values = [float(v) for v in state]
        if len(values) != len(self.state):
            raise PhysicsError(f"{self.label} state has {len(values)} values, needs "
                               f"{len(self.state)}")
        self.check_restorable(values)
        self.state = self.model.initial_state()
        self.state[:] = values
        self._w[:self._n] = self.state
        self._set_mode(self._mode_of(self._w))

    def snapshot(self):
        # A step replaces the state array, never writes into it; the contact mode goes along.
        return self.state, self._airborne

    def restore(self, snapshot):
        self.state, airborne = snapshot
        self._w[:self._n] = self.state
        self._set_mode(airborne)
