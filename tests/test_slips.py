"""A user's slips caught before they become results: mistyped names and options, numbers in
the wrong unit, missing scenario fields; each one line (exit 2) with the likely fix."""
from __future__ import annotations

import pytest

from pneumaroll.naming import did_you_mean
from pneumaroll.orchestrator.cli import main


def one_line_error(capsys, argv):
    code = main(argv)
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert code == 2, captured.err
    assert len(lines) == 1, lines
    assert "Traceback" not in captured.err
    return lines[0]


@pytest.mark.parametrize("name, valid, hint", [
    ("ML", ["ml", "mr", "rl"], "; did you mean 'ml'?"),        # case ignored
    ("eo", ["oe", "balanced"], "; did you mean 'oe'?"),        # two letters swapped
    ("r_phii", ["r_phi", "r_theta"], "; did you mean 'r_phi'?"),
    ("xyz", ["oe", "balanced"], ""),
])
def test_name_hints_ignore_case_and_catch_swapped_letters(name, valid, hint):
    assert did_you_mean(name, valid) == hint


@pytest.mark.parametrize("argv, message", [
    (["run", "static", "--layuot", "oe"], "unrecognized arguments: --layuot oe; did you mean '--layout'?"),
    (["run", "static", "--stpe=0.1"], "did you mean '--step'?"),
    (["params", "--jsno"], "did you mean '--json'?"),
    (["rnu", "static"], "invalid choice: 'rnu'"),
    (["run", "static", "--layout", "eo"], "unknown layout 'eo' (built in: oe, balanced, or a layout file); did you mean 'oe'?"),
])
def test_mistyped_options_and_names_get_a_suggestion(capsys, argv, message):
    line = one_line_error(capsys, argv)
    assert message in line
    if argv[0] == "rnu":
        assert line.endswith("did you mean 'run'?")


def test_a_node_in_capitals_suggests_the_layouts_own(tmp_path):
    from pneumaroll.orchestrator.inputs.layout_files import BUILTIN_DIR, LayoutFileError, read_layout
    path = tmp_path / "mine.toml"
    text = BUILTIN_DIR.joinpath("balanced.toml").read_text().replace('name = "balanced"', 'name = "mine"')
    path.write_text(text.replace('b = "rl"', 'b = "RL"', 1))
    with pytest.raises(LayoutFileError, match="unknown node 'RL'; did you mean 'rl'"):
        read_layout(path)
