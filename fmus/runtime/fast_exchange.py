"""The fast path of a pneumaroll slave's value exchange (bundled into each FMU).

pythonfmu answers ``fmi2GetReal`` / ``fmi2SetReal`` by calling one getter or setter closure
per variable.  :class:`FastExchange` answers them for the inputs and outputs straight from the
slave's lists, one Python call per FMI call, with the plan of each request (which positions,
which cheap leading part of the outputs, which slices of the input lists) made once and cached
by its value references; the input derivatives' requests likewise.  Anything else
(parameters) goes through pythonfmu's own getters and setters.

It reads the slave's ``_out_vr`` (output value reference -> position), ``_in_vr`` (input value
reference -> (store, position)), ``_outputs(count)``, ``_output_levels()``,
``_input_derivative_orders()`` and ``_derivatives``.
"""
from __future__ import annotations

from pythonfmu.enums import Fmi2Status


class FastExchange:
    """The plans of ``fmi2GetReal``, ``fmi2SetReal`` and ``fmi2SetRealInputDerivatives``
    (a mixin of :class:`.slave_support.PneumarollSlave`)."""

    def get_real(self, vrs):
        """``fmi2GetReal``: outputs straight from the output list (one recomputation at
        most); anything else (parameters, inputs) through pythonfmu's getters."""
        key = tuple(vrs)
        plan = self._get_plans.get(key, False)
        if plan is False:
            plan = self._get_plans[key] = self._plan_get(key)
        if plan is None:
            return super().get_real(vrs)
        positions, count = plan
        out = self._outputs(count)
        return [out[k] for k in positions]

    def _plan_get(self, vrs):
        index = self._out_vr
        if not vrs or not all(vr in index for vr in vrs):
            return None
        positions = [index[vr] for vr in vrs]
        need = max(positions) + 1
        # The cheapest leading part of the outputs that holds every position asked for.
        return positions, next((c for c in self._output_levels() if c >= need), len(index))

    def set_real(self, vrs, values):
        """``fmi2SetReal``: inputs written straight into their lists; anything else
        (parameters) through pythonfmu's setters."""
        key = tuple(vrs)
        plan = self._set_plans.get(key, False)
        if plan is False:
            plan = self._set_plans[key] = self._plan_set(key)
        if plan is None:
            return super().set_real(vrs, values)
        # Values arrive as Python floats (pythonfmu converts each fmi2Real).
        for store, start, stop, first, last in plan:
            store[start:stop] = values[first:last]
        self._dirty = True

    def _plan_set(self, vrs):
        """Slice assignments ``(store, start, stop, first, last)`` that write ``values`` for
        the input value references ``vrs``: runs of consecutive positions of one store become
        one slice (the truck's 15 inputs from the master are three)."""
        index = self._in_vr
        if not vrs or not all(vr in index for vr in vrs):
            return None
        plan = []
        for i, vr in enumerate(vrs):
            store, k = index[vr]
            if plan and plan[-1][0] is store and plan[-1][2] == k and plan[-1][4] == i:
                plan[-1][2] += 1
                plan[-1][4] += 1
            else:
                plan.append([store, k, k + 1, i, i + 1])
        return [tuple(p) for p in plan]

    def set_real_input_derivatives(self, vrs, orders, values):
        """``fmi2SetRealInputDerivatives`` (called by the FMU's binary after its own checks of
        state, references and orders): the derivatives hold for the next step.  Returns False
        when an order beyond what the model uses was given (ignored, with a warning logged)."""
        key = (tuple(vrs), tuple(orders))
        plan = self._derivative_plans.get(key)
        if plan is None:
            plan = self._derivative_plans[key] = self._plan_derivatives(vrs, orders)
        keys, ignored = plan
        derivatives = self._derivatives
        for where, value in zip(keys, values):
            if where is not None:
                derivatives[where] = value
        if ignored:
            self.log("input derivatives ignored, the model does not use them: "
                     + ", ".join(ignored), Fmi2Status.warning)
        return not ignored

    _derivative_plans = {}  # (vrs, orders) -> ([(input position, order) or None], ignored)

    def _plan_derivatives(self, vrs, orders):
        if not self._derivative_plans:
            self._derivative_plans = {}  # the instance's own
        used = self._input_derivative_orders()
        keys, ignored = [], []
        for vr, order in zip(vrs, orders):
            if vr not in self._in_vr or order < 1:
                raise ValueError(f"value reference {vr} order {order}: not a Real input's derivative")
            k = self._in_vr[vr][1]
            if order > used.get(k, 0):
                ignored.append(f"{self.vars[vr].name} (order {order}; uses up to {used.get(k, 0)})")
                keys.append(None)
            else:
                keys.append((k, int(order)))
        return keys, ignored
