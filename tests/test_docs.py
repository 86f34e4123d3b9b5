"""The README and docs/: every relative link resolves, every command-line example parses and
runs as written (runs cut to 1 s; what is not run says why and which test covers its kind), the
C-host and fmpy recipes run as written and print what the pages say, and the README's Python
example runs and shows a co-simulation close to the reference."""
from __future__ import annotations

import itertools
import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from pneumaroll.orchestrator.cli import CLIError, build_parser
from test_fmi3 import fmus3  # noqa: F401  (a fixture)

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


# --------------------------------------------------------------- the pages' recipes, run
COMMAND_WORDS = ("pneumaroll", "fmpy", "python", "python3", "make", "git", "fmucontainer",
                 "venv/bin/", ".venv/bin/", "./host", "build/fmusim/", "pip", "cd ", "export ",
                 "PNEUMAROLL_", "LD_LIBRARY_PATH=")
"""How a shell command line of a page's code blocks begins (Python and TOML blocks aside)."""


def _code_blocks(page):
    """``(language, text)`` of every code block of a page: fenced blocks with their info
    string, indented blocks (after a blank line) as language ``""``."""
    lines = page.read_text().splitlines() + [""]
    blocks, block, fence, blank = [], None, None, True
    for line in lines:
        if fence is not None:
            if FENCE.match(line.strip()):
                blocks.append((fence, "\n".join(block) + "\n"))
                fence, block = None, None
            else:
                block.append(line)
        elif FENCE.match(line.strip()):
            fence, block = line.strip()[3:].strip(), []
        elif line.startswith("    ") and (block is not None or blank):
            block = (block or []) + [line[4:]]
        elif block is not None:
            blocks.append(("", "\n".join(block) + "\n"))
            block = None
        blank = not line.strip()
    return blocks


def _block(page, marker):
    """The one code block of ``page`` that holds ``marker``."""
    found = [text for _, text in _code_blocks(REPO / page) if marker in text]
    assert len(found) == 1, f"{page}: {len(found)} code blocks hold {marker!r}"
    return found[0]


def _shell_lines():
    """``(page, line)`` of every shell command line of the pages' code blocks (continuations
    joined, prompts ``$ `` dropped)."""
    for page in PAGES:
        for language, text in _code_blocks(page):
            if language not in ("", "sh", "bash", "shell"):
                continue
            for line in text.replace("\\\n", " ").splitlines():
                line = line.strip().removeprefix("$ ")
                if line.startswith(COMMAND_WORDS) and not re.match(r"pneumaroll[.:]", line):
                    yield page.name, line  # (a logger's or a message's prefix is output)


def _recipe_env(tmp_path, fmu_folder):
    """A folder laid out like the checkout for a recipe (``fmus/`` and ``build/fmus``), and an
    environment whose ``python`` is this interpreter."""
    (tmp_path / "build").mkdir()
    (tmp_path / "build" / "fmus").symlink_to(fmu_folder, target_is_directory=True)
    (tmp_path / "fmus").symlink_to(REPO / "fmus", target_is_directory=True)
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}")
    env.pop("PNEUMAROLL_FMU_DIR", None)
    return env


def _printed_roll(text):
    return float(re.search(r"roll\(1 s\) = (\S+?),? ", text).group(1))


@pytest.mark.parametrize("host, fmu", [("c_host.c", "TruckMultibody"),
                                       ("c_host3.c", "TruckMultibody_fmi3")])
def test_the_c_host_recipes_run_as_written(fmus, fmus3, tmp_path, host, fmu):
    """docs/hosts.md's C-host recipe, compiled and run as printed (zig's cc, the value
    references looked up by name): the roll it prints is fmpy's, and the one the page says."""
    recipe = _block("docs/hosts.md", f"fmus/examples/{host}")
    env = _recipe_env(tmp_path, Path(fmus["TruckMultibody"]).parent)
    proc = subprocess.run(["bash", "-euo", "pipefail", "-c", recipe], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    from test_native_binary import _fmpy_roll
    expected = _fmpy_roll(fmus["TruckMultibody"], -1.5)
    assert _printed_roll(proc.stdout) == expected, proc.stdout[-2000:]
    assert _printed_roll(recipe.split("# prints")[1]) == pytest.approx(expected, rel=1e-12)


def test_the_fmpy_command_lines_run_as_written(fmus, tmp_path):
    """docs/hosts.md's fmpy lines: ``info`` has the variable count the page gives, ``validate``
    finds no problem, ``simulate`` writes its CSV."""
    recipe = _block("docs/hosts.md", "fmpy info")
    env = _recipe_env(tmp_path, Path(fmus["TruckMultibody"]).parent)
    lines = [line.split("#")[0].strip() for line in recipe.splitlines() if line.strip()]
    outputs = [subprocess.run(shlex.split(line), cwd=tmp_path, env=env, capture_output=True,
                              text=True, timeout=300) for line in lines]
    assert [p.returncode for p in outputs] == [0, 0, 0], [p.stderr for p in outputs]
    stated = int(re.search(r"(\d+) variables", recipe).group(1))
    assert int(re.search(r"Variables\s+(\d+)", outputs[0].stdout).group(1)) == stated
    assert "No problems found" in outputs[1].stdout
    assert (tmp_path / "truck.csv").stat().st_size > 1000


# ------------------------------------------------------- every pneumaroll command line, run
NOT_RUN = {
    # what a command holds: why it is not run as written, and which test runs its kind
    "SCHEDULER": "needs a Dask scheduler at a placeholder address (tests/test_sweep.py runs a "
                 "sweep on a local cluster)",
    "build-fmus": "builds FMUs for minutes: 'make fmus' runs 'pneumaroll build-fmus "
                  "--fmi-version all' before the suite, tests/test_layout_fmus.py builds a "
                  "layout file's FMU, tests/test_faults.py the per-user cache",
    "sweep ": "a sweep of many runs (minutes); tests/test_sweep.py runs sweep specs and "
              "tests/test_design.py loads the example specs",
    "optimize ": "minutes of runs (measured in README); tests/test_design.py runs a small "
                 "optimisation and loads examples/optimize_balanced.toml",
    "sensitivity ": "minutes of runs (measured in README); tests/test_design.py runs small "
                    "Sobol and Morris studies and loads examples/sensitivity_assumed.toml",
    "frequency-response": "sine dwells of 10 periods at 8 frequencies on Dask (minutes); "
                          "tests/test_frequency_response.py runs a short one",
    "convergence ": "every master at several steps (minutes); tests/test_accuracy.py and "
                    "tests/test_cli_edges.py run short studies",
    "my-sweep.toml": "a sweep spec the reader writes",
    "--out lk": "follows the page's 'ln -s' of a lock file (a shell line); "
                "tests/test_output_rule.py runs that pair and checks the refusal and the target",
}
SHORT = "--stop-time 1"
"""Appended to the ``run`` lines that give no stop time: the runs as written, cut to a second."""
BUILTIN_SCENARIOS = REPO / "orchestrator" / "inputs" / "builtin_scenarios"


def _short_scenarios(folder):
    """Copies of the built-in scenarios cut to 1 s (``compare`` has no ``--stop-time``), in
    ``folder``: ``{name: path}``."""
    folder.mkdir()
    short = {}
    for path in BUILTIN_SCENARIOS.glob("*.toml"):
        text = re.sub(r"(?m)^stop_time = .*$", "stop_time = 1.0", path.read_text())
        short[path.stem] = folder / path.name
        short[path.stem].write_text(re.sub(r"(?m)^settle_from = .*\n", "", text))
    return short


def _as_run(argv, short):
    """The command line run for one of a page's: a ``run`` cut to 1 s, a ``compare`` on the
    built-in scenarios cut to 1 s."""
    if argv[0] == "run" and "--stop-time" not in argv:
        return argv + SHORT.split()
    if argv[0] == "compare":
        return [str(short.get(a, a)) if not a.startswith("-") and argv[k - 1][:2] != "--" else a
                for k, a in enumerate(argv)]
    return argv
SETUP = {"cornering_oe.ssp": ["export-ssp", "cornering", "--layout", "oe", "--out", "cornering_oe.ssp"]}
"""Files a page's commands read that no command of the page writes, made first."""


def _not_run(command):
    return next((why for what, why in NOT_RUN.items() if what in command), None)


def _shown_output(page):
    """``{command: [lines printed]}`` of the page's ``$ pneumaroll ...`` lines followed by
    output (a refusal as the page shows it)."""
    shown = {}
    for _, text in _code_blocks(page):
        lines = text.splitlines()
        for k, line in enumerate(lines):
            if line.startswith("$ pneumaroll "):
                after = list(itertools.takewhile(lambda ln: not ln.startswith("$ "), lines[k + 1:]))
                if after:
                    shown[line.removeprefix("$ pneumaroll ").strip()] = after
    return shown


def _page_commands():
    pages = {}
    for page, command in _examples():
        pages.setdefault(page, []).append(command)
    return pages


def test_every_command_line_is_run_or_says_why_not():
    """Each ``pneumaroll`` line of the pages is run by test_the_command_lines_of_each_page_run,
    or NOT_RUN gives the reason and the test that covers its kind; NOT_RUN holds no reason
    that no line needs."""
    commands = [c for cs in _page_commands().values() for c in cs]
    used = {what for what in NOT_RUN for c in commands if what in c}
    assert used == set(NOT_RUN), f"NOT_RUN entries no page needs: {set(NOT_RUN) - used}"
    assert sum(_not_run(c) is None for c in commands) >= 30


@pytest.fixture(scope="module")
def docs_fmu_dir(layout_fmu_dir, fmus3):  # noqa: F811  (the fixture)
    """The FMUs (both FMI versions) and the FMUs of the example layout files the pages run."""
    from pneumaroll.fmus.builder.layout_fmu import build_layout_fmu, model_name
    from pneumaroll.orchestrator.inputs.layout_files import read_layout
    for path in fmus3.values():
        shutil.copyfile(path, layout_fmu_dir / Path(path).name)
    for path in sorted((REPO / "examples" / "layouts").glob("*.toml")):
        layout = read_layout(path)
        if not (layout_fmu_dir / f"{model_name(layout)}.fmu").is_file():
            build_layout_fmu(layout, layout_fmu_dir)
    return layout_fmu_dir


@pytest.mark.slow
@pytest.mark.parametrize("page", sorted(_page_commands()))
def test_the_command_lines_of_each_page_run(page, docs_fmu_dir, tmp_path):
    """Every ``pneumaroll`` line of a page not in NOT_RUN, as written, in order, in a folder
    with the checkout's examples (runs cut to 1 s, :func:`_as_run`): exit 0 and the folder ``--out`` names
    written; a line the page shows a refusal for exits 2 with that refusal."""
    (tmp_path / "examples").symlink_to(REPO / "examples", target_is_directory=True)
    shutil.copyfile(BUILTIN_SCENARIOS / "cornering.toml", tmp_path / "my_scenario.toml")
    short = _short_scenarios(tmp_path / "short")
    env = dict(os.environ, PNEUMAROLL_FMU_DIR=str(docs_fmu_dir), HOME=str(tmp_path))
    shown = _shown_output(next(p for p in PAGES if p.name == page))
    failures = []
    for command in _page_commands()[page]:
        if _not_run(command):
            continue
        argv = shlex.split(command)
        for name, setup in SETUP.items():
            if name in argv and not (tmp_path / name).exists():
                _pneumaroll(setup, tmp_path, env)
        argv = _as_run(argv, short)
        proc = _pneumaroll(argv, tmp_path, env)
        expected = shown.get(command)
        if expected:
            if proc.returncode != 2 or proc.stderr.strip().splitlines() != expected:
                failures.append(f"{command}: exit {proc.returncode}, printed {proc.stderr!r}, "
                                f"the page shows {expected}")
        elif proc.returncode != 0:
            failures.append(f"{command}: exit {proc.returncode}: {proc.stderr[-600:]}")
        elif "--out" in argv and not (tmp_path / argv[argv.index("--out") + 1]).exists():
            failures.append(f"{command}: wrote no {argv[argv.index('--out') + 1]}")
    assert not failures, "\n".join(failures)


def _pneumaroll(argv, cwd, env):
    return subprocess.run([sys.executable, "-m", "pneumaroll.orchestrator.cli", *argv], cwd=cwd,
                          env=env, capture_output=True, text=True, timeout=900)


RECIPES = {"docs/hosts.md": ("fmus/examples/c_host.c", "fmus/examples/c_host3.c", "fmpy info"),
           "docs/native_runtime.md": ("write_substep_header",)}
"""The shell blocks run whole, as written, by the tests above (by a text each holds; the
native runtime's by tests/test_native_substep.py)."""
SHELL_NOT_RUN = {
    "make ": "the Makefile's targets: CI (.ci/run) runs make test, make test-slow and "
             "make wheel-check; every make target runs 'make fmus' first",
    "python3 -m venv venv": "a fresh install: make wheel-check (.ci/wheel-check) installs the "
                            "wheel into a fresh venv and runs it from outside the checkout",
    "venv/bin/": "a fresh install (make wheel-check, above)",
    "fmucontainer ": "a pair.csv the page shows in part; tests/test_native_binary.py builds and "
                     "runs the container with the full connection list",
    "git clone ": "fetches sources from the network, which the tests never use",
    "PNEUMAROLL_FMUSIM_SOURCES=": "needs the fetched sources above; tests/test_fmi3_hosts.py "
                                  "runs fmusim when they are named",
    "build/fmusim/": "needs the fetched sources above (tests/test_fmi3_hosts.py)",
    "cd /anywhere": "with the three lines after it: make wheel-check runs an install from "
                    "outside the checkout",
    "export PNEUMAROLL_FMU_DIR": "as 'cd /anywhere'",
    "LD_LIBRARY_PATH=": "Ecos's command-line tool: tests/test_ssp.py runs this block as "
                        "written (with ecospy's tool as $ECOS)",
}
PYTHON_NOT_RUN = {
    "libcosimpy": "tests/test_ssp.py runs these calls on the exported package",
    "ecospy": "tests/test_ssp.py runs these calls on the exported package",
    "simulate_ssp": "tests/test_ssp.py runs these calls on the exported package",
}
"""The pages' Python blocks no test here runs, by a text each holds (the README's runs in
test_the_readme_python_example_runs, the others in test_the_python_blocks_run)."""


def _python_blocks():
    for page in PAGES:
        for language, text in _code_blocks(page):
            if language == "python" and page.name != "README.md":
                yield page.name, text


def test_every_python_block_is_run_or_says_why_not():
    blocks = list(_python_blocks())
    assert len(blocks) >= 4
    assert {what for what in PYTHON_NOT_RUN for _, b in blocks if what in b} == set(PYTHON_NOT_RUN)


@pytest.mark.slow
def test_the_python_blocks_run(docs_fmu_dir, tmp_path, monkeypatch):
    """The pages' Python blocks not in PYTHON_NOT_RUN, as written, in a folder of their own
    (built-in scenario names replaced by the scenario cut to 1 s): they finish and write the
    folders they name."""
    short = _short_scenarios(tmp_path / "short")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("PNEUMAROLL_FMU_DIR", str(docs_fmu_dir))
    ran = 0
    for page, code in _python_blocks():
        if any(what in code for what in PYTHON_NOT_RUN):
            continue
        for name, path in short.items():
            code = code.replace(f'"{name}"', repr(str(path)))
        exec(compile(code, page, "exec"), {})
        for folder in re.findall(r'"(results/[^"]+)"', code):
            assert (tmp_path / folder).is_dir(), (page, folder)
        ran += 1
    assert ran >= 1


def test_every_shell_line_is_run_or_says_why_not():
    """Each shell line of the pages' code blocks that is not a ``pneumaroll`` line (those:
    test_every_command_line_is_run_or_says_why_not) is in a block a test runs as written, or
    SHELL_NOT_RUN gives the reason and the test that covers it."""
    recipes = [_block(page, marker) for page, markers in RECIPES.items() for marker in markers]
    unexplained, used = [], set()
    for page, line in _shell_lines():
        if line.startswith("pneumaroll ") or any(line in r.replace("\\\n", " ") for r in recipes):
            continue
        why = [what for what in SHELL_NOT_RUN if line.startswith(what)]
        used.update(why)
        if not why:
            unexplained.append(f"{page}: {line}")
    assert not unexplained, "\n".join(unexplained)
    assert used == set(SHELL_NOT_RUN), f"SHELL_NOT_RUN entries no page needs: {set(SHELL_NOT_RUN) - used}"
