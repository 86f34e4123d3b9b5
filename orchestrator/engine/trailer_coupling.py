"""The semitrailer's roll plane and its tandem's pneumatics in a run of the combination
(docs/model.md 11.6), coupled one way: they take from the tractor and give it nothing.

The ``Semitrailer`` FMU takes its lateral acceleration from the yaw plane (a steered run) or
the scenario's ``a_y`` (a tilt table, where every roll plane stands on the platform), the
tractor's fifth-wheel motion and roll from the truck's outputs, and exchanges airspring
forces, compressions and rates with its own pneumatic FMU (a trailer layout) as the truck
does with the drive axles'.  Its kingpin load and fifth-wheel roll moment are recorded, not
fed back: the truck's sprung mass is the loaded tractor, which carries the kingpin share
statically already, and the moment would need truck inputs; so every result of the tractor is
the one of the run without the semitrailer's roll plane, bit for bit.

Stepped as an observer after the master's accepted step to ``t_{k+1}`` (and after the yaw
plane): over ``[t_k, t_{k+1}]`` the semitrailer is given the step means of the linear
extrapolation of the airspring forces and of the fifth wheel's height and the tractor's roll
from their values at ``t_k`` and ``t_{k-1}`` (the extrapolation of docs/model.md 11.4's
reference check), its ``a_y`` as the truck's is given; the pneumatics move the springs along
``x_k + v_k (t - t_k)``, as the master's do.

Once the semitrailer has rolled over (``|LTR| = 1``: every high-side wheel of its tandem off
the ground) it is no longer stepped; the first sample from then on records its state at the rollover,
the later ones NaN: past it the
small-angle roll plane diverges where the fifth wheel does not hold it, and the tractor's run
goes on as it would without it (its own rollover ends the run).
"""
from __future__ import annotations

import math

from pneumaroll.interface import TRAILER_CORNERS, TRAILER_NETWORK_CORNERS, semitrailer_interface
from pneumaroll.layout import CORNERS

from .coupling import real_outputs
from .extrapolation import force_step_mean_nonuniform, input_step_mean
from .fmu import FMUError
from .fmu3 import open_fmu

_TABLE = semitrailer_interface()
SPRING_OUTPUTS = ([f"x_{c}" for c in TRAILER_CORNERS] + [f"v_{c}" for c in TRAILER_CORNERS])
"""The semitrailer's airspring outputs, in the order of its pneumatics' inputs."""
PNEUMATIC_INPUTS = ([f"x_{TRAILER_NETWORK_CORNERS[c]}" for c in TRAILER_CORNERS]
                    + [f"v_{TRAILER_NETWORK_CORNERS[c]}" for c in TRAILER_CORNERS])
PNEUMATIC_FORCES = [f"F_{TRAILER_NETWORK_CORNERS[c]}" for c in TRAILER_CORNERS]
TRUCK_SOURCES = ("heave", "pitch", "roll")
"""The truck's outputs the fifth wheel's motion is computed from."""

CONNECTIONS = ([("yaw.a_y_trailer", "semitrailer.a_y")]
               + [(f"truck.{source}", f"semitrailer.{target}") for source in ("heave", "pitch")
                  for target in ("z_fifth_wheel", "v_fifth_wheel")]
               + [("truck.roll", "semitrailer.roll_tractor")]
               + [(f"semitrailer.{s}", f"trailer_pneumatics.{p}")
                  for s, p in zip(SPRING_OUTPUTS, PNEUMATIC_INPUTS)]
               + [(f"trailer_pneumatics.{p}", f"semitrailer.F_{c}")
                  for p, c in zip(PNEUMATIC_FORCES, TRAILER_CORNERS)])
"""The semitrailer's connections, source first (none goes back to the truck); the fifth
wheel's height and rate are computed from the truck's heave and pitch
(:func:`fifth_wheel_height`)."""


def fifth_wheel_height(heave, pitch, behind_cg):
    """The tractor's fifth-wheel plate height from its static position [m]: the body point
    ``behind_cg`` [m] behind the sprung CG on the centreline (pitch > 0 lowers the front, so
    it raises a point behind the CG: ``z + s theta``, the truck's compression law)."""
    return heave + behind_cg * pitch


class SemitrailerUnit:
    """The semitrailer's and its pneumatics' FMU instances in a run.

    Parameters
    ----------
    trailer_path, pneumatics_path : path
        The ``Semitrailer`` FMU and the pneumatic FMU of its trailer layout.
    trailer_start, pneumatic_start : dict
        Their start values (the semitrailer's parameters; ``p0_gauge`` carrying its static
        airspring load).
    airspring_load : float
        The static load of each airspring [N] (the semitrailer's ``F0``).
    fifth_wheel_behind_cg : float
        The fifth wheel behind the tractor's sprung CG [m].
    a_y : callable
        ``a_y(t)`` of the scenario (a tilt table's), or None: the yaw plane's ``a_y_trailer``,
        read from ``yaw`` at each exchange.
    yaw : YawPlaneUnit or None
    """

    def __init__(self, trailer_path, pneumatics_path, trailer_start, pneumatic_start,
                 airspring_load, fifth_wheel_behind_cg, a_y=None, yaw=None, debug_logging=False):
        self.trailer = open_fmu(trailer_path, "semitrailer", debug_logging=debug_logging)
        try:
            self.pneumatics = open_fmu(pneumatics_path, "trailer_pneumatics",
                                       debug_logging=debug_logging)
        except Exception:
            self.trailer.free()
            raise
        self._check(self.trailer, _TABLE.input_names + SPRING_OUTPUTS)
        self._check(self.pneumatics, PNEUMATIC_INPUTS + PNEUMATIC_FORCES)
        self.starts = (dict(trailer_start), dict(pneumatic_start))
        self.F0, self.behind_cg = float(airspring_load), float(fifth_wheel_behind_cg)
        self.signal, self.yaw = a_y, yaw
        self.trailer_out = real_outputs(self.trailer)
        self.pneumatic_out = real_outputs(self.pneumatics)
        self.names = ([f"semitrailer.{n}" for n in self.trailer_out]
                      + [f"trailer_pneumatics.{n}" for n in self.pneumatic_out]
                      + ["input.a_y_trailer"])
        self._F = [self.pneumatic_out.index(n) for n in PNEUMATIC_FORCES]
        self._ltr = self.trailer_out.index("ltr")
        self.rolled_over_at = None
        """The time the semitrailer rolled over (None: it did not)."""
        self.shown_rolled_over = False  # its state there recorded once

    def _check(self, instance, names):
        missing = [n for n in names if n not in instance.variables]
        if missing:
            self.free()
            raise FMUError(instance.name, "interface check", "invalid",
                           reason=f"{instance.path.name} has no variable {missing[0]!r}")

    def start(self, master, t0):
        """Set both FMUs up at ``t0`` (before the truck: the tractor at rest, its fifth wheel
        at its static position) and read the semitrailer at rest."""
        self.order = master.order
        tr, pn = self.trailer, self.pneumatics
        self._in = tr.port(_TABLE.input_names)
        self._out, self._pn_out = tr.port(self.trailer_out), pn.port(self.pneumatic_out)
        self._pn_in = pn.port(PNEUMATIC_INPUTS)
        self._xv_port = tr.port(SPRING_OUTPUTS)
        tr.setup(t0, master.stop_time, self.starts[0])
        pn.setup(t0, master.stop_time, self.starts[1])
        self.tick, self.position, self.t = master.grid()[0], 0, t0
        self.plate, self.plate_prev = [0.0, 0.0], None  # fifth-wheel height, tractor roll
        self.plate_rate = 0.0
        self.F, self.F_prev = [self.F0] * 4, None
        self.h_last = 0.0
        self.a_y_now = 0.0  # the yaw plane's at rest
        tr.set(self._in, self._inputs(t0, 0.0))  # at rest: F0, the plate at its static height
        tr.exit_initialization()
        pn.exit_initialization()
        self._read()
        for corner, F in zip(CORNERS, self.F):
            if abs(F - self.F0) > 1e-6 * self.F0:
                raise FMUError("trailer_pneumatics", "initialisation", "invalid",
                               reason=f"F_{corner} = {F:.6g} N at t = 0 but the semitrailer's "
                                      f"static airspring load is {self.F0:.6g} N")

    def _inputs(self, t, h):
        """The semitrailer's inputs over ``[t, t + h]`` (``h = 0``: the values at ``t``)."""
        if h:
            times = (t, t - self.h_last) if self.h_last else (t,)
            F = force_step_mean_nonuniform(times, (self.F, self.F_prev, None), h, 1)
            plate = force_step_mean_nonuniform(times, (self.plate, self.plate_prev, None), h, 1)
        else:
            F, plate = self.F, self.plate
        if self.signal is None:  # the yaw plane's at t, held over the step (as the truck's)
            a_y = self.a_y_now
        else:  # the platform's, as the truck is given it
            a_y = input_step_mean(self.signal, t, h, self.order) if h else self.signal(t)
        return list(F) + [a_y] + [0.0] * 4 + [plate[0], self.plate_rate, plate[1]]

    def _read(self):
        """The exchange at the current point: the springs' compressions and rates (state
        only) to the pneumatics, their forces and the point's other inputs to the semitrailer,
        whose outputs are then read (the kingpin's loads feed through from its inputs)."""
        xv = self.trailer.get(self._xv_port)
        self.pneumatics.set(self._pn_in, xv)
        self.y_pneu = self.pneumatics.get(self._pn_out)
        self.F_prev, self.F = self.F, [self.y_pneu[i] for i in self._F]
        self.trailer.set(self._in, self._inputs(self.t, 0.0))
        self.y = self.trailer.get(self._out)

    def observe(self, master, t):
        """After the master's step to ``t``: both FMUs step to ``t`` from the inputs of the
        last point, then exchange at ``t`` with the truck's (and yaw plane's) values there."""
        position = round(t / self.tick)
        h = (position - self.position) * self.tick
        self.position = position
        if self.rolled_over_at is not None:
            self.t = t
            return
        self.trailer.set(self._in, self._inputs(self.t, h))
        self.trailer.do_step(self.t, h)
        self.pneumatics.do_step(self.t, h)
        self.t, self.h_last = t, h
        heave, pitch, roll = master.system.truck.get(self._truck(master))
        plate = [fifth_wheel_height(heave, pitch, self.behind_cg), roll]
        self.plate_rate = (plate[0] - self.plate[0]) / h
        self.plate_prev, self.plate = self.plate, plate
        if self.signal is None:
            self.a_y_now = self.yaw.output("a_y_trailer")
        self._read()
        if abs(self.y[self._ltr]) >= 1.0:
            self.rolled_over_at = t

    def _truck(self, master):
        port = getattr(self, "_truck_port", None)
        if port is None:
            port = self._truck_port = master.system.truck.port(list(TRUCK_SOURCES))
        return port

    def sample(self):
        if self.signal is None:
            a_y = self.yaw.output("a_y_trailer") if self.yaw is not None else self.a_y_now
        else:
            a_y = self.signal(self.t)
        if self.rolled_over_at is not None and self.shown_rolled_over:
            return [math.nan] * (len(self.y) + len(self.y_pneu)) + [a_y]
        self.shown_rolled_over = self.rolled_over_at is not None
        return self.y + self.y_pneu + [a_y]

    def describe(self):
        return {"semitrailer": self.trailer.describe(),
                "trailer_pneumatics": self.pneumatics.describe()}

    def free(self):
        for instance in (getattr(self, "pneumatics", None), getattr(self, "trailer", None)):
            if instance is not None:
                instance.free()
        self.pneumatics = self.trailer = None
