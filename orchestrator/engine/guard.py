"""Ending a run on Ctrl-C or at a wall-clock limit, with the samples recorded so far.

Why a handler: a Python FMU runs its code in this interpreter, so Python's default SIGINT
handler raises ``KeyboardInterrupt`` wherever the main thread happens to be, which is almost
always inside the FMU's ``do_step``; pythonfmu turns that exception into ``fmi2Fatal``, and the
run is reported as an FMU failure ("fmi2GetReal returned fatal").  While a :class:`RunGuard` is
active, SIGINT only sets a flag; the master's progress callback checks it (and the time limit)
between communication steps and ends the run with status ``interrupted`` (or ``timeout``), so
the FMU is never interrupted inside a call.  The previous handler is restored on exit.

A step that never returns (an FMU stuck in ``fmi2DoStep``) cannot be stopped from inside this
process.  A watchdog thread therefore gives the master a grace period after the flag or the
deadline; when it has not stopped by then, the watchdog takes the samples the master recorded,
hands them to the ``on_abandon`` callback (which writes them, atomically, as a partial result),
removes the extracted FMUs and ends the process with ``os._exit`` and the callback's exit code.

SIGTERM is treated as SIGINT (status ``interrupted``, message ``terminated (SIGTERM)``,
:attr:`RunGuard.exit_signal` set so that the caller exits with 143).  The time limit counts
from the start of the invocation (:func:`~.deadline.invocation_start`).
"""
from __future__ import annotations

import _thread
import contextlib
import os
import signal
import sys
import threading
import time

from .deadline import TimeLimit, invocation_start
from .masters import RunStopped
from .status import RunStatus

HANG_GRACE_S = 2.0
"""How long the master may take to reach its next check after Ctrl-C or the time limit
before the watchdog gives up on it and saves the partial result itself."""


class StopRequested(KeyboardInterrupt):
    """Ctrl-C, or the time limit, outside FMU code: raised in the main thread like Python's
    own ``KeyboardInterrupt``, with the ``status`` to record."""

    def __init__(self, status, message):
        super().__init__(message)
        self.status = status
        self.message = message


class RunGuard:
    """SIGINT flag, wall-clock deadline and hang watchdog for one invocation.

    Parameters
    ----------
    time_limit : float, optional
        Wall-clock limit of the whole invocation [s]; None for none.
    on_abandon : callable, optional
        ``on_abandon(result_or_None, status, message) -> exit code``: called from the watchdog
        thread when a step hangs past the grace period; it must write what it is given.
    grace : float
        See :data:`HANG_GRACE_S`.
    """

    def __init__(self, time_limit=None, on_abandon=None, grace=HANG_GRACE_S):
        self.time_limit = time_limit
        self.on_abandon = on_abandon
        self.grace = grace
        self.limit = None  # the TimeLimit, from the start of the invocation
        self.deadline = None
        self.stop_status = None  # RunStatus.INTERRUPTED or TIMEOUT once requested
        self._requested_at = None
        self.master = None
        self.phase = "idle"  # "fmus": FMU code runs, SIGINT only sets the flag; "python":
        # a run in plain Python (the monolithic reference) that the time limit interrupts
        self._kicked = False
        self._previous = None
        self._previous_term = None
        self.exit_signal = None  # signal.SIGINT or signal.SIGTERM once one stopped the run
        self._done = threading.Event()
        self._claim = threading.Lock()
        self._thread = None

    # ------------------------------------------------------------------ life cycle
    def __enter__(self):
        if self.time_limit is not None:
            self.limit = TimeLimit(self.time_limit, invocation_start(time.monotonic()))
            self.deadline = self.limit.deadline
        if threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGINT, self._on_sigint)
            self._previous_term = signal.signal(signal.SIGTERM, self._on_sigint)
        self._thread = threading.Thread(target=self._watch, name="pneumaroll-run-watchdog", daemon=True)
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._done.set()
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)
            signal.signal(signal.SIGTERM, self._previous_term or signal.SIG_DFL)
            self._previous = self._previous_term = None

    def _on_sigint(self, signum, frame):
        if self.stop_status is None:
            self.exit_signal = signum
        self.request(RunStatus.INTERRUPTED)
        if self.phase != "fmus":
            raise StopRequested(self.stop_status, self.message(None))

    def request(self, status):
        """Ask the running master to stop at its next check."""
        if self.stop_status is None:
            self.stop_status = status
            self._requested_at = time.monotonic()

    # ------------------------------------------------------------------ the master's side
    def message(self, t):
        """What stopped the run, at simulated time ``t`` (None: outside a simulation)."""
        if self.stop_status == RunStatus.TIMEOUT:
            return self.limit.message(t)
        at = f" at t = {t:.6g} s" if t is not None else ""
        if self.exit_signal == signal.SIGTERM:
            return f"terminated (SIGTERM){at}"
        return f"interrupted{at}"

    def check(self, t):
        """Raise :class:`RunStopped` when a stop was requested or the deadline passed."""
        if self.stop_status is None and self.limit is not None and self.limit.passed():
            self.request(RunStatus.TIMEOUT)
        if self.stop_status is not None:
            raise RunStopped(self.stop_status, self.message(t))

    def progress(self, inner=None):
        """A progress callback for a master that checks this guard, then calls ``inner``."""
        def progress(t):
            self.check(t)
            if inner is not None:
                inner(t)
        return progress

    def watch(self, master):
        """The master whose samples the watchdog saves should it hang (None: no master)."""
        self.master = master

    @contextlib.contextmanager
    def _phase(self, phase):
        if self._requested_at is not None:
            self._requested_at = time.monotonic()  # the grace counts from here
        self.phase, self.master = phase, None
        try:
            yield self
        finally:
            self.phase, self.master = "idle", None

    def inside_fmus(self):
        """Mark the main thread as running FMU code: SIGINT sets the flag only, and a hang
        here is what the watchdog ends."""
        return self._phase("fmus")

    def interruptible(self):
        """Mark the main thread as running plain Python that the time limit may interrupt
        (with :class:`StopRequested`, as Ctrl-C does)."""
        return self._phase("python")

    def finish(self):
        """Called by the main thread once the run has returned: the watchdog stands down.
        Returns False when the watchdog already took over (it will end the process)."""
        if not self._claim.acquire(blocking=False):
            return False
        self._done.set()
        return True

    # ------------------------------------------------------------------ the watchdog
    def _watch(self):
        while not self._done.wait(0.05):
            now = time.monotonic()
            if self.stop_status is None and self.limit is not None and self.limit.passed():
                self.request(RunStatus.TIMEOUT)
            if self._requested_at is None:
                continue
            if self.phase == "python":
                # The monolithic reference has no checks: stop it the way Ctrl-C does.
                if self.stop_status == RunStatus.TIMEOUT and not self._kicked:
                    self._kicked = True
                    _thread.interrupt_main(signal.SIGINT)
            elif self.phase == "fmus" and now - self._requested_at > self.grace:
                self._abandon()
                return

    def _abandon(self):
        if not self._claim.acquire(blocking=False):
            return  # the main thread finished in the meantime
        from .fmu import cleanup_extracted
        master = self.master
        result = None
        what = ("exceeded the time limit" if self.stop_status != RunStatus.INTERRUPTED else
                "terminated (SIGTERM)" if self.exit_signal == signal.SIGTERM else "interrupted")
        message = f"{what} before any sample was recorded"
        recorder = getattr(master, "recorder", None)  # the master's observer of its samples
        if master is not None and recorder is not None:
            t = recorder.t_recorded
            master.status, master.message = self.stop_status, (
                self.message(t) + " (inside an FMU step that did not return)")
            message = master.message
            result = master.partial_result()
        code = 2
        try:
            if self.on_abandon is not None:
                code = self.on_abandon(result, self.stop_status, message)
        finally:
            cleanup_extracted()
            for stream in (sys.stdout, sys.stderr):
                try:
                    stream.flush()
                except (OSError, ValueError):
                    pass
            os._exit(code)
