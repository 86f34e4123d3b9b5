"""Reference-FMUs' ``fmusim`` as an independent FMI 2.0 / 3.0 Co-Simulation host for the tests.

fmusim is the command-line simulator of modelica/Reference-FMUs (BSD 2-clause), a C program
on its own FMI import layer (``src/FMI*.c``) and libxml2. Its sources are not part of this
repository: they are taken from a checkout named by ``PNEUMAROLL_FMUSIM_SOURCES`` (the last
release that holds ``fmusim/``, v0.0.39; later ones moved it out) and zlib's minizip from
``PNEUMAROLL_MINIZIP_SOURCES`` (a zlib checkout or its ``contrib/minizip``). It is compiled
with zig's ``cc`` (the ``ziglang`` package) against the machine's libxml2 and zlib, without
SUNDIALS: CVode serves Model Exchange only (``tests/data/fmusim/cvode_stub.c``). The binary
is cached under ``build/fmusim/<hash of the sources>/``; the first build takes about 12 s.
"""
from __future__ import annotations

import csv
import hashlib
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
SHIMS = Path(__file__).resolve().parent / "data" / "fmusim"
SYSTEM_INCLUDE = Path("/usr/include")
SYSTEM_LIBS = (Path("/usr/lib/x86_64-linux-gnu"), Path("/usr/lib64"), Path("/usr/lib"))
FLAGS = ["-O1", "-g0", "-w", "-Wno-incompatible-pointer-types", "-target", "x86_64-linux-gnu",
         '-DFMUSIM_VERSION="v0.0.39 (pneumaroll test build, no CVode)"']


def _sources():
    """The source files and include folders of fmusim, or a reason why they are missing."""
    ref = os.environ.get("PNEUMAROLL_FMUSIM_SOURCES")
    mz = os.environ.get("PNEUMAROLL_MINIZIP_SOURCES")
    if not ref or not (Path(ref) / "fmusim" / "fmusim.c").is_file():
        return None, ("fmusim's sources are not here: set PNEUMAROLL_FMUSIM_SOURCES to a "
                      "checkout of modelica/Reference-FMUs v0.0.39 (it has fmusim/)")
    mz = Path(mz or "")
    minizip = next((d for d in (mz, mz / "contrib" / "minizip") if (d / "unzip.c").is_file()),
                   None)
    if minizip is None:
        return None, ("zlib's minizip is not here: set PNEUMAROLL_MINIZIP_SOURCES to a zlib "
                      "checkout (contrib/minizip/unzip.c)")
    if not (SYSTEM_INCLUDE / "libxml2" / "libxml" / "parser.h").is_file() or \
            not (SYSTEM_INCLUDE / "zlib.h").is_file():
        return None, "fmusim needs libxml2's and zlib's headers (libxml2-dev, zlib1g-dev)"
    libdir = next((d for d in SYSTEM_LIBS if (d / "libxml2.so").exists()
                   and (d / "libz.so").exists()), None)
    if libdir is None:
        return None, "fmusim needs libxml2.so and libz.so (libxml2-dev, zlib1g-dev)"
    ref = Path(ref)
    files = sorted(p for p in (ref / "fmusim").glob("*.c") if p.name != "FMICVode.c")
    files += [ref / "src" / f for f in ("FMI.c", "FMI1.c", "FMI2.c", "FMI3.c",
                                         "structured_variable_name.yy.c",
                                         "structured_variable_name.tab.c")]
    files += [minizip / "ioapi.c", minizip / "unzip.c", SHIMS / "cvode_stub.c"]
    return {"files": files, "include": [ref / "fmusim", ref / "include", minizip],
            "libdir": libdir}, None


def fmusim_binary():
    """The path of a compiled fmusim (built on first use, then cached), or ``None`` and the
    reason it cannot be built here."""
    if sys.platform != "linux":
        return None, "the fmusim test build is for Linux x86_64"
    src, why = _sources()
    if src is None:
        return None, why
    digest = hashlib.sha256(" ".join(FLAGS).encode())
    for f in src["files"]:
        digest.update(f.name.encode() + f.read_bytes())
    out = REPO / "build" / "fmusim" / digest.hexdigest()[:16]
    exe = out / "fmusim"
    if exe.is_file():
        return exe, None
    include = out / "include"  # zlib.h alone: -I/usr/include would shadow zig's libc headers
    include.mkdir(parents=True, exist_ok=True)
    for name in ("zlib.h", "zconf.h"):
        if (SYSTEM_INCLUDE / name).is_file():
            shutil.copy(SYSTEM_INCLUDE / name, include / name)
    tmp = out / f"fmusim.{os.getpid()}.tmp"
    cmd = [sys.executable, "-m", "ziglang", "cc", *FLAGS, "-o", str(tmp),
           *map(str, src["files"]), *(f"-I{d}" for d in src["include"]),
           f"-I{SYSTEM_INCLUDE / 'libxml2'}", f"-I{include}", f"-I{SHIMS}",
           f"-L{src['libdir']}", "-lxml2", "-lz", "-ldl", "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    if proc.returncode != 0:
        return None, "fmusim did not compile here: " + proc.stderr.strip()[-400:]
    os.replace(tmp, exe)  # a half-written binary never looks complete
    return exe, None


def run_fmusim(exe, fmu, out_csv, stop_time, output_interval, start=None, outputs=(),
               extra=(), timeout=300, env=None):
    """Run ``fmu`` in fmusim (Co-Simulation) and return ``{column: values}``: the time, and for
    each output a float array (an FMI 3.0 array variable gives one row per time, fmusim writes
    its elements space-separated in one column). ``start`` maps a variable to a value or to a
    sequence (an array's elements); ``env`` is fmusim's environment (default this one's, without
    ``PYTHONPATH``)."""
    cmd = [str(exe), "--interface-type", "cs", "--stop-time", repr(stop_time),
           "--output-interval", repr(output_interval), "--output-file", str(out_csv), *extra]
    for name, value in (start or {}).items():
        value = " ".join(map(repr, np.atleast_1d(value).astype(float).tolist()))
        cmd += ["--start-value", name, value]
    for name in outputs:
        cmd += ["--output-variable", name]
    cmd.append(str(fmu))
    if env is None:
        env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=env)
    assert proc.returncode == 0, (proc.returncode, proc.stdout[-1500:], proc.stderr[-1500:])
    with open(out_csv, newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    return {name: _column(body, i) for i, name in enumerate(header)}


def _column(body, i):
    """Column ``i`` of fmusim's CSV rows as floats: 1-D for a scalar, 2-D (time, element) for
    an array variable."""
    values = np.array([[float(x) for x in row[i].split()] for row in body])
    return values[:, 0] if values.shape[1] == 1 else values
