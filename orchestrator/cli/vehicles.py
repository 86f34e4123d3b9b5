"""``pneumaroll vehicles``: the built-in vehicles, one line each (docs/cli.md, "Vehicle
files")."""
from __future__ import annotations

VEHICLE_COMMANDS = ("run", "compare", "export-ssp", "sweep", "optimize", "sensitivity")
"""The sub-commands that take ``--vehicle``; the others refuse it in one line."""


def register(sub):
    """Add the ``vehicles`` subcommand to the ``pneumaroll`` command line."""
    p = sub.add_parser("vehicles", help="list the built-in vehicles (for --vehicle)")
    p.set_defaults(func=cmd_vehicles)


def add_vehicle_option(p):
    p.add_argument("--vehicle", default=None, metavar="NAME|FILE",
                   help="the vehicle: tractor (default: the paper's, driven by the scenario's "
                        "a_y), tractor-semitrailer (steered: steady-circle, lane-change, "
                        "ramp-steer, j-turn; or on tilt-table) or a vehicle file (docs/cli.md, "
                        "'Vehicle files')")


def vehicle_argument(value):
    """A ``--vehicle`` as the libraries take it: a name as given, a file as an absolute path
    (a study spec resolves its own ``vehicle`` beside itself, the command line's from here)."""
    from pathlib import Path
    return str(Path(value).absolute()) if value and value.endswith(".toml") else value


def cmd_vehicles(args):
    from ..inputs.vehicles import builtin_names, describe, load_vehicle
    for name in builtin_names():
        print(describe(load_vehicle(name)))
    return 0
