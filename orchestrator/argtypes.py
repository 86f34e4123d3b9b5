"""Argument types shared by the ``pneumaroll`` sub-commands (``type=`` of argparse options).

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
