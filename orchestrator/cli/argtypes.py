"""Argument types and option groups shared by the ``pneumaroll`` sub-commands.

They live apart from the parser (:mod:`pneumaroll.orchestrator.cli`) so that a module
registering a sub-command needs nothing from the command line that registers it (no import
cycle).
"""
from __future__ import annotations

import argparse
import sys

from pneumaroll.errors import UserError

from ..inputs.layout_names import ALIAS, LAYOUTS


class CLIError(UserError):
    """A user-facing error: printed as one line, exit code 2."""


def positive(text):
    """A number > 0; argparse reports anything else as a usage error."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text!r}")
    return value


def number(text):
    """Any number, also nan or inf: the bound that applies checks it (one line naming it)."""
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None


def count(text):
    """A whole number >= 1 (a repeat or worker count); argparse reports anything else as a usage error."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {text!r}")
    return value


def add_fmi_version_option(p, help_text):
    """``--fmi-version 2|3``: which of the two FMU sets (default 2)."""
    p.add_argument("--fmi-version", type=int, choices=(2, 3), default=2, help=help_text)


def add_fmu_dir_option(p):
    """``--fmu-dir`` (every sub-command that runs or packages the built FMUs)."""
    p.add_argument("--fmu-dir", help="folder of the built FMUs (default: the per-user cache, "
                   "built on first use)")


def add_stop_time_option(p):
    """``--stop-time`` (the sub-commands that run one scenario)."""
    p.add_argument("--stop-time", type=positive, help="run length [s] (default: the scenario's)")


def progress_lines(quiet):
    """The function a command prints its progress lines with (to stderr); nothing when
    ``quiet``."""
    if quiet:
        return lambda *message: None
    return lambda message: print(message, file=sys.stderr, flush=True)


def add_quiet_option(p, progress="bar"):
    """``--quiet``: no progress output (a ``"bar"``, or ``"lines"`` where a command prints them)."""
    p.add_argument("--quiet", action="store_true", help=f"no progress {progress}")


def add_figure_options(p):
    """``--format``, ``--dpi`` and ``--no-plots`` (shared by run, compare and sweep)."""
    from ..report.figure_style import DEFAULT_DPI, FORMATS
    p.add_argument("--format", default="png", choices=FORMATS, help="figure file format (default png)")
    p.add_argument("--dpi", type=number, default=DEFAULT_DPI,
                   help=f"figure resolution in dots per inch (default {DEFAULT_DPI:g})")
    p.add_argument("--no-plots", action="store_true", help="write no figures")


def figure_options(args):
    """The :class:`~.figure_style.FigureOptions` the arguments ask for, or ``False``."""
    from ..report.figure_style import FigureOptions
    return False if args.no_plots else FigureOptions(args.format, args.dpi)


def add_layout_option(parser, required=False, help="pneumatic layout"):
    """``--layout`` on ``parser``, with ``--suspension`` as a hidden alias of the same
    destination (``args.layout``); giving both is a usage error."""
    group = parser.add_mutually_exclusive_group(required=required)
    # A built-in name or a layout file: checked when read (one line naming the problem).
    group.add_argument("--layout", metavar="|".join(LAYOUTS) + "|FILE",
                       help=f"{help}: {', '.join(LAYOUTS)} or a layout file (.toml) "
                            "(--suspension is a deprecated alias)")
    group.add_argument(f"--{ALIAS}", dest="layout", help=argparse.SUPPRESS)


def add_cluster_options(p):
    """``--scheduler`` and ``--workers`` (the sub-commands that run on Dask)."""
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="Dask scheduler address, e.g. tcp://10.0.0.5:8786 (default: a local cluster)")
    p.add_argument("--workers", type=count, help="worker processes of the local cluster (default: CPUs)")
