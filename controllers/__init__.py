"""The prey's brain: the Pavlovian net and its evolution, the actor-critic, the
Monte-Carlo planner and the arbitrator, and the agent that combines them."""

from robotsim.jitcache import configure as _configure_jit_cache

_configure_jit_cache()  # before any compiled function is defined (robotsim/jitcache.py)
