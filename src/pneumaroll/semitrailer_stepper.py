"""The semitrailer's stepper (:class:`~pneumaroll.contact_stepper.ContactStepper` of a
:class:`~pneumaroll.semitrailer.SemitrailerModel`, the tractor's exact piecewise step): its
input vector is :data:`~pneumaroll.semitrailer.INPUT_NAMES`, the airsprings' forces absolute
(the model takes ``F - F0``); its outputs end with the load transfer ratios.
"""
from __future__ import annotations

import math

from . import semitrailer
from .contact_stepper import ContactStepper
from .truck_stepper import ratio_derivatives


class SemitrailerStepper(ContactStepper):
    """Integrator of one :class:`~pneumaroll.semitrailer.SemitrailerModel`.

    Parameters
    ----------
    params : SemitrailerParams
    t0 : float
        Start time [s].
    """

    label = "semitrailer"
    input_names = semitrailer.INPUT_NAMES
    fed_inputs = slice(semitrailer.A_Y, semitrailer.N_INPUT)  # a_y, road, fifth wheel

    def __init__(self, params, t0=0.0):
        super().__init__(semitrailer.SemitrailerModel(params), t0)
        F0 = self.model.params.airspring_load
        self.input_offsets = (F0,) * 4 + (0.0,) * (semitrailer.N_INPUT - 4)

    def _model_inputs(self, u):
        return self.model.inputs(u[0:4], u[4], u[5:9], *u[9:12])

    def _check_inputs(self, u):
        """Refuse an input outside the model's domain, naming it (the model's check; a fast
        sum first, as the tractor's)."""
        if not math.isfinite(sum(u)) or _beyond(self.model, self._model_inputs(u)):
            self.model.check_inputs(self._model_inputs(u))

    def _derived_outputs(self, out):
        return semitrailer.load_transfer_ratios(out[semitrailer.TIRE_LOADS])

    def _derived_derivatives(self, linear, first, second):
        def sides(v):
            l1, r1, l2, r2 = v
            return ((l1, r1), (l2, r2), (l1 + l2, r1 + r2))
        loads = semitrailer.TIRE_LOADS
        return ratio_derivatives(sides, linear[loads], first[loads], second[loads])


def _beyond(model, u):
    limits = model.INPUT_LIMITS
    return (max(abs(v) for v in u[0:4]) > limits["dF"] or abs(u[4]) > limits["a_y"]
            or max(abs(v) for v in u[5:9]) > limits["z_r"]
            or abs(u[9]) > limits["z_fifth_wheel"] or abs(u[10]) > limits["v_fifth_wheel"]
            or abs(u[11]) > limits["roll_tractor"])
