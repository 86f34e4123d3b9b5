"""The "did you mean" hint that every unknown-name error in the project carries."""
from __future__ import annotations

import difflib


def did_you_mean(name, valid, shown="{!r}"):
    """``"; did you mean 'closest'?"`` for the closest of ``valid`` to ``name``, or ``""``.

    ``shown`` formats the suggestion (e.g. ``"'truck.{}'"`` for a dotted name).
    """
    close = difflib.get_close_matches(str(name), list(valid), n=1)
    return f"; did you mean {shown.format(close[0])}?" if close else ""
