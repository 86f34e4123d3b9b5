"""``pneumaroll scenarios``: the built-in scenarios, one line each."""
from __future__ import annotations


def register(sub):
    """Add the ``scenarios`` subcommand to the ``pneumaroll`` command line."""
    p = sub.add_parser("scenarios", help="list the built-in scenarios")
    p.set_defaults(func=cmd_scenarios)


def cmd_scenarios(args):
    from ..inputs.scenarios import builtin_names, load
    for name in builtin_names():
        s = load(name)
        print(f"{name:16s} {s.kind:16s} {s.stop_time:5.1f} s  {s.description}")
    return 0
