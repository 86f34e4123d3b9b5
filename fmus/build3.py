"""The FMI 3.0 Co-Simulation FMUs: the same slaves, tables and kernels as the FMI 2.0 ones.

An FMI 3.0 FMU is built exactly as its FMI 2.0 sibling (:func:`.build.build_fmu`) from a row
of :data:`.build.FMUS` with two changes: its slave class says ``fmi_version = 3`` (so it
writes the FMI 3.0 modelDescription, :mod:`.model_description3`), and its slave script is named
``pneumaroll_slave_<kind>_fmi3_<hash>`` (a module name of its own: both versions of one model
can run in one process).  The binary installed is the FMI 3.0 one (``native/fmi3_cs.c``;
:func:`.native_build.install_native` picks it from the modelDescription's ``fmiVersion``).

The file is ``<model name>_fmi3.fmu`` beside ``<model name>.fmu``; the model name and
``modelIdentifier`` stay the same, so a master that maps names to models needs no change.
"""
from __future__ import annotations

import logging
from pathlib import Path

from .build import FMUS, build_fmu, source_files, source_hash

log = logging.getLogger("pneumaroll.build")

SUFFIX = "_fmi3"
"""What an FMI 3.0 FMU's file stem adds to its model name."""


def fmi3_row(row):
    """The :data:`.build.FMUS` row of the FMI 3.0 FMU of the model of ``row``."""
    kind, base, attributes = row
    return (f"{kind}{SUFFIX}", base, {**attributes, "fmi_version": 3})


def fmi3_file(name, out_dir="build/fmus"):
    """Where the FMI 3.0 FMU of model ``name`` is written in ``out_dir``."""
    return Path(out_dir) / f"{name}{SUFFIX}.fmu"


def build_fmu3(name, out_dir="build/fmus", h=None, resources=None, row=None, target=None):
    """Build the FMI 3.0 FMU of model ``name`` (one of :data:`.build.FMUS`, or any model with
    its ``row``) into ``out_dir/<name>_fmi3.fmu``; returns its path."""
    if row is None and name not in FMUS:
        raise ValueError(f"unknown FMU {name!r} (known: {', '.join(FMUS)})")
    return build_fmu(name, out_dir, h, resources, target=target or fmi3_file(name, out_dir),
                     row=fmi3_row(row or FMUS[name]))


def build_all3(out_dir="build/fmus"):
    """Build the FMI 3.0 FMU of every model of :data:`.build.FMUS`; ``{name: path}``."""
    h = source_hash()
    built = {}
    for number, name in enumerate(FMUS, 1):
        log.info("building %s%s.fmu (FMI 3.0; %d of %d) into %s", name, SUFFIX, number, len(FMUS),
                 out_dir)
        built[name] = build_fmu3(name, out_dir, h)
    return built


def build_layout_fmu3(layout, out_dir="build/fmus", h=None):
    """The FMI 3.0 FMU of a layout (:func:`.layout_fmu.build_layout_fmu`'s sibling)."""
    from .layout_fmu import layout_row, model_name
    name = model_name(layout)
    log.info("building %s%s.fmu (FMI 3.0; layout %r) into %s", name, SUFFIX, layout.name, out_dir)
    return build_fmu3(name, out_dir, h, row=layout_row(layout))


def is_stale3(out_dir="build/fmus"):
    """True when an FMI 3.0 FMU in ``out_dir`` is missing or older than any of its sources."""
    newest = max(p.stat().st_mtime for p in source_files())
    for name in FMUS:
        path = fmi3_file(name, out_dir)
        if not path.is_file() or path.stat().st_mtime < newest:
            return True
    return False
