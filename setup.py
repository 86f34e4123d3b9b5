"""Which folders make up the ``pneumaroll`` distribution (everything else is in pyproject.toml).

The import packages live in three top-level folders, each mapped to its import name
(:data:`ROOTS`).  Every folder below a root is discovered as a package, never listed by hand,
so a new subpackage cannot be left out of a wheel; ``tests/test_structure.py`` checks that
every folder holding Python files is one of them.
"""
from setuptools import find_namespace_packages, setup

ROOTS = {
    "pneumaroll": "src/pneumaroll",               # the physics (bundled into the FMUs)
    "pneumaroll.fmus": "fmus",                    # pythonfmu slaves and their build
    "pneumaroll.orchestrator": "orchestrator",    # fmpy master, scenarios, CLI, sweeps
}
"""Import name of each source folder (relative to this file)."""


def discover(roots=ROOTS, base="."):
    """Every import package under ``roots``: the roots and their subpackages, sorted.

    Parameters
    ----------
    roots : dict
        ``{import name: folder}``.
    base : str
        Folder the root folders are relative to.
    """
    found = set(roots)
    for name, folder in roots.items():
        # Namespace discovery: a folder is a package with or without ``__init__.py``, so data
        # folders (scenarios) are packages too and nothing below a root can be missed.
        found.update(f"{name}.{sub}" for sub in find_namespace_packages(
            f"{base}/{folder}", exclude=["__pycache__", "*.__pycache__"]))
    return sorted(found)


if __name__ == "__main__":  # run by the build backend
    setup(package_dir=ROOTS, packages=discover())
