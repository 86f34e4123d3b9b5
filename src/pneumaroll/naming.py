"""The "did you mean" hint that every unknown-name error in the project carries."""
from __future__ import annotations

import difflib


def did_you_mean(name, valid, shown="{!r}"):
    """``"; did you mean 'closest'?"`` for the closest of ``valid`` to ``name``, or ``""``.

    ``shown`` formats the suggestion (e.g. ``"'truck.{}'"`` for a dotted name).
    """
    close = difflib.get_close_matches(str(name), list(valid), n=1)
    return f"; did you mean {shown.format(close[0])}?" if close else ""


def xml_illegal(text):
    """The first character of ``text`` an XML 1.0 document cannot hold (control characters
    but tab, newline and carriage return; surrogates; U+FFFE, U+FFFF), or None.  Every text
    that reaches a modelDescription.xml or an SSP file is checked with it when it is read."""
    for c in str(text):
        code = ord(c)
        if (code < 0x20 and c not in "\t\n\r") or 0xD800 <= code <= 0xDFFF or code in (0xFFFE, 0xFFFF):
            return c
    return None
