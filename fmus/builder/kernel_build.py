"""Compile a pneumatic FMU's network kernels into its bundled physics at build time.

The C source of each plan's sub-step kernel is written from the generated Python kernel
(:mod:`pneumaroll.kernel_c`) and compiled here, with the C compiler the FMU binary is built
with (zig's ``cc`` from the ``ziglang`` package), for every platform the binary targets
(linux64, win64).  The libraries go next to the kernel modules in the bundled physics'
``generated/`` folder, named by the plan's digest like them
(:func:`pneumaroll.kernel_native.library_name`): an instance loads its layout's library and
compiles nothing.  Compiled libraries are kept in the per-user cache by the digest of their C
source, so a rebuild of unchanged kernels is a copy.  A missing compiler stops the build with
one line (:class:`pneumaroll.kernel_native.KernelCompileError`).
"""
from __future__ import annotations

import logging
from pathlib import Path

from pneumaroll.kernel_c import compilable
from pneumaroll.kernel_native import PLATFORMS, library_bytes, library_name

from .pe_stamp import without_timestamps

log = logging.getLogger("pneumaroll.build")


def write_native_kernels(plans, folder, platforms=tuple(PLATFORMS)):
    """Compile the kernel of each of ``plans`` that has a compiled form for ``platforms``
    into ``folder``; returns the file paths."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for plan in plans:
        if not compilable(plan):
            continue
        for platform in platforms:
            data = library_bytes(plan, platform)
            if PLATFORMS[platform][1] == ".dll":
                data = without_timestamps(data)  # zig's PE linker stamps the build time
            path = folder / library_name(plan, platform)
            path.write_bytes(data)
            paths.append(path)
    log.debug("compiled network kernels: %s", ", ".join(p.name for p in paths))
    return paths
