"""Content-hashed runs: a spec, a store, local and Ray backends, and their execution.

A :class:`~scenarios.runs.spec.RunSpec` is one learning run; its key is a hash of what
it reads plus the seed, so the same run asked for by several figures is computed once
and an interrupted reproduction reuses every finished run.
:mod:`~scenarios.runs.execute` plays a spec (through :mod:`scenarios.engines`),
:mod:`~scenarios.runs.store` keeps the results, :mod:`~scenarios.runs.backends` fans runs
out over local processes or Ray, :mod:`~scenarios.runs.summary` condenses a run's step
log into what the mechanism figures read.
"""
