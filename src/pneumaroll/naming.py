"""Names: the one check of an element or layout name, and the "did you mean" hint that every
unknown-name error in the project carries."""
from __future__ import annotations

import difflib
import re

ELEMENT_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_.-]{0,63}\Z")
"""An element or layout name: a letter, then letters, digits, ``_ . -`` (at most 64).  Matched
whole (``fullmatch``, and ``\\Z`` rather than ``$``, which would let a final newline through)."""


def is_element_name(value):
    """Whether ``value`` is an element or layout name (:data:`ELEMENT_NAME`): the check every
    reader of layouts (files, dictionaries, the Python API) applies."""
    return isinstance(value, str) and ELEMENT_NAME.fullmatch(value) is not None


def did_you_mean(name, valid, shown="{!r}"):
    """``"; did you mean 'closest'?"`` for the closest of ``valid`` to ``name``, or ``""``.

    ``shown`` formats the suggestion (e.g. ``"'truck.{}'"`` for a dotted name).
    """
    close = difflib.get_close_matches(str(name), list(valid), n=1)
    return f"; did you mean {shown.format(close[0])}?" if close else ""
