"""The end-to-end demo ``make paper`` runs until the full reproduction lands.

For every built-in map it plays the hand-written escape heuristic and a random
prey for the same number of episodes and writes a tidy CSV (one row per episode)
and a short summary.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from controllers.base import Controller, RandomController
from controllers.heuristic import EscapeHeuristic
from robotsim.files import atomic_path, write_text_atomic
from robotsim.hexworld import HexWorld, WorldConfig
from robotsim.maps import builtin_maps
from robotsim.percept import Termination
from robotsim.progress import bar as tqdm
from scenarios.engines.objects import play_objects
from scenarios.engines.play import split_seed


def run_demo(out: Path, episodes: int = 1000, seed: int = 0) -> Path:
    """Heuristic and random prey on every built-in map; writes ``demo_episodes.csv`` and
    a summary to ``out`` and returns the CSV's path."""
    out.mkdir(parents=True, exist_ok=True)
    rows: list[dict[str, object]] = []
    jobs = [(m, p) for m in builtin_maps() for p in ("random", "heuristic")]
    for map_name, policy in tqdm(jobs, desc="demo", unit="run"):
        cfg = WorldConfig(map=map_name)
        world_seed, policy_seed = split_seed(seed)
        world = HexWorld(cfg, np.random.default_rng(world_seed))
        controller: Controller = (
            RandomController(np.random.default_rng(policy_seed))
            if policy == "random"
            else EscapeHeuristic(cfg)
        )
        ep, _ = play_objects(controller, world, episodes, learn=False)
        for e in range(episodes):
            rows.append(
                {
                    "map": map_name,
                    "policy": policy,
                    "seed": seed,
                    "episode": e,
                    "steps": int(ep.steps[e]),
                    "mean_fear": float(ep.reward_sum[e]) / int(ep.steps[e]),
                    "reason": Termination(int(ep.reason[e])).label,
                }
            )
    csv_path = out / "demo_episodes.csv"
    with atomic_path(csv_path) as tmp, tmp.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    lines = ["map       policy      mean fear/step  escaped  timeout"]
    for map_name, policy in jobs:
        sel = [r for r in rows if r["map"] == map_name and r["policy"] == policy]
        fear = float(np.mean([float(r["mean_fear"]) for r in sel]))  # type: ignore[arg-type]
        esc = np.mean([str(r["reason"]).startswith("escaped") for r in sel])
        tmo = np.mean([r["reason"] == "timeout" for r in sel])
        lines.append(f"{map_name:9s} {policy:10s} {fear:15.3f} {esc:8.1%} {tmo:8.1%}")
    summary = "\n".join(lines)
    write_text_atomic(out / "summary.txt", summary + "\n")
    print(summary)
    print(f"results written to {out}")
    return out
