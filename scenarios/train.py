"""Learning runs: one config + one seed -> a tidy table (one row per episode) and learned tables."""

from __future__ import annotations

import csv
import dataclasses
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from controllers.agent import Agent, BrainConfig, save_tables
from controllers.arbitration import System
from robotsim.config import (
    MAX_EPISODES,
    MAX_SEED,
    ConfigError,
    FileName,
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
from scenarios.analysis.tables import CSV_FIELDS
from scenarios.engines.multi import PredatorConfig, PreyView
from scenarios.engines.play import HexTables, fresh_brain, play, split_seed
from scenarios.engines.tables import EpisodeTable, StepTable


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
    predator: PredatorConfig = field(default_factory=PredatorConfig)
    """Who the prey learns against: the paper's scripted chase by default, or predators
    played by a policy (the brain, a random one, a PPO model; 1..4 on the grid)."""

    def __post_init__(self) -> None:
        check_nested(self)
        check_range(self, "episodes", 1, MAX_EPISODES)
        check_range(self, "seed", 0, MAX_SEED)
        if self.world.max_steps <= 0:
            raise ConfigError("TrainConfig.world.max_steps must be > 0 for learning runs")
        if self.backend == "hex" and self.physics != PhysicsConfig():
            raise ConfigError(
                "TrainConfig.physics is set but the backend is 'hex', where it has no effect; "
                "set backend = \"physics\" (or --world physics) or remove the [physics] table"
            )

    @classmethod
    def from_toml(cls, path: str | Path) -> TrainConfig:
        p = Path(path)
        return from_mapping(cls, load_toml(p), where=FileName(p.name))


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
                **{k: _cell(col[i]) for k, col in e.draws.items()},
            }
            for i in range(len(e.steps))
        ]

    @property
    def csv_fields(self) -> tuple[str, ...]:
        """The columns of ``episodes.csv``: the tidy ones, then what each episode drew."""
        return (*CSV_FIELDS, *self.episodes.draws)


def _cell(value: Any) -> Any:
    return float(value) if isinstance(value, np.floating) else value


def make_agent(cfg: TrainConfig) -> tuple[Agent, np.random.Generator]:
    """A fresh agent and world generator, split from the run's seed (:func:`~scenarios.engines.play.split_seed`)."""
    return fresh_brain(cfg.brain, cfg.seed)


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
    world: HexWorld | PhysicsWorld | PreyView
    if not cfg.predator.scripted:  # predators played by policies: the objects loop
        world = cfg.predator.prey_view(cfg.backend, cfg.world,
                                       cfg.physics if cfg.backend == "physics" else None, rng,
                                       split_seed(cfg.seed, extra=1)[2])  # fmt: skip
    elif cfg.backend == "physics":
        world = PhysicsWorld(cfg.world, cfg.physics, rng)
    else:
        world = HexWorld(cfg.world, rng)
    tables = HexTables(agent, cfg.world) if isinstance(world, HexWorld) and cfg.engine == "fused" else None
    done = 0
    while done < cfg.episodes:
        n = min(chunk, cfg.episodes - done)
        part = play(agent, world, n, log_steps=log_steps, engine=cfg.engine, tables=tables)
        parts.append(part)
        done += n
        bar.update(n)
        if len(parts[-1][0].steps):
            bar.set_postfix(fear=f"{float(part[0].mean_fear.mean()):.2f}")
        if on_chunk is not None:
            on_chunk(done)
    bar.close()
    episodes = EpisodeTable.concatenate([p[0] for p in parts])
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

    def is_tables(v: Any) -> bool:
        return isinstance(v, list | tuple) and bool(v) and all(isinstance(x, Mapping) for x in v)

    def emit(table: Mapping[str, Any], prefix: str, header: str | None = None) -> None:
        plain = {k: v for k, v in table.items() if not isinstance(v, Mapping) and not is_tables(v)}
        nested = {k: v for k, v in table.items() if isinstance(v, Mapping)}
        arrays = {k: v for k, v in table.items() if is_tables(v)}
        if header is not None:
            lines.append(header)
        elif prefix and plain:
            lines.append(f"[{prefix}]")
        for k, v in plain.items():
            lines.append(f"{k} = {scalar(v)}")
        if plain or header is not None:
            lines.append("")
        for k, v in nested.items():
            emit(v, f"{prefix}.{k}" if prefix else k)
        for k, items in arrays.items():  # an array of tables: [[physics.faults]]
            name = f"{prefix}.{k}" if prefix else k
            for item in items:
                emit(item, name, f"[[{name}]]")

    emit(data, "")
    write_text_atomic(path, "\n".join(lines))


def train_to_folder(cfg: TrainConfig, out: Path, progress: bool = True) -> RunResult:
    """Run and write ``episodes.csv``, ``tables.npz`` and ``config.toml`` into ``out``."""
    result = train(cfg, progress=progress)  # ``out`` appears only when there is something to write
    written: list[Path] = []
    try:
        for name, write in (
            ("episodes.csv", lambda p: write_csv(result.rows(), p, result.csv_fields)),
            ("tables.npz", lambda p: save_tables(result.agent, p)),
            ("config.toml", lambda p: write_toml(to_mapping(cfg, reduce=True), p)),
        ):
            write(out / name)
            written.append(out / name)
    except BaseException:  # all three or none: a full disk leaves no half-written result
        for path in written:
            path.unlink(missing_ok=True)
        raise
    return result
