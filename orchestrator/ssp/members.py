"""The members of an SSP package, read as untrusted data.

A package is a zip archive written by anyone.  Before anything is read from it the archive is
checked as a whole (:func:`check_members`): at most :data:`MAX_MEMBERS` entries, no two of the
same name, no member name that is absolute, climbs with ``..``, carries a drive letter, a
backslash or a control character, and no symbolic link.  Members are then read with a size cap
that holds for the size the archive declares and for the bytes really inflated
(:func:`read_member`, :func:`copy_member`): the XML files up to :data:`MAX_XML_BYTES`, an FMU up
to :data:`MAX_FMU_BYTES`.  An FMU is copied to a file whose name the caller makes, never one
derived from the package.  Every refusal is an :class:`~.SspError` of one line.
"""
from __future__ import annotations

import stat
import zipfile
import zlib

from ..engine.fmu import MAX_ENTRIES, MAX_UNPACKED_BYTES
from . import SspError

MAX_MEMBERS = MAX_ENTRIES
"""A package with more entries than this is refused."""
MAX_XML_BYTES = 16 << 20
"""An ``.ssd`` or ``.ssv`` member larger than this (16 MiB, inflated) is refused."""
MAX_FMU_BYTES = MAX_UNPACKED_BYTES
"""A component FMU larger than this (1 GiB, inflated: the limit an FMU's own contents have)
is refused."""
_CHUNK = 1 << 20


def _unsafe(name):
    parts = name.split("/")
    return (not name or name.startswith("/") or "\\" in name or ".." in parts
            or (len(name) > 1 and name[1] == ":")
            or any(ord(ch) < 32 or ord(ch) == 127 for ch in name))


def check_members(archive, what):
    """Refuse an archive whose entries are not plain, distinct, regular members."""
    infos = archive.infolist()
    if len(infos) > MAX_MEMBERS:
        raise SspError(f"{what}: the package has {len(infos)} entries (limit {MAX_MEMBERS})")
    seen = set()
    for info in infos:
        name = info.filename
        if _unsafe(name):
            raise SspError(f"{what}: the package has an unsafe member name {name!r}")
        if stat.S_ISLNK(info.external_attr >> 16):
            raise SspError(f"{what}: member {name!r} is a symbolic link; a package holds files")
        if name in seen:
            raise SspError(f"{what}: the package has two members named {name!r}")
        seen.add(name)


def _info(archive, member, what, limit):
    try:
        info = archive.getinfo(member)
    except KeyError:
        raise SspError(f"{what}: the archive has no {member!r}") from None
    if info.is_dir():
        raise SspError(f"{what}: {member!r} is a folder, not a file")
    if info.file_size > limit:
        raise SspError(f"{what}: {member} unpacks to {info.file_size} bytes, more than the "
                       f"limit of {limit}")
    return info


def _chunks(archive, info, what, limit):
    """The inflated bytes of a member in chunks, stopped at ``limit`` whatever the header says."""
    total = 0
    try:
        with archive.open(info) as stream:
            while block := stream.read(_CHUNK):
                total += len(block)
                if total > limit:
                    raise SspError(f"{what}: {info.filename} unpacks to more than the limit of "
                                   f"{limit} bytes")
                yield block
    except (zipfile.BadZipFile, zipfile.LargeZipFile, EOFError, NotImplementedError,
            RuntimeError, ValueError, zlib.error, OSError) as exc:
        if isinstance(exc, SspError):
            raise
        raise SspError(f"{what}: member {info.filename!r} cannot be read ({exc})") from None


def read_member(archive, member, what, limit=MAX_XML_BYTES):
    """The bytes of ``member``, refused above ``limit``."""
    info = _info(archive, member, what, limit)
    return b"".join(_chunks(archive, info, what, limit))


def copy_member(archive, member, target, what, limit=MAX_FMU_BYTES):
    """Copy ``member`` into the new file ``target`` (created exclusively: an existing file or
    link there is an error, never overwritten or followed)."""
    info = _info(archive, member, what, limit)
    try:
        out = open(target, "xb")
    except OSError as exc:
        raise SspError(f"{what}: cannot extract {member!r} into the temporary folder "
                       f"{str(target.parent)!r}: {exc.strerror or exc}") from None
    try:
        with out:
            for block in _chunks(archive, info, what, limit):
                out.write(block)
    except OSError as exc:
        target.unlink(missing_ok=True)
        raise SspError(f"{what}: cannot extract {member!r} into the temporary folder "
                       f"{str(target.parent)!r}: {exc.strerror or exc}") from None
    except BaseException:
        target.unlink(missing_ok=True)  # ours: created exclusively above
        raise
    return target
