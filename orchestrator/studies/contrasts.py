"""Several layouts in one comparison: which run, in which order, and the paper's conclusions
judged for each of them against OE ("balanced vs OE", "my_layout vs OE").

The paper's checks (:mod:`..report.conclusions`) compare an OE run with a balanced one; any
other layout is judged by the same checks in the balanced run's place, and its name replaces
the word "balanced" in the statements and the evidence.
"""
from __future__ import annotations

import re

from pneumaroll.layout import BASELINE, BUILTIN_NAMES  # BASELINE: the others are judged against it

from ..inputs.layout_files import LayoutFileError, resolve_layout


def ordered(layouts):
    """Layout names in the order of a comparison: OE, balanced, then the others as given."""
    first = [name for name in BUILTIN_NAMES if name in layouts]
    return first + [name for name in layouts if name not in first]


def resolve_all(sources, layouts=None):
    """``(plumbing, sources)``: every layout of a comparison read and checked, by name, and the
    sources (``[(scenario, {layout spec: package})]``) keyed by layout names.  ``layouts``
    (names, files or Layouts) replaces each scenario's own list."""
    plumbing, out = {}, []
    for scenario, packages in sources:
        if layouts is not None and any(p is not None for p in packages.values()):
            raise LayoutFileError("--layouts does not apply to SSP packages (each package holds "
                                  "its layout's FMU)")
        specs = list(layouts) if layouts is not None else list(packages)
        named = {}
        for spec in specs:
            layout = resolve_layout(spec)
            known = plumbing.setdefault(layout.name, layout)
            if known != layout:
                raise LayoutFileError(f"two different layouts named {layout.name!r} in one "
                                      "comparison; rename one")
            if layout.name in named:
                raise LayoutFileError(f"layout {layout.name!r} is given twice")
            named[layout.name] = packages.get(spec) if layouts is None else None
        out.append((scenario, named))
    return plumbing, out


def contrast_verdicts(judged, evaluate):
    """``{layout: verdicts}``: the paper's conclusions for each layout against OE, from
    ``judged`` (``{scenario: {layout: (result, summary)}}``, each holding OE)."""
    others = ordered({lay for runs in judged.values() for lay in runs} - {BASELINE})
    out = {}
    for layout in others:
        runs = {name: {BASELINE: pair[BASELINE], "balanced": pair[layout]}
                for name, pair in judged.items() if layout in pair}
        verdicts = evaluate(runs)
        out[layout] = verdicts if layout == "balanced" else _renamed(verdicts, layout)
    return out


def _renamed(verdicts, layout):
    """The verdicts with ``layout`` in the balanced run's place, said so."""
    def say(text):
        return re.sub(r"\b[Bb]alanced\b", layout, text)
    return [{**v, "statement": say(v["statement"]),
             "scenarios": {name: {**s, "evidence": [say(e) for e in s["evidence"]]}
                           for name, s in v["scenarios"].items()}} for v in verdicts]


def verdict_sections(verdicts, level="##"):
    """Markdown lines of the verdicts of one comparison against OE."""
    lines = []
    for v in verdicts:
        lines += [f"{level} {v['number']}. {v['statement']}", "", f"**Verdict: {v['verdict']}**", ""]
        for name, s in v["scenarios"].items():
            lines.append(f"- {name}: {s['verdict']}")
            lines += [f"  - {e}" for e in s["evidence"]]
        lines.append("")
    return lines


def contrast_sections(contrasts):
    """Markdown lines: one section per layout judged against OE, with a summary table."""
    numbers = [v["number"] for v in next(iter(contrasts.values()))]
    lines = ["## Verdicts per layout against OE", "",
             "| conclusion | " + " | ".join(f"{lay} vs OE" for lay in contrasts) + " |",
             "|" + "---|" * (len(contrasts) + 1)]
    for k, number in enumerate(numbers):
        lines.append(f"| {number} | " + " | ".join(v[k]["verdict"] for v in contrasts.values())
                     + " |")
    lines.append("")
    for layout, verdicts in contrasts.items():
        lines += [f"## {layout} vs OE", ""] + verdict_sections(verdicts, level="###")
    return lines
