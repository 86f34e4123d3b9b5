"""The pneumatic FMU of any layout (``pneumaroll build-fmus --layout FILE``).

A layout not built in gets a row like those of :data:`.build.FMUS`: its model name and the
name of its slave script carry a digest of the layout's content (so the GUID, made from the
model name and the source hash, follows the content too), and its slave carries the layout as
a plain document (``layout_document``, read by ``Layout.from_dict`` in the FMU).  The build
then runs as for the built-in layouts: kernels generated at build time, modelDescription from
the interface table, reproducible archive.
"""
from __future__ import annotations

import hashlib
import json
import logging
import re
from pathlib import Path

from .build import FMUS, build_fmu, build_note, fmu_file_name

log = logging.getLogger("pneumaroll.build")

BUILTIN_MODELS = {attributes["layout_name"]: name for name, (_, _, attributes) in FMUS.items()
                  if "layout_name" in attributes}
"""The model name of each built-in layout's FMU, by layout name."""


def layout_digest(layout):
    """First 10 hex digits of the SHA-256 of the layout's content (canonical JSON of
    ``Layout.to_dict``)."""
    text = json.dumps(layout.to_dict(), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:10]


def is_builtin(layout):
    """True when ``layout`` is one of the built-in layouts with an FMU, to the last field."""
    from pneumaroll.layout import LAYOUTS
    return layout.name in BUILTIN_MODELS and LAYOUTS.get(layout.name) == layout


def model_name(layout):
    """The FMU model name of ``layout``: the built-in one's, else
    ``PneumaticSuspension_<name>_<digest>`` (the name made an identifier)."""
    if is_builtin(layout):
        return BUILTIN_MODELS[layout.name]
    stem = re.sub(r"[^A-Za-z0-9_]", "_", layout.name)
    return f"PneumaticSuspension_{stem}_{layout_digest(layout)}"


def layout_row(layout):
    """The :data:`.build.FMUS` row of ``layout``'s FMU."""
    if is_builtin(layout):
        return FMUS[BUILTIN_MODELS[layout.name]]
    description = (f"Drive-axle air suspension, layout {layout.name!r}"
                   + (f": {layout.description}" if layout.description else ""))
    return (f"layout_{layout_digest(layout)}", "PneumaticSlave",
            {"layout_document": layout.to_dict(), "model_description": description})


def build_layout_fmu(layout, out_dir="build/fmus", h=None, fmi_version=2, runtime=None):
    """Build the pneumatic FMU of ``layout`` in ``fmi_version`` into ``out_dir/<model
    name>.fmu`` (``_fmi3.fmu``); returns its path.  The same layout and sources give the same
    bytes."""
    name = model_name(layout)
    log.info("building %s (%s) into %s", fmu_file_name(name, fmi_version),
             build_note(fmi_version, f"layout {layout.name!r}"), out_dir)
    extra = {"runtime": runtime} if runtime else {}
    return Path(build_fmu(name, out_dir, h, row=layout_row(layout), fmi_version=fmi_version,
                          **extra))


def layout_document_of(fmu_file):
    """The layout document a layout file's FMU carries (a native FMU's
    ``resources/pneumaroll_layout.json``, a Python-runtime FMU's slave script's
    ``layout_document``), or None for another FMU.  Read as data (JSON, ``ast.literal_eval``),
    never executed."""
    import ast
    import json
    import zipfile
    from .native_network import LAYOUT_DOCUMENT_FILE
    try:
        with zipfile.ZipFile(fmu_file) as archive:
            if f"resources/{LAYOUT_DOCUMENT_FILE}" in archive.namelist():
                document = json.loads(archive.read(f"resources/{LAYOUT_DOCUMENT_FILE}"))
                return document if isinstance(document, dict) else None
            scripts = [n for n in archive.namelist()
                       if n.startswith("resources/pneumaroll_slave_layout_") and n.endswith(".py")]
            if len(scripts) != 1:
                return None
            tree = ast.parse(archive.read(scripts[0]).decode())
    except (zipfile.BadZipFile, OSError, SyntaxError, UnicodeDecodeError, ValueError):
        return None
    for node in ast.walk(tree):
        if (isinstance(node, ast.Assign) and len(node.targets) == 1
                and getattr(node.targets[0], "id", None) == "layout_document"):
            try:
                return ast.literal_eval(node.value)
            except ValueError:
                return None
    return None
