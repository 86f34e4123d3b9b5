"""Files the project keeps in a per-user cache, used again only when they are what it wrote.

A cache folder is shared with whatever else runs as the user, and a file found there by name
could have been planted: a shared library's constructors run when it is loaded, before any
check of its interface.  So each file written into a cache gets a sidecar
``<file>.sha256`` (its content's SHA-256, written atomically right after the file), and a
cached file is used only when

- it is a regular file (not a link) whose content hashes to its sidecar, and
- its folder, and every folder of the cache above it, is owned by the user and writable by no
  one else (on POSIX systems).

Anything else is not opened as code: the caller builds it again, with one warning saying why.
"""
from __future__ import annotations

import hashlib
import logging
import os
import stat
import tempfile
from pathlib import Path

SIDECAR = ".sha256"

log = logging.getLogger("pneumaroll.cache")


def sidecar(path):
    """The file recording ``path``'s content hash."""
    path = Path(path)
    return path.with_name(path.name + SIDECAR)


def digest_of(path):
    """The SHA-256 (hex) of a file's content."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _write_atomically(path, data):
    fd, partial = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".part")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.replace(partial, path)
    except BaseException:
        Path(partial).unlink(missing_ok=True)
        raise


def _chain(folder, root):
    """``folder`` and the folders above it up to the cache ``root``."""
    folder, root = Path(folder), Path(root)
    return [folder, *[p for p in folder.parents if p == root or root in p.parents]]


def make_folder(folder, root):
    """Create a cache folder (and the cache ``root`` above it) accessible by the user alone
    (mode 0700); a folder of the chain the user owns that others may write is closed."""
    Path(folder).mkdir(parents=True, exist_ok=True, mode=0o700)
    if os.name != "posix":
        return
    for part in _chain(folder, root):
        st = os.lstat(part)
        if (stat.S_ISDIR(st.st_mode) and st.st_uid == os.getuid()
                and st.st_mode & (stat.S_IWGRP | stat.S_IWOTH)):
            os.chmod(part, stat.S_IMODE(st.st_mode) & ~(stat.S_IWGRP | stat.S_IWOTH))


def write(path, data, root):
    """Write ``data`` to ``path`` (in the cache ``root``) atomically, then its sidecar."""
    path = Path(path)
    make_folder(path.parent, root)
    _write_atomically(path, data)
    _write_atomically(sidecar(path), (hashlib.sha256(data).hexdigest() + "\n").encode())


def record(path):
    """Write the sidecar of a file the project has just written at ``path`` (by another
    writer, e.g. an FMU build)."""
    path = Path(path)
    _write_atomically(sidecar(path), (digest_of(path) + "\n").encode())


def _unsafe_folder(folder, root):
    """Why ``folder`` (inside the cache ``root``) cannot be trusted, or None."""
    if os.name != "posix":
        return None
    for part in _chain(folder, root):
        try:
            st = os.lstat(part)
        except OSError as exc:
            return f"{part}: {exc.strerror or exc}"
        if stat.S_ISLNK(st.st_mode) and part != root:
            return f"{part} is a symbolic link"
        if os.path.isdir(part):
            st = os.stat(part)
        if st.st_uid != os.getuid():
            return f"{part} is owned by another user (uid {st.st_uid})"
        if st.st_mode & (stat.S_IWGRP | stat.S_IWOTH):
            return f"{part} is writable by others (mode {stat.S_IMODE(st.st_mode):o})"
    return None


def unverified(path, root):
    """Why the cached file ``path`` (in the cache ``root``) cannot be used, or None when it
    is the regular file the project wrote (its content matches its sidecar) in a folder only
    the user can write.  A file that does not exist is simply missing (``"missing"``)."""
    path = Path(path)
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return "missing"
    except OSError as exc:
        return f"{path}: {exc.strerror or exc}"
    if not stat.S_ISREG(st.st_mode):
        return f"{path.name} is not a regular file"
    why = _unsafe_folder(path.parent, root)
    if why:
        return why
    try:
        recorded = sidecar(path).read_text().strip()
    except (OSError, UnicodeDecodeError):
        return f"{path.name} has no record of its content ({sidecar(path).name})"
    if digest_of(path) != recorded:
        return f"{path.name} is not the file that was written there (its content hash differs)"
    return None


def usable(path, root, what):
    """True when ``path`` may be used (:func:`unverified`); False when it is missing or must
    be built again, then with one warning naming ``what`` and why."""
    why = unverified(path, root)
    if why is None:
        return True
    if why != "missing":
        log.warning("not using the cached %s: %s; building it again", what, why)
    return False
