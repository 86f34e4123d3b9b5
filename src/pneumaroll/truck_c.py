"""The truck's numbers as C, generated from :mod:`pneumaroll.truck` by tracing.

A native truck FMU needs, for the parameters a host sets, what :class:`~pneumaroll.truck.
TruckModel` computes: the ground-contact matrices ``A``, ``B``, the output matrix over
``w = [s, u, 1]`` and, per wheel, what its lift-off changes (:func:`~pneumaroll.truck.
mode_matrices`, :func:`~pneumaroll.truck.mode_output_matrix`).  This module runs that Python
code once on traced parameters (:mod:`pneumaroll.tracing`) and writes the C that computes the
same numbers (:mod:`pneumaroll.contact_c`, the layout every contact model shares), with the
parameter checks of :class:`~pneumaroll.parameters.TruckParams` as its guards; nothing of the
truck is written in C by hand.

The boolean parameters choose between formulas (``body_fixed``, ``roll_inertia_about_cg``):
each combination is traced on its own (a *variant*), and the C picks the variant the
parameters name, so every value a host may set has its generated path.

The layout of the numbers: :mod:`pneumaroll.contact_c` (``A``, ``B``, ``C``, then each
wheel's *assignments*: ``(which, row, col)`` positions that take the wheel's value while it is
airborne).
"""
from __future__ import annotations

from . import contact_c, contact_model
from . import parameters as parameters_module
from . import truck as truck_module
from .contact_c import WHICH, ContactTrace  # noqa: F401  (the layout's names, as before)
from .contact_c import c_strings as _c_strings  # noqa: F401  (yaw_c's guards, as the truck's)
from .parameters import TruckParams
from .traced_parameters import traced_parameter_set
from .tracing import Trace, tracing

TruckTrace = ContactTrace


def boolean_parameters():
    """The truck's boolean parameters, in table order: each combination is a variant."""
    return contact_c.boolean_parameters(TruckParams)


def trace_truck(params=None, booleans=None):
    """Trace the truck for ``params`` (default: the paper's) with the boolean parameters
    set to ``booleans`` (``{name: bool}``; default: the set's own)."""
    params = params if params is not None else TruckParams()
    if booleans:
        params = params.replace(**booleans)
    trace = Trace()
    with tracing(truck_module, contact_model, parameters_module):
        p = traced_parameter_set(trace, params, "truck", trace_booleans=True)
        p._check_consistency()
        model = truck_module.TruckModel(p)
        return contact_c.contact_tables(
            model, trace, {name: bool(getattr(params, name)) for name in boolean_parameters()})


def variants(params=None):
    """Every boolean combination traced, in the order of the C's variant index (the
    booleans as bits, the first parameter the lowest)."""
    names = boolean_parameters()
    return [trace_truck(params, {name: bool(bits >> k & 1) for k, name in enumerate(names)})
            for bits in range(2 ** len(names))]


def layout_sizes():
    """``(n, m, outputs)``: the state, input and linear output counts of the tables."""
    return truck_module.N_STATE, truck_module.N_INPUT, truck_module.N_LINEAR_OUTPUTS


def c_source(params=None, prefix="truck"):
    """The C of the truck's numbers (module docstring; :func:`pneumaroll.contact_c.c_source`:
    ``int truck_numbers(const double *P, double *out)``, 0 or the 1-based guard that refuses
    ``P``, ``truck_guard_text`` says why; ``prefix`` names them) and the load transfer ratio
    law."""
    from .kernel_c import law_c_function
    source = contact_c.c_source(variants(params), boolean_parameters(), prefix,
                                "pneumaroll.truck")
    return source + law_c_function(truck_module.LOAD_TRANSFER_LAW) + "\n"
