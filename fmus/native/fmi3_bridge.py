"""Python half of the pneumaroll FMI 3.0 wrapper (run by the FMU's binary, not imported).

The binary (``fmi3_cs.c``) executes this file once per process in a namespace of its own.  It
first runs the FMI 2.0 bridge beside it (``pneumaroll_fmi2_bridge.py``: finding the slave
class, creating slaves, draining their logs, formatting exceptions, checking and
(de)serialising FMU states are the same for both versions), then adds :class:`Adapter`, which
maps the FMI 3.0 variables (``fmi3_arrays`` of the bundled FMI glue: Float64 arrays for the
per-corner signals) onto the slave's scalar value references and checks every get and set.
Only the standard library is used.
"""
import importlib
from pathlib import Path

_FMI2_BRIDGE = Path(__file__).with_name("pneumaroll_fmi2_bridge.py")
exec(compile(_FMI2_BRIDGE.read_text(), str(_FMI2_BRIDGE), "exec"))  # noqa: S102 (our own file)

STEP_MODE = 4
"""The binary's code of Step Mode (``S_STEP`` in ``fmi3_cs.c``)."""

SLAVE_TYPES = {"Real": "Float64", "Boolean": "Boolean", "String": "String"}


def model_token(resources):
    """The instantiationToken in the modelDescription.xml beside ``resources`` ("" if none)."""
    import xml.etree.ElementTree as ElementTree
    path = Path(resources).parent / "modelDescription.xml"
    if not path.is_file():
        return ""
    return ElementTree.parse(path).getroot().get("instantiationToken", "")


class Adapter:
    """The FMI 3.0 view of one slave object.  :meth:`get` and :meth:`set` answer
    ``(reason, value)``: an empty reason and the value, or the reason of a call error (the
    binary logs it and returns fmi3Error; nothing has changed)."""

    def __init__(self, slave):
        arrays = importlib.import_module(f"{slave.manifest['support']}.fmi3_arrays")
        self.slave = slave
        self.table = {v.value_reference: v for v in arrays.fmi3_variables(slave)}
        self.time_reference = arrays.time_reference(slave)
        self.plans = {}  # (kind, vrs, setting in step mode) -> (reason, element vrs, size)

    def _plan(self, kind, vrs, setting, state):
        key = (kind, vrs, setting and state == STEP_MODE, setting)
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
        setter = self.slave.set_real if kind == "Float64" else (
            self.slave.set_boolean if kind == "Boolean" else self.slave.set_string)
        setter(elements, values)
        return "", True
