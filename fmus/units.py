"""FMI ``UnitDefinitions`` for the pneumaroll FMUs: SI units with the paper's display units.

This module is bundled into every FMU (under a hashed name, see :mod:`pneumaroll.fmus.build`)
together with :mod:`slave_support`; it needs nothing but the standard library and takes the
conversion factors from the bundled physics package's ``units`` module, so each factor is
defined once.

FMI 2.0 defines a display unit by ``value_display = factor * value_unit + offset``; the physics
table gives ``SI = display * f``, hence ``factor = 1 / f`` here.  A pressure shown in psi is
absolute-scale psi (factor only, no offset), like the SI value.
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
}


def display_units(phys_units, G):
    """Display units per SI unit: ``{si: [(name, factor, offset), ...]}`` in FMI's sense,
    ``display = factor * SI + offset``.

    Parameters
    ----------
    phys_units : module
        The bundled physics package's ``units`` module (factors PSI, INCH, LBF, DEG, ...).
    G : float
        Standard gravity [m/s2] (display of accelerations in g).
    """
    u = phys_units
    table = {si: [(name, si_per_display, 0.0)]
             for si, (name, si_per_display) in u.DISPLAY_UNITS.items()}
    pound = 0.45359237  # kg, exact by definition
    table.update({
        "m/s2": [("g", G, 0.0)],
        "1/m": [("1/in", 1.0 / u.INCH, 0.0)],
        "kg": [("lb", pound, 0.0)],
        "kg/s": [("lb/s", pound, 0.0)],
        "kg.m2": [("lbf.in.s2", u.LBF * u.INCH, 0.0)],
        "m3/Pa": [("in3/psi", u.IN3 / u.PSI, 0.0)],
        "N.m/rad": [("lbf.in/deg", u.LBF * u.INCH / u.DEG, 0.0)],
    })
    table = {si: [(name, 1.0 / f, 0.0) for name, f, _ in rows] for si, rows in table.items()}
    # Temperature is the one display unit with an offset: degF = 1.8 K - 459.67.
    table["K"] = [("degF", 1.8, -459.67)]
    return table


def unit_definitions(used, phys_units, G):
    """The ``UnitDefinitions`` element for the SI units in ``used`` (sorted for stable XML)."""
    shown = display_units(phys_units, G)
    root = Element("UnitDefinitions")
    for si in sorted(used):
        unit = SubElement(root, "Unit", name=si)
        SubElement(unit, "BaseUnit", {k: str(v) for k, v in BASE_EXPONENTS[si].items()})
        for name, factor, offset in shown.get(si, []):
            attrib = {"name": name, "factor": repr(factor)}
            if offset:
                attrib["offset"] = repr(offset)
            SubElement(unit, "DisplayUnit", attrib)
    return root


def default_display(si, phys_units, G):
    """The name of the paper's display unit for an SI unit, or None."""
    shown = display_units(phys_units, G).get(si)
    return shown[0][0] if shown else None
