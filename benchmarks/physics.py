"""Physics-world throughput, in one run:

* raw pymunk stepping of the same space (map, walls, both robots with their pivot
  and gear control constraints), the control bodies' velocities set once per
  control period, nothing else (substeps/s);
* our PhysicsWorld: low-level controllers, predator, discretisation, percepts,
  termination and resets (substeps/s and decisions/s), and the ratio;
* the same against PettingZoo MPE's simple_tag (1 predator, 1 prey) when ``mpe2``
  (the ``bench`` extra) is installed, else against the ~8k steps/s quoted for it here.

Run: ``python -m benchmarks.physics``.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from robotsim import WorldConfig
from robotsim.physics import CT_PREDATOR, CT_PREY, PhysicsConfig, PhysicsWorld, _build_space, _Robot

MPE_QUOTED = 8000.0


def raw_rate(substeps: int) -> float:
    cfg, ph = WorldConfig(), PhysicsConfig()
    space = _build_space(cfg.arena, ph.iterations)
    a = _Robot(space, ph.prey, 3.0, 5.0, 0.0, CT_PREY)
    b = _Robot(space, ph.predator, 6.0, 5.0, 3.14, CT_PREDATOR)
    n_sub = ph.substeps
    t0 = time.perf_counter()
    for k in range(substeps // n_sub):
        a.drive(20.0, 22.0 if k % 60 < 30 else 18.0, 0.0, 0.0)
        b.drive(10.0, 10.5, 0.0, 0.0)
        for _ in range(n_sub):
            space.step(ph.sim_dt)
    return substeps / (time.perf_counter() - t0)


def world_rate(decisions: int) -> tuple[float, float]:
    ph = PhysicsConfig()
    world = PhysicsWorld(WorldConfig(), ph, np.random.default_rng(0))
    actions = np.random.default_rng(1).integers(0, 9, size=decisions).tolist()
    world.reset()
    t0 = time.perf_counter()
    for a in actions:
        if world.step(a).reason:
            world.reset()
    dt = time.perf_counter() - t0
    return decisions * ph.ticks * ph.substeps / dt, decisions / dt


def mpe_rate(steps: int) -> tuple[float, str]:
    import importlib

    for module in ("mpe2.simple_tag_v3", "pettingzoo.mpe.simple_tag_v3"):
        try:
            simple_tag_v3 = importlib.import_module(module)
            break
        except ImportError:
            continue
    else:  # not installed (pip install -e '.[bench]'): use the quoted figure
        return MPE_QUOTED, "quoted; mpe2 not installed"
    env = simple_tag_v3.parallel_env(
        num_good=1, num_adversaries=1, num_obstacles=2, max_cycles=10**9
    )
    env.reset(seed=0)
    t0 = time.perf_counter()
    for _ in range(steps):
        env.step({a: env.action_space(a).sample() for a in env.agents})
    return steps / (time.perf_counter() - t0), "measured"


def main(argv: list[str] | None = None) -> dict[str, float | str]:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--decisions", type=int, default=3000)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    ph = PhysicsConfig()
    raw = max(raw_rate(args.decisions * ph.ticks * ph.substeps) for _ in range(2))
    ours_sub, ours_dec = max(world_rate(args.decisions) for _ in range(2))
    mpe, how = mpe_rate(20000)
    res: dict[str, float | str] = {
        "raw_substeps_per_s": raw,
        "world_substeps_per_s": ours_sub,
        "world_decisions_per_s": ours_dec,
        "raw_over_world": raw / ours_sub,
        "mpe_steps_per_s": mpe,
        "mpe_source": how,
        "world_over_mpe": ours_sub / mpe,
    }
    if args.json:
        print(json.dumps(res))
        return res
    print(f"{'raw pymunk stepping, same bodies':36s} {raw:12,.0f} substeps/s")
    print(f"{'PhysicsWorld':36s} {ours_sub:12,.0f} substeps/s  {ours_dec:9,.0f} decisions/s")
    print(f"{'raw / PhysicsWorld':36s} {raw / ours_sub:12.2f} x   (target <= 3)")
    print(f"{'MPE simple_tag 1v1 (' + how + ')':36s} {mpe:12,.0f} steps/s")
    print(f"{'PhysicsWorld / MPE':36s} {ours_sub / mpe:12.1f} x   (target >= 20)")
    return res


if __name__ == "__main__":
    main()
