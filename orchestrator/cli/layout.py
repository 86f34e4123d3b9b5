"""``pneumaroll layout FILE [--out layout.svg]``: check a layout file, say what it holds, and
draw its plumbing (:mod:`..report.layout_drawing`)."""
from __future__ import annotations


def register(sub):
    p = sub.add_parser("layout", help="check a layout file and draw its plumbing")
    p.add_argument("layout", help="a layout file (.toml) or a built-in name (oe, balanced)")
    p.add_argument("--out", help="draw the schematic into this file (.png, .svg or .pdf)")
    from .argtypes import number
    p.add_argument("--dpi", type=number, default=200.0, help="resolution of a .png (default 200)")
    p.set_defaults(func=cmd_layout)


def cmd_layout(args):
    from pathlib import Path

    from pneumaroll.fmus.builder.layout_fmu import model_name
    from ..inputs.layout_files import resolve_layout
    from pneumaroll.errors import UserError

    from ..report.figure_style import check_dpi
    check_dpi(args.dpi, "--dpi")  # before the layout is read or anything drawn
    layout = resolve_layout(args.layout)
    if args.out and Path(args.out).suffix not in (".png", ".svg", ".pdf"):
        raise UserError(f"--out {args.out!r}: the drawing is a .png, .svg or .pdf file")
    kinds = [n.kind for n in layout.nodes]
    print(f"layout {layout.name!r}: {kinds.count('airspring')} airsprings, "
          f"{kinds.count('volume')} volumes, {kinds.count('junction')} tees, "
          f"{len(layout.hoses)} hoses, {len(layout.valves)} valves; FMU {model_name(layout)}")
    for valve in layout.valves:
        sensed = (valve.sensor if len(valve.sensors) == 1
                  else f"the mean of {' and '.join(valve.sensors)}")
        print(f"  valve {valve.name}: feeds {valve.port}, senses {sensed}")
    if args.out:
        from ..records.outdir import file_stamp, output_file
        from ..report.layout_drawing import draw_layout
        with output_file(args.out) as path:  # a new file, or a drawing pneumaroll made
            print(f"drawn: {draw_layout(layout, path, dpi=args.dpi, creator=file_stamp('layout'))}")
    return 0
