"""FMI ``UnitDefinitions`` for the pneumaroll FMUs: SI units with the paper's display units.

This module is bundled into every FMU (under a hashed name, see
:mod:`pneumaroll.fmus.builder.build`) together with :mod:`slave_support`; it needs nothing but
the standard library and takes the base-unit exponents and display units from the bundled
physics package's ``units`` module (:data:`pneumaroll.units.UNITS`, the one unit table), so
each one is defined once.

FMI 2.0 defines a display unit by ``value_display = factor * value_unit + offset``; the physics
table gives the SI value of one display unit, hence ``factor = 1 / f`` here.  A pressure shown
in psi is absolute-scale psi (factor only, no offset), like the SI value.
"""
from __future__ import annotations

from xml.etree.ElementTree import Element, SubElement

def unit_definitions(used, phys_units):
    """The ``UnitDefinitions`` element for the SI units in ``used`` (sorted for stable XML),
    its base-unit exponents and every display unit of its row of ``phys_units.UNITS`` (the
    bundled physics package's ``units`` module)."""
    root = Element("UnitDefinitions")
    for si in sorted(used):
        unit = SubElement(root, "Unit", name=si)
        row = phys_units.UNIT_OF[si]
        SubElement(unit, "BaseUnit", {k: str(v) for k, v in row.base})
        for shown in row.display:
            # Rounded to 16 significant digits, which drops the reciprocal's last-bit noise
            # (1 / (1 / 1.8) is 1.7999999999999998) and keeps the factor to 1e-16.
            attrib = {"name": shown.name, "factor": repr(float(f"{1.0 / shown.factor:.16g}"))}
            if shown.offset:
                attrib["offset"] = repr(shown.offset)
            SubElement(unit, "DisplayUnit", attrib)
    return root
