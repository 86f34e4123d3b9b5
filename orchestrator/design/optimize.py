"""``pneumaroll optimize``: a Pareto front of key figures with pymoo's NSGA-II.

The design vector is the design variables in SI, plus, when the spec names several layouts,
one gene in ``[-0.5, n - 0.5]`` rounded to the layout's index (two genes that round alike are
one design, served once).  Each generation is asked of pymoo (``ask``), evaluated on Dask
(:mod:`.evaluate`) and told back (``tell``); pymoo only ever sees numbers.

Constraints (``G <= 0`` is feasible): the first counts what makes a design invalid (a run not
finished, a validity warning, an objective or constraint figure undetermined); then one per
``[[constraints]]`` entry.  pymoo's constrained domination puts every valid design ahead of
every invalid one, so an invalid run is never on the front.

Resume: pymoo's NSGA-II is deterministic for a seed and the evaluations it is told, and every
evaluation is in the store.  A resumed study therefore replays the generations that completed
(served from the store in well under a second each) and goes on from the first incomplete one,
running only what is missing; it ends with the front an uninterrupted study gives.
``generations.json`` records each completed generation.

The front is the non-dominated set of *all* valid designs evaluated (not only of the last
population).
"""
from __future__ import annotations

import math

import numpy as np

from ..records import storage
from .display import shown_parameters
from .evaluate import Design, references, run_study
from .spec import require_optimize

PENALTY = 1e12
"""Objective value of a design whose figure is undetermined (it is infeasible anyway)."""


class Problem:
    """The numeric problem of a spec: bounds, decoding, objective and constraint matrices."""

    def __init__(self, spec):
        self.spec = spec
        self.multi = len(spec.layouts) > 1
        low = [b.low for b in spec.bounds] + ([-0.5] if self.multi else [])
        high = [b.high for b in spec.bounds] + ([len(spec.layouts) - 0.5] if self.multi else [])
        self.xl, self.xu = np.array(low), np.array(high)

    def decode(self, x):
        values = {b.name: float(v) for b, v in zip(self.spec.bounds, x)}
        if self.multi:
            index = int(np.clip(np.rint(x[-1]), 0, len(self.spec.layouts) - 1))
            return Design.of(self.spec.layouts[index], values)
        return Design.of(self.spec.layouts[0], values)

    def rows(self, evaluation):
        """``(F, G, reasons)`` of one evaluation (see the module docstring); ``reasons`` says
        why the design is infeasible (invalid runs, undetermined figures, violated constraints),
        empty when it is feasible."""
        problems = list(evaluation.problems)
        F = []
        for o in self.spec.objectives:
            v = evaluation.value(o.ref)
            if v is None:
                problems.append(f"{o.ref.key} undetermined")
                F.append(PENALTY)
            else:
                F.append(-v if o.sense == "max" else v)
        G, violated = [0.0], []
        for c in self.spec.constraints:
            v = evaluation.value(c.ref)
            if v is None:
                problems.append(f"{c.ref.key} undetermined")
                G.append(0.0)
                continue
            over = max((c.min - v) if c.min is not None else -math.inf,
                       (v - c.max) if c.max is not None else -math.inf)
            G.append(over)
            if over > 0:
                violated.append(f"{c.ref.key} = {v:.4g} outside "
                                f"[{'' if c.min is None else f'{c.min:g}'}, {'' if c.max is None else f'{c.max:g}'}]")
        G[0] = float(len(problems))
        return F, G, problems + violated

    def matrices(self, evaluations):
        rows = [self.rows(e) for e in evaluations]
        return (np.array([r[0] for r in rows], float), np.array([r[1] for r in rows], float),
                [r[2] for r in rows])

    def objectives_shown(self, F):
        """Objective values with their sense undone (the figures themselves)."""
        return [(-f if o.sense == "max" else f) for o, f in zip(self.spec.objectives, F)]


def nsga2(spec, problem):
    """pymoo's NSGA-II set up for this spec (seeded)."""
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.core.problem import Problem as PymooProblem
    from pymoo.termination import get_termination
    numeric = PymooProblem(n_var=len(problem.xl), n_obj=len(spec.objectives),
                           n_ieq_constr=1 + len(spec.constraints), xl=problem.xl, xu=problem.xu)
    algorithm = NSGA2(pop_size=spec.optimize["population"])
    algorithm.setup(numeric, termination=get_termination("n_gen", spec.optimize["generations"]),
                    seed=spec.seed, verbose=False)
    return algorithm, numeric


def non_dominated(F):
    """Indices of the non-dominated rows of ``F`` (pymoo's sorting)."""
    from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting
    if not len(F):
        return np.array([], int)
    return np.asarray(NonDominatedSorting().do(F, only_non_dominated_front=True), int)


def run_optimize(spec, out_dir, progress=True, plots=True, evaluator=None, **cluster):
    """Run (or resume) an optimisation; returns a dict of what it wrote and found.

    ``cluster``: ``scheduler``, ``workers``, ``fmu_dir``, ``client``, ``say`` (as for a sweep);
    ``evaluator`` (tests) replaces the Dask evaluation by any object with
    ``evaluate(designs, desc)`` returning :class:`~.evaluate.Evaluation` objects.
    """
    require_optimize(spec)
    return run_study("optimize", _optimize, spec, out_dir, evaluator, progress, plots, **cluster)


def _optimize(spec, out_dir, ev, progress, plots):
    from pymoo.core.evaluator import Evaluator as PymooEvaluator
    from pymoo.problems.static import StaticProblem
    from tqdm import tqdm
    problem = Problem(spec)
    refs = dict(zip(("oe", "balanced"), ev.evaluate(references(spec), desc="references")))
    algorithm, numeric = nsga2(spec, problem)
    archive = {}  # design -> (evaluation, F, G, problems, generation)
    generations = []
    bar = tqdm(total=spec.optimize["generations"], unit="gen", desc="generations",
               disable=not progress)
    try:
        while algorithm.has_next():
            pop = algorithm.ask()
            X = pop.get("X")
            designs = [problem.decode(x) for x in X]
            evaluations = ev.evaluate(designs, desc=f"generation {len(generations) + 1}")
            F, G, problems = problem.matrices(evaluations)
            PymooEvaluator().eval(StaticProblem(numeric, F=F, G=G), pop)
            algorithm.tell(infills=pop)
            for d, e, f, g, p in zip(designs, evaluations, F, G, problems):
                archive.setdefault(d, (e, f, g, p, len(generations)))
            generations.append({"generation": len(generations) + 1, "X": X.tolist(),
                                "F": F.tolist(), "G": G.tolist(),
                                "valid": int(sum(not p for p in problems)),
                                "case_ids": [e.case_ids for e in evaluations]})
            storage.write_json(out_dir / "generations.json", {"completed": len(generations),
                                                              "generations": generations})
            bar.set_postfix_str(f"valid {sum(1 for v in archive.values() if not v[3])}/{len(archive)}",
                                refresh=False)
            bar.update(1)
    finally:
        bar.close()
    return write_outputs(spec, out_dir, problem, archive, refs, len(generations), plots)


def front_scale(front_F):
    """Per objective: the front's range, or where it has none (a one-design front) the size
    of its value, so that objectives in different units can be compared."""
    span = np.ptp(front_F, axis=0)
    size = np.abs(front_F).max(axis=0)
    return np.where(span > 0, span, np.where(size > 0, size, 1.0))


def _chosen(front_F, objectives):
    """Labels of the designs a reader looks at first: the best of each objective and the
    compromise (nearest the ideal point with the objectives scaled to the front's range)."""
    labels = {}
    for j, o in enumerate(objectives):
        labels.setdefault(int(np.argmin(front_F[:, j])), []).append(
            f"{'lowest' if o.sense == 'min' else 'highest'} {o.ref.figure} ({o.ref.scenario})")
    scaled = (front_F - front_F.min(axis=0)) / front_scale(front_F)
    labels.setdefault(int(np.argmin(np.linalg.norm(scaled, axis=1))), []).append("compromise")
    return {i: "; ".join(v) for i, v in sorted(labels.items())}


def distance_to_front(ref_F, front_F):
    """How far a reference design lies from the front, in the front's own scale.

    Returns ``{"dominated_by": number of front designs at least as good in every objective and
    better in one, "distance": smallest Euclidean distance with each objective divided by the
    front's range, "nearest": index of that front design}``."""
    if ref_F is None or not len(front_F):
        return None
    better = np.all(front_F <= ref_F, axis=1) & np.any(front_F < ref_F, axis=1)
    d = np.linalg.norm((front_F - ref_F) / front_scale(front_F), axis=1)
    return {"dominated_by": int(better.sum()), "distance": float(d.min()), "nearest": int(np.argmin(d))}


def write_outputs(spec, out_dir, problem, archive, refs, n_generations, plots):
    import pandas as pd
    designs = list(archive)
    valid = [d for d in designs if not archive[d][3]]
    F = np.array([archive[d][1] for d in valid]).reshape(len(valid), len(spec.objectives))
    front_idx = non_dominated(F)
    front = [valid[i] for i in front_idx]
    front_F = F[front_idx] if len(front_idx) else F[:0]
    order = np.argsort(front_F[:, 0]) if len(front) else []
    front, front_F = [front[i] for i in order], front_F[order] if len(front) else front_F
    chosen = _chosen(front_F, spec.objectives) if len(front) else {}

    def record(design, e, f=None, problems=()):
        row = {"layout": design.layout}
        row.update(shown_parameters(design.parameters))
        for o in spec.objectives:
            unit = o.ref.unit
            row[f"{o.ref.key}" + (f" [{unit}]" if unit != "-" else "")] = e.value(o.ref)
        for c in spec.constraints:
            unit = c.ref.unit
            row[f"{c.ref.key}" + (f" [{unit}]" if unit != "-" else "")] = e.value(c.ref)
        row["valid"] = not problems
        row["problems"] = "; ".join(problems)
        row["case_ids"] = " ".join(e.case_ids.values())
        return row

    rows = []
    for i, d in enumerate(front):
        e = archive[d][0]
        rows.append({"label": chr(ord("A") + list(chosen).index(i)) if i in chosen else "",
                     "chosen_as": chosen.get(i, ""), **record(d, e), "generation": archive[d][4] + 1})
    pareto = pd.DataFrame(rows)
    storage_csv(out_dir / "pareto.csv", pareto)
    everything = pd.DataFrame([{**record(d, archive[d][0], problems=archive[d][3]),
                                "generation": archive[d][4] + 1} for d in designs])
    storage_csv(out_dir / "evaluations.csv", everything)

    ref_rows = {}
    for name, e in refs.items():
        f, _, problems = problem.rows(e)
        ref_rows[name] = {"objectives": {o.ref.key: e.value(o.ref) for o in spec.objectives},
                          "valid": not problems, "problems": problems,
                          "distance_to_front": distance_to_front(None if problems else np.array(f), front_F)}
    document = {
        "seed": spec.seed, "generations": n_generations, "population": spec.optimize["population"],
        "evaluations": len(designs), "valid": len(valid),
        "objectives": [{"figure": o.ref.key, "sense": o.sense, "unit": o.ref.unit} for o in spec.objectives],
        "front": [{"label": r["label"], "chosen_as": r["chosen_as"], "layout": d.layout,
                   "parameters": d.parameters, "parameters_shown": shown_parameters(d.parameters),
                   "objectives": {o.ref.key: archive[d][0].value(o.ref) for o in spec.objectives},
                   "case_ids": archive[d][0].case_ids}
                  for r, d in zip(rows, front)],
        "references": ref_rows,
    }
    storage.write_json(out_dir / "pareto.json", document)
    paths = []
    if plots:
        from ..report.figure_style import options_from
        from .plots import pareto_figure
        options = options_from(plots)
        paths.append(pareto_figure(spec, problem, archive, front, chosen, refs,
                                   options.path(out_dir / "plots", "pareto"), options.dpi))
    from .report import optimize_report
    report = out_dir / "report.md"
    storage.write_text(report, optimize_report(spec, document, pareto))
    return {"pareto": out_dir / "pareto.csv", "json": out_dir / "pareto.json", "report": report,
            "plots": paths, "front": front, "front_F": front_F, "document": document,
            "evaluations": len(designs)}


def storage_csv(path, frame):
    """A DataFrame as CSV, written atomically."""
    with storage.atomic_path(path) as tmp:
        frame.to_csv(tmp, index=False)
