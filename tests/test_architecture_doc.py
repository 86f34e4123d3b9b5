"""docs/architecture.md is true by test: every module of the three layers has a row in its
layer's table, every module a row names exists, and the references between modules in
docstrings (``:mod:`.name```, ``:func:`~.module.name```...) point at modules that exist."""
from __future__ import annotations

import ast
import re
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
DOC = REPO / "docs" / "architecture.md"
SECTIONS = {"src/pneumaroll/": "pneumaroll", "fmus/": "pneumaroll.fmus",
            "orchestrator/": "pneumaroll.orchestrator"}
"""The headings' folders (``## The physics (`src/pneumaroll/`)``) and their packages."""


def _documented(doc=DOC):
    """``{folder: set of module paths relative to it}`` named in the first cell of each of
    the architecture's tables (a bold ``**sub/**`` row names the sub-package of the rows below
    it; a cell names modules in backticks, ``native/`` a folder of non-Python files)."""
    found, folder, sub = {}, None, ""
    for line in doc.read_text().splitlines():
        heading = re.match(r"^## .*\(`([\w/]+/)`\)", line)
        if heading:
            folder, sub = heading.group(1), ""
            found[folder] = set()
            continue
        if line.startswith("## "):
            folder = None
        if folder is None or not line.startswith("| "):
            continue
        cell = line.split("|")[1]
        bold = re.match(r"\s*\*\*([\w]+)/\*\*", cell)
        if bold:
            sub = bold.group(1) + "/"
            cell = line.split("|")[2]  # a sub-package row may list its modules beside it
        found[folder].update(sub + name for name in re.findall(r"`([\w/.]+\.py)`", cell))
    return found


def _modules(folder):
    root = REPO / folder
    return {p.relative_to(root).as_posix() for p in root.rglob("*.py")
            if "__pycache__" not in p.parts}


def test_every_module_has_a_row_and_every_row_names_a_module():
    documented = _documented()
    assert set(documented) == set(SECTIONS)
    problems = []
    for folder, names in documented.items():
        present = {m for m in _modules(folder) if not m.endswith("__init__.py")
                   or m.count("/") == 1 and folder == "orchestrator/"}
        problems += [f"{folder}{m}: no row" for m in sorted(present - names)
                     if not m.endswith("__init__.py")]
        problems += [f"{folder}{m}: named, does not exist" for m in sorted(names - _modules(folder))]
    assert not problems, problems


def test_the_row_check_sees_a_missing_module(tmp_path):
    doc = tmp_path / "architecture.md"
    doc.write_text(DOC.read_text().replace("| `plan.py` |", "| `plan_gone.py` |"))
    found = _documented(doc)["src/pneumaroll/"]
    assert "plan_gone.py" in found and "plan.py" not in found


ROLE = re.compile(r":(?:mod|func|data|class|meth|attr|exc):`~?(\.{1,3}[\w.]*|pneumaroll\.[\w.]+)`")


def _resolve(package, reference):
    """The absolute dotted name of a reference written in a module of ``package``."""
    if not reference.startswith("."):
        return reference
    dots = len(reference) - len(reference.lstrip("."))
    base = package.split(".")[:len(package.split(".")) - dots + 1]
    return ".".join(base + [reference[dots:]]).rstrip(".")


def _module_files():
    for folder, package in SECTIONS.items():
        for path in (REPO / folder).rglob("*.py"):
            if "__pycache__" in path.parts:
                continue
            parts = list(path.relative_to(REPO / folder).with_suffix("").parts)
            is_package = parts[-1] == "__init__"
            name = ".".join([package, *parts[:-1]] if is_package else [package, *parts])
            yield path, name, name if is_package else name.rpartition(".")[0]


def test_docstring_references_point_at_modules_that_exist():
    """``:mod:`.runner``` after the module was renamed: a reference is found, as Sphinx finds
    it, relative to its module's package or else as the dotted suffix of a module (and a name
    at that module's top level)."""
    files = {name: path for path, name, _ in _module_files()}
    stale = [f"{path.relative_to(REPO)}: {reference}"
             for path, name, package in _module_files()
             for reference in ROLE.findall(path.read_text())
             if not _found(_resolve(package, reference), reference.lstrip("."), files)]
    assert not stale, stale


def _found(target, suffix, files):
    """Whether ``target`` (absolute), or else a module ending in ``suffix``'s leading parts
    followed by a top-level name, exists."""
    def defined(module, rest):
        return not rest or rest[0] in _top_level_names(files[module])

    parts = target.split(".")
    for k in range(len(parts), 0, -1):
        if ".".join(parts[:k]) in files:
            if defined(".".join(parts[:k]), parts[k:]):
                return True
            break
    wanted = suffix.split(".")
    return any((m == ".".join(wanted[:k]) or m.endswith("." + ".".join(wanted[:k])))
               and defined(m, wanted[k:])
               for k in range(len(wanted), 0, -1) for m in files)


def _top_level_names(path):
    names = set()
    for node in ast.parse(path.read_text()).body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, (ast.Assign, ast.AnnAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            names.update(t.id for t in targets if isinstance(t, ast.Name))
        elif isinstance(node, (ast.Import, ast.ImportFrom)):
            names.update((a.asname or a.name).split(".")[0] for a in node.names)
    return names
