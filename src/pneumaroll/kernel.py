"""Generated kernels of a network plan: ``rates``, the RK4 sub-step and the airspring outputs.

Why: an interpreted evaluation walks tables, unpacks them, looks up attributes and stores
every intermediate in lists; at a few dozen floats per evaluation that bookkeeping, not the
arithmetic, was most of the pneumatic FMU's step.  The structure of a network is data fixed
before any parameter is known (:class:`~pneumaroll.plan.NetworkPlan`), so its loops can be
unrolled once per plan, and one compiled module serves every parameter set of a plan at the
speed of literals.

The pieces: :mod:`.kernel_source` writes a plan's readable source; :mod:`.kernel_modules`
writes it to files (an FMU carries its layout's, with bytecode) and finds them again; this
module turns a plan into running kernels bound to parameter values: the written module when
there is one, else the source compiled on first use, at most :data:`CACHE_SIZE` plans per
process.  ``pneumaroll kernel oe`` prints a layout's source; ``tests/test_kernel.py`` checks
the kernels against a slow, independent reference (a bracketed root per junction, the
component classes' flows).  numpy is not used: on vectors of four to eight floats plain float
arithmetic is faster.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass

from .kernel_modules import (GENERATED_PACKAGE, add_module_folder, kernel_namespace, module_name,
                             module_text, shipped_module, shipped_plans, write_modules)
from .kernel_constants import constant_names
from .kernel_source import LAWS, kernel_source, law_namespace

__all__ = ["CACHE_SIZE", "GENERATED_PACKAGE", "Kernels", "LAWS", "add_module_folder",
           "build_kernels", "constant_names", "kernel_factory", "kernel_source", "law_namespace",
           "module_name", "module_text", "shipped_plans", "write_modules"]

CACHE_SIZE = 32
"""Plans whose compiled kernels one process keeps (each is a few hundred kB of code)."""


@functools.lru_cache(maxsize=CACHE_SIZE)
def kernel_factory(plan):
    """The ``make`` function of ``plan``'s kernel module: the module written at build time
    when this package carries one for the plan, else the source generated and compiled now
    (kept for the :data:`CACHE_SIZE` most recent plans)."""
    shipped = shipped_module(plan)
    if shipped is not None:
        return shipped.make
    code = compile(kernel_source(plan), f"<pneumaroll kernel {plan.layout}>", "exec")
    namespace = kernel_namespace()
    exec(code, namespace)
    return namespace["make"]


@dataclass(frozen=True)
class Kernels:
    """The generated functions of one network.

    ``rates(y, x, dy, arrivals=None, guess=None)`` writes ``dy/dt`` and fills the work lists;
    ``substep(y, x0, v, acc, off, h, arrivals, pj, dpj)`` is one RK4 sub-step (updating the junction
    guesses ``pj``, ``dpj`` in place) and returns ``(new_y, departures)``; ``forces(y, x, v=None)``
    the four airspring forces (the end stops' damping at the compression rates ``v``; None: at
    rest) and ``airsprings(y, x, v=None)`` those forces followed by the four pressures.
    """

    rates: object
    substep: object
    forces: object
    airsprings: object


def build_kernels(plan, constants, work, cap_valve_flows, springs):
    """The kernels of ``plan`` bound to parameter values and work lists.

    Parameters
    ----------
    plan : NetworkPlan
    constants : mapping
        Parameter values by the names of :func:`constant_names`.
    work : Workspace-like
        The lists an evaluation fills: ``p, pj, hq, sup, exh, s_in, s_out, sensed, dep``.
    cap_valve_flows : callable
        ``cap_valve_flows(i, pressures)``: supply and exhaust of a valve on a capacitive node.
    springs : sequence of Airspring
        For the pressure of compliant springs.
    """
    make = kernel_factory(plan)
    return Kernels(*make(constants, work.p, work.pj, work.hq, work.sup, work.exh, work.s_in,
                         work.s_out, work.sensed, work.dep, cap_valve_flows, springs))
