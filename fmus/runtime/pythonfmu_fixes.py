"""Reference-count workarounds for pythonfmu 0.7.0's C wrapper (kept alive on purpose).

Each function balances one reference that pythonfmu's binary releases once too often; they
are called by :class:`~.slave_support.PneumarollSlave` and keep their objects alive for the
life of the process.
"""
from __future__ import annotations

import sys

_GLOBALS_KEPT = []


def compensate_findclass_decref(cls):
    """Give the slave script's module namespace one more reference per instantiation.

    pythonfmu 0.7.0's ``findClass`` (run once per ``fmi2Instantiate``, right before this
    class's ``__init__``) releases a *borrowed* reference to the script module's ``__dict__``.
    Left alone, the second or third instance in one process frees that dict: the next
    instantiation fails ("module has no attribute ''") or worse, touches freed memory.  Holding
    one reference per call balances the count; ``fmi2Reset`` (which re-runs ``__init__`` without
    ``findClass``) only adds a reference that is never released, which is harmless.
    """
    module = sys.modules.get(cls.__module__)
    if module is not None:
        _GLOBALS_KEPT.append(module.__dict__)


def survive_fatal(slave):
    """Keep alive what pythonfmu 0.7.0 releases twice after a Python exception.

    Its ``handle_py_exception`` decrements the class, the instance and the log queue when it
    reports ``fmi2Fatal``, and ``fmi2FreeInstance`` decrements them again: without an extra
    reference each, a host that frees the failed instance (as FMI allows) corrupts memory.
    Called right before an exception is allowed to reach pythonfmu.
    """
    _GLOBALS_KEPT.extend((type(slave), slave, slave.log_queue))
