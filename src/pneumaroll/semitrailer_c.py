"""The semitrailer's numbers as C, generated from :mod:`pneumaroll.semitrailer` by tracing.

A native semitrailer FMU needs, for the parameters a host sets, what
:class:`~pneumaroll.semitrailer.SemitrailerModel` computes: its matrices, its output matrix,
the gaps of its six unilateral elements (the four tires, the two sides of the fifth wheel's
lash) and what each one's disengagement changes.  This module runs that Python code once on
traced parameters and lays the numbers out as every contact model does
(:mod:`pneumaroll.contact_c`), with the checks of
:class:`~pneumaroll.semitrailer_parameters.SemitrailerParams` as the guards; the static
airspring load, which the model derives from the parameters, follows the tables (the FMU's
forces are absolute, its runtime takes ``F - F0``).
"""
from __future__ import annotations

from . import contact_c, contact_model, parameters, semitrailer, semitrailer_parameters
from . import truck, yaw_parameters
from .semitrailer_parameters import SemitrailerParams
from .traced_parameters import traced_parameter_set
from .tracing import Trace, tracing

MODULES = (semitrailer, semitrailer_parameters, yaw_parameters, contact_model, truck, parameters)
"""The modules whose ``math`` and ``np`` run traced while the semitrailer is traced."""


def trace_semitrailer(params=None):
    """Trace the semitrailer for ``params`` (default: the shipped set); its numbers end with
    the static airspring load ``F0``."""
    params = params if params is not None else SemitrailerParams()
    trace = Trace()
    with tracing(*MODULES):
        p = traced_parameter_set(trace, params, "semitrailer", trace_booleans=True)
        p._check_consistency()
        tables = contact_c.contact_tables(semitrailer.SemitrailerModel(p), trace)
        tables.values.append(p.airspring_load)
    return tables


def c_source(params=None, prefix="semitrailer"):
    """The C of the semitrailer's numbers (:func:`pneumaroll.contact_c.c_source`:
    ``int semitrailer_numbers(const double *P, double *out)``, 0 or the 1-based guard that
    refuses ``P``, ``semitrailer_guard_text`` says why; ``prefix`` names them) and the load
    transfer ratio law (the tractor's)."""
    from .kernel_c import law_c_function
    source = contact_c.c_source([trace_semitrailer(params)],
                                contact_c.boolean_parameters(SemitrailerParams), prefix,
                                "pneumaroll.semitrailer")
    return source + law_c_function(truck.LOAD_TRANSFER_LAW) + "\n"
