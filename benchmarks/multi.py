"""The multi-agent ParallelEnv's speed beside MPE2's ``simple_tag`` with the same counts.

One step is every agent acting once (uniform random actions, sampled before the clock
starts). robotsim: the prey and k predators on the hex grid (k = 1, 4) and on the robots
(k = 1, 4), the robots also in simulated seconds per wall second (a step is one 1.5 s decision). MPE2: ``simple_tag_v4`` with 1
good agent, k adversaries and its 2 obstacles, discrete actions, in simulated seconds too
(its world steps 0.1 s).

MPE2 is timed in an interpreter of its own (:mod:`benchmarks.mpe`: ``make bench`` makes
one; by hand ``--mpe2-python PATH`` or ``ROBOTSIM_MPE2_PYTHON``); without one its columns
are empty.
"""

from __future__ import annotations

import argparse
import json
import time
from typing import Any

import numpy as np

from benchmarks import mpe
from robotsim.multi import parallel_env


def robotsim_rate(backend: str, k: int, steps: int) -> float:
    """Steps per second of the ParallelEnv, random actions, episodes reset as they end."""
    env = parallel_env(backend=backend, predators=k)
    env.reset(seed=0)
    for a in env.possible_agents:
        env.action_space(a).seed(1)
    acts = [{a: env.action_space(a).sample() for a in env.possible_agents} for _ in range(steps)]
    for act in acts[:20]:  # warm-up: compiled code loaded
        env.step({x: act[x] for x in env.agents})
        if not env.agents:
            env.reset()
    t0 = time.perf_counter()
    for act in acts:
        env.step({x: act[x] for x in env.agents})
        if not env.agents:
            env.reset()
    return steps / (time.perf_counter() - t0)


def mpe2_rate(python: str | None, k: int, steps: int) -> float | None:
    """MPE2's ``simple_tag`` steps per second, in ``python`` (None: not measured)."""
    return mpe.steps_per_s(k, steps, python) if python else None


def main(argv: list[str] | None = None) -> dict[str, Any]:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--steps", type=int, default=2000, help="steps per measurement (robots: a tenth)")
    p.add_argument("--repeats", type=int, default=3, help="measurements per row (the median is shown)")
    p.add_argument("--mpe2-python", default=mpe.interpreter(),
                   help="an interpreter with mpe2 installed (see the module's docstring)")  # fmt: skip
    p.add_argument("--json", action="store_true", help="print the results as JSON")
    args = p.parse_args(argv)
    if args.steps < 100 or args.repeats < 1:
        p.error("--steps must be at least 100 and --repeats at least 1")
    if args.mpe2_python:  # a wrong interpreter is said in one line, before any timing
        try:
            mpe.steps_per_s(1, 10, args.mpe2_python)
        except (RuntimeError, OSError) as exc:
            p.error(f"--mpe2-python {args.mpe2_python}: {exc}")
    decision = parallel_env(backend="physics").physics_config.decision_dt  # type: ignore[union-attr]
    rows: list[dict[str, Any]] = []
    for backend, k in (("hex", 1), ("hex", 4), ("physics", 1), ("physics", 4)):
        n = args.steps if backend == "hex" else max(50, args.steps // 10)
        ours = float(np.median([robotsim_rate(backend, k, n) for _ in range(args.repeats)]))
        theirs = mpe2_rate(args.mpe2_python, k, args.steps)
        if theirs is not None and args.repeats > 1:
            theirs = float(np.median([theirs, *(mpe2_rate(args.mpe2_python, k, args.steps) or 0.0
                                                for _ in range(args.repeats - 1))]))  # fmt: skip
        rows.append({
            "world": backend, "predators": k, "robotsim_steps_per_s": ours,
            "robotsim_sim_s_per_s": ours * decision if (ours and backend == "physics") else None,
            "mpe2_steps_per_s": theirs, "mpe2_sim_s_per_s": theirs * mpe.DT if theirs else None,
        })  # fmt: skip
    if args.json:
        print(json.dumps(rows, indent=1))
        return {"rows": rows}
    print(f"{'world':8s} {'k':>2s} {'robotsim steps/s':>17s} {'sim s/s':>9s} {'MPE2 steps/s':>13s} "
          f"{'sim s/s':>9s} {'robotsim/MPE2 steps':>20s}")  # fmt: skip
    for r in rows:
        ours, theirs = r["robotsim_steps_per_s"], r["mpe2_steps_per_s"]

        def f(v: float | None, w: int, fmt: str = ",.0f") -> str:
            return f"{v:{w}{fmt}}" if v is not None else f"{'-':>{w}s}"

        ratio = f"{ours / theirs:20.2f}" if ours and theirs else f"{'-':>20s}"
        print(f"{r['world']:8s} {r['predators']:2d} {f(ours, 17)} {f(r['robotsim_sim_s_per_s'], 9)} "
              f"{f(theirs, 13)} {f(r['mpe2_sim_s_per_s'], 9)} {ratio}")  # fmt: skip
    if not args.mpe2_python:
        print("MPE2 not measured: give --mpe2-python (an interpreter with mpe2; see "
              "python -m benchmarks.multi --help and the module's docstring)")  # fmt: skip
    return {"rows": rows}


if __name__ == "__main__":
    main()
