"""Deterministic zip archives: the same members give the same bytes.

Every member gets the same timestamp (1980-01-01, the zip epoch) and permissions, and members
are written in the order given; FMUs put into a package are rewritten the same way (their
members sorted), so a package does not change when the FMUs are rebuilt from unchanged
sources.
"""
from __future__ import annotations

import io
import zipfile

EPOCH = (1980, 1, 1, 0, 0, 0)
_MODE = 0o644 << 16


def zip_bytes(members, comment=b""):
    """A zip archive (bytes) of ``members``: ``[(name, bytes), ...]`` in that order, with the
    archive ``comment``."""
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive:
        archive.comment = comment
        for name, data in members:
            info = zipfile.ZipInfo(name, date_time=EPOCH)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = _MODE
            info.create_system = 3  # Unix, whatever the platform writing it
            archive.writestr(info, data, compresslevel=6)
    return buffer.getvalue()


def normalised_zip(path):
    """The zip file at ``path`` rewritten deterministically (members sorted by name)."""
    with zipfile.ZipFile(path) as archive:
        members = [(name, archive.read(name)) for name in sorted(archive.namelist())
                   if not name.endswith("/")]
    return zip_bytes(members)
