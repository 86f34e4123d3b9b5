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


def closest_name(name, valid):
    """The name of ``valid`` closest to ``name``, or None.

    Case is ignored (a node ``ML`` is the layout's ``ml``), and two swapped neighbouring
    letters count as one slip (``eo`` is ``oe``; difflib's ratio alone finds no two-letter
    match), before difflib's closest match."""
    valid = [str(v) for v in valid]
    text = str(name)
    low = text.casefold()
    by_case = [v for v in valid if v.casefold() == low]
    if by_case:
        return by_case[0]
    swapped = [v for v in valid if _one_transposition(low, v.casefold())]
    if swapped:
        return swapped[0]
    folded = {v.casefold(): v for v in reversed(valid)}
    close = difflib.get_close_matches(low, list(folded), n=1)
    return folded[close[0]] if close else None


def _one_transposition(a, b):
    """Whether ``b`` is ``a`` with two neighbouring characters swapped."""
    if len(a) != len(b) or a == b:
        return False
    diff = [i for i in range(len(a)) if a[i] != b[i]]
    return (len(diff) == 2 and diff[1] == diff[0] + 1
            and a[diff[0]] == b[diff[1]] and a[diff[1]] == b[diff[0]])


def did_you_mean(name, valid, shown="{!r}"):
    """``"; did you mean 'closest'?"`` for the closest of ``valid`` to ``name``
    (:func:`closest_name`), or ``""``.

    ``shown`` formats the suggestion (e.g. ``"'truck.{}'"`` for a dotted name).
    """
    close = closest_name(name, valid)
    return f"; did you mean {shown.format(close)}?" if close is not None else ""


def xml_illegal(text):
    """The first character of ``text`` an XML 1.0 document cannot hold (control characters
    but tab, newline and carriage return; surrogates; U+FFFE, U+FFFF), or None.  Every text
    that reaches a modelDescription.xml or an SSP file is checked with it when it is read."""
    for c in str(text):
        code = ord(c)
        if (code < 0x20 and c not in "\t\n\r") or 0xD800 <= code <= 0xDFFF or code in (0xFFFE, 0xFFFF):
            return c
    return None
