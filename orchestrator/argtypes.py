"""Argument types and option groups shared by the ``pneumaroll`` sub-commands.

They live apart from :mod:`.cli` so that a module registering a sub-command needs nothing from
the command line that registers it (no import cycle).
"""
from __future__ import annotations

import argparse


def positive(text):
    """A number > 0; argparse reports anything else as a usage error."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text!r}")
    return value


def add_figure_options(p):
    """``--format``, ``--dpi`` and ``--no-plots`` (shared by run, compare and sweep)."""
    from .figure_style import DEFAULT_DPI, FORMATS
    p.add_argument("--format", default="png", choices=FORMATS, help="figure file format (default png)")
    p.add_argument("--dpi", type=positive, default=DEFAULT_DPI,
                   help=f"figure resolution in dots per inch (default {DEFAULT_DPI:g})")
    p.add_argument("--no-plots", action="store_true", help="write no figures")


def figure_options(args):
    """The :class:`~.figure_style.FigureOptions` the arguments ask for, or ``False``."""
    from .figure_style import FigureOptions
    return False if args.no_plots else FigureOptions(args.format, args.dpi)
