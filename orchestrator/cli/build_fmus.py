"""``pneumaroll build-fmus``: build the FMUs in FMI 2.0 and 3.0
(:func:`pneumaroll.fmus.builder.build.build_all`)."""
from __future__ import annotations

from pathlib import Path

from .argtypes import add_quiet_option

VERSIONS = {"2": (2,), "3": (3,), "all": (2, 3)}
"""The FMI versions each ``--fmi-version`` choice builds."""


def register(sub):
    """Add the ``build-fmus`` subcommand to the ``pneumaroll`` command line."""
    p = sub.add_parser("build-fmus", help="build the FMUs (truck, both pneumatic layouts, scenario player)")
    p.add_argument("--out", help="output folder (default: $PNEUMAROLL_FMU_DIR, else the per-user "
                   "cache that runs use)")
    p.add_argument("--layout", action="append", metavar="FILE",
                   help="build only the pneumatic FMU of this layout (a layout file or a "
                        "built-in name; repeatable)")
    p.add_argument("--fmi-version", choices=list(VERSIONS), default="2",
                   help="FMI 2.0 FMUs (2, default: <model>.fmu), FMI 3.0 FMUs (3: "
                        "<model>_fmi3.fmu) or both (all)")
    p.add_argument("--runtime", choices=["native", "native-all", "python"], default="native",
                   help="native (default): every FMU with a native model (the truck, the "
                        "pneumatics, the yaw plane, the scenario player, the semitrailer) in C "
                        "throughout, "
                        "needing nothing on the host (a layout file with a valve on a volume is "
                        "built with the Python runtime, said in one line: docs/native.md); "
                        "native-all: the same (its earlier name); "
                        "python: every FMU a pythonfmu slave (the reference)")
    add_quiet_option(p, "lines")
    p.set_defaults(func=cmd_build_fmus)


def cmd_build_fmus(args):
    from pneumaroll.fmus.builder.build import FMUS, build_all, fmu_file_name
    from pneumaroll.fmus.builder.layout_fmu import build_layout_fmu, model_name
    from ..inputs.fmu_files import default_fmu_dir, recorded_in_cache, show_build_progress
    if not args.quiet:
        show_build_progress()
    from ..records.outdir import check_output_file
    versions = VERSIONS[args.fmi_version]
    out = args.out or default_fmu_dir()
    layouts = []
    if args.layout:
        from ..inputs.layout_files import resolve_layout
        layouts = [resolve_layout(spec) for spec in args.layout]  # all checked before a build
    # Every FMU file it would replace is one pneumaroll built: refused before any build.
    for name in [model_name(layout) for layout in layouts] or list(FMUS):
        for version in versions:
            check_output_file(Path(out) / fmu_file_name(name, version), "build-fmus --out")
    if layouts:
        for layout in layouts:
            _say_if_python(layout, args.runtime)
            for version in versions:
                path = recorded_in_cache(build_layout_fmu(layout, out, fmi_version=version,
                                                          runtime=args.runtime))
                print(f"{model_name(layout)}{' (FMI 3.0)' if version == 3 else ''}: {path}")
        return 0
    for version in versions:
        for name, path in build_all(out, fmi_version=version, runtime=args.runtime).items():
            print(f"{name}{' (FMI 3.0)' if version == 3 else ''}: {recorded_in_cache(path)}")
    return 0


def _say_if_python(layout, runtime):
    """One line on stderr when a layout's FMU is built with the Python runtime though the
    runtime asked is native (its plan is one the native model does not carry)."""
    import sys
    from pneumaroll.fmus.builder.build import RUNTIMES
    from pneumaroll.fmus.builder.native_network import start_refusal
    if "pneumatics" not in RUNTIMES[runtime]:
        return
    why = start_refusal(layout)
    if why:
        print(f"build-fmus: layout {layout.name!r}: built with the Python runtime: {why}",
              file=sys.stderr)
