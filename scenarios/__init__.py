"""Experiments on the worlds: training runs, the paper's figures and their verdicts,
the readings study, robustness studies, CI suites, videos and the command line."""

from robotsim.jitcache import configure as _configure_jit_cache

_configure_jit_cache()  # before any compiled function is defined (robotsim/jitcache.py)
