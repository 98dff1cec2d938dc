"""Beyond the paper: robustness studies on the robots, and the Pavlovian net's transfer.

``robotsim robustness [--config STUDY] [--quick] --out DIR`` runs a study file
(:mod:`scenarios.studies`; the default is the shipped ``early_advantage`` study: does the
early-learning advantage of Table I survive continuous dynamics and noise?). A study
with a ``[transfer]`` table also plays the shipped hex-evolved Pavlovian net and a net
evolved in the physics world (at a reduced scale) in both worlds on the same held-out
starts. Resumable like the paper runs.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from controllers.base import Controller
from controllers.evolution import EvolutionConfig, next_generation
from controllers.pavlovian import genome_length, load_genome, shipped_weights_path
from robotsim.config import to_mapping
from robotsim.files import write_text_atomic
from robotsim.hexworld import HexWorld, WorldConfig
from robotsim.physics import NoiseConfig, PhysicsConfig, PhysicsWorld
from robotsim.progress import bar as tqdm
from scenarios.analysis.verdict import Check, Outcome
from scenarios.engines.objects import play_objects
from scenarios.studies.config import TransferConfig


# -- transfer ---------------------------------------------------------------------------------------
def play(controller: Controller, world: HexWorld | PhysicsWorld, starts: np.ndarray) -> float:
    """Mean fear per step over one episode from each start (the controller does not learn)."""
    ep, _ = play_objects(controller, world, len(starts), starts=starts, learn=False)
    return float(np.mean(ep.reward_sum / ep.steps))


def transfer(
    cfg: TransferConfig, robot: PhysicsConfig, out: Path, progress: bool = True
) -> dict[str, Any]:
    """Hex-evolved vs physics-evolved Pavlovian nets, each in both worlds, same held-out starts."""
    from controllers.pavlovian_net import PavlovianNet  # torch

    cache = out / "transfer.json"
    key = {"transfer": to_mapping(cfg), "robot": to_mapping(robot)}
    if cache.exists():
        data: dict[str, Any] = json.loads(cache.read_text())
        if data.get("config") == key:
            return data
    world = WorldConfig(max_steps=cfg.steps)
    ph = dataclasses.replace(robot, noise=NoiseConfig())
    phys_world = PhysicsWorld(world, ph, np.random.default_rng(np.random.SeedSequence([0, 4242])))
    clear = phys_world.clear
    # held-out starts valid in both worlds (room for the robots), disjoint from the GA's streams
    pool = HexWorld(world, np.random.default_rng(np.random.SeedSequence([0, 1001]))).draw_starts(
        cfg.starts * 4
    )
    starts = np.array([s for s in pool if clear[s[0]] and clear[s[1]]][: cfg.starts])
    train_pool = HexWorld(
        world, np.random.default_rng(np.random.SeedSequence([0, 2002]))
    ).draw_starts(cfg.episodes * 4)
    train_starts = np.array(
        [s for s in train_pool if clear[s[0]] and clear[s[1]]][: cfg.episodes]
    )
    # the GA of the paper, at a reduced scale, with the fitness played in the physics world
    ga = EvolutionConfig(
        population=cfg.population, generations=cfg.generations, elites=2
    )
    rng = np.random.default_rng(np.random.SeedSequence([0, 3003]))
    pop = rng.uniform(-ga.init_range, ga.init_range, (ga.population, genome_length((10,))))
    best_g, best_f = pop[0].copy(), -math.inf
    t0 = time.perf_counter()
    bar = tqdm(
        total=ga.generations,
        desc="evolve in physics",
        unit="gen",
        disable=not progress,
        leave=False,
    )
    history = []
    for _ in range(ga.generations):
        fit = np.array([play(PavlovianNet(g), phys_world, train_starts) for g in pop])
        i = int(np.argmax(fit))
        if fit[i] > best_f:
            best_f, best_g = float(fit[i]), pop[i].copy()
        history.append([float(fit.max()), float(fit.mean())])
        pop = next_generation(pop, fit, ga, rng)
        bar.update(1)
    bar.close()
    ga_seconds = time.perf_counter() - t0
    hex_genome, _, _ = load_genome(shipped_weights_path())
    hex_world = HexWorld(world, np.random.default_rng(0))
    nets = {
        "hex-evolved (shipped, full scale)": PavlovianNet(hex_genome),
        "physics-evolved (reduced scale)": PavlovianNet(best_g),
    }
    rows = []
    for name, net in nets.items():
        rows.append({
            "net": name,
            "hex_world": play(net, hex_world, starts),
            "physics_world": play(net, phys_world, starts),
        })  # fmt: skip
    rnd = _RandomPolicy(np.random.default_rng(5))
    rows.append(
        {
            "net": "random prey",
            "hex_world": play(rnd, hex_world, starts),
            "physics_world": play(_RandomPolicy(np.random.default_rng(5)), phys_world, starts),
        }
    )
    data = {
        "config": key,
        "rows": rows,
        "starts": len(starts),
        "episode_steps": cfg.steps,
        "physics_ga": {
            "population": ga.population,
            "generations": ga.generations,
            "episodes": len(train_starts),
            "steps": cfg.steps,
            "seconds": round(ga_seconds, 1),
            "history": history,
        },
    }
    write_text_atomic(cache, json.dumps(data, indent=1))
    return data


class _RandomPolicy:
    def __init__(self, rng: np.random.Generator) -> None:
        self.rng = rng

    def act(self, percept: Any) -> int:
        return int(self.rng.integers(9))

    def observe(self, transition: Any) -> None:
        return None


def transfer_outcome(data: dict[str, Any]) -> Outcome:
    """The transfer study's verdict from its stored results."""
    o = Outcome("transfer", "Transfer of the Pavlovian net between the worlds",
                "Not in the paper. The net evolved on the hex grid, deployed on the robots; and a net evolved on the robots.")  # fmt: skip
    rows = {r["net"]: r for r in data["rows"]}
    hexn, phys, rnd = (
        rows["hex-evolved (shipped, full scale)"],
        rows["physics-evolved (reduced scale)"],
        rows["random prey"],
    )
    o.table = data["rows"]
    o.checks.append(Check(
        "the hex-evolved net still beats a random prey in the physics world",
        hexn["physics_world"] > rnd["physics_world"],
        f"physics world: hex-evolved {hexn['physics_world']:.3f}, random {rnd['physics_world']:.3f}; "
        f"hex world: hex-evolved {hexn['hex_world']:.3f}, random {rnd['hex_world']:.3f} mean fear per step, {data['starts']} held-out starts",
    ))  # fmt: skip
    g = data["physics_ga"]
    o.checks.append(Check(
        "a net evolved in the physics world (reduced scale) does at least as well there as the transferred one",
        phys["physics_world"] >= hexn["physics_world"],
        f"physics world: physics-evolved {phys['physics_world']:.3f} vs hex-evolved {hexn['physics_world']:.3f}; "
        f"hex world: {phys['hex_world']:.3f} vs {hexn['hex_world']:.3f}. Physics GA: population {g['population']}, "
        f"{g['generations']} generations, {g['episodes']} episodes x {g['steps']} steps ({g['seconds']} s)",
    ))  # fmt: skip
    return o
