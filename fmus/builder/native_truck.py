"""The generated half of the native truck FMU: ``model_generated.h`` for ``native/lti_model.c``
(:mod:`.native_contact`, over numbers generated from the Python truck by
:mod:`pneumaroll.truck_c`): what the truck's header takes from :mod:`pneumaroll.truck`, the
inputs' domain (:attr:`pneumaroll.truck.TruckModel.INPUT_LIMITS`, refused as the Python
stepper refuses them) and its load transfer ratios (each axle's, the vehicle's).
"""
from __future__ import annotations

import dataclasses

from pneumaroll import truck, truck_c
from pneumaroll.interface import truck_interface
from pneumaroll.parameters import TruckParams

from . import native_contact
from .native_contact import GLUE, RUNTIME  # noqa: F401  (the truck's files, as before)
from .native_tables import HEADER_NAME  # noqa: F401


def _inputs():
    limits = truck.TruckModel.INPUT_LIMITS
    rows = []
    for name in truck.INPUT_NAMES:
        kind = "dF" if name.startswith("dF") else "z_r" if name.startswith("z_r") else "a_y"
        rows.append((name[1:] if kind == "dF" else name, "F - F0" if kind == "dF" else kind,
                     limits[kind]))
    return tuple(rows)


def _truck_fmu():
    names = [f.name for f in dataclasses.fields(TruckParams)]  # the traced parameters' order
    axles = tuple(((2 * k,), (2 * k + 1,)) for k in range(3))
    return native_contact.ContactFMU(
        label="truck", inputs=_inputs(),
        parameters=lambda params: truck_c.trace_truck(params).trace.parameters,
        numbers_c=truck_c.c_source, interface=truck_interface,
        n_linear_outputs=truck.N_LINEAR_OUTPUTS, tire_loads=truck.TIRE_LOADS.start,
        sides=axles + (((0, 2, 4), (1, 3, 5)),), force_offset_c=f"P[{names.index('F0')}]",
        contact_modes="six wheels' 64")


def max_derivative_order():
    """The highest input derivative the truck uses (the layer's derivatives[] stride)."""
    return native_contact.max_derivative_order(_truck_fmu())


def header_source(description2, description3=None, params=None):
    """The truck's ``model_generated.h`` (:func:`.native_contact.header_source`)."""
    return native_contact.header_source(_truck_fmu(), description2, description3, params)


def model_source(description2, description3=None, params=None):
    """The native truck's one model file (:func:`.native_tables.model_source`)."""
    from . import native_tables
    return native_tables.model_source(GLUE, header_source(description2, description3, params))


def build_native(python_fmu2, target, python_fmu3=None, platforms=None, resources=None):
    """Write the native truck FMU ``target`` (FMI 2.0, or FMI 3.0 when ``python_fmu3`` is
    given) with the variables of the Python-runtime FMUs; returns its path."""
    return native_contact.build_native(_truck_fmu(), python_fmu2, target, python_fmu3,
                                       platforms, resources)
