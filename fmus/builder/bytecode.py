"""Precompiled bytecode for the Python code an FMU carries (build time).

Why: an FMU is extracted into a fresh folder, so its bundled modules (about 6,000 lines of
physics and glue) were compiled from source at every first instantiation in a process, about a
third of the load time.  pythonfmu's builder leaves ``__pycache__`` folders out of the archive;
:func:`add_bytecode` adds, for every ``resources/**/*.py`` of a built FMU, the ``.pyc`` the
building interpreter would write, in *checked-hash* form (PEP 552): the interpreter that
imports it compares the hash of the source beside it and recompiles if they differ, so an
edited source is never shadowed by stale bytecode.  Another Python version looks for another
cache tag, finds none, and compiles from source as before.
"""
from __future__ import annotations

import importlib.util
import os
import tempfile
import zipfile
from pathlib import Path, PurePosixPath


_COMPILER = """
import json, py_compile, sys
ok = []
for path, cfile, dfile in json.loads(sys.stdin.read()):
    try:
        py_compile.compile(path, cfile=cfile, dfile=dfile, doraise=True,
                           invalidation_mode=py_compile.PycInvalidationMode.CHECKED_HASH)
    except py_compile.PyCompileError:
        continue
    ok.append(cfile)
print(json.dumps(ok))
"""
"""Compiles in a fresh, isolated interpreter with a fixed hash seed: marshal writes a string
as a back-reference when something else in the process holds it too, so bytecode compiled in
a process that has imported other modules (a test session) can differ in bytes."""


def add_bytecode(fmu_file):
    """Append checked-hash bytecode for the archive's ``resources/**/*.py`` files; returns the
    number of modules compiled.  A source that does not compile is left without bytecode (the
    importing interpreter then reports the error, as it would have)."""
    import json
    import subprocess
    import sys
    fmu_file = Path(fmu_file)
    with zipfile.ZipFile(fmu_file) as archive:
        sources = {name: archive.read(name) for name in archive.namelist()
                   if name.startswith("resources/") and name.endswith(".py")}
    with tempfile.TemporaryDirectory(prefix=f"pneumaroll-pyc-{os.getpid()}-") as tmp, \
            zipfile.ZipFile(fmu_file, "a", compression=zipfile.ZIP_DEFLATED) as archive:
        jobs = []
        for name, source in sources.items():
            path = Path(tmp, *PurePosixPath(name).parts)
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(source)
            jobs.append((str(path), importlib.util.cache_from_source(str(path)), name))
        env = dict(os.environ, PYTHONHASHSEED="0")
        proc = subprocess.run([sys.executable, "-I", "-c", _COMPILER], input=json.dumps(jobs),
                              capture_output=True, text=True, env=env, check=True)
        compiled = json.loads(proc.stdout)
        for cached in compiled:
            archive.write(cached, arcname=Path(cached).relative_to(tmp).as_posix())
    return len(compiled)
