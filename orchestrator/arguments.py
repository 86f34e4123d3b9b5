"""Argument types shared by the ``pneumaroll`` sub-commands (kept apart from :mod:`.cli`, so
that a sub-command module registering itself does not import the command line back)."""
from __future__ import annotations

import argparse


def positive(text):
    """A number > 0 (argparse type); a bad value is argparse's one-line error."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text!r}")
    return value
