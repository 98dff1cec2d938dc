"""HexWorld throughput: raw decisions/s, the same through the Gymnasium env, and their ratio.

Run: ``python -m benchmarks.hexworld`` (prints one table; ``--json`` for machines).
"""

from __future__ import annotations

import argparse
import json
import time

import gymnasium as gym
import numpy as np

import robotsim
from robotsim import HexWorld, WorldConfig


def raw_rate(steps: int, seed: int = 0) -> float:
    world = HexWorld(WorldConfig(), np.random.default_rng(seed))
    actions = np.random.default_rng(seed + 1).integers(0, 9, size=steps).tolist()
    world.reset()
    step, reset = world.step, world.reset
    t0 = time.perf_counter()
    for a in actions:
        if step(a).reason:
            reset()
    return steps / (time.perf_counter() - t0)


def env_rate(steps: int, seed: int = 0) -> float:
    env = gym.make(robotsim.ENV_ID)
    env.reset(seed=seed)
    actions = np.random.default_rng(seed + 1).integers(0, 9, size=steps).tolist()
    t0 = time.perf_counter()
    for a in actions:
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - t0)


def main(argv: list[str] | None = None) -> dict[str, float]:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--steps", type=int, default=200_000)
    parser.add_argument("--repeats", type=int, default=7, help="best of this many runs")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    raw_rate(20_000)  # warm up: tables, caches
    # Best of several runs, as timeit does: this shared 2-core machine has bursts of
    # slowdown of 20-30% from outside; the median is printed too.
    raws = [raw_rate(args.steps, seed) for seed in range(args.repeats)]
    envs = [env_rate(args.steps // 4, seed) for seed in range(args.repeats)]
    raw, env = max(raws), max(envs)
    result = {
        "hexworld_decisions_per_s": raw,
        "hexworld_median_decisions_per_s": float(np.median(raws)),
        "env_steps_per_s": env,
        "env_over_raw": env / raw,
    }
    if args.json:
        print(json.dumps(result))
    else:
        print(f"{'HexWorld.step (raw)':32s} {raw:12,.0f} decisions/s   (target >= 500,000)")
        print(f"{'  median of the runs':32s} {np.median(raws):12,.0f} decisions/s")
        print(f"{'gymnasium.make(...).step':32s} {env:12,.0f} steps/s")
        print(f"{'ratio env / raw':32s} {env / raw:12.3f}")
    return result


if __name__ == "__main__":
    main()
