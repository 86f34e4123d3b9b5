"""Temporary folders of pneumaroll processes that died before they could remove them.

Every temporary folder pneumaroll makes (FMU extraction, FMU build staging, the FMUs of an SSP
package) is named
``pneumaroll-<what>-<pid>-<random>`` in the system's temporary directory, so a later process
can tell its own kind from anything else there and remove those whose process is gone
(:func:`clean_dead`).  Folders of living processes, and names of any other form, are left alone;
folders named as earlier versions named them (no pid) go once they are a week old.
"""
from __future__ import annotations

import os
import re
import shutil
import tempfile
import time
from pathlib import Path

_OWN = re.compile(r"pneumaroll-(?P<what>[A-Za-z0-9_]+)-(?P<pid>\d+)-[A-Za-z0-9_]+\Z")
# Names without a pid, from versions before the pid was added: removed once they are old.  The
# FMU names here are those of the folders those versions wrote (history, not today's table).
_LEGACY = re.compile(r"^(pneumaroll-(TruckMultibody|PneumaticSuspensionOE|PneumaticSuspensionBalanced"
                     r"|bench)-[a-z0-9_]{8}|pneumaroll_build_[a-z0-9_]{8}"
                     r"|pneumaroll_stage_[A-Za-z]+_[a-z0-9_]{8}"
                     r"|pneumaroll_(ssp|ssp_run|native|pyc)_[a-z0-9_]{8})$")
LEGACY_AGE_S = 7 * 24 * 3600.0


def pid_alive(pid):
    """Whether a process with this pid exists (on this machine)."""
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # exists, belongs to someone else
    return True


def make_temp_dir(what):
    """A new temporary folder ``pneumaroll-<what>-<pid>-<random>`` (``what`` reduced to word
    characters, so that the name parses back)."""
    what = re.sub(r"[^A-Za-z0-9_]", "_", str(what)) or "tmp"
    return Path(tempfile.mkdtemp(prefix=f"pneumaroll-{what}-{os.getpid()}-"))


def clean_dead(folder=None):
    """Remove ``pneumaroll-<what>-<pid>-*`` folders of processes that no longer run.

    Returns
    -------
    list of Path
        The folders removed.
    """
    folder = Path(folder or tempfile.gettempdir())
    removed = []
    try:
        entries = list(folder.iterdir())
    except OSError:
        return removed
    now = time.time()
    for path in entries:
        match = _OWN.fullmatch(path.name)
        if match is None:
            if not _LEGACY.fullmatch(path.name):
                continue
            try:
                if now - path.stat().st_mtime < LEGACY_AGE_S:
                    continue
            except OSError:
                continue
        elif int(match["pid"]) == os.getpid() or pid_alive(int(match["pid"])):
            continue
        try:
            if path.is_dir() and not path.is_symlink() and path.stat().st_uid == os.getuid():
                shutil.rmtree(path, ignore_errors=True)
                removed.append(path)
        except OSError:
            continue
    return removed
