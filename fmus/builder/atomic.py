"""Writing a file atomically: a temporary file in the target folder, then ``os.replace``.

A reader sees either the previous complete file or the new complete file, never a half-written
one, even if the writer is killed mid-write.  The FMU build writes its archives this way, and
the orchestrator its results (:mod:`pneumaroll.orchestrator.records.storage`); it lives here, in the
lower of the two layers, so that the build needs nothing from the orchestrator.

Every file the project creates beside or inside a user's folder is created without following
a symbolic link and checked to be the regular file it made (:func:`open_new`, :func:`open_own`):
a link planted under the name of a temporary file, a lock or a marker never leads a write to
the file it points at.  The temporary file is created with ``O_EXCL | O_NOFOLLOW``; before it
is renamed into place it must still be that file (same inode, a regular file, one link).
"""
from __future__ import annotations

import os
import stat
import tempfile
from contextlib import contextmanager
from pathlib import Path

_NOFOLLOW = getattr(os, "O_NOFOLLOW", 0)
_CLOEXEC = getattr(os, "O_CLOEXEC", 0)


class UnsafeFileError(OSError):
    """A path the project writes is a link, or not the regular file the project made."""


def _umask():
    mask = os.umask(0)  # reading the umask means setting it; put it straight back
    os.umask(mask)
    return mask


def _check_regular(fd, path):
    info = os.fstat(fd)
    if not stat.S_ISREG(info.st_mode) or info.st_nlink != 1:
        raise UnsafeFileError(f"{str(path)!r} is not a plain file (a link or a special file)")
    return info


def open_new(path, mode=0o644):
    """A descriptor of a NEW regular file ``path`` (``O_CREAT | O_EXCL | O_NOFOLLOW``): an
    existing file or a symbolic link there raises :class:`FileExistsError`."""
    return os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | _NOFOLLOW | _CLOEXEC, mode)


def open_own(path, mode=0o644):
    """A read-write descriptor of ``path``, created if missing, never through a symbolic link
    (:class:`UnsafeFileError` naming it) and only if it is a regular file with one link (a hard
    link to a user's file is refused as well)."""
    try:
        fd = os.open(path, os.O_RDWR | os.O_CREAT | _NOFOLLOW | _CLOEXEC, mode)
    except OSError as exc:
        if os.path.islink(path):
            raise UnsafeFileError(f"{str(path)!r} is a symbolic link") from None
        raise exc
    try:
        _check_regular(fd, path)
    except BaseException:
        os.close(fd)
        raise
    return fd


def write_new(path, data, mode=0o644):
    """Write ``data`` (bytes or text) into a new file ``path`` (:func:`open_new`)."""
    fd = open_new(path, mode)
    with os.fdopen(fd, "wb") as f:
        f.write(data.encode() if isinstance(data, str) else data)


_WATCHERS = []
"""Callables told of every path :func:`atomic_path` is about to write (a resumable output
folder records what the project writes into it)."""


@contextmanager
def watching(watcher):
    """Call ``watcher(path)`` before every :func:`atomic_path` write inside the block."""
    _WATCHERS.append(watcher)
    try:
        yield watcher
    finally:
        _WATCHERS.remove(watcher)


@contextmanager
def atomic_path(path):
    """Yield a temporary path next to ``path``; on success it is renamed onto ``path``.

    The file ends up with the mode an ordinary new file gets (0666 less the umask), not the
    private 0600 of the temporary file: results and FMUs are read by other users and tools.
    The temporary file is renamed only if it is still the regular file created here (nothing
    swapped a link in while it was written); else :class:`UnsafeFileError`.
    """
    path = Path(path)
    for watcher in tuple(_WATCHERS):
        watcher(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    # mkstemp opens with O_CREAT | O_EXCL | O_NOFOLLOW: never an existing file or a link
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        made = os.fstat(fd)
        yield Path(tmp)
        now = os.lstat(tmp)
        if (now.st_ino, now.st_dev) != (made.st_ino, made.st_dev) or not stat.S_ISREG(now.st_mode):
            raise UnsafeFileError(f"{tmp!r} was replaced while it was written; "
                                  f"{str(path)!r} not written")
        os.fchmod(fd, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        try:
            if os.lstat(tmp).st_ino == os.fstat(fd).st_ino:
                os.unlink(tmp)
        except OSError:
            pass
        raise
    finally:
        os.close(fd)
