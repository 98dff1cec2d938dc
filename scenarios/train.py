"""Learning runs: one config + one seed -> a tidy table (one row per episode) and learned tables."""

from __future__ import annotations

import csv
import dataclasses
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from controllers.agent import Agent, BrainConfig, agent_rngs, save_tables
from controllers.arbitration import System
from controllers.base import Transition
from robotsim.config import (
    MAX_EPISODES,
    MAX_SEED,
    ConfigError,
    check_nested,
    check_range,
    from_mapping,
    load_toml,
    to_mapping,
)
from robotsim.files import atomic_path, write_text_atomic
from robotsim.hexworld import HexWorld, WorldConfig
from robotsim.percept import Termination
from robotsim.physics import PhysicsConfig, PhysicsWorld
from robotsim.progress import bar as tqdm
from scenarios.engine import EpisodeTable, StepTable, run_hex

CSV_FIELDS = (
    "seed",
    "episode",
    "steps",
    "mean_fear",
    "reason",
    "share_pav",
    "share_mf",
    "share_mb",
)


@dataclass(frozen=True)
class TrainConfig:
    """One learning run: a world, a brain, how long, which seed."""

    world: WorldConfig = field(default_factory=WorldConfig)
    brain: BrainConfig = field(default_factory=BrainConfig)
    episodes: int = 1000
    """Episodes to learn for."""
    seed: int = 0
    """Seed of everything random in the run (world starts, each learner)."""
    backend: Literal["hex", "physics"] = "hex"
    """Which world: the paper's hex grid or the pymunk robots."""
    engine: Literal["fused", "python"] = "fused"
    """``fused``: the world and the brain in one numba loop (hex: ~100x faster; robots:
    ~2x, per episode) or ``python``: the world and Agent objects. Both give identical
    numbers (tested); the robots fall back to the objects where Chipmunk cannot be
    called directly."""
    physics: PhysicsConfig = field(default_factory=PhysicsConfig)
    """The robots, time steps and noise of the physics world."""

    def __post_init__(self) -> None:
        check_nested(self)
        check_range(self, "episodes", 1, MAX_EPISODES)
        check_range(self, "seed", 0, MAX_SEED)
        if self.world.max_steps <= 0:
            raise ConfigError("TrainConfig.world.max_steps must be > 0 for learning runs")

    @classmethod
    def from_toml(cls, path: str | Path) -> TrainConfig:
        p = Path(path)
        return from_mapping(cls, load_toml(p), where=p.name)


@dataclass
class RunResult:
    """What a run returns: the per-episode table, the step log (if asked) and the agent."""

    config: TrainConfig
    episodes: EpisodeTable
    steps: StepTable | None
    agent: Agent

    def rows(self) -> list[dict[str, Any]]:
        """The tidy table: one row per episode."""
        e = self.episodes
        shares = e.system_steps / np.maximum(e.steps, 1)[:, None]
        return [
            {
                "seed": self.config.seed,
                "episode": i,
                "steps": int(e.steps[i]),
                "mean_fear": float(e.mean_fear[i]),
                "reason": Termination(int(e.reason[i])).label,
                "share_pav": float(shares[i, System.PAVLOVIAN]),
                "share_mf": float(shares[i, System.MODEL_FREE]),
                "share_mb": float(shares[i, System.MODEL_BASED]),
            }
            for i in range(len(e.steps))
        ]


def make_agent(cfg: TrainConfig) -> tuple[Agent, np.random.Generator]:
    """A fresh agent and world generator, split from the run's seed."""
    world_ss, agent_ss = np.random.SeedSequence(cfg.seed).spawn(2)
    return Agent(cfg.brain, agent_rngs(agent_ss), record=False), np.random.default_rng(world_ss)


def _python_world(
    agent: Agent, world: HexWorld | PhysicsWorld, episodes: int, log_steps: bool
) -> tuple[EpisodeTable, StepTable | None]:
    """Play episodes with the objects: ``world.step`` and ``agent.act``/``observe``."""
    if log_steps:
        from controllers.agent import StepLog

        agent.log = StepLog()
    steps = np.zeros(episodes, np.int64)
    total = np.zeros(episodes)
    reason = np.zeros(episodes, np.int64)
    sys_steps = np.zeros((episodes, 3), np.int64)
    contacts = np.zeros(episodes, np.int64)
    for e in range(episodes):
        p = world.reset()
        agent.episode_start()
        while not p.done:
            a = agent.act(p)
            nxt = world.step(a)
            agent.observe(Transition(p, a, nxt))
            steps[e] += 1
            total[e] += nxt.reward
            sys_steps[e, agent.last_system] += 1
            p = nxt
        reason[e] = int(p.reason)
        contacts[e] = getattr(world, "contacts", 0)
    log = None
    if log_steps and agent.log is not None:
        arr = agent.log.as_arrays()
        log = StepTable(**{f.name: arr[f.name] for f in dataclasses.fields(StepTable)})
        agent.log = None
    return EpisodeTable(steps, total, reason, sys_steps, contacts), log


def train(
    cfg: TrainConfig,
    *,
    log_steps: bool = False,
    progress: bool | str = False,
    chunk: int = 250,
    on_chunk: Callable[[int], None] | None = None,
) -> RunResult:
    """Run ``cfg`` and return its tables; the same config and seed give the same numbers."""
    if cfg.backend == "hex" and cfg.physics != PhysicsConfig():
        raise ConfigError(
            "TrainConfig.physics is set but the backend is 'hex', where it has no effect; "
            "set backend = \"physics\" (or --world physics) or remove the [physics] table"
        )
    agent, rng = make_agent(cfg)
    parts: list[tuple[EpisodeTable, StepTable | None]] = []
    desc = progress if isinstance(progress, str) else "train"
    bar = tqdm(total=cfg.episodes, desc=desc, unit="ep", disable=not progress, leave=False)
    from robotsim import hexkernel as K
    from scenarios.engine import pavlovian_table
    from scenarios.physics_engine import run_physics
    from scenarios.physics_engine import supported as physics_fused

    fused = cfg.backend == "hex" and cfg.engine == "fused"
    if fused:
        kernel = K.make_kernel(cfg.world)
        table = pavlovian_table(agent, cfg.world)
    world: HexWorld | PhysicsWorld = (
        PhysicsWorld(cfg.world, cfg.physics, rng)
        if cfg.backend == "physics"
        else HexWorld(cfg.world, rng)
    )
    done = 0
    while done < cfg.episodes:
        n = min(chunk, cfg.episodes - done)
        if fused:
            part = run_hex(agent, cfg.world, rng, n, log_steps, kernel=kernel, pav_table=table)
        elif cfg.engine == "fused" and isinstance(world, PhysicsWorld) and physics_fused(world):
            part = run_physics(agent, world, n, log_steps)
        else:
            part = _python_world(agent, world, n, log_steps)
        parts.append(part)
        done += n
        bar.update(n)
        if len(parts[-1][0].steps):
            bar.set_postfix(fear=f"{float(part[0].mean_fear.mean()):.2f}")
        if on_chunk is not None:
            on_chunk(done)
    bar.close()
    episodes = EpisodeTable(
        *(
            np.concatenate([getattr(p[0], f.name) for p in parts])
            for f in dataclasses.fields(EpisodeTable)
        )
    )
    steps = None
    if log_steps:
        steps = StepTable(
            *(
                np.concatenate([getattr(p[1], f.name) for p in parts])
                for f in dataclasses.fields(StepTable)
            )
        )
    return RunResult(cfg, episodes, steps, agent)


def write_csv(
    rows: Sequence[Mapping[str, Any]], path: Path, fields: tuple[str, ...] = CSV_FIELDS
) -> None:
    """Write rows atomically (temp file + rename); floats as shortest round-trip reprs."""
    with atomic_path(path) as tmp, tmp.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(fields)
        for row in rows:
            w.writerow([repr(v) if isinstance(v, float) else v for v in (row[f] for f in fields)])


def write_toml(data: Mapping[str, Any], path: Path) -> None:
    """A minimal TOML writer for configs (tables, scalars, lists of scalars)."""

    def scalar(v: Any) -> str:
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
        if isinstance(v, list | tuple):
            return "[" + ", ".join(scalar(x) for x in v) + "]"
        return repr(v)

    lines: list[str] = []

    def emit(table: Mapping[str, Any], prefix: str) -> None:
        plain = {k: v for k, v in table.items() if not isinstance(v, Mapping)}
        nested = {k: v for k, v in table.items() if isinstance(v, Mapping)}
        if prefix and plain:
            lines.append(f"[{prefix}]")
        for k, v in plain.items():
            lines.append(f"{k} = {scalar(v)}")
        if plain:
            lines.append("")
        for k, v in nested.items():
            emit(v, f"{prefix}.{k}" if prefix else k)

    emit(data, "")
    write_text_atomic(path, "\n".join(lines))


def train_to_folder(cfg: TrainConfig, out: Path, progress: bool = True) -> RunResult:
    """Run and write ``episodes.csv``, ``tables.npz`` and ``config.toml`` into ``out``."""
    result = train(cfg, progress=progress)  # ``out`` appears only when there is something to write
    written: list[Path] = []
    try:
        for name, write in (
            ("episodes.csv", lambda p: write_csv(result.rows(), p)),
            ("tables.npz", lambda p: save_tables(result.agent, p)),
            ("config.toml", lambda p: write_toml(to_mapping(cfg), p)),
        ):
            write(out / name)
            written.append(out / name)
    except BaseException:  # all three or none: a full disk leaves no half-written result
        for path in written:
            path.unlink(missing_ok=True)
        raise
    return result
