"""One paper-scale GA generation: fast evaluation vs the step-by-step baseline, same run.

The baseline plays each genome's 28 x 80 episodes with :class:`PavlovianNet`
(torch) on :class:`HexWorld`, one decision at a time; the fast path is the numba
kernel of :class:`FitnessEvaluator`. Both give the same fitness (checked here too).
Run: ``python -m benchmarks.evolution``.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from controllers.evolution import EvolutionConfig, FitnessEvaluator, next_generation
from controllers.pavlovian import load_genome, shipped_weights_path
from controllers.pavlovian_net import PavlovianNet
from robotsim.hexworld import HexWorld


def step_by_step(pop: np.ndarray, cfg: EvolutionConfig, starts: np.ndarray) -> np.ndarray:
    world = HexWorld(cfg.world_config, np.random.default_rng(0))
    out = np.empty(len(pop))
    for i, g in enumerate(pop):
        net = PavlovianNet(g, cfg.hidden_layers)
        total = 0.0
        for s in starts:
            p = world.reset(start=(int(s[0]), int(s[1])))
            while not p.done:
                p = world.step(net.act(p))
                total += p.reward
        out[i] = total / (cfg.episodes * cfg.steps)
    return out


def main(argv: list[str] | None = None) -> dict[str, float]:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument(
        "--warm-generations", type=int, default=200, help="evolve this far before timing"
    )
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    cfg = EvolutionConfig()
    ev = FitnessEvaluator(cfg)
    rng = np.random.default_rng(0)
    pop = rng.uniform(-cfg.init_range, cfg.init_range, (cfg.population, cfg.genome_length))
    ev(pop)  # compile
    # Time an initial (random) generation and one after some evolution: evolved nets escape sooner.
    results: dict[str, float] = {}
    for label in ("initial", "evolved"):
        if label == "evolved":
            for _ in range(args.warm_generations):
                pop = next_generation(pop, ev(pop), cfg, rng)
        times = []
        for _ in range(20):  # best of 20, as timeit does: the machine has bursts of slowdown
            t0 = time.perf_counter()
            fast = ev(pop)
            times.append(time.perf_counter() - t0)
        fast_s = min(times)
        t0 = time.perf_counter()
        nxt = next_generation(pop, fast, cfg, rng)
        ga_s = time.perf_counter() - t0
        del nxt
        t0 = time.perf_counter()
        slow = step_by_step(pop, cfg, ev.starts)
        slow_s = time.perf_counter() - t0
        assert np.array_equal(fast, slow), "fast and step-by-step fitness differ"
        results[f"{label}_generation_s"] = fast_s + ga_s
        results[f"{label}_step_by_step_s"] = slow_s
        results[f"{label}_speedup"] = slow_s / (fast_s + ga_s)
    results["shipped_run_s"] = float(
        load_genome(shipped_weights_path())[2].get("wall_seconds", "nan")
    )
    if args.json:
        print(json.dumps(results))
        return results
    for label in ("initial", "evolved"):
        g, s = results[f"{label}_generation_s"], results[f"{label}_step_by_step_s"]
        print(
            f"{label + ' population':20s} fast generation {g * 1000:8.1f} ms   step-by-step {s:8.2f} s   ratio {s / g:8.0f} x"
        )
    print(
        f"the full {cfg.population} x {cfg.generations} run of the shipped weights took "
        f"{results['shipped_run_s']:.0f} s "
        "(target <= 300 s; later generations run faster than these: fitter nets escape sooner)"
    )
    return results


if __name__ == "__main__":
    main()
