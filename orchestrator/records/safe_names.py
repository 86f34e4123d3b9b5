"""Names that come from files (scenario and package names, SSP component names) used on disk.

A name read from a file is data: it is never joined to a path as it stands.  Where the project
needs a folder or file for it, :func:`folder_name` gives a name that is one plain path
component (letters, digits, ``._+-``, at most 64 characters, not a reserved device name);
a name that is not already such a component is reduced to one and given a short hash of the
original, so that two different names never share a folder.  :func:`inside` checks that a path
built under a folder the project made stays inside it.
"""
from __future__ import annotations

import hashlib
import os
import re
from pathlib import Path

from pneumaroll.errors import UserError

_PLAIN = re.compile(r"[A-Za-z0-9][A-Za-z0-9._+-]{0,63}\Z")
_RESERVED = {"CON", "PRN", "AUX", "NUL", *(f"COM{i}" for i in range(10)),
             *(f"LPT{i}" for i in range(10))}
"""Device names Windows reserves whatever the extension (``nul.txt`` is the device too)."""


def _plain(text):
    return bool(_PLAIN.fullmatch(text)) and text.split(".")[0].upper() not in _RESERVED


def folder_name(name):
    """One safe path component for ``name`` (itself when it already is one)."""
    text = str(name)
    if _plain(text):
        return text
    slug = re.sub(r"[^A-Za-z0-9_+-]+", "_", text)[:40].strip("_-") or "unnamed"
    digest = hashlib.sha256(text.encode("utf-8", "surrogatepass")).hexdigest()[:8]
    return f"{slug}-{digest}"


def inside(folder, path):
    """``path`` resolved, after checking that it lies inside ``folder``; raises
    :class:`~pneumaroll.errors.UserError` otherwise (a programming error were it to happen
    with the names above, kept as a second line of defence)."""
    root = Path(os.path.realpath(folder))
    resolved = Path(os.path.realpath(path))
    if resolved != root and root not in resolved.parents:
        raise UserError(f"refusing to write {str(path)!r}: it is outside {str(root)!r}")
    return resolved


def distinct_folders(names, folder_of=folder_name, what="name"):
    """``{name: folder_of(name)}``, after refusing in one line two names that would share a
    folder or file: the same after ``folder_of`` (``oe.`` and ``oe`` as layout stems), or
    differing only in case or in trailing dots and spaces (one folder on a case-insensitive
    disk, and on Windows)."""
    seen, out = {}, {}
    for name in names:
        folder = folder_of(name)
        key = folder.casefold().rstrip(". ")
        other = seen.setdefault(key, name)
        if other != name:
            raise UserError(f"{what}s {other!r} and {name!r} would be written into the same "
                            f"folder or file ({folder!r}): rename one")
        out[name] = folder
    return out
