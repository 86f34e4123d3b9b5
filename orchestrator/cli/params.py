"""``pneumaroll params``: every parameter of the truck, pneumatic and yaw-plane FMUs, from the
physics' parameter tables (the same tables that define the FMUs' parameters and check
``--set``)."""
from __future__ import annotations

import json

from pneumaroll.parameters import PneumaticParams
from pneumaroll.units import display_unit

from ..inputs.layout_names import LAYOUTS
from ..inputs.overrides import parameter_classes
from ..inputs.plausibility import range_text
from .argtypes import add_layout_option


def _display(value, unit):
    """``(value in the paper's display unit, that unit)``; SI where the unit has none."""
    shown = None if isinstance(value, bool) else display_unit(unit)
    if shown is None:
        return value, unit
    return shown.from_si(value), shown.name


def rows(layout=None):
    """One dict per parameter: ``name`` (dotted), ``si_unit``, ``display_unit``, ``default``
    (SI; per layout for the pneumatics when ``layout`` is None), ``default_display``,
    ``source`` (``"paper"`` or ``"assumed"``), ``description``, ``valid_range`` (SI), and the
    plausible range a given value is checked against (:func:`_plausible`)."""
    from ..inputs.layout_files import resolve_layout
    plumbing = {lay.name: lay for lay in map(resolve_layout, (layout,) if layout else LAYOUTS)}
    layouts = tuple(plumbing)
    out = []
    # The pneumatics with every listed layout's hose lengths (a hose's length is listed for
    # the layouts that have that hose).
    for prefix, cls in parameter_classes(plumbing[layouts[0]] if layout else None).items():
        ranges, plausible = cls.ranges(), cls.plausible_ranges()
        for name, default, unit, description, assumed in cls.table():
            if prefix == "pneumatics":
                sets = {lay: PneumaticParams.for_layout(plumbing[lay]) for lay in layouts}
                per_layout = {lay: getattr(p, name) for lay, p in sets.items() if hasattr(p, name)}
            else:
                per_layout = {lay: default for lay in layouts}
            values = list(per_layout.values())
            value = (values[0] if len(values) == len(layouts) and all(v == values[0] for v in values)
                     else per_layout)
            out.append(_row(prefix, name, value, unit, description, assumed, ranges, plausible))
    # The yaw plane's, set as yaw.<name> on a steered vehicle (the tractor's geometry is the
    # truck's rows).
    from ..inputs.vehicles import YAW_OVERRIDE_FIELDS
    from pneumaroll.yaw_parameters import YawPlaneParams
    ranges, plausible = YawPlaneParams.ranges(), YawPlaneParams.plausible_ranges()
    for name, default, unit, description, assumed in YawPlaneParams.table():
        if name in YAW_OVERRIDE_FIELDS:
            out.append(_row("yaw", name, default, unit, description, assumed, ranges, plausible))
    return out


def _row(prefix, name, value, unit, description, assumed, ranges, plausible):
    """One parameter's row (see :func:`rows`); ``value`` a default or ``{layout: default}``."""
    shown = ({k: _display(v, unit)[0] for k, v in value.items()}
             if isinstance(value, dict) else _display(value, unit)[0])
    return {"name": f"{prefix}.{name}", "si_unit": unit or "-",
            "display_unit": _display(1.0, unit)[1] or "-", "default": value,
            "default_display": shown, "source": "assumed" if assumed else "paper",
            "description": description, "valid_range": ranges[name],
            **_plausible(plausible.get(name), unit)}


def _plausible(plausible, unit):
    """``plausible_range`` (text in its own unit, ``"0-200 mm"``; ``"-"`` for none), its SI
    ends ``plausible_si`` and why it is plausible (``plausible_why``)."""
    if plausible is None:
        return {"plausible_range": "-", "plausible_si": None, "plausible_why": ""}
    return {"plausible_range": range_text(plausible, unit),
            "plausible_si": [plausible.low, plausible.high], "plausible_why": plausible.why}


def _text(value):
    if isinstance(value, dict):
        return " / ".join(f"{k} {_text(v)}" for k, v in value.items())
    if isinstance(value, bool):
        return "true" if value else "false"
    return f"{value:.6g}"


def render(table):
    """A plain-text table: one line per parameter and its description on the next."""
    lines = [f"{'parameter':32s} {'default (SI)':>26s} {'SI':>8s} {'display':>26s} {'unit':>9s} "
             f"{'source':8s} {'valid range':14s} plausible"]
    for r in table:
        lines.append(f"{r['name']:32s} {_text(r['default']):>26s} {r['si_unit']:>8s} "
                     f"{_text(r['default_display']):>26s} {r['display_unit']:>9s} "
                     f"{r['source']:8s} {r['valid_range']:14s} {r['plausible_range']}")
        why = f" (plausible: {r['plausible_why']})" if r["plausible_why"] else ""
        lines.append(f"    {r['description']}{why}")
    return "\n".join(lines)


def cmd_params(args):
    table = rows(args.layout)
    print(json.dumps(table, indent=1) if args.json else render(table))
    return 0


def register(sub):
    """Add the ``params`` subcommand to the CLI's subparsers."""
    p = sub.add_parser("params", help="list every parameter: units, defaults, source, valid and plausible range")
    add_layout_option(p, help="pneumatic defaults of this layout only")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=cmd_params)
