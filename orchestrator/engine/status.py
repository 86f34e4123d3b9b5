"""How a run ended: the one set of statuses a master, the guard, a comparison, a sweep case and
a run's ``summary.json`` record.

A :class:`RunStatus` is a ``str`` (``StrEnum``): written to JSON, compared with a status read
back from a file or printed, it is the plain word (``"finished"``), so files are unchanged.
"""
from __future__ import annotations

from enum import StrEnum


class RunStatus(StrEnum):
    """The life of a run: ``created -> running -> finished | failed | timeout | interrupted``
    (and ``error`` for a sweep case that raised)."""

    CREATED = "created"
    RUNNING = "running"
    FINISHED = "finished"
    FAILED = "failed"
    TIMEOUT = "timeout"          # the wall-clock limit ended it (samples so far recorded)
    INTERRUPTED = "interrupted"  # Ctrl-C ended it (samples so far recorded)
    ERROR = "error"              # a sweep case whose code raised (a bug or a lost worker)

    @property
    def stopped(self):
        """Ended from outside (time limit or Ctrl-C) rather than by the simulation."""
        return self in (RunStatus.TIMEOUT, RunStatus.INTERRUPTED)


EXIT_CODES = {RunStatus.FINISHED: 0, RunStatus.FAILED: 1, RunStatus.TIMEOUT: 2,
              RunStatus.INTERRUPTED: 130}
"""Exit code of ``pneumaroll run`` / ``compare`` by the status of the run (the worst one)."""


def worst(statuses):
    """The status whose exit code is the most severe (interrupted > timeout > failed)."""
    order = (RunStatus.FINISHED, RunStatus.FAILED, RunStatus.TIMEOUT, RunStatus.INTERRUPTED)
    return max(map(RunStatus, statuses), key=order.index, default=RunStatus.FINISHED)
