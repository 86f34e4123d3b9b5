"""Physical constants of the model (docs/model.md section 2), SI units.

The paper mixes the molar and the specific form of the gas law; everything here uses the
specific gas constant of dry air.
"""
import math

R_AIR = 287.05
"""Specific gas constant of air [J/(kg K)]."""

GAMMA = 1.4
"""Ratio of specific heats of air, used for orifice flow [-]."""

T_REF = 293.15
"""Reference (initial) temperature of the air, 68 F [K]."""

P_ATM = 101325.0
"""Atmospheric pressure, absolute [Pa]."""

MU_AIR = 1.81e-5
"""Dynamic viscosity of air at T_REF [Pa s]."""

G = 9.80665
"""Standard gravity [m/s2]."""

SPEED_OF_SOUND = math.sqrt(GAMMA * R_AIR * T_REF)
"""Speed of sound at T_REF, 343.2 m/s; sets the hose transport delay L/c."""
