"""A pneumaroll slave's FMU state: plain JSON-able data, saved whole and checked whole before
anything of it is restored (bundled into each FMU).

A state another build saved, or one changed since it was saved, is refused with a
``ValueError`` naming the field: its form first (the same keys and lengths as this FMU's own
state, finite numbers, a time grid that leads to its time, parameters that make a valid set),
then its physical sense (the slave's ``_check_core_sense``: the stepper's
``check_restorable``).  A refused state changes nothing.
"""
from __future__ import annotations

import math

STATE_FORMAT = 1
"""Version of the FMU-state layout (checked on restore)."""
MAX_STATE_TIME = 1e9
"""A restored state's time beyond this (about 30 years) is refused as tampered."""


def _finite_numbers(value, where):
    """Refuse anything but (nested lists of) finite numbers."""
    if isinstance(value, list):
        for i, item in enumerate(value):
            _finite_numbers(item, f"{where}[{i}]")
    elif isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{where} is {value!r:.40}, not a finite number")


def _like(value, own, where):
    """Refuse ``value`` unless it has the shape of ``own``, this FMU's own state of that part:
    the same keys, lists of the same length, finite numbers where ``own`` has numbers.  A list
    that is empty in ``own`` (packets of air in transit come and go) and the table of air in
    transit (its hoses depend on the parameters) are checked for their numbers only."""
    if isinstance(own, dict):
        if not isinstance(value, dict):
            raise ValueError(f"{where} is not a table")
        if where.endswith(".transit"):
            for key, item in value.items():
                _finite_numbers(item, f"{where}.{key}")
            return
        if set(value) != set(own):
            raise ValueError(f"{where} has the keys {sorted(value)[:6]}, this FMU's state has "
                             f"{sorted(own)[:6]}")
        for key, item in value.items():
            _like(item, own[key], f"{where}.{key}")
    elif isinstance(own, list) and own:
        if not isinstance(value, list) or len(value) != len(own):
            raise ValueError(f"{where} has {len(value) if isinstance(value, list) else 'no'} "
                             f"values, this FMU's state has {len(own)}")
        for i, (item, mine) in enumerate(zip(value, own)):
            _like(item, mine, f"{where}[{i}]")
    elif isinstance(own, (list, int, float)) and not isinstance(own, bool):
        _finite_numbers(value, where)
    elif value != own:
        raise ValueError(f"{where} is {value!r:.40}, this FMU's state has {own!r:.40}")



class FmuStates:
    """``_get_fmu_state`` / ``_set_fmu_state`` and their checks (a mixin of
    :class:`.slave_support.PneumarollSlave`)."""

    def _derivative_state(self):
        return sorted([k, order, value] for (k, order), value in self._derivatives.items())

    def _check_derivative_state(self, rows):
        used = self._input_derivative_orders()
        if not isinstance(rows, list) or not all(
                isinstance(r, list) and len(r) == 3 and all(isinstance(v, int) and not isinstance(v, bool)
                                                           for v in r[:2])
                and 1 <= r[1] <= used.get(r[0], 0) and isinstance(r[2], (int, float))
                and not isinstance(r[2], bool) and math.isfinite(r[2]) for r in rows):
            raise ValueError("FMU state input_derivatives are not [input, order, finite value] "
                             "rows of derivatives this FMU uses")

    def _get_fmu_state(self):
        return {"format": STATE_FORMAT, "model": self.modelName, "hash": self.manifest["hash"],
                "params": dict(self._par), "params_used": dict(self._params_used),
                "initialized": self._initialized, "t": self._t, "grid": list(self._grid),
                "inputs": self._input_values(), "input_derivatives": self._derivative_state(),
                "core": self._core_state()}

    def _check_fmu_state(self, state):
        """Refuse (``ValueError`` naming the field) a state that this FMU did not save or that
        was changed since: every field is checked before anything is restored."""
        if not isinstance(state, dict):
            raise ValueError(f"FMU state is a {type(state).__name__}, not a state of this FMU")
        if state.get("format") != STATE_FORMAT or state.get("model") != self.modelName:
            raise ValueError(f"FMU state of {state.get('model')!r} (format "
                             f"{state.get('format')!r}) cannot be restored into {self.modelName}")
        if state.get("hash") != self.manifest["hash"]:
            raise ValueError(f"FMU state was saved by a build with sources {state.get('hash')}, "
                             f"this FMU has {self.manifest['hash']}")
        missing = {"params", "params_used", "initialized", "t", "grid", "inputs", "core"} - set(state)
        if missing:
            raise ValueError(f"FMU state has no {sorted(missing)[0]!r}")
        for key in ("params", "params_used"):
            values = state[key]
            if not isinstance(values, dict) or set(values) != set(self._par):
                raise ValueError(f"FMU state {key} do not name this FMU's parameters")
        # The parameters the model was built with must be a valid set; so must the current
        # ones after initialisation, when they are the same set (they are fixed).
        try:
            self._param_class()(**state["params_used"])
        except (self.phys.ParameterError, TypeError) as exc:
            raise ValueError(f"FMU state params_used: {exc}") from None
        if not isinstance(state["initialized"], bool):
            raise ValueError("FMU state initialized is not true or false")
        if state["initialized"] and state["params"] != state["params_used"]:
            raise ValueError("FMU state params differ from the parameters the model was built "
                             "with (params_used), after initialisation, when parameters are fixed")
        for name, value in state["params"].items():
            if not isinstance(value, (bool, int, float)) or not math.isfinite(value):
                raise ValueError(f"FMU state parameter {name} is {value!r}, not a finite number")
        t = state["t"]
        if not isinstance(t, (int, float)) or isinstance(t, bool) or not math.isfinite(t) \
                or abs(t) > MAX_STATE_TIME:
            raise ValueError(f"FMU state time t = {t!r} is not a finite time within "
                             f"+-{MAX_STATE_TIME:g} s")
        grid = state["grid"]
        if not (isinstance(grid, (list, tuple)) and len(grid) == 3
                and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in grid)
                and isinstance(grid[2], int) and all(math.isfinite(v) for v in grid[:2])):
            raise ValueError(f"FMU state grid {grid!r} is not [origin, step, count]")
        origin, H, k = grid
        if H < 0 or k < 0 or (k > 0 and H == 0) or \
                abs(origin + k * H - t) > 1e-9 * max(1.0, abs(t)):
            raise ValueError(f"FMU state grid {grid!r} does not lead to its time t = {t!r} "
                             "(t = origin + count x step, step > 0 after a step)")
        inputs = state["inputs"]
        if not isinstance(inputs, list) or len(inputs) != len(self._input_values()) or not all(
                isinstance(v, (int, float)) and math.isfinite(v) for v in inputs):
            raise ValueError(f"FMU state inputs are not {len(self._input_values())} finite numbers")
        self._check_derivative_state(state.get("input_derivatives", []))
        _like(state["core"], self._core_state(), "FMU state core")
        self._check_core_sense(state["core"])

    def _check_core_sense(self, core):
        """Refuse (``ValueError``) a core state of the right form without physical sense; the
        stepper slaves ask their stepper (``check_restorable``)."""

    def _set_fmu_state(self, state):
        self._check_fmu_state(state)
        before = self._get_fmu_state()
        try:
            self._apply_fmu_state(state)
        except Exception:
            self._apply_fmu_state(before)  # the core state was refused: nothing changes
            raise

    def _apply_fmu_state(self, state):
        if state["params_used"] != self._params_used:
            self._par = dict(state["params_used"])
            self._rebuild(self._current_params())
        self._par = dict(state["params"])
        self._initialized = bool(state["initialized"])
        self._t = float(state["t"])
        origin, H, k = state["grid"]
        self._grid = (float(origin), float(H), int(k))
        self._set_input_values(state["inputs"])
        self._derivatives = {(int(k), int(order)): float(value)
                             for k, order, value in state.get("input_derivatives", [])}
        self._set_core_state(state["core"])
        self._dirty = True
