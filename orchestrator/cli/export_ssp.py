"""``pneumaroll export-ssp``: one scenario and layout as an SSP 1.0 package
(:func:`~..ssp.export.export_ssp`)."""
from __future__ import annotations

from .argtypes import add_fmi_version_option, add_fmu_dir_option, add_layout_option, positive
from .run_options import parse_sets


def register(sub):
    """Add the ``export-ssp`` subcommand to the ``pneumaroll`` command line."""
    p = sub.add_parser("export-ssp", help="one scenario and layout as an SSP 1.0 package "
                                          "for other FMI tools")
    p.add_argument("scenario", help="built-in scenario name or scenario file (.toml)")
    add_layout_option(p, required=True)
    p.add_argument("--set", action="append", metavar="NAME=VALUE",
                   help="parameter override by dotted name, written into the package's "
                        "parameter set (repeatable)")
    p.add_argument("--step", type=positive, default=1e-3,
                   help="the package's fixed communication step [s] for generic masters, which "
                        "hold their inputs (default 0.001)")
    add_fmu_dir_option(p)
    add_fmi_version_option(p, "package the FMI 2.0 FMUs (2, default) or the FMI 3.0 ones (3; "
                              "the drive-axle signals then connect as arrays)")
    p.add_argument("--out", required=True, help="the .ssp file to write")
    from .vehicles import add_vehicle_option
    add_vehicle_option(p)
    p.set_defaults(func=cmd_export_ssp)


def cmd_export_ssp(args):
    from ..ssp.export import export_ssp
    out = export_ssp(args.scenario, args.layout, args.out, overrides=parse_sets(args.set),
                     fmu_dir=args.fmu_dir, step=args.step, fmi_version=args.fmi_version,
                     vehicle=args.vehicle)
    on = f" on the {args.vehicle} vehicle" if args.vehicle else ""
    print(f"{out}: {args.scenario} with the {args.layout} layout{on} as an SSP 1.0 package")
    return 0
