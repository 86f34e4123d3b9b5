"""Python half of the pneumaroll FMI 3.0 wrapper (run by the FMU's binary, not imported).

The binary (``fmi3_cs.c``) executes this file once per process in a namespace of its own.  It
first runs the FMI 2.0 bridge beside it (``pneumaroll_fmi2_bridge.py``: finding the slave
class, creating slaves, draining their logs, formatting exceptions, reading the instantiation
token, checking and (de)serialising FMU states are the same for both versions), then adds
:class:`Adapter`, which maps the FMI 3.0 variables (``fmi3_arrays`` of the bundled FMI glue: Float64 arrays for the
per-corner signals) onto the slave's scalar value references and checks every get and set.
Only the standard library is used.
"""
import importlib
import math
from pathlib import Path

# In an FMU's resources/ the FMI 2.0 bridge is pneumaroll_fmi2_bridge.py; in the source tree
# (where this module is imported, by the tests) it is fmi2_bridge.py.
_FMI2_BRIDGE = next(p for p in (Path(__file__).with_name("pneumaroll_fmi2_bridge.py"),
                                Path(__file__).with_name("fmi2_bridge.py")) if p.is_file())
exec(compile(_FMI2_BRIDGE.read_text(), str(_FMI2_BRIDGE), "exec"))  # noqa: S102 (our own file)

STEP_MODE = 4
"""The binary's code of Step Mode (``S_STEP`` in ``fmi3_cs.c``)."""
INTERMEDIATE_MODE = 64
"""The binary's code of Intermediate Update Mode (``S_INTERMEDIATE``)."""

SLAVE_TYPES = {"Real": "Float64", "Boolean": "Boolean", "String": "String"}


class Adapter:
    """The FMI 3.0 view of one slave object.  :meth:`get` and :meth:`set` answer
    ``(reason, value)``: an empty reason and the value, or the reason of a call error (the
    binary logs it and returns fmi3Error; nothing has changed)."""

    def __init__(self, slave):
        arrays = importlib.import_module(f"{slave.manifest['support']}.fmi3_arrays")
        self.events = importlib.import_module(f"{slave.manifest['support']}.fmi3_events")
        self.slave = slave
        self.table = {v.value_reference: v for v in arrays.fmi3_variables(slave)}
        self.time_reference = arrays.time_reference(slave)
        self.plans = {}  # (kind, vrs, setting in step mode) -> (reason, element vrs, size)
        self.saved_inputs = None  # the host's x, v while a step is cut into pieces
        self.host_set = False     # the host set inputs at an intermediate point

    def _plan(self, kind, vrs, setting, state):
        key = (kind, vrs, setting and state, setting)
        plan = self.plans.get(key)
        if plan is None:
            plan = self.plans[key] = self._make_plan(kind, vrs, setting, state)
        return plan

    def _make_plan(self, kind, vrs, setting, state):
        elements = []
        for vr in vrs:
            if vr == self.time_reference and kind == "Float64" and not setting:
                elements.append(None)
                continue
            var = self.table.get(vr)
            if var is None and vr != self.time_reference:
                return f"no variable has value reference {vr}", None
            if var is None:
                return "variable time (value reference %d) is the independent variable; it cannot be set" % vr, None
            scalar = self.slave.vars[var.value_reference]
            own = SLAVE_TYPES.get(type(scalar).__name__, "?")
            where = f"variable {var.name} (value reference {vr})"
            if own != kind:
                return f"{where} is a {own}, not a {kind}", None
            if setting:
                causality, variability = scalar.causality.name, scalar.variability.name
                if causality not in ("input", "parameter") or variability == "constant":
                    return f"{where} is {'a constant' if variability == 'constant' else 'an ' + causality}; only inputs and parameters can be set", None
                if state == INTERMEDIATE_MODE and causality != "input":
                    return f"{where} is not an input: only inputs can be set in Intermediate Update Mode", None
                if state == STEP_MODE and causality == "parameter" and variability != "tunable":
                    return f"{where} is a fixed parameter: it can only be set before fmi3ExitInitializationMode", None
            elements.extend(var.elements)
        return "", elements

    def get(self, kind, vrs, n_values):
        reason, elements = self._plan(kind, tuple(vrs), False, 0)
        if reason:
            return reason, None
        if len(elements) != n_values:
            return f"the {len(vrs)} variables hold {len(elements)} values, not nValues = {n_values}", None
        scalars = [e for e in elements if e is not None]
        getter = self.slave.get_real if kind == "Float64" else (
            self.slave.get_boolean if kind == "Boolean" else self.slave.get_string)
        values = iter(getter(scalars) if scalars else ())
        return "", [float(self.slave._t) if e is None else next(values) for e in elements]

    def set(self, kind, vrs, values, state):
        reason, elements = self._plan(kind, tuple(vrs), True, state)
        if reason:
            return reason, None
        if len(elements) != len(values):
            return f"the {len(vrs)} variables hold {len(elements)} values, not nValues = {len(values)}", None
        if state == INTERMEDIATE_MODE:
            self.host_set = True
        setter = self.slave.set_real if kind == "Float64" else (
            self.slave.set_boolean if kind == "Boolean" else self.slave.set_string)
        setter(elements, values)
        return "", True

    # ------------------------------------------------------- inside a step (fmi3DoStep)
    def event_in(self, h):
        """Time from now to the first event of the next ``h`` seconds (a valve opening or
        closing, :mod:`fmi3_events`), or -1.0 for none."""
        s = self.events.first_event(self.slave, h)
        return -1.0 if s is None else float(s)

    def intermediate_pieces(self, h):
        """How many pieces a step of ``h`` is cut into for intermediate updates: the
        pneumatic stepper's RK4 sub-steps (one for an FMU without them)."""
        stepper = getattr(self.slave, "stepper", None)
        if not self.events.has_valves(self.slave) or stepper is None:
            return 1.0
        return float(max(1, math.ceil(h / stepper.max_substep - 1e-9)))

    def _motion_inputs(self):
        inputs = sorted(vr for vr, var in self.slave.vars.items() if var.causality.name == "input")
        x = [vr for vr in inputs if self.slave.vars[vr].name.startswith("x_")]
        v = [vr for vr in inputs if self.slave.vars[vr].name.startswith("v_")]
        return (x, v) if len(x) == len(v) == 4 else ([], [])

    def advance_inputs(self, h):
        """Move the compressions on by their rates over ``h`` (what the stepper assumes inside
        a step), so a host that sets nothing at an intermediate point changes nothing."""
        x, v = self._motion_inputs()
        if x:
            if self.saved_inputs is None:
                self.saved_inputs, self.host_set = self.slave.get_real(x + v), False
            moved = [xi + vi * h for xi, vi in zip(self.slave.get_real(x), self.slave.get_real(v))]
            self.slave.set_real(x, moved)
        return 0.0

    def end_pieces(self, _):
        """After a step cut into pieces: the host's own inputs back, unless it set others."""
        x, v = self._motion_inputs()
        if self.saved_inputs is not None and not self.host_set:
            self.slave.set_real(x + v, self.saved_inputs)
        self.saved_inputs = None
        return 0.0
