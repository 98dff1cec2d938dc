"""Engines: the one place that plays episodes of a brain in a world.

:mod:`~scenarios.engines.play` picks a fused numba engine (:mod:`~scenarios.engines.hex`,
:mod:`~scenarios.engines.physics`) where one applies and the objects loop
(:mod:`~scenarios.engines.objects`) otherwise; :mod:`~scenarios.engines.brain` holds the
brain's act/learn kernels the fused engines share, :mod:`~scenarios.engines.tables` the
tables every engine returns.
"""
