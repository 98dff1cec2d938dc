"""HexWorld throughput: raw decisions/s, the same through the Gymnasium env, and their ratio;
the native vector env (``gymnasium.make_vec``) against ``SyncVectorEnv`` at the same N.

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


def vector_rate(mode: str, num_envs: int, steps: int, seed: int = 0) -> float:
    """Sub-env steps/s of ``make_vec(..., vectorization_mode=mode)`` over ``steps`` vector
    steps of random actions (autoresets included, as in training)."""
    envs = gym.make_vec(robotsim.ENV_ID, num_envs=num_envs, vectorization_mode=mode)
    envs.reset(seed=seed)
    actions = np.random.default_rng(seed + 1).integers(0, 9, size=(steps, num_envs))
    step = envs.step
    t0 = time.perf_counter()
    for a in actions:
        step(a)
    rate = steps * num_envs / (time.perf_counter() - t0)
    envs.close()
    return rate


def main(argv: list[str] | None = None) -> dict[str, float]:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--steps", type=int, default=200_000)
    parser.add_argument("--repeats", type=int, default=7, help="best of this many runs")
    parser.add_argument("--num-envs", type=int, default=64, help="N of the vector envs")
    parser.add_argument(
        "--vector-steps", type=int, default=1000, help="vector steps of SyncVectorEnv per run"
    )
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    raw_rate(20_000)  # warm up: tables, caches
    vector_rate("vector_entry_point", args.num_envs, 100)  # warm up: numba kernels
    # Best of several runs, as timeit does: this shared 2-core machine has bursts of
    # slowdown of 20-30% from outside; the median is printed too.
    raws = [raw_rate(args.steps, seed) for seed in range(args.repeats)]
    envs = [env_rate(args.steps // 4, seed) for seed in range(args.repeats)]
    n = args.num_envs
    # Sync and native alternate run by run, so that a burst of outside load hits both.
    syncs, natives = [], []
    for seed in range(args.repeats):
        syncs.append(vector_rate("sync", n, args.vector_steps, seed))
        # 10x the vector steps: the native env is that much faster, so similar run times
        natives.append(vector_rate("vector_entry_point", n, 10 * args.vector_steps, seed))
    raw, env = max(raws), max(envs)
    sync, native = max(syncs), max(natives)
    result = {
        "hexworld_decisions_per_s": raw,
        "hexworld_median_decisions_per_s": float(np.median(raws)),
        "env_steps_per_s": env,
        "env_over_raw": env / raw,
        "vector_num_envs": n,
        "vector_env_steps_per_s": native,
        "sync_vector_env_steps_per_s": sync,
        "vector_over_sync": native / sync,
    }
    if args.json:
        print(json.dumps(result))
    else:
        print(f"{'HexWorld.step (raw)':32s} {raw:12,.0f} decisions/s   (target >= 500,000)")
        print(f"{'  median of the runs':32s} {np.median(raws):12,.0f} decisions/s")
        print(f"{'gymnasium.make(...).step':32s} {env:12,.0f} steps/s")
        print(f"{'ratio env / raw':32s} {env / raw:12.3f}")
        print(f"{f'make_vec native, N = {n}':32s} {native:12,.0f} sub-env steps/s")
        print(f"{f'SyncVectorEnv, N = {n}':32s} {sync:12,.0f} sub-env steps/s")
        print(f"{'ratio native / sync':32s} {native / sync:12.1f}x   (target >= 10x at N = 64)")
    return result


if __name__ == "__main__":
    main()
