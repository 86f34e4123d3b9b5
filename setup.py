"""Which folders make up the ``pneumaroll`` distribution (everything else is in pyproject.toml).

The import packages live in three top-level folders, each mapped to its import name
(:data:`ROOTS`).  Every folder below a root is discovered as a package, never listed by hand,
so a new subpackage cannot be left out of a wheel; ``tests/test_structure.py`` checks that
every folder holding Python files is one of them.

Building a wheel also compiles the FMUs' own binary layer (``fmus/native``, linux64 and win64)
into the wheel (:class:`BuildWithBinaries`), so an installed package never compiles C at first
use; an editable install compiles it once, at first use, into the checkout's ``build/native``.
"""
import subprocess
import sys
from pathlib import Path

from setuptools import find_namespace_packages, setup
from setuptools.command.build_py import build_py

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


_COMPILE = """
import importlib, logging, sys, types
lib = sys.argv[1]
# The build's copy of the package, without its __init__ (which needs numpy): the compiler
# driver needs only the standard library, fmpy's FMI headers and ziglang.
for name, folder in (("pneumaroll", lib + "/pneumaroll"), ("pneumaroll.fmus", lib + "/pneumaroll/fmus")):
    module = types.ModuleType(name)
    module.__path__ = [folder]
    sys.modules[name] = module
logging.basicConfig(level=logging.INFO, format="%(message)s")
native = importlib.import_module("pneumaroll.fmus.builder.native_build")
native.write_binaries(native.PREBUILT_DIR, native.compile_binaries())
"""


class BuildWithBinaries(build_py):
    """``build_py`` that also compiles the FMU binaries into the built package
    (``pneumaroll/fmus/native/prebuilt``); skipped for an editable install."""

    def run(self):
        super().run()
        if not self.editable_mode:
            subprocess.run([sys.executable, "-c", _COMPILE, str(Path(self.build_lib).resolve())],
                           check=True)


if __name__ == "__main__":  # run by the build backend
    setup(package_dir=ROOTS, packages=discover(), cmdclass={"build_py": BuildWithBinaries})
