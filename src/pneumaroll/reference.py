"""Monolithic reference: truck (or semitrailer) and pneumatic network integrated as one ODE
with scipy.

This is the ground truth that co-simulation results are measured against: one state vector
``[truck (18), pneumatics (network.n_state)]``, tight tolerances and a stiff-capable implicit
method (Radau by default).  Hose transport delays make the system a delay equation, which
``solve_ivp`` cannot integrate; the reference therefore refuses ``transport_delay=True`` (the
fixed-step integrator of :mod:`pneumaroll.stepper` supports it).
"""
from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from .errors import UserError
from .kernel_c import compilable
from .kernel_native import kernel_choice, native_kernel
from .layout import Layout, get_layout
from .network import PneumaticNetwork, output_names, outputs
from .interface import SEMITRAILER_OUTPUTS, TRAILER_CORNERS
from .parameters import PneumaticParams, TruckParams
from .results import SimulationResult
from .semitrailer import SemitrailerModel
from .semitrailer import load_transfer_ratios as semitrailer_ratios
from .semitrailer_parameters import SemitrailerParams
from .signals import Constant
from .truck import (ALL_CORNERS, N_DOF, N_STATE, OUTPUT_NAMES, TruckModel, contact_correction,
                    truck_outputs)


class CoupledSystem:
    """The truck and one pneumatic network as a single ODE ``dY/dt = f(t, Y)``.

    Parameters
    ----------
    layout : Layout or str
    pneumatics : PneumaticParams, optional
        Defaults to the layout's defaults.
    truck : TruckParams, optional
        Its ``F0`` must equal the pneumatics' static force (checked).
    a_y : callable, optional
        Lateral acceleration ``a_y(t)`` [m/s2] (ISO: towards the turn centre).
    road : dict, optional
        Road height callables by corner name (``"fl"`` ... ``"rr"``) [m].
    kernel : {"c", "python"}, optional
        The network's derivatives compiled (default, see :mod:`pneumaroll.kernel_native`) or
        by the generated Python kernel; the same values.
    """

    def __init__(self, layout, pneumatics=None, truck=None, a_y=None, road=None, kernel=None):
        layout = get_layout(layout) if not isinstance(layout, Layout) else layout
        if pneumatics is None:
            pneumatics = PneumaticParams.for_layout(layout)
        if truck is None:
            truck = TruckParams(F0=pneumatics.F0)
        if abs(truck.F0 - pneumatics.F0) > 1e-9 * pneumatics.F0:
            raise ValueError(f"truck static airspring load F0 = {truck.F0!r} N does not match the "
                             f"pneumatics' (p0 - p_a) A0 = {pneumatics.F0!r} N")
        self._bind_network(layout, pneumatics, kernel)
        self.truck = TruckModel(truck)
        self.a_y = a_y or Constant(0.0)
        self.road = self._road(road, ALL_CORNERS)
        self.n_mech = N_STATE
        self.n_state = N_STATE + self.network.n_state
        self._A = self.truck.A
        self._B = self.truck.B
        self._T_drive = self.truck.T[2:6]
        self._F0 = truck.F0

    def _bind_network(self, layout, pneumatics, kernel):
        """The pneumatic network and its derivatives (compiled where the plan allows)."""
        self.network = PneumaticNetwork(layout, pneumatics)
        if self.network.delayed_hoses:
            delayed = [h.name for h in layout.hoses if h.delay not in (None, False)]
            why = (f"hose {delayed[0]!r} of layout {layout.name!r} has its own transport delay"
                   if delayed else "transport_delay=True")
            raise UserError(f"{why}, which makes the model a delay equation; the monolithic "
                            "reference does not support it (run a co-simulation: --algorithm "
                            "jacobi or gauss-seidel)")
        self._derivatives = self._python_derivatives
        if kernel_choice(kernel) == "c" and compilable(self.network.plan):
            native = native_kernel(self.network.plan, self.network.kernel_constants())
            self._derivatives = native.derivatives

    @staticmethod
    def _road(road, corners):
        road = road or {}
        unknown = set(road) - set(corners)
        if unknown:
            raise ValueError(f"unknown road corners {sorted(unknown)}; use {corners}")
        return [road.get(c, Constant(0.0)) for c in corners]

    def _python_derivatives(self, y, x):
        return self.network.derivatives(y, x)[0]

    def initial_state(self):
        return np.concatenate([self.truck.initial_state(), self.network.initial_state()])

    def inputs(self, t, forces):
        u = np.empty(11)
        u[0:4] = np.asarray(forces) - self._F0
        u[4] = self.a_y(t)
        u[5:] = [r(t) for r in self.road]
        return u

    def rhs(self, t, Y):
        s = Y[:N_STATE]
        yp = Y[N_STATE:].tolist()
        x = (self._T_drive @ s[:N_DOF]).tolist()
        v = (self._T_drive @ s[N_DOF:]).tolist()
        dyp = self._derivatives(yp, x)
        forces = self.network.forces(yp, x, v)
        u = self.inputs(t, forces)
        ds = self._A @ s + self._B @ u + contact_correction(self.truck, s, u[5:])
        return np.concatenate([ds, dyp])

    def signals(self, t, Y):
        """Truck and pneumatic output values at one instant, as ``{dotted_name: value}``."""
        s = Y[:N_STATE]
        yp = Y[N_STATE:].tolist()
        x = (self._T_drive @ s[:N_DOF]).tolist()
        rates = (self._T_drive @ s[N_DOF:]).tolist()
        z_r = [r(t) for r in self.road]
        out = {f"truck.{n}": v for n, v in zip(OUTPUT_NAMES, truck_outputs(self.truck, s, z_r))}
        out.update({f"pneumatics.{n}": v for n, v in zip(
            output_names(self.network), outputs(self.network, yp, x, v=rates))})
        out["input.a_y"] = self.a_y(t)
        return out

    def atol(self, scale=1e-9):
        """Absolute tolerances scaled per state kind: metres and radians, velocities, masses."""
        atol = np.full(self.n_state, scale)
        atol[self.n_mech // 2:self.n_mech] = scale * 10.0
        atol[self.n_mech:] = scale * self.network.springs[0].m0
        return atol


class SemitrailerSystem(CoupledSystem):
    """The semitrailer (docs/model.md 11) and its tandem's pneumatic network as one ODE, the
    fifth wheel held at its static position and the tractor upright (the unit alone).

    Parameters
    ----------
    layout : Layout or str
    pneumatics : PneumaticParams, optional
        Defaults to the layout's defaults with the semitrailer's static pressure ``F0 / A0``.
    semitrailer : SemitrailerParams, optional
    a_y, road, kernel
        As for :class:`CoupledSystem` (road corners ``t1l`` ... ``t2r``).
    """

    def __init__(self, layout, pneumatics=None, semitrailer=None, a_y=None, road=None,
                 kernel=None):
        layout = get_layout(layout) if not isinstance(layout, Layout) else layout
        semitrailer = semitrailer if semitrailer is not None else SemitrailerParams()
        F0 = semitrailer.airspring_load
        if pneumatics is None:
            pneumatics = PneumaticParams.for_layout(layout, p0_gauge=F0 / PneumaticParams().A0)
        if abs(F0 - pneumatics.F0) > 1e-9 * F0:
            raise ValueError(f"semitrailer static airspring load {F0!r} N does not match the "
                             f"pneumatics' (p0 - p_a) A0 = {pneumatics.F0!r} N")
        self._bind_network(layout, pneumatics, kernel)
        self.model = SemitrailerModel(semitrailer)
        self.a_y = a_y or Constant(0.0)
        self.road = self._road(road, TRAILER_CORNERS)
        self.n_mech = self.model.n_state
        self.n_state = self.n_mech + self.network.n_state
        self._T = self.model.T
        self._F0 = F0

    def initial_state(self):
        return np.concatenate([self.model.initial_state(), self.network.initial_state()])

    def inputs(self, t, forces):
        u = np.zeros(self.model.n_input)
        u[0:4] = np.asarray(forces) - self._F0
        u[4] = self.a_y(t)
        u[5:9] = [r(t) for r in self.road]
        return u

    def _split(self, Y):
        n, dof = self.n_mech, self.n_mech // 2
        s, yp = Y[:n], Y[n:].tolist()
        return s, yp, (self._T @ s[:dof]).tolist(), (self._T @ s[dof:]).tolist()

    def rhs(self, t, Y):
        s, yp, x, v = self._split(Y)
        u = self.inputs(t, self.network.forces(yp, x, v))
        ds = self.model.A @ s + self.model.B @ u + self.model.contact_correction(s, u)
        return np.concatenate([ds, self._derivatives(yp, x)])

    def signals(self, t, Y):
        s, yp, x, v = self._split(Y)
        u = self.inputs(t, self.network.forces(yp, x, v))
        w = np.concatenate([s, u, [1.0]])
        linear = (self.model.augmented_output_matrix() @ w).tolist()
        loads = [max(g, 0.0) for g in linear[11:15]]
        linear[11:15] = loads
        # The fifth wheel's moment of the mode the state is in (its lash's springs apart or not).
        off = tuple(g < 0.0 for g in self.model.gap_matrix() @ w)
        linear[16] = float(self.model.mode_output_matrix(off)[16] @ w)
        values = linear + semitrailer_ratios(loads)
        out = {f"semitrailer.{n}": val for n, val in zip(SEMITRAILER_OUTPUTS, values)}
        out.update({f"pneumatics.{n}": val for n, val in zip(
            output_names(self.network), outputs(self.network, yp, x, v=v))})
        out["input.a_y"] = self.a_y(t)
        return out


def simulate_reference(layout, pneumatics=None, truck=None, a_y=None, road=None, *,
                       stop_time=15.0, output_interval=0.01, method="Radau", rtol=1e-9,
                       atol_scale=1e-9, max_step=0.05, initial_state=None, kernel=None,
                       system=None):
    """Integrate the coupled model monolithically.

    Parameters
    ----------
    layout, pneumatics, truck, a_y, road
        As for :class:`CoupledSystem`.
    stop_time : float
        End of the run [s].
    output_interval : float
        Spacing of the recorded samples [s] (the grid ``k * output_interval``).
    method : str
        A ``solve_ivp`` method; an implicit one (``Radau``, ``BDF``, ``LSODA``) by default.
    rtol, atol_scale : float
        Relative tolerance; absolute tolerance per unit of each state's scale.
    max_step : float
        Largest step; keeps the integrator from stepping over short input events.
    kernel : {"c", "python"}, optional
        As for :class:`CoupledSystem`.
    system : CoupledSystem, optional
        The system to integrate instead of the truck's (:class:`SemitrailerSystem`); the
        arguments before ``stop_time`` are then unused.

    Returns
    -------
    SimulationResult
        ``success``/``message`` come from ``solve_ivp``; ``metadata["state"]`` holds the final
        state vector.
    """
    if system is None:
        system = CoupledSystem(layout, pneumatics, truck, a_y, road, kernel=kernel)
    n_out = int(round(stop_time / output_interval))
    t_eval = np.arange(n_out + 1) * output_interval
    t_eval[-1] = min(t_eval[-1], stop_time)
    Y0 = system.initial_state() if initial_state is None else np.asarray(initial_state, float)
    # The tank/vent bookkeeping states never feed back, so their Jacobian columns are zero and
    # scipy's finite-difference step factor grows until it overflows (harmlessly): silence it.
    with np.errstate(over="ignore"):
        sol = solve_ivp(system.rhs, (0.0, stop_time), Y0, method=method, t_eval=t_eval,
                        rtol=rtol, atol=system.atol(atol_scale), max_step=max_step)
    columns = {}
    for k in range(sol.y.shape[1]):
        for name, value in system.signals(sol.t[k], sol.y[:, k]).items():
            columns.setdefault(name, []).append(value)
    meta = {"algorithm": "monolithic", "method": method, "rtol": rtol,
            "layout": system.network.layout.name, "nfev": sol.nfev,
            "pneumatics": system.network.params.as_dict(),
            **({"truck": system.truck.params.as_dict()} if hasattr(system, "truck") else
               {"semitrailer": system.model.params.as_dict()}),
            "state": sol.y[:, -1].copy() if sol.y.size else Y0,
            "p_atm": system.network.params.p_atm}
    return SimulationResult.from_columns(sol.t, columns, success=sol.success,
                                         message=sol.message, metadata=meta)
