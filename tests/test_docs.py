"""The README and docs/: every relative link resolves, every command-line example parses, and
the README's Python example runs and shows a co-simulation close to the reference."""
from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest

from pneumaroll.orchestrator.cli import CLIError, build_parser

REPO = Path(__file__).resolve().parent.parent
PAGES = [REPO / "README.md", REPO / "CHANGELOG.md"] + sorted((REPO / "docs").glob("*.md"))
LINK = re.compile(r"\]\(([^)\s]+)\)")
FENCE = re.compile(r"^(```|~~~)")
COMMAND = re.compile(r"^\s*(?:\$ )?(?:\S*/)?pneumaroll (?!\S+: )(.*)$")
"""A command line: ``pneumaroll ...``, not a message the program prints (``pneumaroll run: ...``)."""


def _anchor(heading):
    """GitHub's anchor of a Markdown heading."""
    text = re.sub(r"[^\w\- ]", "", heading.strip().lower())
    return text.replace(" ", "-")


def _anchors(page):
    return {_anchor(line.lstrip("#")) for line in page.read_text().splitlines()
            if line.startswith("#")}


def _links():
    for page in PAGES:
        for target in LINK.findall(page.read_text()):
            if not re.match(r"[a-z]+:", target):
                yield page, target


def test_there_are_pages_and_links():
    assert len(PAGES) >= 10 and sum(1 for _ in _links()) >= 30


@pytest.mark.parametrize("page, target", list(_links()),
                         ids=lambda v: v.name if isinstance(v, Path) else v)
def test_every_relative_link_resolves(page, target):
    path, _, anchor = target.partition("#")
    resolved = (page.parent / path).resolve() if path else page
    assert resolved.exists(), f"{page.name}: {target} does not exist"
    assert REPO in resolved.parents or resolved == REPO, f"{page.name}: {target} leaves the repository"
    if anchor and resolved.suffix == ".md":
        assert anchor in _anchors(resolved), f"{page.name}: no heading for #{anchor} in {path or page.name}"


def _examples():
    """Every ``pneumaroll ...`` line of the pages' code (indented blocks and fences)."""
    for page in PAGES:
        fenced = False
        # shell continuations joined into one line
        for line in page.read_text().replace("\\\n", " ").splitlines():
            if FENCE.match(line.strip()):
                fenced = not fenced
                continue
            if not (fenced or line.startswith("    ")):
                continue
            match = COMMAND.match(line)
            if match:
                command = match.group(1).split(" #")[0].split("&&")[0].strip()
                yield page.name, command


def test_there_are_command_examples():
    assert sum(1 for _ in _examples()) >= 25


@pytest.mark.parametrize("page, command", list(_examples()))
def test_every_command_example_parses(page, command):
    argv = shlex.split(command)
    try:
        args = build_parser().parse_args(argv)
    except CLIError as exc:
        pytest.fail(f"{page}: 'pneumaroll {command}' does not parse: {exc}")
    except SystemExit as exc:  # --help
        assert exc.code == 0
        return
    assert callable(args.func)


def test_the_readme_python_example_runs(fmus, monkeypatch):
    """The README's API example, as printed there: the co-simulation's roll stays within 1e-4
    of the reference's peak roll (the default configuration's documented accuracy)."""
    monkeypatch.setenv("PNEUMAROLL_FMU_DIR", str(Path(fmus["TruckMultibody"]).parent))
    text = (REPO / "README.md").read_text()
    code = re.search(r"```python\n(.*?)```", text, re.S).group(1)
    namespace = {}
    exec(compile(code, "README.md", "exec"), namespace)
    cosim, ref = namespace["cosim"], namespace["ref"]
    peak = abs(ref["truck.roll"]).max()
    assert cosim.success and abs(cosim["truck.roll"] - ref["truck.roll"]).max() <= 1e-4 * peak
