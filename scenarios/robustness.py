"""Beyond the paper: does the brain's early-learning advantage survive continuous dynamics and noise?

* Sweeps in the physics world: for each noise source a series of levels, crossed
  with {model-free, Pavlovian + model-free, all three}, several seeds; each run
  learns from scratch for ``episodes`` episodes (early learning, as in Table I).
  Per episode: mean fear per step, how it ended, time to escape, obstacle contacts.
  The verdict per source: up to which level the advantage of Pavlovian + model-free
  and of all three systems over model-free alone (paired by seed) stays above 0.
* Transfer: the shipped hex-evolved Pavlovian net and a net evolved in the physics
  world (at a reduced scale) are each played in both worlds on the same held-out
  starts.

``robotsim robustness [--quick] --out DIR``: resumable like the paper runs.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from controllers.agent import BrainConfig
from controllers.base import Controller
from controllers.evolution import EvolutionConfig, next_generation
from controllers.pavlovian import genome_length, load_genome, shipped_weights_path
from robotsim.config import (
    MAX_EPISODES,
    MAX_SEEDS,
    MAX_STEPS,
    ConfigError,
    check_range,
    from_mapping,
    load_toml,
    to_mapping,
)
from robotsim.files import atomic_path, folder_lock, write_text_atomic
from robotsim.hexworld import HexWorld, WorldConfig
from robotsim.percept import Termination
from robotsim.physics import NoiseConfig, PhysicsConfig, PhysicsWorld
from scenarios.paper import DARK, LIGHT, Check, Outcome, _plt, _save, fmt_ci, mean_ci
from scenarios.runner import RunSpec, RunStore, run_all

ARMS = (
    ("model-free", ("mf",)),
    ("Pavlovian + model-free", ("pav", "mf")),
    ("all three", ("pav", "mf", "mb")),
)
COLOURS = ("#636363", LIGHT, DARK)


@dataclass(frozen=True)
class RobustnessConfig:
    """The sweeps and the transfer study."""

    episodes: int = 200
    """Episodes per run, learning from scratch in the physics world."""
    seeds: int = 5
    max_steps: int = 60
    pose_position: tuple[float, ...] = (0.1, 0.25, 0.5)
    """Levels (m) of pose-sensing noise; level 0 (no noise) is shared by all sources."""
    wheel_speed: tuple[float, ...] = (0.1, 0.3, 0.6)
    slip: tuple[float, ...] = (0.2, 0.4, 0.6)
    """Levels of slip: longitudinal U[0, s] and lateral N(0, s/2)."""
    latency: tuple[int, ...] = (2, 4, 8)
    """Control periods (1/10 s) of actuation latency."""
    predator_speed: tuple[float, ...] = (0.2, 0.4, 0.6)
    sim_dt: float = 1.0 / 60.0
    ctrl_dt: float = 0.1
    transfer_starts: int = 100
    transfer_population: int = 20
    transfer_generations: int = 12
    transfer_episodes: int = 6
    transfer_steps: int = 40

    def __post_init__(self) -> None:
        check_range(self, "episodes", 1, MAX_EPISODES)
        check_range(self, "sim_dt", 0.0, 1.0, low_open=True)
        check_range(self, "ctrl_dt", 0.0, 10.0, low_open=True)
        check_range(self, "seeds", 1, MAX_SEEDS)
        check_range(self, "max_steps", 1, MAX_STEPS)
        for name in ("transfer_starts", "transfer_population", "transfer_episodes"):
            check_range(self, name, 1, 100_000)
        check_range(self, "transfer_population", 3, 100_000)  # more than its GA's 2 elites
        check_range(self, "transfer_generations", 1, 100_000)
        check_range(self, "transfer_steps", 1, 100_000)
        if not self.sources:
            raise ConfigError(
                "RobustnessConfig: every noise source has an empty list of levels; give at least "
                "one level to one of pose_position, wheel_speed, slip, latency, predator_speed"
            )
        # every noise level and the time steps are checked now, not when their runs start
        for source, levels in self.sources.items():
            if len(set(levels)) != len(levels):
                raise ConfigError(f"RobustnessConfig.{source} lists a level twice: {list(levels)}")
            if 0 in levels:
                raise ConfigError(
                    f"RobustnessConfig.{source}: level 0 (no noise) is always run; list only "
                    f"the other levels, got {list(levels)}"
                )
            for level in levels:
                try:
                    physics_config(self, noise_of(source, level))
                except ConfigError as exc:
                    raise ConfigError(f"RobustnessConfig.{source} level {level!r}: {exc}") from None

    @property
    def sources(self) -> dict[str, tuple[float, ...]]:
        """The varied noise sources and their levels (a source with no levels is not varied)."""
        every = {
            "pose_position": self.pose_position,
            "wheel_speed": self.wheel_speed,
            "slip": self.slip,
            "latency": tuple(float(v) for v in self.latency),
            "predator_speed": self.predator_speed,
        }
        return {name: levels for name, levels in every.items() if levels}

    def scaled(self, quick: bool) -> RobustnessConfig:
        """This study at the quick smoke scale (``quick``), or unchanged."""
        if not quick:
            return self
        return dataclasses.replace(
            self, episodes=min(self.episodes, 60), seeds=min(self.seeds, 2), pose_position=self.pose_position[-1:],
            wheel_speed=self.wheel_speed[-1:], slip=self.slip[-1:], latency=self.latency[-1:],
            predator_speed=self.predator_speed[-1:], transfer_starts=min(self.transfer_starts, 30),
            transfer_population=min(self.transfer_population, 8), transfer_generations=min(self.transfer_generations, 3),
            transfer_episodes=min(self.transfer_episodes, 3), transfer_steps=min(self.transfer_steps, 30),
        )  # fmt: skip


def noise_of(source: str, level: float) -> NoiseConfig:
    """The noise config of one source at one level (0: none)."""
    if level == 0:
        return NoiseConfig()
    if source == "slip":
        return NoiseConfig(slip_longitudinal=level, slip_lateral=level / 2)
    if source == "latency":
        return NoiseConfig(latency=round(level))
    kwargs: dict[str, Any] = {source: level}
    return NoiseConfig(**kwargs)


def physics_config(cfg: RobustnessConfig, noise: NoiseConfig) -> PhysicsConfig:
    """The study's physics world (its time steps) with ``noise``."""
    return PhysicsConfig(sim_dt=cfg.sim_dt, ctrl_dt=cfg.ctrl_dt, noise=noise)


def specs(cfg: RobustnessConfig) -> dict[tuple[str, float, str], list[RunSpec]]:
    """Every run of the sweeps, by (source, level, arm)."""
    world = WorldConfig(max_steps=cfg.max_steps)
    out: dict[tuple[str, float, str], list[RunSpec]] = {}
    for source, levels in cfg.sources.items():
        for level in (0.0, *levels):
            ph = physics_config(cfg, noise_of(source, level))
            for arm, systems in ARMS:
                out[(source, level, arm)] = [
                    RunSpec(
                        BrainConfig(systems=systems),
                        world,
                        cfg.episodes,
                        seed,
                        physics=ph,
                        label=f"robustness/{source}={level:g}/{arm}/{seed}",
                    )
                    for seed in range(cfg.seeds)
                ]
    return out


# -- transfer ---------------------------------------------------------------------------------------
def play(controller: Controller, world: HexWorld | PhysicsWorld, starts: np.ndarray) -> float:
    """Mean fear per step over one episode from each start (the controller does not learn)."""
    fears = []
    for s in starts:
        p = world.reset(start=(int(s[0]), int(s[1])))
        total, n = 0.0, 0
        while not p.done:
            p = world.step(controller.act(p))
            total += p.reward
            n += 1
        fears.append(total / n)
    return float(np.mean(fears))


def transfer(cfg: RobustnessConfig, out: Path, progress: bool = True) -> dict[str, Any]:
    """Hex-evolved vs physics-evolved Pavlovian nets, each in both worlds, same held-out starts."""
    from tqdm import tqdm

    from controllers.pavlovian_net import PavlovianNet

    cache = out / "transfer.json"
    if cache.exists():
        data: dict[str, Any] = json.loads(cache.read_text())
        if data.get("config") == to_mapping(cfg):
            return data
    world = WorldConfig(max_steps=cfg.transfer_steps)
    ph = physics_config(cfg, NoiseConfig())
    phys_world = PhysicsWorld(world, ph, np.random.default_rng(np.random.SeedSequence([0, 4242])))
    clear = phys_world.clear
    # held-out starts valid in both worlds (room for the robots), disjoint from the GA's streams
    pool = HexWorld(world, np.random.default_rng(np.random.SeedSequence([0, 1001]))).draw_starts(
        cfg.transfer_starts * 4
    )
    starts = np.array([s for s in pool if clear[s[0]] and clear[s[1]]][: cfg.transfer_starts])
    train_pool = HexWorld(
        world, np.random.default_rng(np.random.SeedSequence([0, 2002]))
    ).draw_starts(cfg.transfer_episodes * 4)
    train_starts = np.array(
        [s for s in train_pool if clear[s[0]] and clear[s[1]]][: cfg.transfer_episodes]
    )
    # the GA of the paper, at a reduced scale, with the fitness played in the physics world
    ga = EvolutionConfig(
        population=cfg.transfer_population, generations=cfg.transfer_generations, elites=2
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
        "config": to_mapping(cfg),
        "rows": rows,
        "starts": len(starts),
        "episode_steps": cfg.transfer_steps,
        "physics_ga": {
            "population": ga.population,
            "generations": ga.generations,
            "episodes": len(train_starts),
            "steps": cfg.transfer_steps,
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


# -- analysis ---------------------------------------------------------------------------------------
def analyse(
    cfg: RobustnessConfig,
    store: RunStore,
    all_specs: dict[tuple[str, float, str], list[RunSpec]],
    out: Path,
) -> Outcome:
    """The sweeps' figure and verdict: does the planner's early gain survive each source?"""
    plt = _plt()
    o = Outcome("robustness", "Robustness of the early-learning advantage under noise (physics world)",
                "Not in the paper. Question: does the early advantage of the Pavlovian and model-based systems "
                "(Table I) survive continuous dynamics and noise, and where does it break?")  # fmt: skip
    sources = list(cfg.sources)
    fig, axes = plt.subplots(1, len(sources), figsize=(3.0 * len(sources), 3.0), sharey=True)
    rows = []
    episode_rows: list[list[Any]] = []
    for ax, source in zip(np.atleast_1d(axes), sources, strict=True):
        levels = (0.0, *cfg.sources[source])
        per_arm = {}
        for arm, _ in ARMS:
            vals = []
            for level in levels:
                res = [store.load(s) for s in all_specs[(source, level, arm)]]
                fear = np.array([np.mean(r["reward_sum"] / np.maximum(r["steps"], 1)) for r in res])
                vals.append(fear)
                for seed, r in enumerate(res):
                    for e in range(len(r["steps"])):
                        episode_rows.append([source, level, arm, seed, e, int(r["steps"][e]),
                                             repr(float(r["reward_sum"][e] / max(int(r["steps"][e]), 1))),
                                             Termination(int(r["reason"][e])).label, int(r["contacts"][e])])  # fmt: skip
                    esc = np.isin(
                        r["reason"], (Termination.ESCAPED_DISTANCE, Termination.ESCAPED_HIDDEN)
                    )
                    rows.append({
                        "source": source, "level": level, "arm": arm, "seed": seed,
                        "mean_fear": float(np.mean(r["reward_sum"] / np.maximum(r["steps"], 1))),
                        "escaped_distance": float(np.mean(r["reason"] == Termination.ESCAPED_DISTANCE)),
                        "escaped_hidden": float(np.mean(r["reason"] == Termination.ESCAPED_HIDDEN)),
                        "timeout": float(np.mean(r["reason"] == Termination.TIMEOUT)),
                        "time_to_escape": float(r["steps"][esc].mean()) if esc.any() else math.nan,
                        "obstacle_contacts": float(np.mean(r["contacts"])),
                    })  # fmt: skip
            per_arm[arm] = np.stack(vals, axis=1)  # (seeds, levels)
        for (arm, _), colour in zip(ARMS, COLOURS, strict=True):
            m = per_arm[arm].mean(axis=0)
            ax.plot(levels, m, "o-", color=colour, label=arm, lw=1.2, ms=3)
            if cfg.seeds > 1:
                half = 1.96 * per_arm[arm].std(axis=0, ddof=1) / math.sqrt(cfg.seeds)
                ax.fill_between(levels, m - half, m + half, color=colour, alpha=0.15, lw=0)
        ax.set_title(source.replace("_", " "))
        ax.set_xlabel("level")
        base = per_arm["model-free"]
        for arm in ("Pavlovian + model-free", "all three"):
            diffs = [mean_ci(per_arm[arm][:, j] - base[:, j]) for j in range(len(levels))]
            holds_at = [lv for lv, d in zip(levels, diffs, strict=True) if d[1] > 0]
            broken = [lv for lv, d in zip(levels, diffs, strict=True) if not d[1] > 0]
            o.checks.append(Check(
                f"{source}: {arm} keeps an early advantage over model-free alone at every level",
                not broken,
                "; ".join(f"level {lv:g}: {fmt_ci(*d)}" for lv, d in zip(levels, diffs, strict=True))
                + " -> significant (CI above 0) at "
                + (", ".join(f"{lv:g}" for lv in holds_at) if holds_at else "no level")
                + (f"; not at {', '.join(f'{lv:g}' for lv in broken)}" if broken else ""),
            ))  # fmt: skip
    np.atleast_1d(axes)[0].set_ylabel(f"mean fear per step, first {cfg.episodes} episodes")
    np.atleast_1d(axes)[0].legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    o.figure = _save(fig, out / "robustness.png")
    from scenarios.paper import write_table_csv

    write_table_csv(out / "robustness.csv", rows)
    import csv

    with atomic_path(out / "robustness_episodes.csv") as tmp, tmp.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(
            [
                "source",
                "level",
                "arm",
                "seed",
                "episode",
                "steps",
                "mean_fear",
                "reason",
                "obstacle_contacts",
            ]
        )
        w.writerows(episode_rows)
    o.csv = "robustness.csv"
    return o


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


def run_robustness(out: Path, quick: bool = False, backend: str = "local", address: str | None = None,
                   workers: int | None = None, progress: bool = True, config: Path | None = None) -> list[Outcome]:  # fmt: skip
    """Run the study into ``out`` (resumable, locked) and return its outcomes."""
    base = from_mapping(RobustnessConfig, load_toml(config)) if config else RobustnessConfig()
    cfg = base.scaled(quick)
    with folder_lock(out):
        store = RunStore(out)
        all_specs = specs(cfg)
        report = run_all(
            [s for v in all_specs.values() for s in v], store, backend, workers, address, progress
        )
        if report.failed:
            raise RuntimeError(f"{len(report.failed)} robustness runs failed; rerun to retry them")
        outcomes = [
            analyse(cfg, store, all_specs, out),
            transfer_outcome(transfer(cfg, out, progress)),
        ]
    summary = {
        o.name: {
            "holds": o.holds,
            "checks": [c.__dict__ for c in o.checks],
            "table": o.table,
            "figure": o.figure,
        }
        for o in outcomes
    }
    write_text_atomic(out / "verdicts.json", json.dumps(summary, indent=1, default=float))
    return outcomes
