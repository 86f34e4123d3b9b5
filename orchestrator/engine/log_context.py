"""Log records that name what they are about: ``with labelled("case 3f2a"):`` puts the label in
front of every message pneumaroll logs meanwhile (a sweep's workers log for many cases, and a
warning that does not say which one cannot be acted on)."""
from __future__ import annotations

import contextlib
import logging
import threading

_local = threading.local()
_installed = False
_lock = threading.Lock()


def _install():
    """Wrap the record factory once: records of ``pneumaroll.*`` loggers get the label of the
    thread that logs them."""
    global _installed
    with _lock:
        if _installed:
            return
        previous = logging.getLogRecordFactory()

        def factory(name, *args, **kwargs):
            record = previous(name, *args, **kwargs)
            label = getattr(_local, "label", None)
            if label and (name == "pneumaroll" or name.startswith("pneumaroll.")):
                record.msg = f"{label}: {record.getMessage()}"
                record.args = ()
            return record

        logging.setLogRecordFactory(factory)
        _installed = True


@contextlib.contextmanager
def labelled(label):
    """Within the block, pneumaroll's log messages from this thread start with ``label: ``."""
    _install()
    before = getattr(_local, "label", None)
    _local.label = label
    try:
        yield
    finally:
        _local.label = before
