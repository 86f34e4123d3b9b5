"""A parameter set on traced numbers, its table's checks traced as guards (:mod:`.tracing`).

The generated C of a model (:mod:`.truck_c`, :mod:`.network_c`) checks the parameters a host
sets as :class:`~pneumaroll.parameters.ParameterSet` checks them: each value finite, its rule
(``must be > 0``), its limits, in the same words.  Here each check runs once on the traced
value, inside ``trace.reason(words)``, so it becomes a guard that says them.
"""
from __future__ import annotations

import dataclasses
import sys

from .parameters import _CHECKS


def _checks(trace, name, value, metadata):
    with trace.reason(f"{name} must be finite"):
        abs(value) <= sys.float_info.max  # false for NaN and the infinities
    ok, rule = _CHECKS[metadata["check"]]
    with trace.reason(f"{name} {rule}"):
        ok(value)
    limits = metadata.get("limits")
    if limits:
        with trace.reason(f"{name} must lie in [{limits[0]:g}, {limits[1]:g}]"):
            limits[0] <= value <= limits[1]


def traced_parameter_set(trace, params, prefix, trace_booleans):
    """``params``' class with every number a traced parameter of ``trace`` (named as the
    set's fields, its checks guards worded ``<prefix>.<name> ...``).  A boolean is traced
    too with ``trace_booleans`` (the generated C picks a variant by it), else kept as it is (a
    boolean chooses the formulas: its value is part of the traced path).  Built without the
    set's own checks, which need the numbers; the caller runs the cross-checks it wants
    traced."""
    cls = type(params)
    values = {}
    for f in dataclasses.fields(cls):
        value = getattr(params, f.name)
        if isinstance(value, bool):
            values[f.name] = trace.parameter(f.name, float(value)) if trace_booleans else value
        elif isinstance(value, float):
            values[f.name] = trace.parameter(f.name, value)
            _checks(trace, f"{prefix}.{f.name}", values[f.name], f.metadata)
        else:
            values[f.name] = value
    p = object.__new__(cls)
    for name, value in values.items():
        object.__setattr__(p, name, value)
    return p
