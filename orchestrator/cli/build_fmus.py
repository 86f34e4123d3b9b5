"""``pneumaroll build-fmus``: build the FMUs (:func:`pneumaroll.fmus.build.build_all`)."""
from __future__ import annotations

from .argtypes import add_quiet_option


def register(sub):
    """Add the ``build-fmus`` subcommand to the ``pneumaroll`` command line."""
    p = sub.add_parser("build-fmus", help="build the FMUs (truck, both pneumatic layouts, scenario player)")
    p.add_argument("--out", help="output folder (default: $PNEUMAROLL_FMU_DIR, else the per-user "
                   "cache that runs use)")
    p.add_argument("--layout", action="append", metavar="FILE",
                   help="build only the pneumatic FMU of this layout (a layout file or a "
                        "built-in name; repeatable)")
    add_quiet_option(p, "lines")
    p.set_defaults(func=cmd_build_fmus)


def cmd_build_fmus(args):
    from pneumaroll.fmus.build import build_all
    from ..inputs.fmu_files import default_fmu_dir, show_build_progress
    if not args.quiet:
        show_build_progress()
    if args.layout:
        from pneumaroll.fmus.layout_fmu import build_layout_fmu, model_name
        from ..inputs.layout_files import resolve_layout
        layouts = [resolve_layout(spec) for spec in args.layout]  # all checked before a build
        for layout in layouts:
            path = build_layout_fmu(layout, args.out or default_fmu_dir())
            print(f"{model_name(layout)}: {path}")
        return 0
    for name, path in build_all(args.out or default_fmu_dir()).items():
        print(f"{name}: {path}")
    return 0
