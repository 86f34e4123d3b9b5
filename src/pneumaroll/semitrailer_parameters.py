"""The semitrailer's roll-plane parameter set (docs/model.md section 11).

One table, in :mod:`pneumaroll.parameters`' style.  The semitrailer's mass and its
lengthwise geometry (``trailer_mass``, ``kingpin_to_cg``, ``kingpin_to_axles``,
``trailer_axle_spread``) are the yaw plane's rows (:mod:`pneumaroll.yaw_parameters`), taken
from its table, so that both planes describe the same semitrailer.  No source gives a
semitrailer for the paper's tractor: every other value is **assumed**, each with its reason.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from . import constants
from .parameters import ParameterError, ParameterSet, TruckParams, borrowed_fields, parameter
from .yaw_parameters import _YawPlaneOwn, check_trailer_geometry

SHARED_FIELDS = ("trailer_mass", "kingpin_to_cg", "kingpin_to_axles", "trailer_axle_spread")
"""The yaw plane's semitrailer rows the roll plane reads, with their defaults and descriptions."""

_TRUCK = TruckParams()


@dataclass(frozen=True)
class _SemitrailerOwn(ParameterSet):
    """The roll plane's own parameters (the mass and lengths are added from the yaw plane's)."""

    PREFIX = "semitrailer."

    m_u: float = parameter(340.0, "kg", "Unsprung mass per corner of each trailer axle: half an axle with its hubs, brakes and dual wheels (assumed: a 680 kg trailer axle)", assumed=True, plausible=(20.0, 3000.0, "kg", "a wheel end to a heavy axle's half"))
    h_cg: float = parameter(2.0, "m", "Height of the sprung mass's CG above the ground (assumed: a van loaded to 22.7 t with freight of uniform density; UMTRI's rollover studies put loaded van semitrailers' CGs near 2 m)", assumed=True, plausible=(0.8, 3.5, "m", "an empty flatbed to a high-cube van or a tanker"))
    roll_inertia: float = parameter(22200.0, "kg.m2", "Roll inertia of the sprung mass about its own CG (assumed: a uniformly loaded box 2.6 m wide and 2.4 m high, m (W^2 + H^2) / 12)", assumed=True, plausible=(1000.0, 500000.0, "kg.m2", "about m (0.3-2 m)^2"))
    pitch_inertia: float = parameter(4.73e5, "kg.m2", "Pitch inertia of the sprung mass about its CG (assumed: the same box 16.15 m long, m (L^2 + H^2) / 12)", assumed=True, plausible=(1.0e4, 5.0e6, "kg.m2", "trailers of 5-20 m"))
    h_fifth_wheel: float = parameter(1.22, "m", "Height of the fifth wheel's plate (the kingpin's coupling point) above the ground (assumed 48 in, a common fifth-wheel height)", assumed=True, plausible=(0.8, 1.6, "m", "fifth-wheel heights"))
    h_rc: float = parameter(0.6, "m", "Roll-centre height of the trailer's tandem suspension above the ground (assumed: near the axles' height, as a trailing-arm air suspension's)", check="nonnegative", assumed=True, plausible=(0.0, 1.5, "m", "roll centres up to 1.5 m"))
    h_unsprung: float = parameter(0.5, "m", "Height of the trailer axles' centre (the wheel centre) above the ground (assumed: 22.5 in wheels, as the tractor's rollover-threshold value)", check="nonnegative", assumed=True, plausible=(0.0, 1.5, "m", "wheel centres up to 1.5 m"))
    track: float = parameter(1.83, "m", "Track of each trailer axle, between the centres of its dual tires (assumed 72 in)", plausible=(1.0, 2.6, "m", "vehicle tracks (road vehicles are at most 2.6 m wide)"))
    spring_track: float = parameter(1.0, "m", "Lateral spacing of each axle's two airsprings (assumed: trailer airsprings sit under the frame rails, about 1 m apart)", plausible=(0.3, 2.6, "m", "within the vehicle's width"))
    k_aux_roll: float = parameter(4.0e5, "N.m/rad", "Auxiliary roll stiffness of each trailer axle, body to axle (assumed: a trailing-arm air suspension's arm-to-axle joint and axle torsion; the value is a guess, the source that would give it was not found here)", check="nonnegative", assumed=True, plausible=(0.0, 1.0e8, "N.m/rad", "none to nearly rigid"))
    c: float = parameter(_TRUCK.c_r, "N.s/m", "Damper per corner (assumed: the tractor's drive-axle damper)", check="nonnegative", assumed=True, plausible=(0.0, 1.0e6, "N.s/m", "up to 5700 lbf.s/in"))
    k_t: float = parameter(_TRUCK.k_tr, "N/m", "Tire stiffness per corner, its dual pair (assumed: the tractor's drive-axle duals)", assumed=True, plausible=(1.0e5, 1.0e9, "N/m", "truck tires to nearly rigid"))
    k_fifth_wheel: float = parameter(2.0e7, "N/m", "Vertical stiffness of the fifth wheel between the kingpin and the tractor's frame (assumed: nearly rigid, the plate's mounts and the frame)", assumed=True, plausible=(1.0e5, 1.0e9, "N/m", "soft mounts to rigid"))
    c_fifth_wheel: float = parameter(5.0e4, "N.s/m", "Vertical damping of the fifth wheel (assumed)", check="nonnegative", assumed=True, plausible=(0.0, 1.0e7, "N.s/m", "none to heavy"))
    k_roll_fifth_wheel: float = parameter(1.0e7, "N.m/rad", "Roll stiffness of the fifth wheel once its lash is taken up (assumed: the plate's rocker and the tractor frame's torsion near it; a fifth wheel couples the units' roll stiffly past a few degrees of lash)", check="nonnegative", assumed=True, plausible=(0.0, 1.0e9, "N.m/rad", "none to nearly rigid"))
    lash_fifth_wheel: float = parameter(0.035, "rad", "Roll lash of the fifth wheel, the whole free play between the units' roll (assumed 2 deg)", check="nonnegative", assumed=True, limits=(0.0, 0.5))


def _check(self):
    check_trailer_geometry(self)
    if self.sprung_mass <= 0.25 * self.trailer_mass:
        raise ParameterError(f"the unsprung masses (4 x m_u = {4 * self.m_u:g} kg) leave the "
                             f"semitrailer of {self.trailer_mass:g} kg too little sprung mass")
    if self.airspring_load <= 0.0:
        raise ParameterError("the kingpin would carry the whole sprung weight (airspring load "
                             f"{self.airspring_load:.0f} N): kingpin_to_cg too small")
    if not self.h_cg > self.roll_axis_height:
        raise ParameterError(f"h_cg ({self.h_cg} m) must lie above the roll axis at the CG "
                             f"({self.roll_axis_height:.3f} m)")


class _Derived:
    """The quantities the roll plane derives from its parameters."""

    @property
    def sprung_mass(self):
        """The sprung mass [kg]: the semitrailer less its four unsprung corners."""
        return self.trailer_mass - 4 * self.m_u

    @property
    def kingpin_load(self):
        """The static kingpin load [N], ``m_t g (l - d) / l`` (the yaw plane's kingpin share)."""
        return self.trailer_mass * constants.G * (1.0 - self.kingpin_to_cg / self.kingpin_to_axles)

    @property
    def airspring_load(self):
        """The static load of each airspring [N]: the sprung weight less the kingpin's share,
        over four (both axles of a side share their pressure, as every shipped layout does)."""
        return (self.sprung_mass * constants.G - self.kingpin_load) / 4

    @property
    def sprung_cg_behind_kingpin(self):
        """The sprung mass's CG behind the kingpin [m]: the whole trailer's CG with the
        unsprung masses, at the tandem's centre, taken out."""
        l = self.kingpin_to_axles
        return (self.trailer_mass * self.kingpin_to_cg - 4 * self.m_u * l) / self.sprung_mass

    @property
    def roll_axis_height(self):
        """The roll axis's height at the sprung CG [m]: the line from the fifth wheel to the
        tandem's roll centre."""
        x = self.sprung_cg_behind_kingpin / self.kingpin_to_axles
        return self.h_fifth_wheel + (self.h_rc - self.h_fifth_wheel) * x

    @property
    def r_phi(self):
        """The sprung CG's height above the roll axis [m]."""
        return self.h_cg - self.roll_axis_height


SemitrailerParams = dataclasses.make_dataclass(
    "SemitrailerParams", borrowed_fields(_YawPlaneOwn, SHARED_FIELDS), bases=(_Derived, _SemitrailerOwn), frozen=True,
    namespace={"_check_consistency": _check,
               "__doc__": "Parameters of the semitrailer's roll plane (docs/model.md section "
                          "11)."})
SemitrailerParams.__module__ = __name__
