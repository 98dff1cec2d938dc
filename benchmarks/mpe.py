"""PettingZoo MPE2's ``simple_tag``, timed in an interpreter of its own.

MPE2 installs ``pygame-ce``, which overwrites ``pygame``'s files in the environment it goes
into (the project's live viewer and its tests use ``pygame``), so it is not a dependency of
the project: ``make bench`` makes ``.venv-mpe2`` with MPE2 alone and passes its interpreter
in ``ROBOTSIM_MPE2_PYTHON`` (by hand: ``python3.11 -m venv /tmp/mpe2 && /tmp/mpe2/bin/pip
install mpe2``, then ``ROBOTSIM_MPE2_PYTHON=/tmp/mpe2/bin/python``).
"""

from __future__ import annotations

import json
import os
import subprocess

#: MPE2's world step (``World.dt`` of its ``core``), seconds.
DT = 0.1

_CODE = """
import json, sys, time
import numpy as np
from mpe2 import simple_tag_v4
k, steps = int(sys.argv[1]), int(sys.argv[2])
env = simple_tag_v4.parallel_env(num_good=1, num_adversaries=k, num_obstacles=2, max_cycles=10**9)
env.reset(seed=0)
rng = np.random.default_rng(1)
n = {a: env.action_space(a).n for a in env.possible_agents}
acts = [{a: int(rng.integers(n[a])) for a in env.possible_agents} for _ in range(steps)]
t0 = time.perf_counter()
for a in acts:
    env.step({x: a[x] for x in env.agents})
print(json.dumps({"steps_per_s": steps / (time.perf_counter() - t0)}))
"""


def interpreter() -> str | None:
    """The interpreter with MPE2 (``ROBOTSIM_MPE2_PYTHON``), or None."""
    return os.environ.get("ROBOTSIM_MPE2_PYTHON") or None


def steps_per_s(k: int, steps: int, python: str | None = None) -> float | None:
    """``simple_tag`` with 1 good agent, ``k`` adversaries and 2 obstacles, uniform random
    discrete actions: steps (every agent acting once) per second; None without MPE2."""
    python = python or interpreter()
    if not python:
        return None
    done = subprocess.run([python, "-c", _CODE, str(k), str(steps)], capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"MPE2 in {python}: {(done.stderr.strip().splitlines() or ['failed'])[-1]}")
    return float(json.loads(done.stdout.strip().splitlines()[-1])["steps_per_s"])
