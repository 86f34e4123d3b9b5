"""Parameter sweeps on Dask: ``pneumaroll sweep SPEC.toml``.

Modules: :mod:`.spec` (TOML specs, cases), :mod:`.worker` (FMU plugin, one case on a worker),
:mod:`.client` (cluster, submission, resume, progress), :mod:`.store` (files),
:mod:`.plots` (figures against parameters), :mod:`.speedup` (the speed-up figure of ``pneumaroll bench``),
and the CLI sub-command in :mod:`..cli.sweep`.
"""
from .spec import SweepError, SweepSpec, load_spec


def run_sweep(*args, **kwargs):
    """See :func:`.client.run_sweep` (imported lazily: it pulls in distributed)."""
    from .client import run_sweep as _run
    return _run(*args, **kwargs)


def bench_speedup(*args, **kwargs):
    """See :func:`.speedup.bench_speedup`."""
    from .speedup import bench_speedup as _bench
    return _bench(*args, **kwargs)


__all__ = ["SweepError", "SweepSpec", "bench_speedup", "load_spec", "run_sweep"]
