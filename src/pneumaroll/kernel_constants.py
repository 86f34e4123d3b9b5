"""The parameter values a plan's kernels read: one table of name, meaning and value.

The generated kernels receive their parameters as a mapping ``K`` (``make(K, ...)``,
:mod:`pneumaroll.kernel_source`) and read each as ``K_<name>``.  Each row of
:data:`KERNEL_CONSTANTS` is one such value per element of its kind (airspring, extra volume,
hose, valve) or one for the network: its name stem, what it means (with its unit) and how a
:class:`~pneumaroll.network.PneumaticNetwork` computes it.  :func:`constant_names` (what a
plan's kernels may read) and :func:`kernel_constants` (what a network hands them) are both
read from it, so the two cannot drift apart.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from .constants import R_AIR
from .plan import Source


@dataclass(frozen=True)
class KernelConstant:
    """One row: ``stem`` plus the element's index is the name (``spring_volume0``); ``per``
    the element kind (``"spring"``, ``"volume"``, ``"hose"``, ``"valve"``) or ``""`` for one
    value; ``value(network, index)``."""

    stem: str
    per: str
    meaning: str
    value: Callable


def _spring(attribute, scale=1.0):
    return lambda net, i: scale * getattr(net.springs[i], attribute)


def _hose(position):
    return lambda net, k: net.hose_coefficients[k][position]


def _valve(attribute):
    return lambda net, i: getattr(net.valve_models[i], attribute)


def _stop(position):
    return lambda net, _: net.stop_coefficients[position]


KERNEL_CONSTANTS = (
    KernelConstant("spring_volume", "spring", "airspring volume plus dead volume at design height [m3]",
                   lambda net, i: net.springs[i].V0 + net.springs[i].dead_volume),
    KernelConstant("spring_area", "spring", "airspring effective area at design height [m2]",
                   _spring("A0")),
    KernelConstant("half_area_gradient", "spring", "half the area gradient [1/m]",
                   _spring("k_area", 0.5)),
    KernelConstant("area_gradient", "spring", "area gradient [1/m]", _spring("k_area")),
    KernelConstant("p_ref", "spring", "reference pressure [Pa]", _spring("p0")),
    KernelConstant("rho_ref", "spring", "reference density", _spring("rho0")),
    KernelConstant("polytropic_n", "spring", "polytropic exponent", _spring("n")),
    KernelConstant("radial_compliance", "spring", "radial compliance: volume change per unit "
                   "gauge pressure [m3/Pa]", _spring("radial_compliance")),
    KernelConstant("wall_conductance", "spring", "heat model: wall heat transfer coefficient "
                   "times wall area [W/K]", lambda net, i: net.wall_conductances[i]),
    KernelConstant("volume", "volume", "extra volume plus dead volume [m3] (at the airsprings' polytropic)",
                   lambda net, i: net.volumes[i - 4]),
    KernelConstant("hose_laminar", "hose", "laminar hose coefficient", _hose(0)),
    KernelConstant("hose_plateau_flow", "hose", "hose plateau flow [kg/s]", _hose(1)),
    KernelConstant("hose_turbulent", "hose", "turbulent hose coefficient", _hose(2)),
    KernelConstant("dead_band", "valve", "valve dead band [m]", _valve("dead_band")),
    KernelConstant("x_ramp", "valve", "valve ramp [m]", _valve("x_ramp")),
    KernelConstant("area_supply", "valve", "supply area [m2]", _valve("area_supply")),
    KernelConstant("area_exhaust", "valve", "exhaust area [m2]", _valve("area_exhaust")),
    KernelConstant("tau_valve", "valve", "valve spool lag [s]", lambda net, i: net.valve_lags[i]),
    KernelConstant("critical_ratio", "", "orifice critical ratio", lambda net, _: net.valve_model.b),
    KernelConstant("laminar_ratio", "", "orifice laminar ratio",
                   lambda net, _: net.valve_model.laminar_ratio),
    KernelConstant("orifice_constant", "", "orifice constant C / sqrt(T0)",
                   lambda net, _: net.orifice_k),
    KernelConstant("p_tank", "", "tank pressure [Pa]",
                   lambda net, _: net.source_pressure[Source.TANK]),
    KernelConstant("p_atm", "", "atmospheric pressure [Pa]",
                   lambda net, _: net.source_pressure[Source.ATMOSPHERE]),
    KernelConstant("T_ref", "", "heat model: reference and inflow air temperature T0 [K]",
                   lambda net, _: net.T0),
    KernelConstant("T_wall", "", "heat model: wall temperature [K]",
                   lambda net, _: net.params.T_wall),
    KernelConstant("gas_constant", "", "specific gas constant of air [J/(kg K)]",
                   lambda net, _: R_AIR),
    KernelConstant("stroke_jounce", "", "jounce stroke limit [m]", _stop(0)),
    KernelConstant("stroke_rebound", "", "rebound stroke limit [m]", _stop(1)),
    KernelConstant("bump_stop_progression", "", "bump-stop progression [N/m2]", _stop(2)),
    KernelConstant("rebound_limit_progression", "", "rebound-limit progression [N/m2]", _stop(3)),
    KernelConstant("bump_stop_damping_progression", "", "bump-stop damping progression [N s/m2]",
                   _stop(4)),
    KernelConstant("rebound_limit_damping_progression", "", "rebound-limit damping progression "
                   "[N s/m2]", _stop(5)),
)
"""Every value the kernels read, grouped by element kind in the order the mapping lists them."""


def _elements(plan):
    """The indices of each element kind of ``plan``."""
    return {"spring": range(4), "volume": range(4, plan.n_cap),
            "hose": [h.index for h in plan.hoses], "valve": [v.index for v in plan.valves],
            "": [None]}


def _rows(plan):
    """``(name, row, index)`` of every constant of ``plan``: element by element within each
    kind, the kinds in table order."""
    elements = _elements(plan)
    kinds = list(dict.fromkeys(row.per for row in KERNEL_CONSTANTS))
    for kind in kinds:
        rows = [row for row in KERNEL_CONSTANTS if row.per == kind]
        for index in elements[kind]:
            for row in rows:
                yield (row.stem if index is None else f"{row.stem}{index}"), row, index


def constant_names(plan):
    """Every parameter name a plan's kernels may read, with its meaning."""
    return {name: row.meaning for name, row, _ in _rows(plan)}


def kernel_constants(network):
    """The values ``network``'s kernels read, by name (:func:`constant_names`)."""
    return {name: row.value(network, index) for name, row, index in _rows(network.plan)}
