"""The generated half of the native semitrailer FMU: ``model_generated.h`` for
``native/lti_model.c`` (:mod:`.native_contact`, over numbers generated from the Python
semitrailer by :mod:`pneumaroll.semitrailer_c`): the inputs' domain
(:attr:`pneumaroll.semitrailer.SemitrailerModel.INPUT_LIMITS`, refused as the Python stepper
refuses them), the load transfer ratios (each tandem axle's, the semitrailer's) and the static
airspring load, which the traced numbers end with.
"""
from __future__ import annotations

from pneumaroll import semitrailer, semitrailer_c
from pneumaroll.interface import semitrailer_interface

from . import native_contact


def _inputs():
    limits = semitrailer.SemitrailerModel.INPUT_LIMITS
    rows = []
    for name in semitrailer.INPUT_NAMES:
        kind = "dF" if name.startswith("F_") else "z_r" if name.startswith("z_r") else name
        rows.append((name, "F - F0" if kind == "dF" else kind, limits[kind]))
    return tuple(rows)


SEMITRAILER = native_contact.ContactFMU(
    label="semitrailer", inputs=_inputs(),
    parameters=lambda params: semitrailer_c.trace_semitrailer(params).trace.parameters,
    numbers_c=semitrailer_c.c_source, interface=semitrailer_interface,
    n_linear_outputs=semitrailer.N_LINEAR_OUTPUTS, tire_loads=semitrailer.TIRE_LOADS.start,
    sides=(((0,), (1,)), ((2,), (3,)), ((0, 2), (1, 3))),
    force_offset_c="numbers[GEN_NUMBERS - 1]",  # semitrailer_c: the numbers end with F0
    contact_modes="tires' and lash sides' 64")
"""What the semitrailer's header takes from :mod:`pneumaroll.semitrailer`."""


def header_source(description2, description3=None, params=None):
    """The semitrailer's ``model_generated.h`` (:func:`.native_contact.header_source`)."""
    return native_contact.header_source(SEMITRAILER, description2, description3, params)


def build_native(python_fmu2, target, python_fmu3=None, platforms=None, resources=None):
    """Write the native semitrailer FMU ``target`` (FMI 2.0, or FMI 3.0 when ``python_fmu3``
    is given) with the variables of the Python-runtime FMUs; returns its path."""
    return native_contact.build_native(SEMITRAILER, python_fmu2, target, python_fmu3,
                                       platforms, resources)
