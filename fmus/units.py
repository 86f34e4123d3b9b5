"""FMI ``UnitDefinitions`` for the pneumaroll FMUs: SI units with the paper's display units.

This module is bundled into every FMU (under a hashed name, see :mod:`pneumaroll.fmus.build`)
together with :mod:`slave_support`; it needs nothing but the standard library and takes the
display units from the bundled physics package's ``units`` module
(:data:`pneumaroll.units.DISPLAY_UNITS`), so each one is defined once.

FMI 2.0 defines a display unit by ``value_display = factor * value_unit + offset``; the physics
table gives the SI value of one display unit, hence ``factor = 1 / f`` here.  A pressure shown
in psi is absolute-scale psi (factor only, no offset), like the SI value.
"""
from __future__ import annotations

from xml.etree.ElementTree import Element, SubElement

# SI base-unit exponents (FMI BaseUnit attributes) of every unit the FMUs use.
BASE_EXPONENTS = {
    "1": {},
    "m": {"m": 1},
    "m/s": {"m": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "m2": {"m": 2},
    "m3": {"m": 3},
    "1/m": {"m": -1},
    "s": {"s": 1},
    "K": {"K": 1},
    "kg": {"kg": 1},
    "kg/s": {"kg": 1, "s": -1},
    "kg.m2": {"kg": 1, "m": 2},
    "N": {"kg": 1, "m": 1, "s": -2},
    "Pa": {"kg": 1, "m": -1, "s": -2},
    "m3/Pa": {"kg": -1, "m": 4, "s": 2},
    "N/m": {"kg": 1, "s": -2},
    "N.s/m": {"kg": 1, "s": -1},
    "N.m/rad": {"kg": 1, "m": 2, "s": -2, "rad": -1},
    "rad": {"rad": 1},
    "W/(m2.K)": {"kg": 1, "s": -3, "K": -1},
}


def unit_definitions(used, phys_units):
    """The ``UnitDefinitions`` element for the SI units in ``used`` (sorted for stable XML),
    each with every display unit of ``phys_units.DISPLAY_UNITS`` (the bundled physics
    package's ``units`` module)."""
    root = Element("UnitDefinitions")
    for si in sorted(used):
        unit = SubElement(root, "Unit", name=si)
        SubElement(unit, "BaseUnit", {k: str(v) for k, v in BASE_EXPONENTS[si].items()})
        for shown in phys_units.DISPLAY_UNITS.get(si, ()):
            # Rounded to 16 significant digits, which drops the reciprocal's last-bit noise
            # (1 / (1 / 1.8) is 1.7999999999999998) and keeps the factor to 1e-16.
            attrib = {"name": shown.name, "factor": repr(float(f"{1.0 / shown.factor:.16g}"))}
            if shown.offset:
                attrib["offset"] = repr(shown.offset)
            SubElement(unit, "DisplayUnit", attrib)
    return root
