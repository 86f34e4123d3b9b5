"""An output folder written as a whole: locked, staged beside the target, swapped into place.

A run writes every file into a hidden staging folder next to ``--out``
(``.<name>.pneumaroll-staging-<pid>-<random>``); :meth:`OutputFolder.commit` then puts the
staging folder in the target's place in one ``renameat2(RENAME_EXCHANGE)`` (Linux) and
removes the previous run.  A reader, or a process killed at any moment, therefore finds either
the previous complete run or the new complete run under ``--out``, never a mix; after a commit
the folder holds that run's files only.  Where an atomic exchange is not available the
previous run is first renamed to ``.<name>.pneumaroll-previous-<pid>`` and restored by the
next run should the process die between the two renames.

The folder is locked for the whole run with ``flock`` on ``.<name>.pneumaroll-lock`` beside it
(the lock file holds the holder's pid); a second run into the same folder is refused with a
:class:`OutputBusyError` naming that process.  The kernel drops the lock when its holder dies,
so a killed run never leaves the folder locked.
"""
from __future__ import annotations

import ctypes
import errno
import fcntl
import os
import shutil
import uuid
from pathlib import Path

from pneumaroll.errors import UserError

from .temp_folders import pid_alive

MARKER = ".pneumaroll-output"
"""A file in every folder this module commits; a folder that has it may be replaced."""

_KNOWN_OUTPUTS = ("summary.json", "report.md", "result.csv", "result.partial.csv")
_AT_FDCWD = -100
_RENAME_EXCHANGE = 2


class OutputError(UserError):
    """The output folder cannot be used or written; the message names it and says why."""


class OutputBusyError(OutputError):
    """Another process holds the output folder's lock."""


def _reason(exc):
    return exc.strerror or type(exc).__name__


def _exchange(a, b):
    """Swap two existing paths atomically; False when the platform or file system cannot."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError):
        return False
    renameat2.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    if renameat2(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    code = ctypes.get_errno()
    if code in (errno.EINVAL, errno.ENOSYS, errno.ENOTSUP):
        return False
    raise OSError(code, os.strerror(code), str(b))


def _is_replaceable(folder):
    """An empty folder, or one written by pneumaroll (marker, or an older run's summary)."""
    try:
        entries = {p.name for p in folder.iterdir()}
    except OSError:
        return False
    return not entries or MARKER in entries or bool(entries & set(_KNOWN_OUTPUTS))


class _Held:
    """The ``with`` protocol of a resource with ``acquire`` and ``release``: entering acquires
    it, leaving releases it, also when the block raised."""

    def __enter__(self):
        self.acquire()
        return self

    def __exit__(self, *exc):
        self.release()


class FolderLock(_Held):
    """An exclusive ``flock`` on ``.<name>.pneumaroll-lock`` beside a folder.

    The lock file holds the holder's pid, for the message a refused process prints; the kernel
    releases the lock when the holder dies, and the holder removes the file when it is done.
    """

    def __init__(self, target):
        self.target = Path(os.path.realpath(target))
        self.path = self.target.parent / f".{self.target.name}.pneumaroll-lock"
        self._fd = None

    def acquire(self):
        """Take the lock or raise :class:`OutputBusyError` naming the holder."""
        path = self.path
        while True:
            try:
                fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
            except OSError as exc:
                raise OutputError(f"cannot write to output folder {str(self.target)!r}: "
                                  f"{_reason(exc)}") from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = os.read(fd, 64).decode(errors="replace").strip() or "unknown"
                os.close(fd)
                raise OutputBusyError(f"output folder {str(self.target)!r} is in use by another "
                                      f"pneumaroll run (pid {holder}); wait for it or choose "
                                      "another --out") from None
            # The lock file may have been removed by its previous holder between our open and
            # flock: then we hold a lock nobody else sees; take the new file instead.
            try:
                same = os.stat(path).st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:
                same = False
            if same:
                break
            os.close(fd)
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        self._fd = fd

    def release(self):
        if self._fd is not None:
            try:
                os.unlink(self.path)  # still holding the lock: see acquire for the race
            except OSError:
                pass
            os.close(self._fd)
            self._fd = None


class OutputFolder(_Held):
    """The ``--out`` folder of one run or comparison.

    Use as a context manager: entering locks the folder, cleans what dead runs left beside it
    and creates the staging folder (so an unwritable location is refused before any
    simulation); :attr:`staging` is where the files go; :meth:`commit` swaps them into place;
    leaving without a commit discards them and leaves the previous run untouched.

    Parameters
    ----------
    target : path-like
        The folder the user asked for.
    kind : str
        What is written (``"run"``, ``"compare"``), recorded in the marker file.
    """

    def __init__(self, target, kind="run"):
        # Through symbolic links: a link named as --out keeps pointing at the new run.
        self.target = Path(os.path.realpath(target))
        self.kind = kind
        self.staging = None
        self.lock = FolderLock(self.target)
        self.committed = False

    # ------------------------------------------------------------------ names
    def _sibling(self, what):
        return self.target.parent / f".{self.target.name}.pneumaroll-{what}"

    # ------------------------------------------------------------------ set-up
    def acquire(self):
        """Check, lock and stage; raises :class:`OutputError` with one line."""
        target = self.target
        if target.exists() and not target.is_dir():
            raise OutputError(f"output folder {str(target)!r} is an existing file")
        if os.path.ismount(target):
            raise OutputError(f"output folder {str(target)!r} is a mount point, which cannot be "
                              "replaced as a whole; choose a folder inside it")
        try:
            target.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OutputError(f"cannot create output folder {str(target)!r}: {_reason(exc)}") from None
        if target.is_dir() and not _is_replaceable(target):
            raise OutputError(f"output folder {str(target)!r} holds files that are not a pneumaroll "
                              "result; choose a new or empty folder")
        self.lock.acquire()
        try:
            self._recover()
            self.staging = self._sibling(f"staging-{os.getpid()}-{uuid.uuid4().hex[:8]}")
            self.staging.mkdir()
            # A probe write: a full disk or a quota shows now, not after the simulation.
            probe = self.staging / MARKER
            probe.write_text(f"{self.kind} written by pneumaroll, pid {os.getpid()}\n")
        except OSError as exc:
            self.release()
            raise OutputError(f"cannot write to output folder {str(target)!r}: {_reason(exc)}") from None
        return self

    def _recover(self):
        """Clean what killed runs left beside the target; restore a previous run that a
        killed commit had moved aside."""
        parent, stem = self.target.parent, f".{self.target.name}.pneumaroll-"
        for path in parent.glob(f"{stem}*"):
            what = path.name[len(stem):]
            kind, _, rest = what.partition("-")
            if kind not in ("staging", "previous"):
                continue
            pid = rest.split("-", 1)[0]
            if not pid.isdigit() or pid_alive(int(pid)):
                continue
            if kind == "previous" and not self.target.exists():
                os.rename(path, self.target)
            else:
                shutil.rmtree(path, ignore_errors=True)

    # ------------------------------------------------------------------ the end
    def commit(self):
        """Put the staged files in place of the target, atomically; the previous run goes."""
        staging, target = self.staging, self.target
        if not target.exists():
            os.rename(staging, target)
        elif _exchange(staging, target):
            shutil.rmtree(staging, ignore_errors=True)  # now holds the previous run
        else:
            previous = self._sibling(f"previous-{os.getpid()}")
            os.rename(target, previous)
            os.rename(staging, target)
            shutil.rmtree(previous, ignore_errors=True)
        self.staging = None
        self.committed = True

    def discard(self):
        if self.staging is not None:
            shutil.rmtree(self.staging, ignore_errors=True)
            self.staging = None

    def release(self):
        """Discard an uncommitted staging folder and release the lock."""
        self.discard()
        self.lock.release()
