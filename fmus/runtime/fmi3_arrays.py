"""How a pneumaroll slave's scalar variables become the FMI 3.0 variables of its FMU.

The interface table (``pneumaroll.interface``) says of each per-corner signal of the four
drive-axle airsprings, the corners the truck and the pneumatics are coupled at, which element
of which array it is (``Variable.element``: ``x_mr`` is element 1 of ``x`` over ml, mr, rl,
rr).  In FMI 3.0 those rows become one ``Float64`` array with ``<Dimension start="4"/>``, and
the element labels go into the variable's ``<Annotations>`` as data
(:data:`ELEMENTS_ANNOTATION`), which the orchestrator reads back; every other variable
(parameters, ``roll``, the front axle's ``x_fl``, ``mdot_valve_left``, ``m_total``) stays a
scalar.  So the coupled signals connect array to array (the truck's ``x`` [4] to the
pneumatics' ``x`` [4], ``F`` [4] back), in an SSP package too.  An array is made only of a
complete run of its elements (consecutive value references in element order, one causality,
variability and unit).

An FMI 3 variable's value reference is the slave's value reference of its first element, so
the two numberings never clash, and the FMI 3 ``time`` (the independent variable FMI 3.0
requires) takes the first value reference after the slave's.  This module is bundled into the
FMUs: the build writes the modelDescription from it and the binary's Python bridge maps value
references with it, so the two cannot disagree.
"""
from __future__ import annotations

from dataclasses import dataclass

ELEMENTS_ANNOTATION = "pneumaroll.elements"
"""The ``type`` of the FMI 3.0 ``<Annotation>`` of an array variable whose text is its
elements' labels in order, separated by spaces (``ml mr rl rr``)."""


@dataclass(frozen=True)
class Fmi3Variable:
    """One FMI 3.0 variable: ``elements`` are the slave's value references it is made of (one
    for a scalar), ``corners`` the label of each element (empty for a scalar)."""

    name: str
    value_reference: int
    elements: tuple[int, ...]
    corners: tuple[str, ...] = ()

    @property
    def is_array(self):
        return bool(self.corners)

    def element_names(self):
        """The FMI 2.0 (scalar) names of the elements, in order."""
        if not self.corners:
            return (self.name,)
        return tuple(f"{self.name}_{c}" for c in self.corners)


def _signature(var, unit):
    return (type(var).__name__, var.causality.name, var.variability.name, unit)


def _run_at(order, position, slave, units):
    """The array and its labels of a complete run of elements starting at ``position`` of
    ``order`` (the slave's value references in order), as the interface table gives them
    (``Variable.element``); else None."""
    elements = getattr(slave, "_elements", ())
    vr = order[position]
    first = elements[vr] if vr < len(elements) else None
    if first is None or first.index != 0 or position + len(first.labels) > len(order):
        return None
    run = order[position:position + len(first.labels)]
    signature = _signature(slave.vars[vr], units.get(vr))
    if all(r < len(elements) and elements[r] is not None
           and (elements[r].array, elements[r].labels, elements[r].index) == (first.array, first.labels, i)
           and slave.vars[r].name == f"{first.array}_{first.labels[i]}"
           and _signature(slave.vars[r], units.get(r)) == signature
           for i, r in enumerate(run)):
        return first.array, first.labels
    return None


def fmi3_variables(slave):
    """The FMI 3.0 variables of ``slave`` (a ``PneumarollSlave``), in value-reference order,
    without ``time`` (see :func:`time_reference`)."""
    order = sorted(slave.vars)
    units = {vr: slave._meta[vr][0] for vr in order} if getattr(slave, "_meta", None) else {}
    taken = {var.name for var in slave.vars.values()}
    table, position = [], 0
    while position < len(order):
        vr = order[position]
        var = slave.vars[vr]
        run = None
        if var.causality.name in ("input", "output"):
            run = _run_at(order, position, slave, units)
        if run is not None and run[0] in taken:  # the stem names another variable: scalars
            run = None
        if run is None:
            table.append(Fmi3Variable(var.name, vr, (vr,)))
            position += 1
            continue
        stem, corners = run
        elements = tuple(order[position:position + len(corners)])
        table.append(Fmi3Variable(stem, vr, elements, corners))
        position += len(corners)
    return table


def time_reference(slave):
    """The value reference of the FMI 3 ``time`` variable: the first after the slave's."""
    return max(slave.vars, default=-1) + 1
