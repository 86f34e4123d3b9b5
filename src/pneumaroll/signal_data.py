"""Signals as plain data (JSON-able dicts in SI units) and back.

The scenario FMU carries its scenario's input signals in this form and rebuilds the very
callables of :mod:`.signals` from it, so the manoeuvre played inside another FMI tool is
computed by the same code, bit for bit, as the one the co-simulation master evaluates.
A signal is ``{"type": NAME, field: value, ...}`` with the type names of the scenario files
(``constant``, ``trapezoid``, ``sine``, ``half-sine``, ``table``, ``sum``), and ``tilt`` (a
tilt table's lateral load, its ``angle`` a signal).
"""
from __future__ import annotations

import dataclasses

from . import signals
from .errors import UserError

SIGNAL_TYPES = {
    "constant": signals.Constant,
    "trapezoid": signals.Trapezoid,
    "sine": signals.Sine,
    "half-sine": signals.HalfSineBump,
    "table": signals.Table,
    "sum": signals.Sum,
    "tilt": signals.TiltLateral,
}
"""Signal classes by their data type name."""

_TYPE_NAMES = {cls: name for name, cls in SIGNAL_TYPES.items()}


class SignalDataError(UserError):
    """A signal description is not one of :data:`SIGNAL_TYPES` or has wrong fields."""


def to_data(signal):
    """The JSON-able description of ``signal`` (floats kept exactly: JSON writes ``repr``)."""
    name = _TYPE_NAMES.get(type(signal))
    if name is None:
        raise SignalDataError(f"a {type(signal).__name__} signal cannot be written as data")
    data = {"type": name}
    for f in dataclasses.fields(signal):
        value = getattr(signal, f.name)
        if name == "sum":
            value = [to_data(term) for term in value]
        elif name == "tilt":
            value = to_data(value)
        elif isinstance(value, tuple):
            value = [float(v) for v in value]
        else:
            value = float(value)
        data[f.name] = value
    return data


def from_data(data, where="signal"):
    """The signal callable described by ``data`` (see :func:`to_data`)."""
    if not isinstance(data, dict) or data.get("type") not in SIGNAL_TYPES:
        kind = data.get("type") if isinstance(data, dict) else data
        raise SignalDataError(f"{where}: unknown signal type {kind!r} "
                              f"(one of {', '.join(SIGNAL_TYPES)})")
    cls = SIGNAL_TYPES[data["type"]]
    allowed = {f.name for f in dataclasses.fields(cls)}
    fields = {k: v for k, v in data.items() if k != "type"}
    extra = sorted(set(fields) - allowed)
    if extra:
        raise SignalDataError(f"{where}: unknown field {extra[0]!r} for {data['type']}")
    try:
        if cls is signals.Sum:
            return cls(tuple(from_data(t, f"{where}.terms[{i}]")
                             for i, t in enumerate(fields.get("terms", ()))))
        if cls is signals.TiltLateral:
            return cls(from_data(fields["angle"], f"{where}.angle"))
        if cls is signals.Table:
            return cls(tuple(fields["time"]), tuple(fields["value"]))
        return cls(**{k: float(v) for k, v in fields.items()})
    except (KeyError, TypeError, ValueError) as exc:
        raise SignalDataError(f"{where}: {exc}") from None
