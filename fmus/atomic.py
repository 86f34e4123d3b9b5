"""Writing a file atomically: a temporary file in the target folder, then ``os.replace``.

A reader sees either the previous complete file or the new complete file, never a half-written
one, even if the writer is killed mid-write.  The FMU build writes its archives this way, and
the orchestrator its results (:mod:`pneumaroll.orchestrator.records.storage`); it lives here, in the
lower of the two layers, so that the build needs nothing from the orchestrator.
"""
from __future__ import annotations

import os
import tempfile
from contextlib import contextmanager
from pathlib import Path


def _umask():
    mask = os.umask(0)  # reading the umask means setting it; put it straight back
    os.umask(mask)
    return mask


@contextmanager
def atomic_path(path):
    """Yield a temporary path next to ``path``; on success it is renamed onto ``path``.

    The file ends up with the mode an ordinary new file gets (0666 less the umask), not the
    private 0600 of the temporary file: results and FMUs are read by other users and tools.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
