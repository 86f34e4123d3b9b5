"""Conversion factors between SI (used inside) and the paper's display units.

Multiply a value in the named unit by the factor to get SI; divide an SI value by it to display.
"""
import math

PSI = 6894.757293168361
"""One pound-force per square inch in Pa."""

INCH = 0.0254
"""One inch in m."""

LBF = 4.4482216152605
"""One pound-force in N."""

DEG = math.pi / 180.0
"""One degree in rad."""

IN2 = INCH**2
IN3 = INCH**3

DISPLAY_UNITS = {
    # SI unit -> (display unit name, factor such that SI = display * factor)
    "Pa": ("psi", PSI),
    "m": ("in", INCH),
    "m/s": ("in/s", INCH),
    "N": ("lbf", LBF),
    "rad": ("deg", DEG),
    "m2": ("in2", IN2),
    "m3": ("in3", IN3),
    "N/m": ("lbf/in", LBF / INCH),
    "N.s/m": ("lbf.s/in", LBF / INCH),
}
"""The paper's display unit for each SI unit used by the model."""
