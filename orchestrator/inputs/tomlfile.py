"""Reading the project's TOML documents (scenarios, sweep specs) with one-line errors."""
from __future__ import annotations

import tomllib
from pathlib import Path


def read_toml(path, error, what="file"):
    """``(document, text)`` of a TOML file; an unreadable or malformed file raises ``error``
    (a ValueError subclass) with one line naming the file (and the line, for syntax errors)."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise error(f"{path}: cannot read {what} ({exc.strerror})") from None
    try:
        return tomllib.loads(text), text
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{path}: {exc}") from None
