"""Reproducible FMU archives: the same files give the same bytes.

A zip archive records, besides the files' contents, their order, modification times and
permission bits; pythonfmu's builder writes them as the build folder happens to list them,
with the time of the build.  :func:`normalize_archive` rewrites an archive with its entries
sorted by name, one fixed timestamp and ``0644``/``0755`` modes, so that two builds from the
same sources are byte-identical and an FMU's SHA-256 (which a sweep records to resume) only
changes when its contents do.
"""
from __future__ import annotations

import os
import stat
import tempfile
import zipfile
from pathlib import Path

TIMESTAMP = (1980, 1, 1, 0, 0, 0)
"""The date of every entry: the earliest a zip archive can hold (as Python's wheels do)."""


def _mode(info):
    """``0755`` for an entry whose owner may execute it, ``0644`` otherwise."""
    executable = (info.external_attr >> 16) & stat.S_IXUSR
    return 0o755 if executable else 0o644


def canonical_entry(name, mode=0o644):
    """The ``ZipInfo`` of an entry in canonical form: fixed timestamp, Unix ``mode``, deflated."""
    canonical = zipfile.ZipInfo(name, date_time=TIMESTAMP)
    canonical.create_system = 3  # Unix, wherever the build ran
    canonical.external_attr = (stat.S_IFREG | mode) << 16
    canonical.compress_type = zipfile.ZIP_DEFLATED
    return canonical


def normalize_archive(path):
    """Rewrite the zip archive ``path`` in canonical form (sorted entries, fixed timestamp,
    fixed modes, deflate compression); the contents are unchanged.

    Parameters
    ----------
    path : path-like
        The archive, replaced in place (through a temporary file in its folder).
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        with zipfile.ZipFile(path) as source, zipfile.ZipFile(tmp, "w") as target:
            entries = sorted(source.infolist(), key=lambda info: info.filename)
            names = [info.filename for info in entries]
            if len(set(names)) != len(names):
                raise ValueError(f"{path.name} holds the same name twice; cannot normalize it")
            for info in entries:
                if info.is_dir():
                    continue  # folders are implied by the files' names
                canonical = canonical_entry(info.filename, _mode(info))
                target.writestr(canonical, source.read(info), compresslevel=9)
        os.replace(tmp, path)  # both archives closed first (Windows cannot replace open files)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path
