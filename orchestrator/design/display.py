"""Design variables and key figures in display units, for tables, figures and the report.

Parameters are shown in the paper's units (:data:`pneumaroll.units.DISPLAY_UNITS`: in, psi,
lbf/in, ...); key figures carry their unit in their name (``peak_roll_deg``) and are shown so,
except air mass, shown in grams (an airspring holds about 85 g; kilograms read as zeros).
"""
from __future__ import annotations

from pneumaroll.units import display_unit

from ..inputs.overrides import unit_of
from .spec import figure_unit

FIGURE_SCALES = {"kg": ("g", 1e3)}
"""Figure unit -> (shown unit, shown per figure unit)."""


def parameter_unit(dotted):
    """``(shown unit, function SI -> shown)`` of a design variable."""
    if dotted.startswith("scenario."):
        from ..inputs.scenarios import field_unit
        _, name, fld = dotted.split(".")
        si = field_unit(name, fld)
    else:
        si = unit_of(dotted)[0]
    unit = display_unit(si) if si else None
    if unit is None:
        return (si if si and si != "1" else "-"), (lambda v: v)
    return unit.name, unit.from_si


def shown_parameters(values):
    """``{"name [unit]": shown value}`` of ``{dotted: SI value}``."""
    out = {}
    for dotted, value in values.items():
        unit, convert = parameter_unit(dotted)
        out[f"{dotted} [{unit}]"] = float(convert(value))
    return out


def figure_display(ref):
    """``(shown unit, factor)`` of a key figure."""
    unit = figure_unit(ref.figure)
    return FIGURE_SCALES.get(unit, (unit, 1.0))


def figure_words(ref):
    """An axis label: the figure in words, its scenario and its shown unit."""
    from ..sweep.plots import FIGURE_LABELS
    words = FIGURE_LABELS.get(ref.figure, (ref.figure.replace("_", " "),))[0]
    unit = figure_display(ref)[0]
    return f"{words}, {ref.scenario}" + (f" [{unit}]" if unit != "-" else "")


def parameter_label(dotted):
    """A design variable on a chart: its description in words and its shown unit
    (``"roll arm [in]"``), never the dotted name alone (that only where it has no description)."""
    from ..sweep.plots import parameter_words
    unit = parameter_unit(dotted)[0]
    return parameter_words(dotted) + (f" [{unit}]" if unit != "-" else "")
