"""Evaluating designs: each design runs every scenario of the study, as sweep cases on Dask.

A design is a layout and values of the design variables.  Its run in one scenario is a sweep
:class:`~..sweep.spec.Case` with the sweep's case id (layout, scenario, settings, parameters),
run by the sweep's worker (:func:`..sweep.worker.run_case`, the normal run path) and stored by
the sweep's store under ``cases/<id>/``.  A case already recorded (``finished``, or ``failed``:
the model refused it, which would happen again) with the same FMUs is served from the store,
so a resumed or repeated study runs nothing twice.

A design is *valid* when every scenario finished without a validity warning
(:mod:`..validity`); an invalid design is infeasible in an optimisation, never a good point.
"""
from __future__ import annotations

import datetime as _dt
import math
from contextlib import contextmanager
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

from ..inputs.layout_names import LAYOUTS
from ..engine.registry import ALGORITHMS
from ..engine.status import RunStatus
from ..sweep import store
from ..sweep.spec import Case, case_id

DETERMINISTIC = (RunStatus.FINISHED, RunStatus.FAILED)
"""Recorded outcomes that a re-run would repeat (``timeout`` and ``error`` may not)."""


def _now():
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")


@dataclass(frozen=True)
class Design:
    """A layout and the values [SI] of the design variables."""

    layout: str
    values: tuple  # ((dotted name, value), ...) in the spec's order: hashable

    @classmethod
    def of(cls, layout, values):
        return cls(layout, tuple((k, float(v)) for k, v in values.items()))

    @property
    def parameters(self):
        return dict(self.values)


@dataclass
class Evaluation:
    """A design's key figures over the study's scenarios and what made it invalid."""

    design: Design
    figures: dict                 # "<scenario>:<figure>" -> float or None
    statuses: dict                # scenario -> run status
    case_ids: dict                # scenario -> case id
    problems: list = field(default_factory=list)  # one line each: failures, warnings

    @property
    def valid(self):
        return not self.problems

    def value(self, ref):
        v = self.figures.get(ref.key)
        return None if v is None or (isinstance(v, float) and math.isnan(v)) else float(v)


def _recorded(summary, used):
    """Whether a stored case can serve (a deterministic outcome with the same FMUs)."""
    if not summary or summary.get("status") not in DETERMINISTIC:
        return False
    return store.is_done({**summary, "status": RunStatus.FINISHED.value}, used)


@lru_cache(maxsize=1)
def figure_names():
    """The summary's key figures (taken at run time: new figures need no change here)."""
    from ..sweep.spec import key_figure_names
    return tuple(key_figure_names())


def evaluation_of(design, summaries, case_ids):
    """An :class:`Evaluation` from the stored summaries of a design's runs."""
    figures, statuses, problems = {}, {}, []
    for scenario, summary in summaries.items():
        statuses[scenario] = summary.get("status")
        if summary.get("status") != RunStatus.FINISHED:
            problems.append(f"{scenario}: {summary.get('status')}: {summary.get('message', '')}".strip())
        for w in summary.get("warnings", []):
            problems.append(f"{scenario}: {w.get('message') or w.get('what')}")
        for name in figure_names():
            figures[f"{scenario}:{name}"] = summary.get(name)
    return Evaluation(design, figures, statuses, case_ids, problems)


class Evaluator:
    """Runs designs through the sweep machinery (see the module docstring).

    Use :func:`session` to make one: it owns the folder lock, the FMU files, the manifest and
    (lazily: a study served entirely from the store starts no cluster) the Dask client.
    """

    def __init__(self, spec, out_dir, sha, start, invocation, progress=True):
        self.spec, self.out_dir, self.sha = spec, Path(out_dir), sha
        self._start = start          # () -> client, started on the first run needed
        self.invocation = invocation
        self.progress = progress
        self.ran = 0                 # cases run by this invocation
        self.served = 0              # cases served from the store

    def cases(self, design):
        """``{scenario: Case}`` of a design."""
        params = {**self.spec.fixed, **design.parameters}
        out = {}
        for name, run in self.spec.runs.items():
            cid = case_id(design.layout, run.scenario, self.spec.settings_of(name), params,
                          self.spec.layout_content(design.layout))
            out[name] = Case(cid, design.layout, params, design.parameters)
        return out

    def evaluate(self, designs, desc="evaluations"):
        """The :class:`Evaluation` of each design (in order); runs only what is not stored."""
        from ..sweep.client import case_fmus, case_settings, run_cases
        plan = [self.cases(d) for d in designs]
        summaries, jobs = {}, {}
        for cases in plan:
            for scenario, case in cases.items():
                if case.id in summaries or case.id in jobs:
                    continue
                fmus = case_fmus(self.sha, case.layout, self.spec.runs[scenario].steered)
                found = store.read_case(self.out_dir, case.id)
                if _recorded(found, fmus):
                    summaries[case.id] = found
                    self.served += 1
                else:
                    run = self.spec.runs[scenario]
                    jobs[case.id] = (case, run.scenario, case_settings(run), fmus)
        if jobs:
            client = self._start()
            from tqdm import tqdm
            bar = tqdm(total=len(jobs), unit="run", desc=desc, disable=not self.progress,
                       leave=False, smoothing=0.1)
            limit = max(run.time_limit for run in self.spec.runs.values())
            outcomes = run_cases(client, list(jobs.values()), limit)
            try:
                for case, scenario, outcome in outcomes:
                    summaries[case.id] = store.write_case(self.out_dir, case, outcome,
                                                          scenario.settle_from, self.invocation, _now())
                    self.ran += 1
                    bar.update(1)
            finally:
                outcomes.close()
                bar.close()
        return [evaluation_of(d, {s: summaries[c.id] for s, c in cases.items()},
                              {s: c.id for s, c in cases.items()})
                for d, cases in zip(designs, plan)]


def references(spec):
    """The paper's two designs under the study's fixed parameters: OE and balanced at their
    layout defaults (the design variables left at each layout's value)."""
    return [Design.of(layout, {}) for layout in LAYOUTS]


@contextmanager
def session(spec, out_dir, kind, scheduler=None, workers=None, fmu_dir=None, client=None,
            progress=True, say=None):
    """An :class:`Evaluator` over a locked study folder; records the invocation in
    ``manifest.json`` (state ``finished``, ``interrupted`` or ``failed``)."""
    from ..engine.fmu import extract_once
    from ..inputs.fmu_files import fmu_path, pneumatics_fmu_path
    from ..records.temp_folders import clean_dead
    from ..records.outdir import StoreFolder
    from ..sweep.client import (_ignore_sigint, _restore_sigint, check_workers, client_versions,
                                quiet_workers, record_failure, start_client)
    from ..sweep.worker import FMUFiles, read_fmus
    say = say or (lambda m: None)
    out_dir = Path(out_dir)
    with StoreFolder(out_dir, kind):  # resumed only if it holds this kind's files alone
        clean_dead()
        algorithm = next(iter(spec.runs.values())).algorithm
        files = {}
        if ALGORITHMS[algorithm].uses_fmus:
            files = {k: fmu_path(k, fmu_dir) for k in ("truck",) + LAYOUTS}
            files.update({name: pneumatics_fmu_path(layout, fmu_dir)
                          for name, layout in spec.layout_files.items()})
            if any(run.steered for run in spec.runs.values()):
                files["yaw"] = fmu_path("yaw", fmu_dir)
        for path in files.values():
            extract_once(path)  # a broken FMU file is refused here, not once per run on a worker
        payload = read_fmus(files.values()) if files else {}
        sha = {k: next(s for s, (n, _) in payload.items() if n == Path(p).name) for k, p in files.items()}
        manifest = store.read_manifest(out_dir) or {"invocations": []}
        manifest.update({"kind": kind, "spec": spec.describe(), "versions": {"client": client_versions()},
                         "fmus": {k: {"file": str(p), "sha256": sha[k]} for k, p in files.items()}})
        invocation = {"index": len(manifest["invocations"]), "started": _now(), "state": "running"}
        manifest["invocations"].append(invocation)
        store.write_manifest(out_dir, manifest)
        held = {"client": client, "cluster": None}

        def start():
            if held.get("ready"):
                return held["client"]
            if held["client"] is None:
                held["client"], held["cluster"] = start_client(scheduler, workers)
            c = held["client"]
            manifest["versions"]["workers"] = check_workers(c)
            invocation["scheduler"] = c.scheduler.address
            invocation["n_workers"] = len(c.scheduler_info().get("workers", {}))
            say(f"{kind}: {invocation['n_workers']} workers at {invocation['scheduler']}")
            if payload:
                c.register_plugin(FMUFiles(payload), name=FMUFiles.name)
            if not progress:
                quiet_workers(c)
            held["ready"] = True
            return c

        evaluator = Evaluator(spec, out_dir, sha, start, invocation["index"], progress)
        try:
            yield evaluator
            invocation["state"] = "finished"
        except BaseException as exc:
            record_failure(invocation, exc)
            raise
        finally:
            previous = _ignore_sigint()  # a second Ctrl-C must not cut the record short
            try:
                invocation.update({"finished": _now(), "ran": evaluator.ran, "served": evaluator.served})
                store.write_manifest(out_dir, manifest)
                if client is None and held["client"] is not None:
                    held["client"].close()
                if held["cluster"] is not None:
                    held["cluster"].close()
            finally:
                _restore_sigint(previous)


def run_study(kind, body, spec, out_dir, evaluator=None, progress=True, plots=True, **cluster):
    """``body(spec, out_dir, evaluator, progress, plots)`` in a :func:`session` (``cluster``:
    its scheduler, workers, fmu_dir, client, say), or with the given ``evaluator`` (tests);
    adds ``ran`` and ``served`` to the outcome."""
    out_dir = Path(out_dir)
    if evaluator is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
        return body(spec, out_dir, evaluator, progress, plots)
    with session(spec, out_dir, kind, progress=progress, **cluster) as ev:
        outcome = body(spec, out_dir, ev, progress, plots)
        outcome.update({"ran": ev.ran, "served": ev.served})
        return outcome
