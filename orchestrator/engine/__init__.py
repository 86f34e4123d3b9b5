"""The co-simulation: FMU instances, their coupling, the masters, the runner registry, the guard
that ends a run, and one run of one scenario (:func:`.single_run.run`).
"""
