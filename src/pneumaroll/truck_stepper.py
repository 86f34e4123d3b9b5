"""The truck's stepper (:class:`~pneumaroll.contact_stepper.ContactStepper` of a
:class:`~pneumaroll.truck.TruckModel`): its input vector is ``[F_ml, F_mr, F_rl, F_rr, a_y,
z_r_fl, ..., z_r_rr]`` (:func:`pneumaroll.interface.truck_interface`), the drive airsprings'
forces absolute (the model takes ``F - F0``); its outputs end with the load transfer ratios.
"""
from __future__ import annotations

import math

from . import truck
from .contact_stepper import MAX_STATE_MAGNITUDE, ContactStepper
from .inline import Law

__all__ = ["TruckStepper", "MAX_STATE_MAGNITUDE", "LOAD_TRANSFER_RATES_LAW"]


class TruckStepper(ContactStepper):
    """Integrator of one :class:`~pneumaroll.truck.TruckModel`.

    Parameters
    ----------
    params : TruckParams
    t0 : float
        Start time [s].
    """

    label = "truck"
    input_names = tuple(n[1:] if n.startswith("dF") else n for n in truck.INPUT_NAMES)
    fed_inputs = slice(5, truck.N_INPUT)
    gap_outputs = truck.TIRE_LOADS

    def __init__(self, params, t0=0.0):
        super().__init__(truck.TruckModel(params), t0)
        self._F0 = self.model.params.F0
        limits = self.model.INPUT_LIMITS
        self._limits = (limits["dF"], limits["a_y"], limits["z_r"])

    def _write_inputs(self, w, u):
        F0 = self._F0
        w[self._n:-1] = [u[0] - F0, u[1] - F0, u[2] - F0, u[3] - F0, *u[4:11]]

    def _model_inputs(self, u):
        return self.model.inputs(u[0:4], u[4], u[5:11])

    def _check_inputs(self, u):
        """The domain test of :meth:`advance`.  Fast: one C-level sum catches NaN and inf
        (min/max alone could skip a NaN), then the limits; the model's own check names the
        offending input whenever this one does not pass."""
        F, a, zr = u[0:4], u[4], u[5:11]
        F0 = self._F0
        lim_F, lim_a, lim_z = self._limits
        if not (math.isfinite(sum(u)) and max(F) - F0 <= lim_F and F0 - min(F) <= lim_F
                and abs(a) <= lim_a and max(zr) <= lim_z and min(zr) >= -lim_z):
            self.model.check_inputs(self.model.inputs(F, a, zr))

    def _derived_outputs(self, out):
        return truck.load_transfer_ratios(out[15:21])

    def _derived_derivatives(self, linear, first, second):
        loads = linear[truck.TIRE_LOADS]
        return _ltr_derivatives(loads, first[truck.TIRE_LOADS], second[truck.TIRE_LOADS])


LOAD_TRANSFER_RATES_LAW = Law("load_transfer_rates", ("l0", "r0", "l1", "r1", "l2", "r2"),
                              ("q1", "q2"), """
D = l0 + r0
if D > 0.0:
    q = (r0 - l0) / D
    q1 = ((r1 - l1) - q * (l1 + r1)) / D
    q2 = ((r2 - l2) - 2.0 * q1 * (l1 + r1) - q * (l2 + r2)) / D
else:
    q1 = 0.0
    q2 = 0.0
""", "First and second time derivatives of one load transfer ratio (right - left) / (right + "
     "left) from the loads' own (left l, right r; 0, 1, 2: value, first, second).")
"""For ``q = N / D``: ``q' = (N' - q D') / D``, ``q'' = (N'' - 2 q' D' - q D'') / D`` (the
native FMUs' C is translated from it)."""
_ratio_rates = LOAD_TRANSFER_RATES_LAW.function


def _ltr_derivatives(loads, first, second):
    """First and second time derivatives of :func:`~pneumaroll.truck.load_transfer_ratios`
    from those of the tire loads (:data:`LOAD_TRANSFER_RATES_LAW` per ratio)."""
    def sides(v):
        fl, fr, ml, mr, rl, rr = v
        return ((fl, fr), (ml, mr), (rl, rr), (fl + ml + rl, fr + mr + rr))
    return ratio_derivatives(sides, loads, first, second)


def ratio_derivatives(sides, loads, first, second):
    """First and second time derivatives of load transfer ratios: ``sides(v)`` gives each
    ratio's ``(left, right)`` sums of the loads ``v`` (value, first, second derivatives)."""
    d1, d2 = [], []
    for (l0, r0), (l1, r1), (l2, r2) in zip(sides(loads), sides(first), sides(second)):
        q1, q2 = _ratio_rates(l0, r0, l1, r1, l2, r2)
        d1.append(q1)
        d2.append(q2)
    return d1, d2
