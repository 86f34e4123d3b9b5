"""Waiting in tests without wall-clock limits that a busy machine breaks.

A test that must act "while a run is under way" waits for an event the run leaves on disk
(:func:`wait_for`) and then for CPU time the process has used (:func:`wait_cpu`), not for
seconds of wall time: on a loaded machine a process gets a fraction of a core, and seconds of
wall time may be no work at all.  A limit that must be in seconds (a run stopped rather than
waited for) is given as seconds on a quiet machine and multiplied by :func:`slowdown`, measured
when the limit is checked.  Every process a test starts is ended with its process group when
the test ends (``conftest.py``), so a limit that fails leaves nothing running.
"""
from __future__ import annotations

import os
import time

SAFETY_S = 1800.0
"""Wall-clock limit of a wait that should end within seconds: only a net for a test that
hangs (the test fails), never a check."""


def cpu_seconds(pid):
    """User plus system CPU time of process ``pid`` [s] (``/proc/<pid>/stat``); None once it
    is gone."""
    try:
        with open(f"/proc/{pid}/stat") as stat:
            fields = stat.read().rsplit(")", 1)[1].split()
    except OSError:
        return None
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def wait_for(condition, proc=None, what="the condition"):
    """Poll ``condition()`` until it is true; fails when ``proc`` ends first."""
    deadline = time.monotonic() + SAFETY_S
    while not condition():
        if proc is not None and proc.poll() is not None:
            raise AssertionError(f"the process ended (exit code {proc.returncode}) before {what}")
        if time.monotonic() > deadline:
            raise AssertionError(f"no {what} after {SAFETY_S:g} s")
        time.sleep(0.02)


def wait_cpu(proc, seconds):
    """Wait until ``proc`` has used ``seconds`` more CPU time than now (or has ended)."""
    start = cpu_seconds(proc.pid)
    if start is None:
        return
    wait_for(lambda: proc.poll() is not None or (cpu_seconds(proc.pid) or 0.0) >= start + seconds,
             what=f"{seconds} s of CPU time")


def wait_idle(proc, quiet_s=2.0):
    """Wait until ``proc`` has used no CPU time for ``quiet_s`` of wall time: it sleeps (a
    step that hangs) rather than works.  A busy machine only makes this come later."""
    last, since = cpu_seconds(proc.pid), time.monotonic()

    def idle():
        nonlocal last, since
        now = cpu_seconds(proc.pid)
        if now != last:
            last, since = now, time.monotonic()
        return now is None or time.monotonic() - since >= quiet_s

    wait_for(idle, what="an idle process")


def slowdown(work_s=0.2):
    """How many times slower than a free core this process runs now: wall time over CPU time
    of a short busy loop (at least 1)."""
    wall0, cpu0 = time.perf_counter(), time.process_time()
    while time.process_time() - cpu0 < work_s:
        pass
    return max(1.0, (time.perf_counter() - wall0) / (time.process_time() - cpu0))


def scaled(seconds):
    """``seconds`` on a quiet machine, as a limit on this machine now (:func:`slowdown`)."""
    return seconds * slowdown()
