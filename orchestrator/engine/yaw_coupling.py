"""The yaw-plane FMU of a steered vehicle, stepped beside the truck and its pneumatics
(docs/model.md 10.6).

At each communication point ``t_k`` the yaw plane is given the scenario's speed, its steer
(or its path driver's) and the truck's tire loads at ``t_k``; its tractor lateral acceleration
at ``t_k`` is the truck's ``a_y`` over the step (held: a Jacobi exchange, as the truck and the
pneumatics).  The master takes the unit as one of its ``coupled_units`` (initialised before
the truck, recorded with it) and as an observer (stepped after every accepted step); without
one a run is as it always was, bit for bit.
"""
from __future__ import annotations

from pneumaroll.interface import yaw_plane_interface

from .coupling import YAW_PLANE_CONNECTIONS
from .fmu import FMUError
from .fmu3 import open_fmu

_TABLE = yaw_plane_interface()
TRACTOR_LOADS = [source.split(".", 1)[1] for source, _ in YAW_PLANE_CONNECTIONS
                 if source.startswith("truck.")]
"""The truck's outputs the yaw plane takes, by the same names as its inputs."""
A_Y_SOURCE = next(source.split(".", 1)[1] for source, target in YAW_PLANE_CONNECTIONS
                  if target == "truck.a_y")


class HeldInput:
    """The truck's ``a_y`` signal of a steered run: the value the yaw plane last gave, at any
    time (so a step mean or an extrapolation of it is that value, its derivatives zero)."""

    def __init__(self, value=0.0):
        self.value = float(value)

    def __call__(self, t):
        return self.value


class PathDriver:
    """A driver holding a path radius (ISO 14792's constant-radius method): the steer angle
    integrates the curvature error, ``d delta / dt = (L / tau) (1 / R - r / u)``, from the
    kinematic ``delta = L / R`` (``L``: the front axle to the drive tandem's centre; ``R < 0``
    a right turn), so the curvature follows its target with about the time constant ``tau``
    (assumed, :data:`~..inputs.scenarios.DRIVER_FIELDS`)."""

    def __init__(self, radius, time_constant, wheelbase):
        self.curvature = 1.0 / radius
        self.gain = wheelbase / time_constant
        self.steer = wheelbase / radius

    def advance(self, h, yaw_rate, speed):
        """The steer after ``h`` with the yaw rate and speed of the step's start."""
        self.steer += h * self.gain * (self.curvature - yaw_rate / speed)
        return self.steer


class YawPlaneUnit:
    """The yaw-plane FMU's instance in a run, its inputs from the scenario (speed, steer or
    driver) and the truck (tire loads), its ``a_y_tractor`` the truck's ``a_y``.

    Parameters
    ----------
    path : path
        The YawPlane FMU.
    scenario : Scenario
        A steered scenario (``steer`` or ``driver``, and ``speed``).
    start : dict
        The FMU's start values (:meth:`~..inputs.vehicles.Vehicle.yaw_start`).
    loads_at_rest : list of float
        Every tire load at rest, the FMU's input order [N]: the tractor's until the truck's
        first step, the trailer's throughout (it has no roll plane of its own yet).
    wheelbase : float
        The path driver's ``L`` [m].
    """

    def __init__(self, path, scenario, start, loads_at_rest, wheelbase, debug_logging=False):
        self.instance = open_fmu(path, "yaw", debug_logging=debug_logging)
        missing = [n for n in _TABLE.input_names + [A_Y_SOURCE, "yaw_rate_tractor"]
                   if n not in self.instance.variables]
        if missing:
            self.instance.free()
            raise FMUError("yaw", "interface check", "invalid",
                           reason=f"{path} has no variable {missing[0]!r}")
        self.scenario, self.start_values = scenario, dict(start)
        self.at_rest = list(loads_at_rest)
        self.trailer_loads = self.at_rest[len(TRACTOR_LOADS):]
        self.driver = (PathDriver(scenario.driver["radius"], scenario.driver["time_constant"],
                                  wheelbase) if scenario.driver else None)
        self.a_y = HeldInput()
        self.output_names = [v.name for v in self.instance.variables.values()
                             if v.causality == "output" and v.type == "Real"]
        self.names = ([f"yaw.{n}" for n in self.output_names] + ["input.steer", "input.speed"])
        self._a_y = self.output_names.index(A_Y_SOURCE)
        self._r = self.output_names.index("yaw_rate_tractor")

    def _steer(self, t, h):
        if self.driver is None:
            return self.scenario.steer(t)
        return self.driver.advance(h, self.y[self._r], self.speed) if h else self.driver.steer

    def _exchange(self, t, loads, h=0.0):
        """Give the FMU its inputs at ``t`` and read its outputs there."""
        self.steer = self._steer(t, h)
        self.speed = self.scenario.speed(t)
        self.instance.set(self._in, [self.steer, self.speed] + list(loads) + self.trailer_loads)
        self.y = self.instance.get(self._out)
        self.a_y.value = self.y[self._a_y]

    def start(self, master, t0):
        """Set up the FMU at ``t0``, before the truck (whose ``a_y`` at ``t0`` it gives: 0,
        the yaw plane starts at rest), with the tractor's loads at rest."""
        inst = self.instance
        self._in, self._out = inst.port(_TABLE.input_names), inst.port(self.output_names)
        self._loads = master.system.truck.port(TRACTOR_LOADS)
        inst.setup(t0, master.stop_time, self.start_values)
        inst.exit_initialization()
        self.t = t0
        # Steps as whole ticks of the master's grid (t_k - t_{k-1} in floating point differs
        # from the step by an ulp, and the FMU's cached transition is kept per step length).
        self.tick, self.position = master.grid()[0], 0
        self._exchange(t0, self.at_rest[:len(TRACTOR_LOADS)])

    def observe(self, master, t):
        """After the master's step to ``t``: the yaw plane's step to ``t`` from the inputs of
        the last point, then the exchange at ``t`` with the truck's new tire loads."""
        position = round(t / self.tick)
        h = (position - self.position) * self.tick
        self.position = position
        self.instance.do_step(self.t, h)
        self.t = t
        self._exchange(t, master.system.truck.get(self._loads), h)

    def output(self, name):
        """The FMU's output ``name`` at the last exchange."""
        return self.y[self.output_names.index(name)]

    def sample(self):
        return self.y + [self.steer, self.speed]

    def free(self):
        self.instance.free()
