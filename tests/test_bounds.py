"""The bounds on sizes (orchestrator/inputs/limits.py): one table, documented in docs/cli.md,
read by every command that takes a size, each refused in one line before anything is built and
moved with ``--limit NAME=VALUE``."""
from __future__ import annotations

import re
from pathlib import Path

import pytest
from matplotlib.figure import Figure

from pneumaroll.orchestrator.cli import main
from pneumaroll.orchestrator.inputs.limits import LIMITS, LimitError, check, overridden
from pneumaroll.orchestrator.report.figure_style import (FigureOptions, FigureOptionsError,
                                                         save_figure)

DOCS = Path(__file__).resolve().parent.parent / "docs" / "cli.md"


def test_the_bounds_table_in_the_docs_is_the_table_in_the_code():
    """docs/cli.md lists every bound with its smallest and default largest value."""
    rows = {m.group(1): (float(m.group(2).replace("_", "")), float(m.group(3).replace("_", "")))
            for m in re.finditer(r"^\| `(\w+)` \| ([\d.e+_-]+) \| ([\d.e+_-]+) \|", DOCS.read_text(),
                                 re.MULTILINE)}
    assert rows == {name: (float(b.low), float(b.high)) for name, b in LIMITS.items()}


@pytest.mark.parametrize("dpi, message", [
    ("0", "--dpi: must be a number >= 1, got 0.0"),
    ("nan", "--dpi: must be a finite number, got nan"),
    ("5000", "--dpi: 5000 is more than the limit of 1200 (figure resolution"),
])
def test_layout_dpi_is_refused_in_one_line_before_drawing(tmp_path, capsys, dpi, message):
    out = tmp_path / "oe.png"
    assert main(["layout", "oe", "--out", str(out), "--dpi", dpi]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1, err
    assert not out.exists()


@pytest.mark.parametrize("command", [["run", "bump", "--layout", "oe"], ["compare", "bump"],
                                     ["frequency-response", "--layout", "oe"]])
def test_every_plotting_command_bounds_dpi_before_running(tmp_path, capsys, command):
    out = tmp_path / "out"
    assert main([*command, "--dpi", "5000", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert "--limit dpi=N" in err and len(err.splitlines()) == 1, err
    assert not out.exists()


def test_a_figure_past_the_pixel_bound_is_refused_before_rendering(tmp_path):
    """A figure grows with what it shows: its pixels are bounded too (vector files are not)."""
    fig = Figure(figsize=(400, 300))
    with pytest.raises(FigureOptionsError, match="figure big.png .* --limit figure_pixels=N"):
        save_figure(tmp_path / "big.png", fig, dpi=100)
    assert not list(tmp_path.iterdir())
    with overridden({"figure_pixels": 2e9}), pytest.raises(FigureOptionsError, match="dpi"):
        FigureOptions("png", 1e4)  # one bound moved, the other still holds


def test_a_bound_on_a_whole_number_refuses_floats_and_flags():
    for value in (1e9, True, "12", float("nan")):
        with pytest.raises(LimitError, match="must be a whole number"):
            check("population", value, "population")
    assert check("population", 4, "population") == 4


@pytest.mark.parametrize("seed", [-5, 2**32, True])
def test_a_sweeps_random_seed_outside_the_bound_is_one_line(seed):
    """``[random] seed = -5`` (found by the fuzz test: numpy's ValueError) is refused in one
    line naming the key, like a study's seed."""
    from pneumaroll.orchestrator.sweep.spec import SweepError, from_dict as spec_from_dict
    doc = {"scenario": "static", "layouts": ["oe"], "stop_time": 0.5,
           "random": {"n": 2, "seed": seed, "parameters": {"truck.c_f": {"min": 1e4, "max": 2e4}}}}
    with pytest.raises(SweepError, match=r"random\.seed") as caught:
        spec_from_dict(doc)
    assert "\n" not in str(caught.value)
