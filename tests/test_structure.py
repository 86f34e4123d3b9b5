"""The package's structure: what a wheel holds, how the modules import each other, and that
the FMU build is reproducible.

The module list and the import graph are read from the source folders themselves (with
:mod:`ast`), so that a new module is checked without being listed anywhere.
"""
from __future__ import annotations

import argparse
import ast
import fnmatch
import os
import runpy
import shutil
import subprocess
import sys
import tomllib
import zipfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path, PurePosixPath

import pytest

REPO = Path(__file__).resolve().parent.parent
SETUP = runpy.run_path(str(REPO / "setup.py"), run_name="pneumaroll_setup")
ROOTS = SETUP["ROOTS"]
PHYSICS, FMU_LAYER, ORCHESTRATOR = "pneumaroll", "pneumaroll.fmus", "pneumaroll.orchestrator"

KNOWN_CYCLES = []
"""Cycles that are known and accepted (none); a new cycle fails the test."""


def _source_files(folder):
    return sorted(p for p in (REPO / folder).rglob("*") if p.is_file()
                  and "__pycache__" not in p.parts and not p.name.endswith(".pyc"))


def _modules():
    """``{module name: (path, is_package)}`` of every Python file in the source folders."""
    out = {}
    for package, folder in ROOTS.items():
        for path in _source_files(folder):
            if path.suffix != ".py":
                continue
            parts = list(path.relative_to(REPO / folder).with_suffix("").parts)
            is_package = parts[-1] == "__init__"
            if is_package:
                parts.pop()
            out[".".join([package, *parts])] = (path, is_package)
    return out


MODULES = _modules()


def _imported(name, path, is_package):
    """Names of the project modules that module ``name`` imports, anywhere in its body (a
    function-level import is a dependency all the same)."""
    package = name if is_package else name.rpartition(".")[0]
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            yield from (alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[:len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module
            for alias in node.names:  # "from . import x": x may be a module
                full = f"{target}.{alias.name}"
                yield full if full in MODULES else target


def _graph():
    return {name: {t for t in _imported(name, *info) if t in MODULES and t != name}
            for name, info in MODULES.items()}


def _cycles(graph):
    """The strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on_stack, found = {}, {}, [], set(), []

    def visit(node):
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for nxt in graph[node]:
            if nxt not in index:
                visit(nxt)
                low[node] = min(low[node], low[nxt])
            elif nxt in on_stack:
                low[node] = min(low[node], index[nxt])
        if low[node] == index[node]:
            component = set()
            while True:
                member = stack.pop()
                on_stack.discard(member)
                component.add(member)
                if member == node:
                    break
            if len(component) > 1:
                found.append(component)

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return found


def _layer(module):
    for layer in (ORCHESTRATOR, FMU_LAYER):
        if module == layer or module.startswith(layer + "."):
            return layer
    return PHYSICS


# ----------------------------------------------------------------------------- packaging
def test_every_folder_with_python_files_is_a_packaged_package():
    """setup.py's discovery finds every folder below the source roots that holds a module, and
    pyproject.toml lists no packages by hand (they would drift)."""
    packages = set(SETUP["discover"](base=str(REPO)))
    needed = {name if info[1] else name.rpartition(".")[0] for name, info in MODULES.items()}
    assert needed <= packages, sorted(needed - packages)
    assert {ORCHESTRATOR + ".sweep", ORCHESTRATOR + ".inputs.builtin_scenarios"} <= packages
    tool = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]
    assert "packages" not in tool and "package-dir" not in tool


def _declared(relative, patterns):
    """Whether a file at ``relative`` (a PurePath below its package's folder) matches one of
    setuptools' ``package-data`` glob patterns (``*`` does not cross a ``/``)."""
    parts = relative.parts
    for pattern in patterns:
        pieces = pattern.split("/")
        if len(pieces) == len(parts) and all(map(fnmatch.fnmatchcase, parts, pieces)):
            return True
    return False


def test_every_data_file_in_the_source_folders_is_declared_package_data():
    """A non-Python file below a source root either matches a ``package-data`` pattern of its
    package or of a package above it (so a wheel has it), or is documentation that no code
    reads."""
    declared = tomllib.loads((REPO / "pyproject.toml").read_text())[
        "tool"]["setuptools"]["package-data"]
    documentation = {"fmus/README.md", "fmus/examples/c_host.c"}
    undeclared = []
    for package, folder in ROOTS.items():
        for path in _source_files(folder):
            relative = path.relative_to(REPO / folder)
            if path.suffix == ".py" or f"{folder}/{relative.as_posix()}" in documentation:
                continue
            owners = [(".".join([package, *relative.parts[:depth]]),
                       PurePosixPath(*relative.parts[depth:]))
                      for depth in range(len(relative.parts))]
            if not any(_declared(rel, declared.get(owner, ())) for owner, rel in owners):
                undeclared.append(f"{folder}/{relative.as_posix()}")
    assert not undeclared, undeclared
    # and the files the code reads are among them
    assert (REPO / "fmus" / "builder" / "slave_script.template").is_file()
    assert len(list((REPO / "orchestrator" / "inputs" / "builtin_scenarios").glob("*.toml"))) >= 5


def test_package_data_patterns_match_as_setuptools_globs():
    """The checker itself: ``*`` stays within one folder, a folder in the pattern must match."""
    assert _declared(PurePosixPath("scenarios/cornering.toml"), ["scenarios/*.toml"])
    assert not _declared(PurePosixPath("scenarios/cornering.toml"), ["*.toml"])
    assert _declared(PurePosixPath("slave_script.template"), ["*.template"])
    assert not _declared(PurePosixPath("native/loader.c"), ["native/*.h", "*.c"])


# ------------------------------------------------------------------------------ imports
@pytest.mark.slow
def test_every_module_imports_in_a_fresh_interpreter():
    """Each module on its own, in its own interpreter: no module relies on another having been
    imported first, and no import fails (a failing import must fail loudly, here)."""
    env = {**os.environ, "PYTHONDONTWRITEBYTECODE": "1"}

    def try_import(name):
        proc = subprocess.run([sys.executable, "-c", f"import {name}"], capture_output=True,
                              text=True, cwd=REPO.parent, env=env, timeout=300)
        return name, proc.returncode, proc.stderr.strip().splitlines()[-1:] or [""]

    with ThreadPoolExecutor(max_workers=2) as pool:
        failed = [(name, err[0]) for name, code, err in pool.map(try_import, sorted(MODULES))
                  if code != 0]
    assert not failed, failed


def test_a_clone_named_pneumaroll_does_not_shadow_the_installed_package(tmp_path):
    """``git clone`` names the folder ``pneumaroll``; Python started in the folder that holds
    it sees that folder as a namespace package.  The install this suite runs in (``make
    venv``'s strict editable install: a link tree on a static path entry) must win, so the
    README's example works from there.  (A wheel install is checked by ``.ci/wheel-check``,
    which installs one anyway.)"""
    clone = tmp_path / "pneumaroll"
    for folder in ("src/pneumaroll", "fmus", "orchestrator"):  # what a clone has at its top
        (clone / folder).mkdir(parents=True)
    code = ("import pneumaroll, pneumaroll.orchestrator.cli\n"
            "from pneumaroll import simulate_reference\n"
            "print(pneumaroll.__file__)")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          cwd=tmp_path, env={k: v for k, v in os.environ.items()
                                             if k != "PYTHONPATH"})
    assert proc.returncode == 0, proc.stderr
    found = Path(proc.stdout.strip()).resolve()
    assert not found.is_relative_to(clone.resolve())
    assert found == (REPO / "src" / "pneumaroll" / "__init__.py").resolve() or \
        "site-packages" in found.parts


def test_the_module_import_graph_has_no_cycle():
    cycles = [c for c in _cycles(_graph()) if c not in KNOWN_CYCLES]
    assert not cycles, [sorted(c) for c in cycles]


def test_cycle_detection_finds_a_cycle_through_a_function_level_import(tmp_path):
    """The checker itself: a relative import inside a function is an edge all the same, and
    a cycle of three modules is found as one component."""
    source = tmp_path / "bench.py"
    source.write_text("def register(sub):\n    from .cli import positive\n")
    assert set(_imported(ORCHESTRATOR + ".bench", source, False)) == {ORCHESTRATOR + ".cli"}
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert _cycles(graph) == [{"a", "b", "c"}]


def test_layers_import_only_downwards():
    """physics <- FMU layer <- orchestrator: the physics (bundled into every FMU) imports
    neither of the others, and the FMU build imports nothing of the orchestrator."""
    rank = {PHYSICS: 0, FMU_LAYER: 1, ORCHESTRATOR: 2}
    upward = sorted(f"{src} -> {dst}" for src, targets in _graph().items() for dst in targets
                    if rank[_layer(dst)] > rank[_layer(src)])
    assert not upward, upward


RUNTIME, BUILDER, NATIVE = (FMU_LAYER + ".runtime", FMU_LAYER + ".builder",
                            FMU_LAYER + ".native")


def test_the_fmu_layer_is_runtime_and_builder_apart():
    """Every module of the FMU layer is in ``runtime`` (bundled whole into every FMU, loaded
    there under a hashed name), ``builder`` (never bundled) or ``native`` (the C binary's
    Python halves, copied into an FMU beside the binary); the runtime imports no project
    module outside itself (in an FMU there is none: the bundled physics is loaded by file
    location), and nothing of the runtime imports the builder."""
    layer = [m for m in MODULES if _layer(m) == FMU_LAYER and m != FMU_LAYER]
    homeless = sorted(m for m in layer if not m.startswith((RUNTIME, BUILDER, NATIVE)))
    assert not homeless, homeless
    outside = sorted(f"{src} -> {dst}" for src, targets in _graph().items()
                     if src.startswith(RUNTIME) for dst in targets if not dst.startswith(RUNTIME))
    assert not outside, outside


ORCHESTRATOR_LAYERS = {
    "inputs": set(),
    "records": set(),
    "engine": {"inputs", "records"},
    "report": {"inputs", "records", "engine"},
    "ssp": {"inputs", "records", "engine"},
    "sweep": {"inputs", "records", "engine", "report"},
    "studies": {"inputs", "records", "engine", "report", "ssp", "sweep"},
    "design": {"inputs", "records", "engine", "report", "sweep"},
    "cli": {"inputs", "records", "engine", "report", "ssp", "sweep", "studies", "design"},
}
"""The orchestrator's sub-packages and the ones each may import (docs/architecture.md): what
a run is asked (inputs) and the disk (records) at the bottom, the co-simulation engine on them,
the reports of its results next, the SSP packages, sweeps and studies above, the command line
last."""


def _sub_package(module):
    """The orchestrator sub-package a module belongs to (``""`` for the package itself)."""
    return module[len(ORCHESTRATOR) + 1:].split(".")[0] if module != ORCHESTRATOR else ""


def test_the_orchestrator_is_made_of_the_layer_packages_only():
    """Every orchestrator module sits in one of the layer packages (a new module in the flat
    folder has no layer: put it where it belongs)."""
    homeless = sorted(m for m in MODULES if _layer(m) == ORCHESTRATOR and m != ORCHESTRATOR
                      and _sub_package(m) not in ORCHESTRATOR_LAYERS)
    assert not homeless, homeless


def test_orchestrator_packages_import_only_the_layers_below_them():
    """Each orchestrator sub-package imports only those :data:`ORCHESTRATOR_LAYERS` allows; the
    package itself only binds :func:`run` (from the engine)."""
    allowed = {**ORCHESTRATOR_LAYERS, "": {"engine"}}
    wrong = sorted(f"{src} -> {dst}" for src, targets in _graph().items() for dst in targets
                   if _layer(src) == ORCHESTRATOR and _layer(dst) == ORCHESTRATOR
                   and _sub_package(src) != _sub_package(dst)
                   and _sub_package(dst) not in allowed.get(_sub_package(src), set()))
    assert not wrong, wrong


def test_argparse_is_imported_only_by_the_command_line():
    """Every study is a library call: parsing arguments belongs to ``cli/`` alone."""
    users = sorted(name for name, (path, is_package) in MODULES.items()
                   if _layer(name) == ORCHESTRATOR and _sub_package(name) != "cli"
                   and any(isinstance(node, (ast.Import, ast.ImportFrom)) and "argparse" in
                           ([a.name for a in node.names] if isinstance(node, ast.Import)
                            else [node.module])
                           for node in ast.walk(ast.parse(path.read_text()))))
    assert not users, users


def test_the_layer_check_sees_an_upward_import(tmp_path):
    """The checker itself: a report module importing a study is found as an upward edge."""
    source = tmp_path / "summary.py"
    source.write_text("from ..studies.compare import compare\n")
    name = ORCHESTRATOR + ".report.summary"
    assert set(_imported(name, source, False)) == {ORCHESTRATOR + ".studies.compare"}
    assert _sub_package(ORCHESTRATOR + ".studies.compare") not in ORCHESTRATOR_LAYERS["report"]


def test_the_cli_registers_every_subcommand():
    """No sub-command hidden by a failed import: sweep and bench are on the parser."""
    from pneumaroll.orchestrator.cli import build_parser
    parser = build_parser()
    choices = next(a.choices for a in parser._actions if hasattr(a, "choices") and a.choices)
    assert {"build-fmus", "run", "compare", "sweep", "bench", "scenarios"} <= set(choices)


OUTPUT_RULE = {"OutputFolder", "StoreFolder", "output_file", "check_output_file"}
"""The entry points of the one ``--out`` rule (``orchestrator/records/outdir.py``)."""
OUTDIR = ORCHESTRATOR + ".records.outdir"


def _called_names(node):
    """The names a function's body calls: ``f(...)`` and ``x.f(...)`` give ``f``."""
    return {n.func.id if isinstance(n.func, ast.Name) else n.func.attr for n in ast.walk(node)
            if isinstance(n, ast.Call) and isinstance(n.func, (ast.Name, ast.Attribute))}


def _calls(path, names):
    """The names of ``names`` that the module at ``path`` calls."""
    return _called_names(ast.parse(path.read_text())) & set(names)


def _reaches(module, function, rule, seen=None):
    """Whether ``function`` of ``module`` calls one of ``rule``, itself or through the project
    functions it calls (those of its own module, and those it imports by name, at module or
    function level): a call graph of names, read with :mod:`ast`."""
    seen = set() if seen is None else seen
    if (module, function) in seen or module not in MODULES:
        return False
    seen.add((module, function))
    path, is_package = MODULES[module]
    tree = ast.parse(path.read_text())
    body = next((n for n in ast.walk(tree) if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))
                 and n.name == function), None)
    if body is None:
        return False
    called = _called_names(body)
    if called & set(rule):
        return True
    package = module if is_package else module.rpartition(".")[0]
    imported = {}  # name as called -> (module, name there)
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            base = package.split(".")[:len(package.split(".")) - node.level + 1] if node.level else []
            target = ".".join(base + ([node.module] if node.module else [])) if node.level else node.module
            for alias in node.names:
                imported[alias.asname or alias.name] = (target, alias.name)
    local = {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}
    return any(_reaches(*(imported[name] if name in imported else (module, name)), rule, seen)
               for name in called if name in imported or name in local)


def test_every_out_goes_through_the_one_output_rule():
    """Every sub-command with an ``--out`` option calls the output rule: its command function
    reaches an entry point of :data:`OUTPUT_RULE` through the calls it makes (the behaviour is
    tried on every such command in ``tests/test_output_rule.py``)."""
    from pneumaroll.orchestrator.cli import build_parser
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    outside = sorted(name for name, command in sub.choices.items()
                     if any("--out" in action.option_strings for action in command._actions)
                     and not _reaches(command.get_default("func").__module__,
                                      command.get_default("func").__name__, OUTPUT_RULE))
    assert not outside, outside


def test_the_output_rule_check_sees_a_command_that_writes_around_it(tmp_path, monkeypatch):
    """The checker itself: a command that writes its --out with ``write_text`` is found, one
    that goes through a helper calling ``OutputFolder`` is not."""
    source = tmp_path / "fake.py"
    source.write_text("from ..records.storage import write_text\n"
                      "def cmd_bad(args):\n    write_text(args.out, 'x')\n"
                      "def helper(out):\n    with OutputFolder(out) as f:\n        f.commit()\n"
                      "def cmd_good(args):\n    helper(args.out)\n")
    name = ORCHESTRATOR + ".cli.fake"
    monkeypatch.setitem(MODULES, name, (source, False))
    assert not _reaches(name, "cmd_bad", OUTPUT_RULE)
    assert _reaches(name, "cmd_good", OUTPUT_RULE)


def test_only_the_output_rule_takes_an_output_lock():
    """A lock alone is not the rule (a sweep once locked its folder and wrote into a user's
    files): nothing outside ``records.outdir`` takes ``FolderLock`` or writes a marker."""
    users = sorted(name for name, (path, _) in MODULES.items() if name != OUTDIR
                   and _calls(path, {"FolderLock"}))
    assert not users, users


LONGEST_FUNCTION = 80
"""Lines of the longest function of any layer: a longer one is split into named parts."""


def test_no_function_is_longer_than_the_limit():
    long = sorted((node.end_lineno - node.lineno + 1, str(path.relative_to(REPO)), node.name)
                  for folder in ROOTS.values() for path in (REPO / folder).rglob("*.py")
                  for node in ast.walk(ast.parse(path.read_text()))
                  if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))
                  and node.end_lineno - node.lineno + 1 > LONGEST_FUNCTION)
    assert not long, long


def test_each_subcommand_is_its_own_cli_module():
    """The command line's package holds the parser and the shared options; every sub-command
    is defined (its parser and its function) in a module of ``cli/`` other than
    ``__init__``."""
    from pneumaroll.orchestrator.cli import build_parser
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    homes = {name: command.get_default("func").__module__ for name, command in sub.choices.items()}
    cli = ORCHESTRATOR + ".cli"
    assert all(home.startswith(cli + ".") and home.count(".") == cli.count(".") + 1
               for home in homes.values()), homes
    init = ast.parse((REPO / "orchestrator" / "cli" / "__init__.py").read_text())
    assert not [node.name for node in ast.walk(init)
                if isinstance(node, ast.FunctionDef) and node.name.startswith("cmd_")]


# ------------------------------------------------------------------------- the FMU build
def test_the_bundled_physics_is_the_same_from_a_wheel_layout(tmp_path, monkeypatch):
    """Installed from a wheel, ``fmus`` and ``orchestrator`` sit inside the ``pneumaroll``
    folder: the build still bundles the physics alone and computes the same source hash, so
    a wheel and a checkout build the same FMUs."""
    from pneumaroll.fmus.builder import build

    checkout_hash, checkout_files = build.source_hash(), build.physics_sources()
    checkout_dir = build.PHYSICS_DIR  # src/pneumaroll, or the link tree of a strict editable install
    installed = tmp_path / "site-packages" / "pneumaroll"
    shutil.copytree(REPO / "src" / "pneumaroll", installed,
                    ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copytree(REPO / "fmus", installed / "fmus", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copytree(REPO / "orchestrator", installed / "orchestrator",
                    ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(build, "PHYSICS_DIR", installed)
    monkeypatch.setattr(build, "FMU_LAYER_DIR", installed / "fmus")
    monkeypatch.setattr(build, "RUNTIME_DIR", installed / "fmus" / "runtime")
    monkeypatch.setattr(build, "SCRIPT_TEMPLATE",
                        installed / "fmus" / "builder" / "slave_script.template")
    assert [p.relative_to(installed) for p in build.physics_sources()] == \
        [p.relative_to(checkout_dir) for p in checkout_files]
    assert build.source_hash() == checkout_hash
    stage = tmp_path / "stage"
    stage.mkdir()
    _, (physics, glue, _) = build._stage(stage, "TruckMultibody", checkout_hash)
    assert not {"fmus", "orchestrator"} & {p.name for p in physics.iterdir()}
    # the support package is the runtime package, whole, and nothing of the builder
    assert sorted(p.name for p in glue.glob("*.py")) == \
        sorted(p.name for p in (REPO / "fmus" / "runtime").glob("*.py"))
    assert not (glue / "build.py").exists()


def _entries(fmu):
    with zipfile.ZipFile(fmu) as archive:
        return {info.filename: archive.read(info) for info in archive.infolist()}


@pytest.mark.slow
def test_two_builds_from_the_same_sources_are_byte_identical(tmp_path):
    """One build in this process, one by the CLI in another (other hash seed, other imported
    modules, other working directory): the same bytes, bytecode included; so an FMU's SHA-256,
    which a sweep records to resume, survives a rebuild."""
    from pneumaroll.fmus.builder.build import FMUS, build_all

    here = build_all(tmp_path / "a")
    # the CLI's default folder is $PNEUMAROLL_FMU_DIR, as for the commands that use the FMUs
    proc = subprocess.run([sys.executable, "-m", "pneumaroll.orchestrator.cli", "build-fmus"],
                          capture_output=True, text=True, cwd=tmp_path, timeout=600,
                          env={**os.environ, "PYTHONHASHSEED": "12345",
                               "PNEUMAROLL_FMU_DIR": str(tmp_path / "b")})
    assert proc.returncode == 0, proc.stderr
    for name in FMUS:
        first, second = here[name].read_bytes(), (tmp_path / "b" / f"{name}.fmu").read_bytes()
        assert first == second, name
    entries = _entries(here["PneumaticSuspensionOE"])  # native: its compiled C is compared
    assert any(n.startswith("binaries/linux64/") and n.endswith(".so") for n in entries)
    assert any(n.startswith("sources/model_") for n in entries)


def test_normalize_archive_gives_the_same_bytes_for_the_same_files(tmp_path):
    """Two archives of the same files, written in another order, at other times and with other
    modes, are byte-identical once normalized, and their contents are unchanged."""
    from pneumaroll.fmus.builder.archive import normalize_archive

    files = {"resources/b.py": b"x = 1\n", "binaries/linux64/m.so": b"\x7fELF...",
             "modelDescription.xml": b"<fmiModelDescription/>"}
    paths = []
    for k, (order, when, mode) in enumerate(((sorted(files), (2020, 5, 1, 12, 0, 0), 0o600),
                                             (sorted(files, reverse=True),
                                              (2026, 1, 2, 3, 4, 6), 0o664))):
        path = tmp_path / f"{k}.fmu"
        with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_STORED) as archive:
            for name in order:
                info = zipfile.ZipInfo(name, date_time=when)
                info.external_attr = mode << 16
                archive.writestr(info, files[name])
        paths.append(normalize_archive(path))
    first, second = (p.read_bytes() for p in paths)
    assert first == second
    assert _entries(paths[0]) == files
    with zipfile.ZipFile(paths[0]) as archive:
        assert [i.filename for i in archive.infolist()] == sorted(files)


def test_normalize_archive_keeps_the_executable_bit(tmp_path):
    from pneumaroll.fmus.builder.archive import normalize_archive

    path = tmp_path / "x.zip"
    with zipfile.ZipFile(path, "w") as archive:
        for name, mode in (("run.sh", 0o775), ("data.txt", 0o600)):
            info = zipfile.ZipInfo(name)
            info.external_attr = mode << 16
            archive.writestr(info, b"")
    normalize_archive(path)
    with zipfile.ZipFile(path) as archive:
        modes = {i.filename: (i.external_attr >> 16) & 0o777 for i in archive.infolist()}
    assert modes == {"data.txt": 0o644, "run.sh": 0o755}


def test_normalize_archive_refuses_a_name_held_twice(tmp_path):
    import warnings

    from pneumaroll.fmus.builder.archive import normalize_archive

    path = tmp_path / "twice.zip"
    with warnings.catch_warnings(), zipfile.ZipFile(path, "w") as archive:
        warnings.simplefilter("ignore")  # zipfile warns about the duplicate name
        archive.writestr("a.txt", b"1")
        archive.writestr("a.txt", b"2")
    before = path.read_bytes()
    with pytest.raises(ValueError, match="same name twice"):
        normalize_archive(path)
    assert path.read_bytes() == before and list(tmp_path.iterdir()) == [path]


def test_the_truck_inputs_a_scenario_drives_are_those_the_scenario_fmu_plays():
    """The scenario FMU's outputs (written in the FMU glue, bundled into the FMU) are the truck
    inputs a scenario drives (from the truck's interface table), in the same order."""
    from pneumaroll.fmus.runtime.scenario_slave import OUTPUTS
    from pneumaroll.orchestrator.inputs.scenarios import INPUT_UNITS, TRUCK_INPUTS
    from pneumaroll.orchestrator.ssp.export import SCENARIO_SIGNALS

    assert tuple(OUTPUTS) == TRUCK_INPUTS == tuple(SCENARIO_SIGNALS)
    assert INPUT_UNITS == {"a_y": "m/s2", **{n: "m" for n in TRUCK_INPUTS[1:]}}
