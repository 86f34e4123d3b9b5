"""The one rule of every ``--out``: a folder or file is written only where it is new, or holds
exactly what pneumaroll wrote there.

Three forms, one rule:

- :class:`OutputFolder` (``run``, ``compare``, ``frequency-response``, ``convergence``): a
  folder written as a whole.  Every file goes into a hidden staging folder next to ``--out``
  (``.<name>.pneumaroll-staging-<pid>-<random>``); :meth:`OutputFolder.commit` then puts it in
  the target's place in one ``renameat2(RENAME_EXCHANGE)`` (Linux), checks the previous run
  once more where it now lies (anything that appeared in it puts it back in place) and removes
  it entry by entry, only what its manifest lists.  A reader, or a process killed at any
  moment, finds either the previous complete run or the new one, never a mix.  Where an atomic
  exchange is not available the previous run is first renamed to
  ``.<name>.pneumaroll-previous-<pid>`` and restored by the next run should the process die
  between the two renames.
- :class:`StoreFolder` (``sweep``, ``optimize``, ``sensitivity``): a resumable folder written
  in place; what is written into it is journaled and folded into the marker.
- :func:`output_file` / :func:`check_output_file` (``export-ssp``, ``layout --out``,
  ``build-fmus``): a file, replaced only when pneumaroll wrote it (:func:`file_stamp`).

The marker ``.pneumaroll-output`` in every folder is a manifest of what pneumaroll wrote (each
file's relative path, size and SHA-256, each sub-folder) and the kind of result; an existing
folder is used when it is empty, or when it holds a marker of the same kind and exactly what
the marker lists, unchanged (:func:`foreign_entry`).  A file added, edited or linked in by
hand, a folder without a readable manifest or of another kind, makes the command refuse with
one line naming the first such entry, before anything is written.

The target is locked for the whole command with ``flock`` on ``.<name>.pneumaroll-lock``
beside it (the lock file holds the holder's pid); a second command into the same target is
refused with a :class:`OutputBusyError` naming that process.  The kernel drops the lock when
its holder dies, so a killed run never leaves it locked.  The lock, the marker and every
temporary file are created without following links (:mod:`pneumaroll.fmus.builder.atomic`).
"""
from __future__ import annotations

import contextlib
import ctypes
import errno
import fcntl
import hashlib
import json
import logging
import os
import re
import stat
import shutil
import uuid
from pathlib import Path

from pneumaroll.errors import UserError

from glob import escape as glob_escape

from pneumaroll.fmus.builder.atomic import UnsafeFileError, open_own, watching, write_new

from .temp_folders import pid_alive

log = logging.getLogger("pneumaroll.output")

MARKER = ".pneumaroll-output"
"""The manifest in every folder this module commits: what the run wrote, so that only that is
ever replaced."""
MANIFEST_FORMAT = "pneumaroll-output-manifest/1"
MAX_OUTPUT_ENTRIES = 1_000_000
"""A folder with more entries than this is not inspected (nor replaced): a sweep of the
largest size (``sweep --max-cases``, 100000) holds about three entries per case."""
MAX_MANIFEST_BYTES = 256 << 20
"""A manifest larger than this is not read (one of :data:`MAX_OUTPUT_ENTRIES` entries is about
120 MB)."""
MAX_DESCRIPTION_BYTES = 16 << 20
"""An FMU's modelDescription.xml larger than this is not read to recognise the FMU."""
_LOCK_TEXT = re.compile(rb"(\d{1,10}\n?)?")
"""What a lock file holds: nothing (new) or the pid of its last holder."""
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


def _sha256(path):
    with open(path, "rb") as f:
        return hashlib.file_digest(f, "sha256").hexdigest()


def _entries(folder):
    """``{relative posix path: entry}`` of everything under ``folder`` except the marker, an
    entry being ``"dir"``, ``["file", size, sha256]`` or ``"other"`` (links, devices...); links
    are never followed.  None when the folder has more than :data:`MAX_OUTPUT_ENTRIES`."""
    out = {}
    def fail(exc):
        raise exc  # an unreadable sub-folder is not skipped: it might hold anything

    for root, dirs, files in os.walk(folder, followlinks=False, onerror=fail):
        rel_root = os.path.relpath(root, folder)
        for name in dirs + files:
            rel = name if rel_root == "." else f"{rel_root}/{name}".replace(os.sep, "/")
            if rel in (MARKER, JOURNAL):
                continue
            mode = os.lstat(os.path.join(root, name)).st_mode
            if stat.S_ISDIR(mode):
                out[rel] = "dir"
            elif stat.S_ISREG(mode):
                out[rel] = ["file", os.lstat(os.path.join(root, name)).st_size, None]
            else:
                out[rel] = "other"
            if len(out) > MAX_OUTPUT_ENTRIES:
                return None
    return out


def manifest(folder):
    """The manifest of ``folder``'s present contents (what :meth:`OutputFolder.commit`
    records)."""
    entries = _entries(folder) or {}
    for rel, entry in entries.items():
        if isinstance(entry, list):
            entry[2] = _sha256(Path(folder) / rel)
    return entries


def write_manifest(folder, kind, entries=None):
    """Write the marker of ``folder``: the manifest of what it holds now (or ``entries``),
    created afresh without following a link (:func:`~pneumaroll.fmus.builder.atomic.write_new`)."""
    record = {"format": MANIFEST_FORMAT, "kind": kind, "pid": os.getpid(),
              "entries": manifest(folder) if entries is None else entries}
    marker = Path(folder) / MARKER
    partial = Path(folder) / f"{MARKER}.{os.getpid()}-{uuid.uuid4().hex[:8]}.tmp"
    write_new(partial, json.dumps(record, indent=1, sort_keys=True) + "\n")
    os.replace(partial, marker)


def read_marker(folder):
    """The marker document of ``folder`` (``format``, ``kind``, ``entries``), or None when it
    has none that is readable."""
    marker = Path(folder) / MARKER
    try:
        info = os.lstat(marker)
        if not stat.S_ISREG(info.st_mode) or info.st_size > MAX_MANIFEST_BYTES:
            return None
        doc = json.loads(marker.read_bytes())
        if doc.get("format") != MANIFEST_FORMAT or not isinstance(doc.get("entries"), dict):
            return None
    except (OSError, ValueError, TypeError, AttributeError):
        return None
    return doc


def foreign_entry(folder, kind=None):
    """Why ``folder`` may not be replaced (or resumed), or None: None for an empty folder or
    one holding exactly what its manifest lists (and, given ``kind``, a manifest of that
    kind); else a short phrase naming the first entry pneumaroll did not write (or the
    missing or unreadable manifest, or the other kind)."""
    folder = Path(folder)
    try:
        present = _entries(folder)
        has_marker = os.path.lexists(folder / MARKER)
    except OSError as exc:
        return f"cannot be inspected ({_reason(exc)})"
    if present is None:
        return f"holds more than {MAX_OUTPUT_ENTRIES} entries"
    if not present and not has_marker:
        return None
    doc = read_marker(folder)
    if doc is None:
        first = sorted(present)[0] if present else MARKER
        return (f"holds {first!r} and no pneumaroll manifest (a folder pneumaroll wrote has a "
                f"{MARKER} listing its files)")
    if kind is not None and doc.get("kind") != kind:
        return (f"holds a pneumaroll {str(doc.get('kind'))!r} result, not {kind!r} (a folder is "
                "never reused for another kind of result)")
    return _unlisted(folder, present, doc["entries"])


def _unlisted(folder, present, listed):
    """The first of ``present`` that ``listed`` does not hold as it is now, as a phrase."""
    for rel in sorted(present):
        entry, expected = present[rel], listed.get(rel)
        if isinstance(entry, list) and isinstance(expected, list) and len(expected) == 3:
            if entry[1] == expected[1]:
                try:
                    entry[2] = _sha256(Path(folder) / rel)
                except OSError as exc:
                    return f"holds {rel!r}, which cannot be read ({_reason(exc)})"
        if entry != expected:
            what = "was changed since pneumaroll wrote it" if expected is not None else \
                "which pneumaroll did not write"
            return f"holds {rel!r}, {what}"
    return None


def remove_listed(folder):
    """Remove ``folder`` entry by entry: only the files its manifest lists (regular files of
    the listed size) and then the emptied sub-folders; whatever else is there (a file that
    appeared after the last check) stays.  Returns the relative paths left, ``[]`` when
    ``folder`` is gone."""
    folder = Path(folder)
    doc = read_marker(folder) or {"entries": {}}
    listed = doc["entries"]
    for root, dirs, files in os.walk(folder, topdown=False):
        rel_root = os.path.relpath(root, folder)
        for name in files:
            rel = name if rel_root == "." else f"{rel_root}/{name}".replace(os.sep, "/")
            expected, path = listed.get(rel), os.path.join(root, name)
            info = os.lstat(path)
            if isinstance(expected, list) and stat.S_ISREG(info.st_mode) and info.st_size == expected[1]:
                os.unlink(path)
        for name in dirs:
            rel = name if rel_root == "." else f"{rel_root}/{name}".replace(os.sep, "/")
            if listed.get(rel) == "dir":
                with contextlib.suppress(OSError):
                    os.rmdir(os.path.join(root, name))
    left = sorted(_entries(folder) or {})
    if not left:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(folder / MARKER)
        with contextlib.suppress(OSError):
            os.rmdir(folder)
    return left if os.path.lexists(folder) else []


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
        """Take the lock or raise :class:`OutputBusyError` naming the holder; a lock path that
        is a symbolic link, a hard link or not a lock pneumaroll wrote is refused untouched."""
        path = self.path
        while True:
            fd = self._open()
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
                same = os.lstat(path).st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:
                same = False
            if same:
                break
            os.close(fd)
        if not _LOCK_TEXT.fullmatch(os.pread(fd, 64, 0)):
            os.close(fd)
            raise OutputError(f"lock file {str(path)!r} holds something pneumaroll did not "
                              "write: refused, nothing changed (remove it if it is not yours)")
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        self._fd = fd

    def _open(self):
        try:
            return open_own(self.path)
        except UnsafeFileError as exc:
            raise OutputError(f"lock file {str(self.path)!r} of output folder "
                              f"{str(self.target)!r} is not a plain file pneumaroll made "
                              f"({str(exc).rsplit(' is ', 1)[-1]}): refused, its target is "
                              "untouched; remove it") from None
        except OSError as exc:
            raise OutputError(f"cannot write to output folder {str(self.target)!r}: "
                              f"{_reason(exc)}") from None

    def release(self):
        if self._fd is not None:
            try:
                os.unlink(self.path)  # still holding the lock: see acquire for the race
            except OSError:
                pass
            os.close(self._fd)
            self._fd = None


def _refusal(target, reason):
    if reason.startswith("holds a pneumaroll"):
        return OutputError(f"output folder {str(target)!r} {reason}; choose another --out")
    return OutputError(f"output folder {str(target)!r} {reason}: not a pneumaroll result it may "
                       "replace; move your files or choose a new or empty --out")


def _check_location(target):
    """Refuse a target that is a file or a mount point; create its parent."""
    if target.exists() and not target.is_dir():
        raise OutputError(f"output folder {str(target)!r} is an existing file")
    if os.path.ismount(target):
        raise OutputError(f"output folder {str(target)!r} is a mount point, which cannot be "
                          "replaced as a whole; choose a folder inside it")
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"cannot create output folder {str(target)!r}: {_reason(exc)}") from None


class OutputFolder(_Held):
    """The ``--out`` folder of one run, comparison or study that is written as a whole.

    Use as a context manager: entering locks the folder, cleans what dead runs left beside it
    and creates the staging folder (so an unwritable location is refused before any
    simulation); :attr:`staging` is where the files go; :meth:`commit` swaps them into place;
    leaving without a commit discards them and leaves the previous run untouched.

    Parameters
    ----------
    target : path-like
        The folder the user asked for.
    kind : str
        What is written (``"run"``, ``"compare"``, ...), recorded in the marker file; a folder
        of another kind is never replaced.
    """

    def __init__(self, target, kind="run"):
        # Through symbolic links: a link named as --out keeps pointing at the new run.
        self.target = Path(os.path.realpath(target))
        self.kind = kind
        self.staging = None
        self.lock = FolderLock(self.target)
        self.committed = False
        self.kept = None
        """Where entries that appeared in the previous run during the swap were kept."""

    # ------------------------------------------------------------------ names
    def _sibling(self, what):
        return self.target.parent / f".{self.target.name}.pneumaroll-{what}"

    # ------------------------------------------------------------------ set-up
    def acquire(self):
        """Check, lock and stage; raises :class:`OutputError` with one line."""
        target = self.target
        _check_location(target)
        if target.is_dir():
            reason = foreign_entry(target, self.kind)
            if reason is not None:
                raise _refusal(target, reason)
        self.lock.acquire()
        try:
            self._recover()
            self.staging = self._sibling(f"staging-{os.getpid()}-{uuid.uuid4().hex[:8]}")
            self.staging.mkdir()
            # A probe write: a full disk or a quota shows now, not after the simulation.
            write_new(self.staging / MARKER, f"{self.kind} written by pneumaroll, pid {os.getpid()}\n")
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
            if kind not in ("staging", "previous") or path.is_symlink() or not path.is_dir():
                continue
            pid = rest.split("-", 1)[0]
            if not pid.isdigit() or pid_alive(int(pid)):
                continue
            if kind == "previous" and not self.target.exists():
                os.rename(path, self.target)
            elif kind == "previous":
                remove_listed(path)  # what a user put there stays
            else:
                shutil.rmtree(path, ignore_errors=True)

    # ------------------------------------------------------------------ the end
    def commit(self):
        """Write the manifest, then put the staged files in place of the target, atomically;
        the previous run goes, entry by entry, and only what pneumaroll wrote of it."""
        staging, target = self.staging, self.target
        if target.exists():
            reason = foreign_entry(target, self.kind)  # files may have been added meanwhile
            if reason is not None:
                raise OutputError(f"output folder {str(target)!r} {reason}: not replaced; the "
                                  "new result is discarded (move your files and run again)")
        write_manifest(staging, self.kind)
        if not target.exists():
            os.rename(staging, target)
            previous = None
        elif _exchange(staging, target):
            previous = staging  # now holds the previous run
        else:
            previous = self._sibling(f"previous-{os.getpid()}")
            os.rename(target, previous)
            os.rename(staging, target)
        self.staging = None
        if previous is not None:
            self._retire(previous)
        self.committed = True

    def _retire(self, previous):
        """The previous run, renamed away: checked once more (a file written into it between
        the check and the swap), put back in place when it holds anything else, else removed
        entry by entry."""
        target = self.target
        reason = foreign_entry(previous, self.kind)
        if reason is not None:
            if _exchange(previous, target):
                shutil.rmtree(previous, ignore_errors=True)  # now holds the new, discarded run
            else:
                self._swap_back_by_rename(previous)
            raise OutputError(f"output folder {str(target)!r} {reason} (added during the "
                              "swap): restored as it was; the new result is discarded")
        left = remove_listed(previous)
        if left:
            kept = target.parent / f"{target.name}.pneumaroll-kept-{os.getpid()}-{uuid.uuid4().hex[:8]}"
            os.mkdir(kept)  # a new name: the rename below cannot replace anything of the user's
            os.rename(previous, kept / target.name)
            kept = kept / target.name
            self.kept = kept
            log.warning("output folder %r: %r appeared in the previous run while it was being "
                        "replaced; kept in %r", str(target), left[0], str(kept))

    def _swap_back_by_rename(self, previous):
        new = self._sibling(f"discarded-{os.getpid()}")
        os.rename(self.target, new)
        os.rename(previous, self.target)
        shutil.rmtree(new, ignore_errors=True)

    def discard(self):
        if self.staging is not None:
            shutil.rmtree(self.staging, ignore_errors=True)
            self.staging = None

    def release(self):
        """Discard an uncommitted staging folder and release the lock."""
        self.discard()
        self.lock.release()


JOURNAL = ".pneumaroll-journal"
"""Beside the marker in a resumable folder while a run writes into it: the paths written, so
that what a killed run wrote is still known to be the project's."""
MAX_JOURNAL_BYTES = 64 << 20


class StoreFolder(_Held):
    """The ``--out`` folder of a resumable command (``sweep``, ``optimize``, ``sensitivity``),
    written in place and resumed by the next invocation of the same kind.

    Entering locks it and checks it by the same rule as :class:`OutputFolder`: a new or empty
    folder, or one holding a marker of this ``kind`` and exactly what the marker lists
    (:func:`foreign_entry`); anything else is refused in one line before anything is written.
    Every file written inside it through :func:`~pneumaroll.fmus.builder.atomic.atomic_path` is
    recorded in :data:`JOURNAL` before it is written; leaving folds those files into the
    marker (as does the next invocation after a kill).  A file that appeared while the command
    ran is not folded in: it is left where it is, reported in one line, and the next
    invocation refuses the folder until it is moved.
    """

    def __init__(self, target, kind):
        self.given = Path(os.path.abspath(target))
        self.target = Path(os.path.realpath(target))
        self.kind = kind
        self.lock = FolderLock(self.target)
        self.entries = None
        self.foreign = None
        """What :meth:`release` found that the project did not write, as a phrase, or None."""
        self._journal = None
        self._watch = None

    def acquire(self):
        target = self.target
        _check_location(target)
        self.lock.acquire()
        try:
            target.mkdir(exist_ok=True)
            self._fold_journal()
            reason = foreign_entry(target, self.kind)
            if reason is not None:
                raise _refusal(target, reason)
            doc = read_marker(target)
            self.entries = doc["entries"] if doc is not None else {}
            write_manifest(target, self.kind, self.entries)
            self._journal = open_own(target / JOURNAL)
            os.ftruncate(self._journal, 0)
        except OSError as exc:
            self.lock.release()
            raise OutputError(f"cannot write to output folder {str(target)!r}: {_reason(exc)}") from None
        except BaseException:
            self.lock.release()
            raise
        self._watch = watching(self._record_intent)
        self._watch.__enter__()
        return self

    def _relative(self, path):
        path = Path(os.path.abspath(path))
        for root in (self.target, self.given):
            if path.is_relative_to(root) and path != root:
                return path.relative_to(root).as_posix()
        return None

    def _record_intent(self, path):
        rel = self._relative(path)
        if rel is not None and "\n" not in rel and self._journal is not None:
            os.write(self._journal, (rel + "\n").encode("utf-8", "surrogateescape"))

    def _fold(self, entries, rel):
        """Record ``rel`` as it is now in ``entries``, with its folders; remove the temporary
        files an interrupted atomic write of it left."""
        parts = rel.split("/")
        if not rel or ".." in parts or rel.startswith("/") or parts[0] in (MARKER, JOURNAL):
            return
        path = self.target / rel
        for depth in range(1, len(parts)):
            folder = self.target.joinpath(*parts[:depth])
            if folder.is_dir() and not folder.is_symlink():
                entries["/".join(parts[:depth])] = "dir"
        with contextlib.suppress(OSError):
            for stale in path.parent.glob(f".{glob_escape(path.name)}.*.tmp"):
                if stale.is_file() and not stale.is_symlink():
                    stale.unlink()
        try:
            info = os.lstat(path)
        except FileNotFoundError:
            entries.pop(rel, None)
            return
        if stat.S_ISREG(info.st_mode):
            entries[rel] = ["file", info.st_size, _sha256(path)]

    def _fold_journal(self):
        """What a killed invocation wrote (its journal) into the marker, before the check."""
        journal = self.target / JOURNAL
        doc = read_marker(self.target)
        if doc is None or doc.get("kind") != self.kind or not os.path.lexists(journal):
            return
        fd = open_own(journal)
        try:
            lines = os.read(fd, MAX_JOURNAL_BYTES).decode("utf-8", "surrogateescape").splitlines()
        finally:
            os.close(fd)
        entries = doc["entries"]
        for rel in dict.fromkeys(lines):
            self._fold(entries, rel)
        write_manifest(self.target, self.kind, entries)
        os.unlink(journal)

    def release(self):
        """Fold what this invocation wrote into the marker; report anything else."""
        if self._watch is None:
            return
        self._watch.__exit__(None, None, None)
        self._watch = None
        try:
            os.lseek(self._journal, 0, os.SEEK_SET)
            lines = os.read(self._journal, MAX_JOURNAL_BYTES).decode("utf-8", "surrogateescape")
            os.close(self._journal)
            self._journal = None
            for rel in dict.fromkeys(lines.splitlines()):
                self._fold(self.entries, rel)
            write_manifest(self.target, self.kind, self.entries)  # a full disk: the journal stays
            os.unlink(self.target / JOURNAL)
            # Only what is new is looked for (an edit is found by the next invocation's check,
            # which hashes every file; hashing twice per invocation would double its cost).
            added = sorted(set(_entries(self.target) or {}) - set(self.entries))
            self.foreign = f"holds {added[0]!r}, which pneumaroll did not write" if added else None
            if self.foreign is not None:
                log.warning("output folder %r %s (added while pneumaroll wrote it): left in "
                            "place; the next run into it refuses it until it is moved",
                            str(self.target), self.foreign)
        finally:
            if self._journal is not None:
                os.close(self._journal)
                self._journal = None
            self.lock.release()


STAMP = "pneumaroll-output:"
"""What every file written as a whole ``--out`` file carries (a figure's Creator, an SSP
package's zip comment), followed by its kind: how the next run knows it may replace it."""
_STAMP_WINDOW = 1 << 20


def file_stamp(kind):
    """The stamp a ``--out`` file of this kind carries."""
    return f"{STAMP}{kind}"


def written_by_pneumaroll(path):
    """Whether the regular file ``path`` carries a pneumaroll stamp in its first or last MiB
    (where PNG and SVG metadata, and PDF and zip trailers, lie); never opens anything else."""
    try:
        info = os.lstat(path)
        if not stat.S_ISREG(info.st_mode):
            return False
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOFOLLOW", 0))
        with os.fdopen(fd, "rb") as f:
            if not stat.S_ISREG(os.fstat(f.fileno()).st_mode):
                return False
            head = f.read(_STAMP_WINDOW)
            f.seek(max(0, info.st_size - _STAMP_WINDOW))
            tail = f.read(_STAMP_WINDOW)
    except OSError:
        return False
    return STAMP.encode() in head or STAMP.encode() in tail


def _pneumaroll_fmu(path):
    """Whether ``path`` is an FMU pneumaroll built: its modelDescription.xml names pneumaroll
    as the generation tool (read from the archive, at most 16 MiB of it)."""
    import zipfile
    try:
        with zipfile.ZipFile(path) as archive:
            info = archive.getinfo("modelDescription.xml")
            if info.file_size > MAX_DESCRIPTION_BYTES:
                return False
            return b'generationTool="pneumaroll ' in archive.read(info)
    except Exception:  # noqa: BLE001  (anything that is not such an FMU)
        return False


def check_output_file(path, option="--out"):
    """Refuse in one line to write ``path`` unless it is new or pneumaroll wrote it (a
    :func:`file_stamp`, or a pneumaroll FMU for a ``.fmu``); a folder, a FIFO or a device is
    refused too, all without opening anything but a regular file."""
    target = Path(os.path.realpath(path))
    if not os.path.lexists(target):
        return
    if target.suffix == ".fmu" and stat.S_ISREG(os.lstat(target).st_mode) and _pneumaroll_fmu(target):
        return
    _check_file(target, option)


def _check_file(target, option):
    if not os.path.lexists(target):
        return
    if os.path.isdir(target):
        raise OutputError(f"{option} {str(target)!r} is a folder; name the file to write")
    if not written_by_pneumaroll(target):
        raise OutputError(f"{option} {str(target)!r} exists and is not a file pneumaroll wrote: "
                          "not overwritten; remove it or choose another name")


@contextlib.contextmanager
def output_file(path, option="--out"):
    """The one rule of an ``--out`` that is a file: a new file, or one pneumaroll wrote (it
    carries :func:`file_stamp`), else refused in one line; locked beside it while written.
    Yields the path to write (atomically, with the stamp)."""
    target = Path(os.path.realpath(path))
    check_output_file(target, option)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"cannot create the folder of {option} {str(target)!r}: "
                          f"{_reason(exc)}") from None
    with FolderLock(target):
        check_output_file(target, option)  # again, now that no other pneumaroll writes it
        yield target
