"""What runs on a Dask worker: the FMU files, a reusable FMU pair per process, one case.

The FMUs travel inside :class:`FMUFiles`, a :class:`distributed.WorkerPlugin`: the scheduler
keeps it and hands it to every worker that joins (also one that replaces a killed worker), so
the workers of a multi-machine cluster need only ``pip install pneumaroll``, not the FMU files.
Each worker writes the bytes once into its local directory and extracts them once.

:func:`run_case` reuses one :class:`~..coupling.CoupledFMUs` per (truck, pneumatics) pair for
the life of the worker process and calls ``fmi2Reset`` on both instances between cases
(instantiating a Python FMU costs milliseconds, and reset avoids reloading anything).  FMU
objects never leave the worker: a case returns only plain data and its
:class:`~pneumaroll.results.SimulationResult`.  A case is idempotent (it writes nothing; the
client writes), so Dask may rerun it on another worker after a worker dies.
"""
from __future__ import annotations

import logging
import os
import socket
import threading
import time
from pathlib import Path

from distributed.diagnostics.plugin import WorkerPlugin

from pneumaroll.layout import Layout

from ..engine.coupling import CoupledFMUs
from ..engine.deadline import TimeLimit
from ..engine.fmu import FMUError, extract_once, file_checksum
from ..engine.registry import ALGORITHMS, uses_fmus
from ..engine.masters import MasterError
from ..records.storage import atomic_path
from ..engine.status import RunStatus

log = logging.getLogger("pneumaroll.sweep.worker")

PLUGIN_NAME = "pneumaroll-fmus"

# sha256 -> local path of an FMU file on this worker process (filled by FMUFiles.setup).
_FILES = {}
# (truck sha256, pneumatics sha256) -> CoupledFMUs, reused between cases.
_SYSTEMS = {}
_LOCK = threading.Lock()


def read_fmus(paths):
    """``{sha256: (file name, bytes)}`` of FMU files, for :class:`FMUFiles`."""
    out = {}
    for path in paths:
        path = Path(path)
        out[file_checksum(path)] = (path.name, path.read_bytes())
    return out


def install(files, folder):
    """Write FMU bytes into ``folder`` (once per checksum) and extract them once per process.

    Parameters
    ----------
    files : dict
        ``{sha256: (file name, bytes)}`` as made by :func:`read_fmus`.
    folder : path
        Where the files go (a worker's local directory).
    """
    for sha, (name, data) in files.items():
        target = Path(folder) / "pneumaroll-fmus" / sha[:16] / name
        if not target.is_file() or file_checksum(target) != sha:
            with atomic_path(target) as tmp:  # two workers on one disk may race: rename wins
                tmp.write_bytes(data)
        extract_once(target)
        _FILES[sha] = target


class FMUFiles(WorkerPlugin):
    """Carries the FMU files to every worker and installs them there once.

    Parameters
    ----------
    files : dict
        ``{sha256: (file name, bytes)}`` (:func:`read_fmus`).
    """

    name = PLUGIN_NAME

    def __init__(self, files):
        self.files = files

    def setup(self, worker):
        install(self.files, worker.local_directory)

    def teardown(self, worker):
        free_systems()


class QuietLogs(WorkerPlugin):
    """``--quiet`` on the workers: their pneumaroll log records below ERROR (a case's FMU
    warnings, one line per case) are not printed; a case's warnings are in its row of the
    table all the same (``n_warnings``, ``warnings``)."""

    name = "pneumaroll-quiet-logs"

    def setup(self, worker):
        logging.getLogger("pneumaroll").setLevel(logging.ERROR)


def free_systems():
    """Free every cached FMU pair of this process."""
    with _LOCK:
        for system in _SYSTEMS.values():
            try:
                system.free()
            except Exception:  # noqa: BLE001 - freeing is best effort at shutdown
                pass
        _SYSTEMS.clear()


def checkout(truck_sha, pneumatics_sha):
    """The cached FMU pair for these checksums, reset to the instantiated state (or a new one).

    A pair whose reset fails (an FMU left in a fatal state by an earlier case) is freed and
    replaced by a fresh one.
    """
    try:
        truck_path, pneu_path = _FILES[truck_sha], _FILES[pneumatics_sha]
    except KeyError:
        raise FMUError("sweep", "install", "invalid",
                       reason="FMU files not installed on this worker (plugin missing?)") from None
    key = (truck_sha, pneumatics_sha)
    system = _SYSTEMS.pop(key, None)
    if system is not None:
        try:
            system.truck.reset()
            system.pneumatics.reset()
            return system
        except FMUError as exc:
            log.warning("reset failed (%s); instantiating afresh", exc)
            system.free()
    return CoupledFMUs(truck_path, pneu_path)


def checkin(truck_sha, pneumatics_sha, system):
    _SYSTEMS[(truck_sha, pneumatics_sha)] = system


class CaseTimeout(MasterError):
    """Raised from the master's progress callback when a case exceeds its wall-time limit
    (its :class:`~..engine.deadline.TimeLimit`); the master records it as a failure and
    returns the partial result, and the case's status is ``timeout``.  Not the guard's
    :class:`~..engine.guard.RunGuard`: that one owns the process's signals and ends a hung
    process, which on a Dask worker is the client's :class:`~.client._Watchdog`'s job."""


def run_case(case, scenario, settings, fmus):
    """Run one case on this worker; returns a dict of plain data and the result.

    Parameters
    ----------
    case : Case
    scenario : Scenario
        The sweep's scenario (already loaded by the client: workers need no scenario files).
    settings : dict
        ``algorithm``, ``step``, ``stop_time``, ``extrapolation``, ``time_limit``.
    fmus : dict
        ``{"truck": sha256, "pneumatics": sha256}`` of the FMUs to use, and ``"yaw"`` of a
        steered case's yaw-plane FMU.

    Returns
    -------
    dict
        ``id``, ``status`` (``finished``/``failed``/``timeout``/``error``), ``message``,
        ``wall_time_s``, ``worker`` (host:pid), ``result`` (SimulationResult or None).
    """
    from ..engine.log_context import labelled
    from ..engine.single_run import run
    from .spec import apply_scenario_changes

    start = time.perf_counter()
    limit = TimeLimit(settings["time_limit"])
    limit_hit = []

    def progress(t):
        # The master calls this at every recorded sample: the finest point at which a Python
        # FMU can be stopped (a step itself cannot be interrupted from another thread).
        if limit.passed():
            limit_hit.append(t)
            # 4 digits, as the case tables written so far say it
            raise CaseTimeout(limit.message(t, digits=4))

    out = {"id": case.id, "worker": f"{socket.gethostname()}:{os.getpid()}", "result": None}
    system = None
    try:
        # What the worker logs during the case names the case (layout and id).
        with _LOCK, labelled(f"case {case.id} ({case.layout})"):  # one case per process at a time owns the cached pair
            if uses_fmus(scenario, settings["algorithm"]):
                system = checkout(fmus["truck"], fmus["pneumatics"])
            documents = settings.get("layouts") or {}
            layout = (Layout.from_dict(documents[case.layout]) if case.layout in documents
                      else case.layout)  # a layout file's travels as its document
            result = run(apply_scenario_changes(scenario, case.scenario_changes()), layout,
                         algorithm=settings["algorithm"],
                         step=settings["step"] if ALGORITHMS[settings["algorithm"]].coupled
                         and scenario.co_simulated else None,
                         stop_time=settings["stop_time"], overrides=case.overrides(),
                         extrapolation=(settings["extrapolation"]
                                        if ALGORITHMS[settings["algorithm"]].coupled else None),
                         progress=progress, system=system,
                         master_options=settings.get("master_options"),
                         vehicle=settings.get("vehicle"),
                         # the yaw plane's FMU, found by its name in the folder it was put in
                         fmu_dir=_FILES[fmus["yaw"]].parent if fmus.get("yaw") else None)
            if system is not None:
                checkin(fmus["truck"], fmus["pneumatics"], system)
                system = None
        out["result"] = result
        # the plain word: the outcome travels between processes and into the case table
        out["status"] = (RunStatus.FINISHED if result.success
                         else RunStatus.TIMEOUT if limit_hit else RunStatus.FAILED).value
        out["message"] = result.message
    except Exception as exc:  # noqa: BLE001 - a case's failure is data, not a sweep failure
        if system is not None:
            system.free()
        out["status"] = RunStatus.ERROR.value
        out["message"] = (f"{type(exc).__name__}: {exc}".splitlines() or [type(exc).__name__])[0]
    out["wall_time_s"] = time.perf_counter() - start
    return out
