"""``pneumaroll sensitivity``: global sensitivity of key figures with SALib.

Sobol: Saltelli's scheme through SALib's Sobol' sequence (``SALib.sample.sobol``, ``N (D + 2)``
evaluations without second-order terms), first-order ``S1`` and total ``ST`` indices with
bootstrap confidence intervals (``SALib.analyze.sobol``).  Morris: ``N`` trajectories of
``D + 1`` points (``SALib.sample.morris``), ``mu*`` with its confidence interval and ``sigma``
(``SALib.analyze.morris``).  Both seeded by the spec's seed.

With several layouts, each layout gets the whole sample and its own indices.  Every sample is
evaluated through :mod:`.evaluate` (the normal run path, stored and served like sweep cases);
the estimators need a value at every sample, so a figure undetermined at any sample has no
indices (the table says why), and the number of samples with validity warnings is reported
beside the indices (the indices include them: they are the model's answer, but the answer of
a model beyond its validity).  Indices that sampling noise has made meaningless (outside
[0, 1], or ``S1`` above ``ST``: :func:`index_problems`) are flagged in the report and in one
logged warning, with the advice to increase N.
"""
from __future__ import annotations

import logging

import numpy as np

from ..records import storage
from .evaluate import Design, run_study
from .optimize import storage_csv
from .spec import require_sensitivity


def salib_problem(spec):
    return {"num_vars": len(spec.bounds), "names": spec.names,
            "bounds": [[b.low, b.high] for b in spec.bounds]}


def sample(spec):
    """The sample matrix (rows: designs, SI) of the spec's method and seed."""
    problem = salib_problem(spec)
    s = spec.sensitivity
    if s["method"] == "sobol":
        from SALib.sample import sobol
        return sobol.sample(problem, s["samples"], calc_second_order=False, scramble=True,
                            seed=spec.seed)
    from SALib.sample import morris
    return morris.sample(problem, s["samples"], num_levels=s["levels"], seed=spec.seed)


def analyse(spec, X, Y):
    """``{measure: array over parameters}`` of one output ``Y`` at the samples ``X``."""
    problem = salib_problem(spec)
    s = spec.sensitivity
    if s["method"] == "sobol":
        from SALib.analyze import sobol
        out = sobol.analyze(problem, Y, calc_second_order=False, num_resamples=s["resamples"],
                            conf_level=0.95, seed=spec.seed)
        return {k: np.asarray(out[k]) for k in ("S1", "S1_conf", "ST", "ST_conf")}
    from SALib.analyze import morris
    out = morris.analyze(problem, X, Y, num_resamples=s["resamples"], conf_level=0.95,
                         num_levels=s["levels"], seed=spec.seed)
    return {k: np.asarray(out[k]) for k in ("mu_star", "mu_star_conf", "mu", "sigma")}


INDEX_SLACK = 0.05
"""How far outside [0, 1] a Sobol index may lie before it is flagged: the estimators scatter
indices of a parameter that does not matter slightly below 0 at any N, and below 0.05 the
report calls a parameter one that does not matter (:data:`.report.MATTERS`)."""


def index_problems(names, indices):
    """Sentences about the Sobol indices of one figure that sampling noise has made
    meaningless (an empty list when there are none, and always for Morris): an index outside
    [0, 1] by more than :data:`INDEX_SLACK`, or a first-order index above the total one by more
    than its own confidence interval (``S1 > ST + S1_conf``; in exact arithmetic
    ``S1 <= ST``).  Both shrink with N, so the cure is a larger N."""
    if "S1" not in indices:
        return []
    out = []
    for n, name in enumerate(names):
        s1, st, conf = (float(indices[k][n]) for k in ("S1", "ST", "S1_conf"))
        for label, value in (("S1", s1), ("ST", st)):
            if not -INDEX_SLACK <= value <= 1 + INDEX_SLACK:
                out.append(f"{label} of {name} is {value:.3g}, outside [0, 1]")
        if s1 > st + conf:
            out.append(f"S1 of {name} ({s1:.3g}) exceeds its ST ({st:.3g}) by more than its "
                       f"confidence interval ({conf:.2g})")
    return out


def _warn_unreliable(spec, summary):
    """One logged warning for the whole study when any figure's indices are unreliable."""
    flagged = {key: v["problems"] for key, v in summary.items() if v.get("problems")}
    if flagged:
        key, problems = next(iter(flagged.items()))
        more = sum(map(len, flagged.values())) - 1
        logging.getLogger("pneumaroll.sensitivity").warning(
            f"sensitivity: indices unreliable at N = {spec.sensitivity['samples']} ({key}: "
            f"{problems[0]}{f'; {more} more in report.md' if more else ''}); increase N")


def run_sensitivity(spec, out_dir, progress=True, plots=True, evaluator=None, **cluster):
    """Run (or resume) a sensitivity study; returns a dict of what it wrote.

    ``cluster``: ``scheduler``, ``workers``, ``fmu_dir``, ``client``, ``say`` (as for a sweep);
    ``evaluator`` (tests) replaces the Dask evaluation by any object with
    ``evaluate(designs, desc)`` returning :class:`~.evaluate.Evaluation` objects.
    """
    require_sensitivity(spec)
    return run_study("sensitivity", _sensitivity, spec, out_dir, evaluator, progress, plots, **cluster)


def _sensitivity(spec, out_dir, ev, progress, plots):
    import pandas as pd
    X = sample(spec)
    s = spec.sensitivity
    rows, summary = [], {}
    for layout in spec.layouts:
        designs = [Design.of(layout, dict(zip(spec.names, x))) for x in X]
        evaluations = ev.evaluate(designs, desc=f"{layout} samples")
        invalid = sum(1 for e in evaluations if not e.valid)
        for ref in s["figures"]:
            values = [e.value(ref) for e in evaluations]
            key = f"{layout} {ref.key}"
            base = {"layout": layout, "figure": ref.key, "unit": ref.unit, "samples": len(X),
                    "invalid_samples": invalid}
            missing = sum(v is None for v in values)
            Y = np.array([np.nan if v is None else v for v in values])
            if missing or not np.all(np.isfinite(Y)):
                why = f"undetermined at {missing} of {len(X)} samples"
                rows += [{**base, "parameter": n, "why": why} for n in spec.names]
                summary[key] = {"why": why}
                continue
            if np.ptp(Y) == 0:
                why = "the same value at every sample (no variance to apportion)"
                rows += [{**base, "parameter": n, "why": why} for n in spec.names]
                summary[key] = {"why": why}
                continue
            indices = analyse(spec, X, Y)
            rank_by = "ST" if s["method"] == "sobol" else "mu_star"
            ranks = np.argsort(-indices[rank_by]).argsort() + 1
            for n, name in enumerate(spec.names):
                rows.append({**base, "parameter": name, "rank": int(ranks[n]),
                             **{k: float(v[n]) for k, v in indices.items()}, "why": "",
                             "mean": float(Y.mean()), "std": float(Y.std())})
            summary[key] = {"mean": float(Y.mean()), "std": float(Y.std()),
                            "ranking": [spec.names[i] for i in np.argsort(-indices[rank_by])],
                            "problems": index_problems(spec.names, indices)}
    _warn_unreliable(spec, summary)
    frame = pd.DataFrame(rows)
    measures = (["S1", "S1_conf", "ST", "ST_conf"] if s["method"] == "sobol"
                else ["mu_star", "mu_star_conf", "mu", "sigma"])
    for col in measures + ["rank"]:
        if col not in frame:
            frame[col] = np.nan
    frame = frame[["layout", "figure", "unit", "parameter", "rank", *measures, "samples",
                   "invalid_samples", "why"]]
    storage_csv(out_dir / "sensitivity.csv", frame)
    document = {"method": s["method"], "seed": spec.seed, "samples": s["samples"],
                "evaluations_per_layout": len(X), "parameters": spec.names,
                "bounds": {b.name: [b.low, b.high] for b in spec.bounds},
                "figures": summary,
                "indices": frame.replace({np.nan: None}).to_dict(orient="records")}
    storage.write_json(out_dir / "sensitivity.json", document)
    paths = []
    if plots:
        from ..report.figure_style import options_from
        from .display import figure_words
        from .plots import sensitivity_figure
        options = options_from(plots)
        for layout in spec.layouts:
            for ref in s["figures"]:
                part = frame[(frame["layout"] == layout)]
                if part[part["figure"] == ref.key]["why"].astype(bool).all():
                    continue
                stem = f"sensitivity-{layout}-{ref.scenario}-{ref.figure}"
                paths.append(sensitivity_figure(part, s["method"], ref.key,
                                                f"{figure_words(ref)}, {layout}: {'Sobol' if s['method'] == 'sobol' else 'Morris'} indices, "
                                                f"{len(X)} runs", options.path(out_dir / "plots", stem),
                                                options.dpi))
    from .report import sensitivity_report
    report = out_dir / "report.md"
    storage.write_text(report, sensitivity_report(spec, document, frame))
    return {"table": out_dir / "sensitivity.csv", "json": out_dir / "sensitivity.json",
            "report": report, "plots": paths, "frame": frame, "document": document,
            "evaluations": len(X) * len(spec.layouts)}
