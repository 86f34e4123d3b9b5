"""The ``pneumaroll`` command line (placeholder; filled by the orchestrator)."""
from __future__ import annotations

import argparse
import sys


def _cmd_build_fmus(args):
    from pneumaroll.fmus.build import build_all
    for name, path in build_all(args.out).items():
        print(f"{name}: {path}")
    return 0


def build_parser():
    parser = argparse.ArgumentParser(prog="pneumaroll")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("build-fmus", help="build the three FMUs")
    p.add_argument("--out", default="build/fmus", help="output folder (default build/fmus)")
    p.set_defaults(func=_cmd_build_fmus)
    return parser


def main(argv=None):
    args = build_parser().parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
