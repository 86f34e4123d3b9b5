"""``pneumaroll vehicles``: the built-in vehicles, one line each (docs/cli.md, "Vehicle
files")."""
from __future__ import annotations

VEHICLE_COMMANDS = ("run", "compare")
"""The sub-commands that take ``--vehicle``; the others refuse it in one line."""


def register(sub):
    """Add the ``vehicles`` subcommand to the ``pneumaroll`` command line."""
    p = sub.add_parser("vehicles", help="list the built-in vehicles (for --vehicle)")
    p.set_defaults(func=cmd_vehicles)


def add_vehicle_option(p):
    p.add_argument("--vehicle", default=None, metavar="NAME|FILE",
                   help="the vehicle: tractor (default: the paper's, driven by the scenario's "
                        "a_y), tractor-semitrailer (steered: steady-circle, lane-change) or a "
                        "vehicle file (docs/cli.md, 'Vehicle files')")


def cmd_vehicles(args):
    from ..inputs.vehicles import builtin_names, describe, load_vehicle
    for name in builtin_names():
        print(describe(load_vehicle(name)))
    return 0
