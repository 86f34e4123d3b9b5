"""The yaw plane's parameter set (docs/model.md section 10): the tractor's geometry and masses
as the truck has them, its yaw inertia, the tires' cornering law and the semitrailer.

One table, in :mod:`pneumaroll.parameters`' style: each field its SI unit, description, check,
plausible range and whether it is assumed.  The tractor's fields (``a``, ``b1``, ``b2``,
``m``, ``m_uf``, ``m_ur``) are :class:`~pneumaroll.parameters.TruckParams`' own rows, taken
from its table, so that the yaw plane and the roll plane describe the same tractor.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from . import constants
from .parameters import ParameterError, ParameterSet, TruckParams, borrowed_fields, parameter

TRACTOR_FIELDS = ("a", "b1", "b2", "m", "m_uf", "m_ur")
"""The truck's parameters the yaw plane reads, with the truck's defaults and descriptions."""

_TRUCK = TruckParams()
_UNSPRUNG_YAW = (2 * _TRUCK.m_uf * _TRUCK.a ** 2
                 + 2 * _TRUCK.m_ur * (_TRUCK.b1 ** 2 + _TRUCK.b2 ** 2))
TRACTOR_YAW_INERTIA = _TRUCK.I_p + _UNSPRUNG_YAW
"""The loaded tractor's yaw inertia about its CG [kg m2], assumed: the sprung mass's pitch
inertia (both are about a vertical or lateral axis through the CG and dominated by the mass's
spread along the length) plus each unsprung mass at its axle, ``m_u x^2``."""


@dataclass(frozen=True)
class _YawPlaneOwn(ParameterSet):
    """The yaw plane's own parameters (the tractor's geometry is added from the truck's)."""

    PREFIX = "yaw."

    tractor_yaw_inertia: float = parameter(TRACTOR_YAW_INERTIA, "kg.m2", "Yaw inertia of the loaded tractor (the truck's m with its unsprung masses) about its CG (assumed: the sprung mass's pitch inertia I_p plus each unsprung mass at its axle, m_u x^2)", assumed=True, plausible=(5000.0, 1000000.0, "kg.m2", "a tractor's mass at 0.6-6 m radius of gyration"))
    cornering_coefficient: float = parameter(9.0, "1/rad", "Cornering stiffness per unit vertical load of a truck tire at light load, C/Fz as Fz -> 0 (assumed 0.157 /deg: UMTRI's factbook (Fancher et al. 1986) reports 0.1-0.2 /deg for truck tires near rated load; the law C = k Fz (1 - Fz / (2 Fz_peak)) is its quadratic-in-load form)", assumed=True, plausible=(1.0, 30.0, "1/rad", "0.02-0.5 /deg, bias-ply to radial truck and car tires"))
    cornering_peak_load: float = parameter(45000.0, "N", "Vertical load per tire at which the cornering stiffness saturates (its maximum; held beyond) (assumed 10 kip, about 1.6 times an 11R22.5 tire's rated load, as the factbook's curves flatten there)", assumed=True, plausible=(5000.0, 200000.0, "N", "1-45 kip per tire"))
    friction: float = parameter(0.8, "1", "Tire-road friction coefficient: an axle's lateral force is at most friction x its load (assumed dry asphalt)", assumed=True, limits=(0.05, 2.0))
    relaxation_length: float = parameter(0.6, "m", "Lateral relaxation length of the tires: the force lags the slip by sigma / u (assumed; truck tires 0.5-1 m)", assumed=True, plausible=(0.01, 5.0, "m", "1 cm to 5 m"))
    tires_per_side_front: float = parameter(1.0, "1", "Tires on each side of the front axle (assumed singles)", assumed=True, limits=(1.0, 2.0))
    tires_per_side_drive: float = parameter(2.0, "1", "Tires on each side of each drive axle (assumed duals)", assumed=True, limits=(1.0, 2.0))
    tires_per_side_trailer: float = parameter(2.0, "1", "Tires on each side of each trailer axle (assumed duals)", assumed=True, limits=(1.0, 2.0))
    trailer: bool = parameter(True, "", "Tow the semitrailer (false: the tractor alone with the truck's loaded mass)", check="any")
    trailer_mass: float = parameter(22680.0, "kg", "Semitrailer mass with its payload (assumed 50 klb, a loaded 53 ft van)", assumed=True, plausible=(1000.0, 60000.0, "kg", "an empty trailer to a heavy loaded one"))
    trailer_yaw_inertia: float = parameter(5.06e5, "kg.m2", "Semitrailer yaw inertia about its CG (assumed: a uniformly loaded box 16.15 m long and 2.6 m wide, m (L^2 + W^2) / 12)", assumed=True, plausible=(1.0e4, 5.0e6, "kg.m2", "trailers of 5-20 m"))
    kingpin_to_cg: float = parameter(8.27, "m", "Kingpin to the semitrailer's CG (assumed: the kingpin then carries 7313 kg, the truck's loaded tractor less a 6x4 tractor's 8 t)", assumed=True, plausible=(0.5, 16.0, "m", "within a trailer's length"))
    kingpin_to_axles: float = parameter(12.2, "m", "Kingpin to the centre of the trailer's tandem (assumed 40 ft, a 53 ft van)", assumed=True, plausible=(2.0, 16.0, "m", "within a trailer's length"))
    trailer_axle_spread: float = parameter(1.245, "m", "Spread of the trailer's tandem, axle to axle (assumed 49 in)", check="nonnegative", assumed=True, plausible=(0.0, 3.0, "m", "tandem spreads up to 3 m"))
    fifth_wheel_offset: float = parameter(0.3, "m", "Fifth wheel (kingpin) ahead of the drive tandem's centre (assumed 12 in)", check="any", assumed=True, plausible=(-1.0, 1.5, "m", "fifth-wheel settings"))


def check_trailer_geometry(params):
    """Refuse a semitrailer whose CG is not between its kingpin and its axles, or whose tandem
    reaches ahead of the CG (the yaw plane's and the roll plane's one check)."""
    if not params.kingpin_to_cg < params.kingpin_to_axles:
        raise ParameterError(f"kingpin_to_cg ({params.kingpin_to_cg} m) must be less than "
                             f"kingpin_to_axles ({params.kingpin_to_axles} m): the trailer's "
                             "CG lies between its kingpin and its axles")
    if not params.trailer_axle_spread < 2 * (params.kingpin_to_axles - params.kingpin_to_cg):
        raise ParameterError("trailer_axle_spread puts a trailer axle ahead of the trailer's "
                             "CG")


def _check(self):
    if self.b2 <= self.b1:
        raise ParameterError(f"b2 ({self.b2}) must exceed b1 ({self.b1}): the rear drive axle "
                             "is behind the middle one")
    if self.trailer:
        check_trailer_geometry(self)
        own = self.tractor_mass_total - self.kingpin_mass
        if own <= 0.1 * self.tractor_mass_total:
            raise ParameterError(
                f"the kingpin carries {self.kingpin_mass:.0f} kg of the loaded tractor's "
                f"{self.tractor_mass_total:.0f} kg: the tractor itself would weigh "
                f"{own:.0f} kg (trailer_mass, kingpin_to_cg or kingpin_to_axles too large)")


class _Derived:
    """The quantities the yaw plane derives from its parameters."""

    @property
    def tractor_mass_total(self):
        """The loaded tractor's whole mass [kg]: the truck's sprung mass with its unsprung."""
        return self.m + 2 * self.m_uf + 4 * self.m_ur

    @property
    def kingpin_mass(self):
        """The trailer's share on the kingpin [kg], ``m_t (l - d) / l``; 0 without trailer."""
        if not self.trailer:
            return 0.0
        return self.trailer_mass * (1.0 - self.kingpin_to_cg / self.kingpin_to_axles)

    @property
    def trailer_axle_side_load(self):
        """The static load on each side of each trailer axle [N]."""
        return self.trailer_mass * constants.G * self.kingpin_to_cg / self.kingpin_to_axles / 4


YawPlaneParams = dataclasses.make_dataclass(
    "YawPlaneParams", borrowed_fields(TruckParams, TRACTOR_FIELDS), bases=(_Derived, _YawPlaneOwn), frozen=True,
    namespace={"_check_consistency": _check,
               "__doc__": "Parameters of the yaw plane of the tractor-semitrailer "
                          "(docs/model.md section 10)."})
YawPlaneParams.__module__ = __name__
