"""The client side of a sweep: cluster, submission, recording, resume, progress and plots.

Without a scheduler address a :class:`distributed.LocalCluster` of worker *processes* with
one thread each is started (Python FMUs hold the GIL: threads would not run cases in
parallel).  With an address the same code runs on that cluster.  Cases are submitted as
futures and collected with :func:`distributed.as_completed`; the client alone writes files.

Time limits are enforced twice: inside the case (the master stops at the next recorded sample
past the limit, see :func:`.worker.run_case`) and, for a case stuck inside one FMU step, by a
watchdog on the client that cancels the future and restarts the worker once the case has
been processing for the limit plus a grace period.
"""
from __future__ import annotations

import datetime as _dt
import logging
import os
import threading
import time
import uuid
from pathlib import Path

from ..engine.registry import ALGORITHMS
from ..engine.status import RunStatus
from . import store
from .spec import SweepError, key_figure_names
from .worker import FMUFiles, read_fmus, run_case

log = logging.getLogger("pneumaroll.sweep")

TABLE_EVERY_S = 10.0  # rewrite the summary table at most this often while running
WATCHDOG_GRACE_S = 30.0


def _now():
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")


def client_versions():
    import dask
    import distributed
    import pandas

    from ..engine.single_run import versions
    out = versions()
    out.update({"dask": dask.__version__, "distributed": distributed.__version__,
                "pandas": pandas.__version__})
    return out


def resolve_fmus(spec, fmu_dir=None):
    """``{"truck": path, "oe": path, ...}`` of the FMUs the spec's layouts need."""
    from ..inputs.fmu_files import fmu_path, pneumatics_fmu_path
    from ..inputs.layout_files import resolve_layout
    out = {"truck": fmu_path("truck", fmu_dir)}
    out.update({name: pneumatics_fmu_path(resolve_layout(spec.plumbing(name)), fmu_dir)
                for name in spec.layouts})
    if spec.steered:
        out["yaw"] = fmu_path("yaw", fmu_dir)
    return out


def case_fmus(sha, layout, steered=False):
    """The checksums of a case's FMUs (:func:`.worker.run_case`'s ``fmus``, and what a
    recorded case must have used to be done): the truck, the layout's pneumatics and, for a
    steered case, the yaw plane."""
    if not sha:
        return {}
    used = {"truck": sha.get("truck"), "pneumatics": sha.get(layout)}
    if steered:
        used["yaw"] = sha["yaw"]
    return used


def quiet_distributed_logs():
    """distributed logs every scheduler and worker event at INFO; the progress bar says
    enough.  Warnings and errors still show."""
    for name in ("distributed", "distributed.scheduler", "distributed.nanny", "distributed.core",
                 "distributed.http.proxy", "distributed.worker"):
        logging.getLogger(name).setLevel(logging.WARNING)
    import warnings
    # The scheduler's HTTP endpoint moves to a free port when 8787 is taken; nothing to act on.
    warnings.filterwarnings("ignore", message=r"Port \d+ is already in use")


def quiet_workers(client):
    """No per-case log lines from the workers (:class:`.worker.QuietLogs`), for ``--quiet``;
    it applies to workers that join later too (a worker restarted by the watchdog)."""
    from .worker import QuietLogs
    client.register_plugin(QuietLogs(), name=QuietLogs.name)


def start_client(scheduler=None, workers=None, n_cases=None):
    """A connected :class:`distributed.Client` and the LocalCluster it owns (or None).

    Raises
    ------
    SweepError
        The scheduler cannot be reached.
    """
    from distributed import Client, LocalCluster
    quiet_distributed_logs()
    if scheduler:
        try:
            return Client(scheduler, timeout="20s"), None
        except (OSError, TimeoutError, ValueError) as exc:
            # ValueError: an address dask cannot parse (unknown scheme, no port).
            reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise SweepError(f"cannot connect to the Dask scheduler at {scheduler!r}: "
                             f"{reason}") from None
    n = workers or os.cpu_count() or 1
    if n_cases:
        n = max(1, min(n, n_cases))
    # Ctrl-C in a terminal reaches the whole process group: the workers would die of it
    # mid-case (with tracebacks) while the client records the interrupt.  Started with SIGINT
    # ignored, they inherit that (Python keeps an inherited SIG_IGN); the client stops them.
    previous = _ignore_sigint()
    try:
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                               dashboard_address=None, silence_logs=logging.ERROR)
    finally:
        _restore_sigint(previous)
    return Client(cluster), cluster


def check_workers(client):
    """Per-worker pneumaroll version; refuses a cluster whose workers lack pneumaroll."""
    import importlib.metadata
    try:
        found = client.run(importlib.metadata.version, "pneumaroll", on_error="return")
    except Exception as exc:  # noqa: BLE001 - any failure here means the workers are unusable
        raise SweepError(f"cannot query the Dask workers: {exc}") from None
    if not found:
        raise SweepError("the Dask cluster has no workers")
    bad = {w: v for w, v in found.items() if not isinstance(v, str)}
    if bad:
        worker, exc = next(iter(bad.items()))
        raise SweepError(f"worker {worker} cannot run pneumaroll ({type(exc).__name__}: {exc}); "
                         "install it there with 'pip install pneumaroll'")
    return found


class _Watchdog(threading.Thread):
    """Cancels futures processing longer than the time limit plus a grace period and
    restarts their worker (the only way to stop a Python FMU stuck inside a step).

    Not a second time limit: each case's :class:`~..engine.deadline.TimeLimit` is checked on
    its worker between steps (:func:`~.worker.run_case`).  This is the sweep's counterpart of
    the run guard's hang watchdog, which cannot serve here: the guard ends its own process
    (``os._exit``), while a stuck case must be ended from the client, through the scheduler,
    so that the sweep goes on with a fresh worker."""

    def __init__(self, client, futures, limit, poll=2.0):
        super().__init__(daemon=True, name="pneumaroll-sweep-watchdog")
        self.client, self.futures, self.limit, self.poll = client, futures, limit, poll
        self.seen = {}
        self.expired = set()
        self.stop = threading.Event()

    def run(self):
        budget = self.limit + max(WATCHDOG_GRACE_S, 0.2 * self.limit)
        while not self.stop.wait(self.poll):
            try:
                processing = self.client.processing()
            except Exception:  # noqa: BLE001 - the client is closing
                return
            now = time.monotonic()
            for worker, keys in processing.items():
                for key in keys:
                    first = self.seen.setdefault(key, now)
                    future = self.futures.get(key)
                    if future is not None and now - first > budget and key not in self.expired:
                        self.expired.add(key)
                        log.warning("case %s stuck for %.0f s: restarting %s", key, now - first, worker)
                        future.cancel()
                        try:
                            self.client.restart_workers([worker], raise_for_error=False)
                        except Exception as exc:  # noqa: BLE001
                            log.warning("could not restart %s: %s", worker, exc)


def _progress_bar(total, enabled):
    from tqdm import tqdm
    return tqdm(total=total, unit="case", desc="sweep", disable=not enabled, smoothing=0.1,
                bar_format="{desc}: {n}/{total} |{bar}| {elapsed}<{remaining}, {rate_fmt}{postfix}")


def run_sweep(spec, out_dir, scheduler=None, workers=None, fmu_dir=None, progress=True,
              client=None, plots=True, log_fn=None):
    """Run (or resume) a sweep; returns a dict describing what happened.

    Parameters
    ----------
    spec : SweepSpec
    out_dir : path
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://host:8786``); default: a LocalCluster.
    workers : int, optional
        Worker processes of the LocalCluster (default: CPU count, at most one per case).
    client : distributed.Client, optional
        Use this client (tests); neither ``scheduler`` nor ``workers`` then apply.
    progress : bool
        Show the tqdm bar (cases done, failed, rate).
    plots : bool or FigureOptions
        Draw the figures (in this format and resolution).

    Returns
    -------
    dict
        ``table`` (path), ``plots`` (paths), ``submitted`` (case ids run now), ``skipped``
        (already finished), ``counts`` (status -> number), ``invocation`` (its index).
    """
    from ..records.outdir import StoreFolder
    out_dir = Path(out_dir)
    # Locked (a second sweep into the same folder is refused), resumed only if it holds
    # a sweep's files and nothing else.
    with StoreFolder(out_dir, "sweep"):
        return _run_sweep(spec, out_dir, scheduler, workers, fmu_dir, progress, client, plots,
                          log_fn or (lambda m: None))


def _run_sweep(spec, out_dir, scheduler, workers, fmu_dir, progress, client, plots, say):
    from ..engine.fmu import extract_once
    from ..records.temp_folders import clean_dead
    clean_dead()
    fmu_files = resolve_fmus(spec, fmu_dir) if ALGORITHMS[spec.algorithm].uses_fmus else {}
    for path in fmu_files.values():
        extract_once(path)  # a broken FMU file is refused here, not once per case on a worker
    payload = read_fmus(fmu_files.values())
    sha = {kind: next(s for s, (name, _) in payload.items() if name == Path(p).name)
           for kind, p in fmu_files.items()}
    figures_all = key_figure_names()

    todo, skipped = [], []
    for case in spec.cases:
        used = case_fmus(sha, case.layout, spec.steered)
        (skipped if store.is_done(store.read_case(out_dir, case.id), used) else todo).append(case)

    manifest = store.read_manifest(out_dir) or {"invocations": []}
    manifest.setdefault("versions", {})["client"] = client_versions()
    manifest.update({"spec": spec.describe(),
                     "fmus": {k: {"file": str(p), "sha256": sha[k]} for k, p in fmu_files.items()},
                     "case_ids": [c.id for c in spec.cases],
                     "table": store.table_path(out_dir).name})
    invocation = {"index": len(manifest["invocations"]), "started": _now(), "scheduler": scheduler,
                  "submitted": [c.id for c in todo], "skipped": len(skipped), "state": "running"}
    counts = {}
    own_client = client is None
    cluster = None
    manifest["invocations"].append(invocation)
    try:
        store.write_manifest(out_dir, manifest)
        say(f"sweep: {len(spec.cases)} cases, {len(skipped)} already finished, {len(todo)} to run")
        if todo:
            if own_client:
                client, cluster = start_client(scheduler, workers, len(todo))
            manifest["versions"]["workers"] = check_workers(client)
            invocation["scheduler"] = client.scheduler.address
            invocation["n_workers"] = len(client.scheduler_info().get("workers", {}))
            say(f"sweep: {invocation['n_workers']} workers at {invocation['scheduler']}")
            client.register_plugin(FMUFiles(payload), name=FMUFiles.name)
            if not progress:
                quiet_workers(client)
            _collect(client, spec, todo, sha, out_dir, invocation["index"], progress,
                     figures_all, counts)
        invocation["state"] = "finished"
    except BaseException as exc:
        record_failure(invocation, exc)
        raise
    finally:
        # A second Ctrl-C must not cut the record short: the manifest would keep this
        # invocation as "running".
        previous = _ignore_sigint()
        try:
            invocation["finished"] = _now()
            # From what is on disk: an interrupt between a case's write and its count must
            # not leave the record one case short.
            invocation["counts"] = _recorded_counts(out_dir, invocation["index"])
            store.write_manifest(out_dir, manifest)
            table, df = store.write_table(spec, out_dir, figures_all)
            if own_client and client is not None:
                client.close()
            if cluster is not None:
                cluster.close()
        finally:
            _restore_sigint(previous)
    paths = []
    if plots:
        from .plots import settings_text, sweep_figures
        paths = sweep_figures(df, list(spec.swept), spec.figures, out_dir / "plots",
                              title=spec.scenario.name, settings=settings_text(spec),
                              options=plots if not isinstance(plots, bool) else None)
    totals = df["status"].value_counts().to_dict()
    return {"table": table, "plots": paths, "submitted": [c.id for c in todo],
            "skipped": [c.id for c in skipped], "counts": counts, "totals": totals,
            "invocation": invocation["index"], "frame": df}


def record_failure(invocation, exc):
    """Mark an invocation record ``interrupted`` (Ctrl-C) or ``failed`` with a one-line message."""
    if isinstance(exc, KeyboardInterrupt):
        invocation["state"] = "interrupted"
    else:
        invocation["state"] = "failed"
        invocation["message"] = f"{type(exc).__name__}: {exc}".splitlines()[0]


def _ignore_sigint():
    import signal
    if threading.current_thread() is not threading.main_thread():
        return None
    return signal.signal(signal.SIGINT, signal.SIG_IGN)


def _restore_sigint(previous):
    import signal
    if previous is not None:
        signal.signal(signal.SIGINT, previous)


def _recorded_counts(out_dir, invocation):
    """``{status: number}`` of the case summaries that invocation ``invocation`` wrote."""
    import json
    counts = {}
    for path in sorted(Path(out_dir).glob("cases/*/summary.json")):
        try:
            summary = json.loads(path.read_text())
        except (OSError, ValueError):
            continue  # a case being replaced right now: written atomically, read next time
        if isinstance(summary, dict) and summary.get("invocation") == invocation:
            counts[summary["status"]] = counts.get(summary["status"], 0) + 1
    return counts


def _collect(client, spec, todo, sha, out_dir, invocation, progress, figures_all, counts):
    """Submit the cases and record each as it completes, counting statuses into ``counts``."""
    settings = case_settings(spec)
    # The scenario travels with each task (a few hundred bytes): scattered data would be lost
    # with the workers holding it, and workers need no scenario files.
    jobs = [(case, spec.scenario, settings, case_fmus(sha, case.layout, spec.steered))
            for case in todo]
    bar = _progress_bar(len(todo), progress)
    last_table = time.monotonic()
    outcomes = run_cases(client, jobs, spec.time_limit)
    try:
        for case, _, outcome in outcomes:
            store.write_case(out_dir, case, outcome, spec.scenario.settle_from, invocation, _now())
            counts[outcome["status"]] = counts.get(outcome["status"], 0) + 1
            bar.set_postfix_str(f"failed {sum(v for k, v in counts.items() if k != 'finished')}",
                                refresh=False)
            bar.update(1)
            if time.monotonic() - last_table > TABLE_EVERY_S:
                store.write_table(spec, out_dir, figures_all)
                last_table = time.monotonic()
    finally:
        outcomes.close()
        bar.close()


def case_settings(spec):
    """The run settings :func:`.worker.run_case` takes, from a spec's fields."""
    return {"algorithm": spec.algorithm, "step": spec.step, "stop_time": spec.stop_time,
            "extrapolation": spec.extrapolation, "time_limit": spec.time_limit,
            "master_options": spec.master_options, "layouts": spec.layout_documents,
            # The semitrailer's roll plane is not carried to the workers in this version (its
            # FMUs are not among the files they get): the cases run its yaw plane, and the
            # tractor's figures are those of the coupled run (it is coupled one way).
            "vehicle": (spec.vehicle.without_trailer_roll_plane()
                        if spec.vehicle is not None else None)}


def run_cases(client, jobs, time_limit):
    """Submit ``(case, scenario, settings, fmus)`` jobs and yield ``(case, scenario, outcome)``
    as each completes (the outcome of :func:`.worker.run_case`, or a ``timeout``/``error``
    outcome made here).  Closing the generator (an interrupt) cancels what is still queued.
    Design studies (:mod:`..design`) submit through this too."""
    from distributed import as_completed
    token = uuid.uuid4().hex[:8]  # keys unique per invocation on a long-lived scheduler
    futures, by_key = {}, {}
    for case, scenario, settings, fmus in jobs:
        # pure=False: a failed case must be able to run again in a later invocation.
        # One key prefix for every case (the hex token ends it): Dask then treats the cases
        # as one task group and queues them on the scheduler, handing each to the next free
        # worker.  Prefixes per layout made it pin all OE cases to one worker and all
        # balanced ones to the other, and a worker death cost all its pre-assigned cases.
        f = client.submit(run_case, case, scenario, settings, fmus,
                          key=f"pneumaroll-case-{token}-{case.id}", pure=False, retries=0)
        futures[f] = (case, scenario)
        by_key[f.key] = f
    watchdog = _Watchdog(client, by_key, time_limit)
    watchdog.start()
    try:
        for future in as_completed(list(futures)):
            case, scenario = futures.pop(future)
            if future.status == "finished":
                outcome = future.result()
            elif future.cancelled() or future.key in watchdog.expired:
                outcome = {"status": RunStatus.TIMEOUT.value, "message": "exceeded the time limit inside one "
                           "FMU step; the worker was restarted"}
            else:  # e.g. KilledWorker after repeated worker deaths on this case
                exc = future.exception()
                outcome = {"status": RunStatus.ERROR.value, "message": f"{type(exc).__name__}: {exc}".splitlines()[0]}
            future.release()
            yield case, scenario, outcome
    finally:
        watchdog.stop.set()
        for f in futures:  # interrupted: do not leave work queued on a shared cluster
            f.cancel()
