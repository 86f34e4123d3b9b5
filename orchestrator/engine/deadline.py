"""The wall-clock budget of one invocation (``--time-limit``) and SIGTERM.

``--time-limit`` counts from the start of the invocation, not from the start of the simulation:
for the ``pneumaroll`` command that is the moment the kernel started the process
(:func:`process_start`, from ``/proc/self/stat``, on the monotonic clock), so interpreter
start-up, imports, FMU extraction and building count too; for ``cli.main(argv)`` called from
Python it is the call (:func:`invocation`), and for the library functions the start of the run.
:func:`interrupt_at` bounds a piece of plain-Python work after the run (drawing figures) by
the same deadline.  :class:`TimeLimit` is the one wall-clock limit of a run: the guard of a
CLI invocation and a sweep case on a Dask worker both check it between steps and say the
same thing when it passed.

SIGTERM is handled as SIGINT is (a service manager's stop, ``kill``, ``timeout``): during a run
the guard stops it at the next step with its partial result; elsewhere :func:`terminate`
raises :class:`Terminated` (a ``KeyboardInterrupt``), and the CLI exits with 143 (128 +
SIGTERM) after the staging folder has been removed.
"""
from __future__ import annotations

import contextlib
import os
import signal
import threading
import time

EXIT_SIGTERM = 128 + signal.SIGTERM


class TimeLimit:
    """A wall-clock limit of ``seconds`` from ``start`` (``time.monotonic()``; default now).

    Checked between a master's steps (:meth:`passed`): by :class:`~.guard.RunGuard` for a
    run of the command line (from the invocation's start) and by a sweep worker for each case
    (from the case's start).
    """

    def __init__(self, seconds, start=None):
        self.seconds = seconds
        self.start = time.monotonic() if start is None else start
        self.deadline = self.start + seconds
        """When the limit passes, on ``time.monotonic()``'s clock."""

    def passed(self):
        """Whether the deadline has passed."""
        return time.monotonic() > self.deadline

    def message(self, t=None, digits=6):
        """What is recorded when the limit stopped a run at simulated time ``t`` (None:
        outside a simulation), ``t`` to ``digits`` significant digits."""
        at = f" at t = {t:.{digits}g} s" if t is not None else ""
        return f"exceeded the time limit of {self.seconds:g} s{at}"


class Terminated(KeyboardInterrupt):
    """SIGTERM outside a run: unwinds like Ctrl-C, ends with :data:`EXIT_SIGTERM`."""


def terminate(signum, frame):
    raise Terminated("terminated (SIGTERM)")


def handle_sigterm():
    """Install :func:`terminate` for SIGTERM (main thread only; elsewhere a no-op); returns
    the previous handler (None when nothing was installed)."""
    if threading.current_thread() is threading.main_thread():
        return signal.signal(signal.SIGTERM, terminate)
    return None


def process_start():
    """When this process started, on ``time.monotonic()``'s clock; now if unknown."""
    now = time.monotonic()
    try:
        with open("/proc/self/stat", "rb") as f:
            fields = f.read().rsplit(b")", 1)[1].split()
        ticks = int(fields[19])  # field 22, starttime, counted after the ")" of the name
        with open("/proc/uptime", "rb") as f:
            uptime = float(f.read().split()[0])
        age = uptime - ticks / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return now
    # CLOCK_MONOTONIC and /proc/uptime (CLOCK_BOOTTIME) differ by suspended time: never count
    # more than the process can have lived, nor less than nothing.
    return now - min(max(age, 0.0), 3600.0 * 24 * 365)


_STARTED = []  # the start of the invocation in progress (monotonic), innermost last


@contextlib.contextmanager
def invocation(start):
    """Mark ``start`` (monotonic) as the start of the invocation for the block's duration."""
    _STARTED.append(start)
    try:
        yield
    finally:
        _STARTED.pop()


def invocation_start(default):
    """The start of the invocation in progress, or ``default`` outside one."""
    return _STARTED[-1] if _STARTED else default


class _Expired:
    def __init__(self):
        self.fired = False


@contextlib.contextmanager
def interrupt_at(deadline):
    """Raise ``KeyboardInterrupt`` in the main thread at ``deadline`` (monotonic) unless the
    block ended first; yields an object whose ``fired`` says which it was."""
    state = _Expired()
    if deadline is None or threading.current_thread() is not threading.main_thread():
        yield state
        return
    done = threading.Event()
    main = threading.main_thread().ident

    def watch():
        if not done.wait(max(0.0, deadline - time.monotonic())):
            state.fired = True
            # A real signal, not _thread.interrupt_main: it also wakes a blocking call.
            signal.pthread_kill(main, signal.SIGINT)

    thread = threading.Thread(target=watch, name="pneumaroll-deadline", daemon=True)
    thread.start()
    try:
        yield state
    finally:
        done.set()
        thread.join()
