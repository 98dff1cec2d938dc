"""Robustness studies as data: a TOML file says what to run, this module runs and judges it.

A study compares *arms* (brains: a set of systems, their parameters, optionally a
starting point: tables from ``robotsim train`` or a pretraining phase on the hex grid
or the robots) across *conditions* (the robots' noise: a baseline, each source's
levels one at a time, and/or a grid of two named sources), on one or more maps, with
several seeds. Each run (map, arm, condition, seed) plays ``episodes`` of learning
and then ``eval_episodes`` of evaluation in the physics world. The measured episodes
(the evaluation's, or the learning's when there is none) give four metrics per run:

* ``escape_rate``: the fraction of episodes that end in an escape (out of reach or hidden);
* ``mean_fear``: the reward per decision (fear is negative: 0 is best);
* ``time_to_escape``: simulated seconds from the start to an escape (escapes only);
* ``contacts``: prey-obstacle contacts per episode.

Outputs, all regenerated from the stored runs: ``degradation.png`` (a panel per varied
source and metric, one line per arm with its 95% band), ``grid.png`` (heat maps of
the grid), ``study.json`` / ``study.md`` (the comparisons' verdicts, every number with
its 95% interval, and two sentences of what the data say), ``study_runs.csv`` (one
row per run) and ``study_episodes.csv.gz`` (one tidy row per episode).

The schema is documented in the README ("Robustness studies as data") and in the
annotated example ``scenarios/examples/study.toml``.
"""

from __future__ import annotations

import copy
import csv
import dataclasses
import gzip
import hashlib
import itertools
import json
import math
import textwrap
import tomllib
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from controllers.agent import BrainConfig
from robotsim.config import (
    MAX_EPISODES,
    MAX_SEEDS,
    ConfigError,
    check_range,
    from_mapping,
    load_toml,
    to_mapping,
)
from robotsim.files import atomic_path, folder_lock, write_text_atomic
from robotsim.hexworld import WorldConfig
from robotsim.percept import Termination
from robotsim.physics import NoiseConfig, PhysicsConfig
from scenarios.paper import Check, Outcome, _plt, _save, fmt_ci, mean_ci, t95
from scenarios.runner import RunSpec, RunStore, ray_session, run_all, tables_of

#: Where the shipped studies live (``robotsim robustness --config NAME`` finds them by name).
STUDIES = Path(__file__).with_name("studies")
DEFAULT_STUDY = STUDIES / "early_advantage.toml"


@dataclass(frozen=True)
class Source:
    """A noise source a study can vary: its unit (the axes say it) and what a level does."""

    unit: str
    meaning: str
    note: str = ""
    """Said above the source's panels."""


#: The noise sources, in plotting order.
SOURCES: dict[str, Source] = {
    "pose_position": Source("m", "std of the sensed x and y"),
    "pose_heading": Source(
        "rad", "std of the sensed heading", "a null control: the brain perceives positions only"
    ),
    "wheel_speed": Source("fraction", "std of multiplicative wheel-speed noise"),
    "slip": Source("fraction", "slip: forward speed lost U[0, s], sideways N(0, s/2)"),
    "slip_longitudinal": Source("fraction", "forward speed lost to slip, U[0, s]"),
    "slip_lateral": Source("fraction", "sideways slip, N(0, s) x forward speed"),
    "latency": Source("control periods", "actuation latency"),
    "predator_speed": Source("x predator speed", "predator top speed x (1 + U[-s, s]) per episode"),
}


@dataclass(frozen=True)
class Metric:
    """A per-run number the study reports: its label, unit and which way is better."""

    label: str
    unit: str
    higher_is_better: bool
    bounds: tuple[float, float]
    """The values it can take (a 95% band is drawn clipped to them)."""


METRICS: dict[str, Metric] = {
    "escape_rate": Metric("escape rate", "fraction of episodes", True, (0.0, 1.0)),
    "mean_fear": Metric(
        "mean fear per step", "reward per decision, 0 best", True, (-math.inf, 0.0)
    ),
    "time_to_escape": Metric("time to escape", "simulated s", False, (0.0, math.inf)),
    "contacts": Metric("obstacle contacts", "per episode", False, (0.0, math.inf)),
}
MetricName = Literal["escape_rate", "mean_fear", "time_to_escape", "contacts"]


# -- the schema --------------------------------------------------------------------------------
@dataclass(frozen=True)
class NoiseLevels:
    """Levels of each source to run (0, no noise, is always run as the baseline)."""

    pose_position: tuple[float, ...] = ()
    """m: std of the sensed x and y."""
    pose_heading: tuple[float, ...] = ()
    """rad: std of the sensed heading."""
    wheel_speed: tuple[float, ...] = ()
    """Fraction: std of multiplicative wheel-speed noise."""
    slip: tuple[float, ...] = ()
    """Fraction s: forward speed lost U[0, s] and sideways slip N(0, s/2), together."""
    slip_longitudinal: tuple[float, ...] = ()
    """Fraction: forward speed lost to slip alone, U[0, s]."""
    slip_lateral: tuple[float, ...] = ()
    """Fraction: sideways slip alone, N(0, s) x forward speed."""
    latency: tuple[int, ...] = ()
    """Control periods of actuation latency (integers)."""
    predator_speed: tuple[float, ...] = ()
    """x predator speed: its top speed x (1 + U[-s, s]), drawn per episode (< 0.99)."""

    def __post_init__(self) -> None:
        for name in SOURCES:
            levels = getattr(self, name)
            if len(set(levels)) != len(levels):
                raise ConfigError(f"NoiseLevels.{name} lists a level twice: {list(levels)}")
            for level in levels:
                if level <= 0:
                    raise ConfigError(
                        f"NoiseLevels.{name}: levels must be > 0 (level 0, no noise, is always "
                        f"run as the baseline), got {level!r}"
                    )
                try:
                    noise_with(NoiseConfig(), {name: float(level)})
                except ConfigError as exc:
                    raise ConfigError(f"NoiseLevels.{name} level {level!r}: {exc}") from None

    def of(self, source: str) -> tuple[float, ...]:
        """The source's levels, sorted, as floats."""
        return tuple(sorted(float(v) for v in getattr(self, source)))

    @property
    def varied(self) -> list[str]:
        """The sources with at least one level, in :data:`SOURCES` order."""
        return [name for name in SOURCES if getattr(self, name)]


@dataclass(frozen=True)
class NoiseStudy:
    """Which noise conditions the study runs."""

    base: NoiseConfig = field(default_factory=NoiseConfig)
    """Noise under every condition, the baseline included (a varied source replaces
    its own fields)."""
    levels: NoiseLevels = NoiseLevels()
    one_at_a_time: bool = True
    """Run each source with levels at each of its levels, the others at ``base``."""
    grid: tuple[str, ...] | None = None
    """Two sources whose levels are crossed (every pair, 0 included): drawn as heat maps."""

    def __post_init__(self) -> None:
        if self.base.range_sensor:
            raise ConfigError(
                "NoiseStudy.base.range_sensor: the range sensor feeds only the Gymnasium env's "
                "vector observation, never the brain; leave it at 0"
            )
        if self.grid is None and not self.one_at_a_time and self.levels.varied:
            raise ConfigError(
                f"NoiseStudy: levels are given for {', '.join(self.levels.varied)} but neither "
                "one_at_a_time nor a grid uses them; set one_at_a_time = true or a grid"
            )
        if self.grid is not None:
            if len(self.grid) != 2 or len(set(self.grid)) != 2:
                raise ConfigError(
                    f"NoiseStudy.grid must name two different sources, got {list(self.grid)}"
                    + (" (an empty grid; leave the key out for none)" if not self.grid else "")
                )
            for name in self.grid:
                if name not in SOURCES:
                    raise ConfigError(
                        f"NoiseStudy.grid: unknown source {name!r} (sources: {', '.join(SOURCES)})"
                    )
            for name in self.grid:
                if not getattr(self.levels, name):
                    raise ConfigError(
                        f"NoiseStudy.grid names {name!r} but levels.{name} is empty: give it levels"
                    )


@dataclass(frozen=True)
class Pretrain:
    """A learning phase before the study's runs, shared by all their conditions."""

    world: Literal["hex", "robots"] = "robots"
    """``hex``: the paper's grid (the fused engine); ``robots``: the study's robots with
    the base noise only."""
    episodes: int = 0
    """0: no pretraining."""

    def __post_init__(self) -> None:
        check_range(self, "episodes", 0, MAX_EPISODES)


@dataclass(frozen=True)
class Arm:
    """One brain the study compares."""

    name: str
    """Required; unique in the study (comparisons and the outputs use it)."""
    systems: tuple[str, ...]
    """Required: any of ``pav``, ``mf``, ``mb``."""
    brain: BrainConfig = field(default_factory=BrainConfig)
    """Brain parameters (actor_critic, planner, arbitrator, pavlovian); not systems."""
    tables: str = ""
    """A ``tables.npz`` from ``robotsim train`` to start from (path relative to the study
    file); its systems must be the arm's."""
    pretrain: Pretrain = Pretrain()

    def __post_init__(self) -> None:
        if not self.name.strip():
            raise ConfigError("Arm.name must not be empty")
        try:
            BrainConfig(systems=self.systems)
        except ConfigError as exc:
            raise ConfigError(f"Arm {self.name!r}.systems: {exc}") from None
        if self.tables and self.pretrain.episodes:
            raise ConfigError(
                f"Arm {self.name!r}: give tables or pretrain, not both (pretraining would "
                "start from scratch, not from the tables)"
            )

    @property
    def config(self) -> BrainConfig:
        """The arm's brain: its parameters with its systems."""
        return dataclasses.replace(self.brain, systems=self.systems)


@dataclass(frozen=True)
class Comparison:
    """A claim to judge: arm ``a`` does better than arm ``b`` on ``metric``."""

    a: str
    """An arm's name."""
    b: str
    """Another arm's name."""
    metric: MetricName = "mean_fear"
    """``escape_rate``, ``mean_fear``, ``time_to_escape`` or ``contacts``."""
    where: Literal["every", "baseline"] = "every"
    """``every``: at every condition; ``baseline``: at the baseline only."""


@dataclass(frozen=True)
class TransferConfig:
    """The Pavlovian-net transfer study (hex-evolved vs robots-evolved nets, both worlds)."""

    starts: int = 100
    """Held-out starts (valid in both worlds) each net is played from."""
    population: int = 20
    """The robots GA's population ..."""
    generations: int = 12
    """... its generations ..."""
    episodes: int = 6
    """... and the episodes of its fitness."""
    steps: int = 40
    """Decisions per episode."""

    def __post_init__(self) -> None:
        for name in ("starts", "episodes", "generations", "steps"):
            check_range(self, name, 1, 100_000)
        check_range(self, "population", 3, 100_000)  # more than its GA's 2 elites


@dataclass(frozen=True)
class StudyConfig:
    """A robustness study (README: "Robustness studies as data")."""

    name: str = "study"
    """Shown in the report and the figures' titles."""
    question: str = ""
    """One sentence: what the study asks (shown in the report)."""
    maps: tuple[str, ...] = ("paper",)
    """Built-in map names or map TOML paths (relative to the study file)."""
    world: WorldConfig = field(default_factory=WorldConfig)
    """The task (every WorldConfig key but map)."""
    robot: PhysicsConfig = field(default_factory=PhysicsConfig)
    """The robots (every PhysicsConfig key but noise)."""
    arms: tuple[Arm, ...] = ()
    noise: NoiseStudy = NoiseStudy()
    episodes: int = 200
    """Episodes of learning per run, in the run's condition."""
    eval_episodes: int = 0
    """Episodes of evaluation after them (0: the metrics come from the learning episodes)."""
    evaluation: Literal["frozen", "learning"] = "frozen"
    """``frozen``: no learning while evaluated (critic, actor, planner memory fixed)."""
    seeds: int = 5
    """Runs per (map, arm, condition), paired across arms by seed (at least 2)."""
    compare: tuple[Comparison, ...] = ()
    transfer: TransferConfig | None = None
    """Also run the Pavlovian-net transfer study (absent: not run)."""

    def __post_init__(self) -> None:
        if not self.name.strip():
            raise ConfigError("StudyConfig.name must not be empty (it names the study in the outputs)")
        check_range(self, "episodes", 0, MAX_EPISODES)
        check_range(self, "eval_episodes", 0, MAX_EPISODES)
        check_range(self, "seeds", 2, MAX_SEEDS)  # a 95% interval needs two
        if self.episodes + self.eval_episodes == 0:
            raise ConfigError(
                "StudyConfig: episodes and eval_episodes are both 0: nothing to measure"
            )
        if not self.arms:
            raise ConfigError("StudyConfig.arms: a study needs at least one arm ([[arms]] tables)")
        names = [a.name for a in self.arms]
        for name in names:
            if names.count(name) > 1:
                raise ConfigError(f"StudyConfig.arms: two arms are named {name!r}")
        for i, c in enumerate(self.compare):
            for side in ("a", "b"):
                if getattr(c, side) not in names:
                    raise ConfigError(
                        f"StudyConfig.compare[{i}].{side}: no arm named {getattr(c, side)!r} "
                        f"(arms: {', '.join(map(repr, names))})"
                    )
            if c.a == c.b:
                raise ConfigError(f"StudyConfig.compare[{i}]: compares arm {c.a!r} with itself")
        if not self.maps:
            raise ConfigError("StudyConfig.maps: name at least one map")
        if len(set(self.maps)) != len(self.maps):
            raise ConfigError(f"StudyConfig.maps lists a map twice: {list(self.maps)}")
        for i, m in enumerate(self.maps):
            try:
                world = dataclasses.replace(self.world, map=m)
                world.arena  # noqa: B018 - loads and checks the map now, not when a run starts
            except (ConfigError, ValueError, OSError) as exc:
                raise ConfigError(f"StudyConfig.maps[{i}]: {exc}") from None
        if self.robot.noise.any:
            raise ConfigError(
                "StudyConfig.robot.noise: put the study's noise in [noise.base] (under every "
                "condition) and [noise.levels] (varied), not in [robot.noise]"
            )

    # -- what it runs --------------------------------------------------------------------------
    @property
    def conditions(self) -> list[Condition]:
        """The noise conditions, the baseline first, each once."""
        out = [Condition(())]
        lv = self.noise.levels
        if self.noise.one_at_a_time:
            out += [Condition(((s, v),)) for s in lv.varied for v in lv.of(s)]
        if self.noise.grid is not None:
            a, b = self.noise.grid
            for va, vb in itertools.product((0.0, *lv.of(a)), (0.0, *lv.of(b))):
                out.append(Condition(tuple((s, v) for s, v in ((a, va), (b, vb)) if v)))
        seen: set[tuple[tuple[str, float], ...]] = set()
        unique = []
        for c in out:
            if c.levels not in seen:
                seen.add(c.levels)
                unique.append(c)
        return unique

    @property
    def n_runs(self) -> int:
        """Runs in the study (pretraining runs not counted)."""
        return len(self.maps) * len(self.arms) * self.seeds * len(self.conditions)

    def world_of(self, map_name: str) -> WorldConfig:
        """The task on one of the study's maps."""
        return dataclasses.replace(self.world, map=map_name)

    def physics_of(self, condition: Condition) -> PhysicsConfig:
        """The robots under one condition's noise (the base noise, the varied sources set)."""
        return dataclasses.replace(
            self.robot, noise=noise_with(self.noise.base, dict(condition.levels))
        )

    def scaled(self, quick: bool) -> StudyConfig:
        """This study at the quick smoke scale (``quick``: 2 seeds, short runs, each source
        at its highest level only), or unchanged."""
        if not quick:
            return self
        lv = self.noise.levels
        levels = dataclasses.replace(lv, **{s: tuple(sorted(getattr(lv, s)))[-1:] for s in SOURCES})
        arms = tuple(
            dataclasses.replace(a, pretrain=dataclasses.replace(a.pretrain, episodes=min(a.pretrain.episodes, 100)))
            for a in self.arms
        )  # fmt: skip
        transfer = self.transfer and TransferConfig(
            starts=min(self.transfer.starts, 30), population=min(self.transfer.population, 8),
            generations=min(self.transfer.generations, 3), episodes=min(self.transfer.episodes, 3),
            steps=min(self.transfer.steps, 30),
        )  # fmt: skip
        return dataclasses.replace(
            self, seeds=2, episodes=min(self.episodes, 60), eval_episodes=min(self.eval_episodes, 10),
            arms=arms, noise=dataclasses.replace(self.noise, levels=levels), transfer=transfer,
        )  # fmt: skip


@dataclass(frozen=True)
class Condition:
    """The varied sources' levels of one condition (``()``: the baseline)."""

    levels: tuple[tuple[str, float], ...]

    @property
    def name(self) -> str:
        """``baseline`` or ``source=level, ...``: how the outputs name the condition."""
        return ", ".join(f"{s}={v:g}" for s, v in self.levels) or "baseline"

    def level(self, source: str) -> float:
        """The level of ``source`` here (0 when the condition does not vary it)."""
        return dict(self.levels).get(source, 0.0)


def noise_with(base: NoiseConfig, levels: dict[str, float]) -> NoiseConfig:
    """``base`` with each named source set to its level."""
    kwargs: dict[str, Any] = {}
    for name, level in levels.items():
        if name == "slip":
            kwargs.update(slip_longitudinal=level, slip_lateral=level / 2)
        elif name == "latency":
            kwargs["latency"] = round(level)
        else:
            kwargs[name] = level
    return dataclasses.replace(base, **kwargs)


def load_study(path: str | Path) -> StudyConfig:
    """Read and check a study file; every error names the file and the key."""
    p = Path(path)
    if not p.exists() and not p.suffix:
        if not (STUDIES / f"{p}.toml").exists():
            shipped = ", ".join(sorted(q.stem for q in STUDIES.glob("*.toml")))
            raise ConfigError(f"study file not found: {p} (shipped studies, by name: {shipped})")
        p = STUDIES / f"{p}.toml"  # a shipped study by name
    data = load_toml(p, "study file")
    where = p.name
    world = data.get("world", {})
    if isinstance(world, dict) and "map" in world:
        raise ConfigError(
            f"{where}: world.map: list the study's maps at the top level: maps = [...]"
        )
    for i, arm in enumerate(data.get("arms", []) if isinstance(data.get("arms"), list) else []):
        if (
            isinstance(arm, dict)
            and isinstance(arm.get("brain"), dict)
            and "systems" in arm["brain"]
        ):
            raise ConfigError(
                f"{where}: arms[{i}].brain.systems: give the arm's systems as arms[{i}].systems"
            )
    base = p.parent

    def relative(value: str) -> str:
        q = Path(value)
        return str(base / q) if not q.is_absolute() and (base / q).exists() else value

    if isinstance(data.get("maps"), list):
        data["maps"] = [
            relative(m) if isinstance(m, str) and m.endswith(".toml") else m for m in data["maps"]
        ]
    for arm in data.get("arms", []) if isinstance(data.get("arms"), list) else []:
        if isinstance(arm, dict) and isinstance(arm.get("tables"), str) and arm["tables"]:
            q = Path(arm["tables"])
            arm["tables"] = str(q if q.is_absolute() else base / q)
    study = from_mapping(StudyConfig, data, where=where)
    for i, arm in enumerate(study.arms):
        if arm.tables:
            try:
                _file_tables(arm)
            except (ConfigError, ValueError, OSError) as exc:
                raise ConfigError(f"{where}: arms[{i}].tables ({arm.name!r}): {exc}") from None
    return study


# -- runs -----------------------------------------------------------------------------------------
@dataclass
class StudyRuns:
    """Every run of a study: the pretraining runs, then the measured runs by key."""

    pretrain: dict[tuple[str, str, int], RunSpec]
    """(map, arm, seed) -> the run whose tables the arm's runs start from."""
    runs: dict[tuple[str, str, str, int], RunSpec]
    """(map, arm, condition name, seed) -> run."""
    files: dict[str, dict[str, np.ndarray]]
    """``initial`` digest -> tables read from an arm's ``tables`` file."""


def _file_tables(arm: Arm) -> tuple[str, dict[str, np.ndarray]]:
    """An arm's tables file, checked against its brain: (content digest, arrays)."""
    from controllers.agent import Agent, agent_rngs, apply_tables
    from controllers.pavlovian import WeightsError
    from robotsim.files import load_npz

    path = Path(arm.tables)
    if not path.is_file():
        raise ConfigError(f"arm {arm.name!r}: tables file {path} does not exist")
    data = load_npz(path, "agent tables file", WeightsError)
    probe = Agent(arm.config, agent_rngs(np.random.SeedSequence(0)), record=False)
    apply_tables(probe, data, path)  # names what is wrong before any run starts
    digest = hashlib.sha256(path.read_bytes()).hexdigest()[:16]
    return f"file:{digest}", data


def study_runs(study: StudyConfig) -> StudyRuns:
    """The runs of ``study`` (reads and checks the arms' tables files)."""
    pretrain: dict[tuple[str, str, int], RunSpec] = {}
    runs: dict[tuple[str, str, str, int], RunSpec] = {}
    files: dict[str, dict[str, np.ndarray]] = {}
    conditions = study.conditions
    for arm in study.arms:
        file_key = ""
        if arm.tables:
            file_key, files[file_key] = _file_tables(arm)
        for map_name in study.maps:
            world = study.world_of(map_name)
            for seed in range(study.seeds):
                initial = file_key
                if arm.pretrain.episodes:
                    spec = RunSpec(
                        arm.config, world, arm.pretrain.episodes, seed,
                        physics=None if arm.pretrain.world == "hex" else study.physics_of(Condition(())),
                        keep_tables=True, label=f"{study.name}/pretrain/{map_name}/{arm.name}/{seed}",
                    )  # fmt: skip
                    pretrain[(map_name, arm.name, seed)] = spec
                    initial = spec.key
                for c in conditions:
                    runs[(map_name, arm.name, c.name, seed)] = RunSpec(
                        arm.config, world, study.episodes, seed, physics=study.physics_of(c),
                        eval_episodes=study.eval_episodes, evaluation=study.evaluation,
                        initial=initial, label=f"{study.name}/{map_name}/{arm.name}/{c.name}/{seed}",
                    )  # fmt: skip
    return StudyRuns(pretrain, runs, files)


def run_study(
    study: StudyConfig,
    out: Path,
    backend: str = "local",
    workers: int | None = None,
    address: str | None = None,
    progress: bool = True,
) -> list[Outcome]:
    """Run ``study`` into ``out`` (locked, resumable: finished runs are kept) and judge it."""
    from scenarios.robustness import transfer, transfer_outcome

    plan = study_runs(study)  # reads and checks the arms' tables files, before any folder
    with folder_lock(out), ray_session(backend, address, workers):
        store = RunStore(out)
        write_text_atomic(out / "study_config.json", json.dumps(to_mapping(study), indent=1))
        if plan.pretrain:
            stage = run_all(list(plan.pretrain.values()), store, backend, workers, address,
                            progress, desc="pretraining")  # fmt: skip
            if stage.failed:
                raise RuntimeError(f"{len(stage.failed)} pretraining runs failed; rerun to retry them")
        cache: dict[str, dict[str, np.ndarray]] = dict(plan.files)
        by_key = {s.key: s for s in plan.pretrain.values()}

        def initial_of(spec: RunSpec) -> dict[str, np.ndarray]:
            if spec.initial not in cache:
                cache[spec.initial] = tables_of(store.load(by_key[spec.initial]))
            return cache[spec.initial]

        report = run_all(list(plan.runs.values()), store, backend, workers, address, progress,
                         initial_of=initial_of)  # fmt: skip
        if report.failed:
            raise RuntimeError(f"{len(report.failed)} study runs failed; rerun to retry them")
        outcomes = [analyse(study, store, plan, out)]
        if study.transfer is not None:
            outcomes.append(transfer_outcome(transfer(study.transfer, study.robot, out, progress)))
    write_summary(study, outcomes, out)
    return outcomes


# -- analysis -------------------------------------------------------------------------------------
def measured(study: StudyConfig) -> slice:
    """The episodes of a run the metrics come from: the evaluation's, else all."""
    return slice(study.episodes, None) if study.eval_episodes else slice(0, None)


ESCAPES = (Termination.ESCAPED_DISTANCE, Termination.ESCAPED_HIDDEN)


def run_metrics(res: dict[str, np.ndarray], part: slice, decision_dt: float) -> dict[str, float]:
    """The four metrics of one run over its episodes ``part``."""
    steps, reason = res["steps"][part], res["reason"][part]
    esc = np.isin(reason, ESCAPES)
    return {
        "escape_rate": float(esc.mean()),
        "mean_fear": float(np.mean(res["reward_sum"][part] / np.maximum(steps, 1))),
        "time_to_escape": float(steps[esc].mean() * decision_dt) if esc.any() else math.nan,
        "contacts": float(np.mean(res["contacts"][part])),
    }


def _band(values: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean and 95% t band over axis 0, NaN-aware (time to escape is NaN without escapes)."""
    m = np.full(values.shape[1:], math.nan)
    lo, hi = m.copy(), m.copy()
    for j in np.ndindex(values.shape[1:]):
        v = values[(slice(None), *j)]
        v = v[np.isfinite(v)]
        if len(v):
            m[j] = v.mean()
        if len(v) > 1:
            half = t95(len(v)) * v.std(ddof=1) / math.sqrt(len(v))
            lo[j], hi[j] = m[j] - half, m[j] + half
    return m, lo, hi


#: Sources whose levels are counts (written and ticked as integers).
INTEGER_SOURCES = frozenset({"latency"})


def level_text(source: str, level: float) -> str:
    """A level as the CSVs write it (integers for counts)."""
    return str(round(level)) if source in INTEGER_SOURCES else repr(float(level))


def axis_label(source: str) -> str:
    """A source's name with its unit, for an axis."""
    return f"{source.replace('_', ' ')} ({SOURCES[source].unit})"


def analyse(study: StudyConfig, store: RunStore, plan: StudyRuns, out: Path) -> Outcome:
    """The figures, the tidy CSVs and the comparisons' verdicts, from the stored runs."""
    o = Outcome("study", f"{study.name}: robustness study ({study.n_runs} runs)", study.question)
    conditions = study.conditions
    decision_dt = study.robot.decision_dt
    part = measured(study)
    # metrics[map][arm][condition] -> (seeds,) per metric
    values: dict[str, dict[str, dict[str, dict[str, np.ndarray]]]] = {}
    varied = sorted({s for c in conditions for s, _ in c.levels}, key=list(SOURCES).index)
    run_rows: list[list[Any]] = []
    with atomic_path(out / "study_episodes.csv.gz") as tmp:
        with gzip.open(tmp, "wt", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["study", "map", "arm", "condition", *varied, "seed", "phase", "episode",
                        "decisions", "mean_fear", "termination", "escaped", "time_to_escape_s",
                        "contacts", "share_pavlovian", "share_model_free", "share_model_based"])  # fmt: skip
            for map_name in study.maps:
                for arm in study.arms:
                    for c in conditions:
                        per = {m: np.zeros(study.seeds) for m in METRICS}
                        for seed in range(study.seeds):
                            res = store.load(plan.runs[(map_name, arm.name, c.name, seed)])
                            met = run_metrics(res, part, decision_dt)
                            for m, v in met.items():
                                per[m][seed] = v
                            levels = [level_text(s, c.level(s)) for s in varied]
                            run_rows.append([study.name, map_name, arm.name, c.name, *levels, seed,
                                             *(met[m] for m in METRICS)])  # fmt: skip
                            for row in _episode_rows(res, study, decision_dt):
                                w.writerow(
                                    [study.name, map_name, arm.name, c.name, *levels, seed, *row]
                                )
                        values.setdefault(map_name, {}).setdefault(arm.name, {})[c.name] = per
    with atomic_path(out / "study_runs.csv") as tmp, tmp.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["study", "map", "arm", "condition", *varied, "seed",
                    *(f"{m}_s" if m == "time_to_escape" else m for m in METRICS)])  # fmt: skip
        w.writerows(run_rows)
    o.csv = "study_runs.csv"
    figures = []
    for map_name in study.maps:
        suffix = "" if len(study.maps) == 1 else f"-{Path(map_name).stem}"
        if study.noise.one_at_a_time and study.noise.levels.varied:
            figures.append(
                _degradation_figure(
                    study, values[map_name], out / f"degradation{suffix}.png", map_name
                )
            )
        if study.noise.grid is not None:
            figures.append(
                _grid_figure(study, values[map_name], out / f"grid{suffix}.png", map_name)
            )
    o.figure = figures[0] if figures else ""
    o.notes = [f"figure: {f}" for f in figures[1:]]
    for i, comp in enumerate(study.compare):
        for map_name in study.maps:
            check, key = _judge(study, comp, values[map_name], map_name, i)
            o.checks.append(check)
            o.keys.append(key)
    o.table = [
        {"map": m, "arm": a, "condition": c.name,
         **{k: band_numbers(values[m][a][c.name][k], METRICS[k].bounds) for k in METRICS}}
        for m in study.maps for a in (x.name for x in study.arms) for c in conditions
    ]  # fmt: skip
    o.mechanism_notes = summary_sentences(study, values, o.keys)
    return o


def band_numbers(v: np.ndarray, bounds: tuple[float, float]) -> dict[str, float | int | None]:
    """Mean and 95% interval (clipped to the metric's range) over the seeds with a value
    (``None`` where there are too few: an interval needs two)."""
    v = v[np.isfinite(v)]
    if not len(v):
        return {"mean": None, "low": None, "high": None, "seeds": 0}
    m, lo, hi = mean_ci(v)
    if len(v) < 2:
        return {"mean": m, "low": None, "high": None, "seeds": 1}
    return {"mean": m, "low": max(lo, bounds[0]), "high": min(hi, bounds[1]), "seeds": len(v)}


def _episode_rows(
    res: dict[str, np.ndarray], study: StudyConfig, decision_dt: float
) -> Iterator[list[Any]]:
    steps, reason, total = res["steps"], res["reason"], res["reward_sum"]
    shares = res["system_steps"] / np.maximum(steps, 1)[:, None]
    for e in range(len(steps)):
        n = int(steps[e])
        why = Termination(int(reason[e]))
        escaped = why in ESCAPES
        yield [
            "learning" if e < study.episodes else "evaluation", e, n, repr(float(total[e] / max(n, 1))),
            why.label, int(escaped), repr(n * decision_dt) if escaped else "",
            int(res["contacts"][e]), *(repr(float(x)) for x in shares[e]),
        ]  # fmt: skip


ARM_COLOURS = ("#2171b5", "#e6550d", "#31a354", "#756bb1", "#636363", "#d6616b")
ARM_STYLES = ("o-", "s--", "^:", "D-.")


def _degradation_figure(study: StudyConfig, values: dict[str, dict[str, dict[str, np.ndarray]]],
                        path: Path, map_name: str) -> str:  # fmt: skip
    """One column per varied source, one row per metric, a line per arm with its 95% band."""
    from matplotlib.ticker import MaxNLocator

    plt = _plt()
    sources = study.noise.levels.varied
    fig, axes = plt.subplots(len(METRICS), len(sources), figsize=(2.9 * len(sources) + 0.6, 2.2 * len(METRICS)),
                             squeeze=False, sharex="col")  # fmt: skip
    for col, source in enumerate(sources):
        levels = (0.0, *study.noise.levels.of(source))
        names = [Condition(((source, v),) if v else ()).name for v in levels]
        for row, (metric, meta) in enumerate(METRICS.items()):
            ax = axes[row, col]
            for k, arm in enumerate(study.arms):
                colour = ARM_COLOURS[k % len(ARM_COLOURS)]
                v = np.stack(
                    [values[arm.name][n][metric] for n in names], axis=1
                )  # (seeds, levels)
                m, lo, hi = _band(v)
                lo, hi = (
                    np.clip(lo, *meta.bounds),
                    np.clip(hi, *meta.bounds),
                )  # a rate stays in [0, 1]
                style = ARM_STYLES[k % len(ARM_STYLES)]  # identical arms stay visible
                ax.plot(levels, m, style, color=colour, lw=1.2, ms=3, label=arm.name)
                ax.fill_between(levels, lo, hi, color=colour, alpha=0.15, lw=0)
            if row == 0 and SOURCES[source].note:
                ax.set_title(SOURCES[source].note, fontsize=7)
            if source in INTEGER_SOURCES:
                ax.xaxis.set_major_locator(MaxNLocator(integer=True))
            if row == len(METRICS) - 1:
                ax.set_xlabel(axis_label(source))
            if col == 0:
                ax.set_ylabel(f"{meta.label}\n({meta.unit})", fontsize=8)
            ax.tick_params(labelsize=7)
    axes[0, 0].legend(fontsize=7, loc="best")
    phase = (
        f"{study.eval_episodes} evaluation episodes"
        if study.eval_episodes
        else f"{study.episodes} learning episodes"
    )
    title = f"{study.name}: {Path(map_name).stem} map, {phase}, {study.seeds} seeds, 95% bands"
    fig.suptitle(textwrap.fill(title, int(fig.get_figwidth() * 11)), fontsize=9)
    fig.tight_layout()
    return _save(fig, path)


def _grid_figure(study: StudyConfig, values: dict[str, dict[str, dict[str, np.ndarray]]],
                 path: Path, map_name: str) -> str:  # fmt: skip
    """Heat maps of the grid: one row per arm, one column per metric (mean over seeds)."""
    plt = _plt()
    assert study.noise.grid is not None
    a, b = study.noise.grid
    la, lb = (0.0, *study.noise.levels.of(a)), (0.0, *study.noise.levels.of(b))
    arms = study.arms
    fig, axes = plt.subplots(
        len(arms), len(METRICS), figsize=(3.2 * len(METRICS), 2.7 * len(arms)), squeeze=False
    )
    for col, (metric, meta) in enumerate(METRICS.items()):
        grids = {}
        for arm in arms:
            g = np.full((len(lb), len(la)), math.nan)
            for i, vb in enumerate(lb):
                for j, va in enumerate(la):
                    name = Condition(tuple((s, v) for s, v in ((a, va), (b, vb)) if v)).name
                    v = values[arm.name][name][metric]
                    v = v[np.isfinite(v)]
                    g[i, j] = v.mean() if len(v) else math.nan
            grids[arm.name] = g
        finite = np.concatenate([g[np.isfinite(g)] for g in grids.values()])
        vmin, vmax = (float(finite.min()), float(finite.max())) if len(finite) else (0.0, 1.0)
        cmap = "viridis" if meta.higher_is_better else "viridis_r"
        for row, arm in enumerate(arms):
            ax = axes[row, col]
            g = grids[arm.name]
            im = ax.imshow(g, origin="lower", cmap=cmap, vmin=vmin, vmax=vmax, aspect="auto")
            ax.grid(False)
            for i, j in np.ndindex(g.shape):
                if np.isfinite(g[i, j]):
                    r, gr, bl, _ = im.cmap(im.norm(g[i, j]))
                    ink = "black" if 0.299 * r + 0.587 * gr + 0.114 * bl > 0.5 else "white"
                    ax.text(j, i, f"{g[i, j]:.2f}", ha="center", va="center", fontsize=6, color=ink)
            ax.set_xticks(range(len(la)), [f"{v:g}" for v in la], fontsize=7)
            ax.set_yticks(range(len(lb)), [f"{v:g}" for v in lb], fontsize=7)
            ax.set_xlabel(axis_label(a), fontsize=8)
            ax.set_ylabel(axis_label(b), fontsize=8)
            ax.set_title(f"{arm.name}: {meta.label}", fontsize=8)
            fig.colorbar(im, ax=ax, label=meta.unit, shrink=0.85)
    title = (f"{study.name}: {Path(map_name).stem} map, {a.replace('_', ' ')} x {b.replace('_', ' ')} "
             f"(mean of {study.seeds} seeds)")  # fmt: skip
    fig.suptitle(textwrap.fill(title, int(fig.get_figwidth() * 11)), fontsize=9)
    fig.tight_layout()
    return _save(fig, path)


#: Seeds needed for a sign test at 5% (two-sided: 2 x 0.5^6 = 0.031).
SIGN_TEST_SEEDS = 6


def better(d: np.ndarray, sign: float) -> bool:
    """Whether paired differences ``d`` (finite, at least 2) show a better arm: the 95%
    t-interval lies on the better side of 0. When every difference is the same (rates
    in steps of 1/episodes tie often), the interval has no width and says nothing; then
    all of them must lie on the better side of 0 and there must be enough for a sign
    test (:data:`SIGN_TEST_SEEDS`)."""
    m, lo, hi = mean_ci(d)
    if tied(d):
        return len(d) >= SIGN_TEST_SEEDS and bool(sign * m > 0)
    return bool(lo > 0) if sign > 0 else bool(hi < 0)


def tied(d: np.ndarray) -> bool:
    """Whether every paired difference is the same (to rounding: 0.3 - 0.2 vs 0.4 - 0.3)."""
    return bool(np.ptp(d) <= 1e-9 * max(1.0, float(np.abs(d).max())))


def _judge(study: StudyConfig, comp: Comparison, values: dict[str, dict[str, dict[str, np.ndarray]]],
           map_name: str, index: int) -> tuple[Check, dict[str, Any]]:  # fmt: skip
    """``a`` better than ``b`` on the metric (paired by seed; 95% interval of the difference
    on the better side of 0) at every judged condition."""
    meta = METRICS[comp.metric]
    sign = 1.0 if meta.higher_is_better else -1.0
    judged = study.conditions if comp.where == "every" else study.conditions[:1]
    parts, wins = [], 0
    for c in judged:
        d = values[comp.a][c.name][comp.metric] - values[comp.b][c.name][comp.metric]
        d = d[np.isfinite(d)]
        if len(d) < 2:
            parts.append(f"{c.name}: {len(d)} seeds with a value (needs 2)")
            continue
        m, lo, hi = mean_ci(d)
        won = better(d, sign)
        wins += won
        tie = " (all seeds equal)" if tied(d) else ""
        parts.append(f"{c.name}: {fmt_ci(m, lo, hi)}{tie}")
    where = "at every condition" if comp.where == "every" else "at the baseline"
    claim = (f"compare[{index}]: {comp.a} does better than {comp.b} on {meta.label} "
             f"({'higher' if sign > 0 else 'lower'} is better) {where}"
             + (f", {Path(map_name).stem} map" if len(study.maps) > 1 else ""))  # fmt: skip
    numbers = (f"{comp.a} minus {comp.b} ({meta.unit}), paired by seed, {study.seeds} seeds: "
               + "; ".join(parts) + f" -> better at {wins} of {len(judged)}")  # fmt: skip
    base = values[comp.a]["baseline"][comp.metric] - values[comp.b]["baseline"][comp.metric]
    base = base[np.isfinite(base)]
    key = {"label": claim, "baseline": mean_ci(base) if len(base) >= 2 else None,
           "better_at": wins, "judged": len(judged)}  # fmt: skip
    return Check(claim, wins == len(judged), numbers), key


def plural(n: int, word: str) -> str:
    """``n word`` or ``n words``."""
    return f"{n} {word}{'' if n == 1 else 's'}"


def _degradation_sentence(study: StudyConfig, vals: dict[str, dict[str, dict[str, np.ndarray]]]) -> str:
    """How the escape rate (averaged over the arms) moves on one map."""
    arms = [a.name for a in study.arms]

    def rate(name: str) -> float:
        return float(np.mean([np.nanmean(vals[a][name]["escape_rate"]) for a in arms]))

    base = rate("baseline")
    lv = study.noise.levels
    if study.noise.one_at_a_time and lv.varied:
        moves = sorted((rate(Condition(((src, lv.of(src)[-1]),)).name) - base, src) for src in lv.varied)
        worst, mild = moves[0], moves[-1]

        def said(move: tuple[float, str]) -> str:
            src = move[1]
            verb = "falls to" if move[0] < 0 else ("rises to" if move[0] > 0 else "stays at")
            return (f"{verb} {base + move[0]:.2f} at {src.replace('_', ' ')} {lv.of(src)[-1]:g} "
                    f"({SOURCES[src].unit})")  # fmt: skip

        if len(moves) == 1:
            return f"the escape rate, {base:.2f} with no varied noise, {said(worst)}"
        return (f"the escape rate, {base:.2f} with no varied noise, {said(worst)}, the most harmful "
                f"of the {len(moves)} sources at their highest levels, and {said(mild)}, the least")  # fmt: skip
    if study.noise.grid is not None:
        a, b = study.noise.grid
        corner = Condition(((a, lv.of(a)[-1]), (b, lv.of(b)[-1])))
        return (f"the escape rate goes from {base:.2f} with no varied noise to {rate(corner.name):.2f} "
                f"with both {a.replace('_', ' ')} = {lv.of(a)[-1]:g} {SOURCES[a].unit} and "
                f"{b.replace('_', ' ')} = {lv.of(b)[-1]:g} {SOURCES[b].unit}")  # fmt: skip
    best = max(arms, key=lambda x: float(np.nanmean(vals[x]["baseline"]["escape_rate"])))
    return f"{best} escapes most often ({np.nanmean(vals[best]['baseline']['escape_rate']):.2f} of episodes)"


def summary_sentences(study: StudyConfig, values: dict[str, dict[str, dict[str, dict[str, np.ndarray]]]],
                      judged: list[dict[str, Any]]) -> list[str]:  # fmt: skip
    """What the data say, in two sentences computed from the runs: how the escape rate
    moves (averaged over the arms: the most and the least harmful varied source, or the
    grid's far corner; per map) and how the comparisons came out (``judged``: what
    the comparisons' judgement found, per comparison and map, in that order)."""
    if len(study.maps) == 1:
        first = "Averaged over the arms, " + _degradation_sentence(study, values[study.maps[0]]) + "."
    else:
        first = "Averaged over the arms, " + "; ".join(
            f"on the {Path(m).stem} map {_degradation_sentence(study, values[m])}" for m in study.maps
        ) + "."
    if not study.compare:
        return [first, "The study names no comparisons to judge."]
    said = []
    per = len(study.maps)
    for i, comp in enumerate(study.compare):
        keys = judged[i * per : (i + 1) * per]
        wins, total = sum(k["better_at"] for k in keys), sum(k["judged"] for k in keys)
        unit = "condition" if per == 1 else "(map, condition) pair"
        said.append(
            f"{comp.a} does better than {comp.b} on {METRICS[comp.metric].label} at {wins} of "
            f"{total} {unit}" + ("s" if total != 1 else "")
        )
    return [first, "Of the comparisons (95% intervals of the seed-paired differences): " + "; ".join(said) + "."]


def write_summary(study: StudyConfig, outcomes: list[Outcome], out: Path) -> None:
    """``study.json`` (read by the report) and ``study.md`` (for a README)."""
    o = outcomes[0]
    data = {
        "kind": "robotsim-study/1",
        "name": study.name,
        "question": study.question,
        "runs": study.n_runs,
        "conditions": [c.name for c in study.conditions],
        "summary": o.mechanism_notes,
        "outcomes": {
            x.name: {"title": x.title, "holds": x.holds, "checks": [c.__dict__ for c in x.checks],
                     "table": x.table, "figure": x.figure, "comparisons": x.keys,
                     "figures": [x.figure, *(n.removeprefix("figure: ") for n in x.notes if n.startswith("figure: "))]
                     if x.figure else []}
            for x in outcomes
        },
    }  # fmt: skip
    write_text_atomic(out / "study.json", json.dumps(data, indent=1, default=float))
    lines = [
        f"**{study.name}** ({study.n_runs} runs). {study.question}",
        "",
        " ".join(o.mechanism_notes),
        "",
    ]
    if o.keys:  # the comparisons at a glance
        lines += ["| comparison | holds | difference at the baseline (95% interval) | better at |",
                  "|---|---|---|---|"]  # fmt: skip
        for c, k in zip(o.checks, o.keys, strict=True):
            at = fmt_ci(*k["baseline"]) if k["baseline"] else "too few seeds"
            lines.append(f"| {c.claim} | {'yes' if c.holds else 'no'} | {at} | "
                         f"{k['better_at']} of {k['judged']} conditions |")  # fmt: skip
        lines.append("")
    checks = [c for x in outcomes for c in x.checks]  # the transfer study's too
    if checks:
        lines += ["| claim | verdict | numbers |", "|---|---|---|"]
        lines += [
            f"| {c.claim} | {'holds' if c.holds else 'does not hold'} | {c.numbers} |"
            for c in checks
        ]
    write_text_atomic(out / "study.md", "\n".join(lines) + "\n")


# -- the annotated example ------------------------------------------------------------------------
def example_study() -> str:
    """The text of ``scenarios/examples/study.toml``: every key of a study, annotated
    (generated from the dataclasses above, so it cannot drift from them)."""
    from robotsim.config import annotated_toml

    study = StudyConfig(
        name="example",
        question="Does a brain that learned on the robots keep escaping as pose noise and slip rise?",
        world=WorldConfig(max_steps=60),
        arms=(
            Arm("robots-trained", ("pav", "mf", "mb"), pretrain=Pretrain("robots", 500)),
            Arm("model-free", ("mf",), pretrain=Pretrain("robots", 500)),
        ),
        noise=NoiseStudy(
            levels=NoiseLevels(pose_position=(0.05, 0.1, 0.2), slip=(0.2, 0.4), latency=(2, 4)),
            grid=("pose_position", "slip"),
        ),
        episodes=0,
        eval_episodes=40,
        seeds=5,
        compare=(Comparison("robots-trained", "model-free", "escape_rate"),),
        transfer=TransferConfig(),
    )
    header = (
        "robotsim robustness --config study.toml --out DIR: a robustness study (README:\n"
        '"Robustness studies as data"). Every key is shown with its default or an example\n'
        "value and its meaning; leave out a key or table to keep its default. Paths are\n"
        "relative to this file. Generated by `python -m scenarios.config_examples`.\n"
        "\n"
        "Runs: every map x arm x seed x noise condition; conditions are the baseline\n"
        "(noise.base), each source of noise.levels at each level (one_at_a_time) and every\n"
        "pair of the two grid sources' levels (0 included), each once. Metrics per run,\n"
        "over the evaluation episodes (or the learning ones when eval_episodes = 0):\n"
        + "".join(f"  {k}: {m.label} ({m.unit}, {'higher' if m.higher_is_better else 'lower'} is better)\n"
                  for k, m in METRICS.items())
        + "Noise sources (noise.levels keys) and their units:\n"
        + "".join(f"  {k} ({s.unit}): {s.meaning}\n" for k, s in SOURCES.items())
    )  # fmt: skip
    shown = copy.copy(study)  # the first arm in full; the second is written by hand below
    object.__setattr__(shown, "arms", study.arms[:1])
    text = annotated_toml(
        shown, header.rstrip("\n"), skip=("world.map", "robot.noise", "arms.brain.systems")
    )
    lines = text.splitlines()
    at = lines.index("[noise]")
    while lines[at - 1].startswith("#"):
        at -= 1
    second = [
        "[[arms]]",
        "# A second arm: only name and systems are required (the brain keys above keep",
        "# their defaults when left out). Start from learned tables with",
        '# tables = "results/run/tables.npz" (written by `robotsim train`).',
        'name = "model-free"',
        'systems = ["mf"]',
        'pretrain = { world = "robots", episodes = 500 }',
        "",
    ]
    text = "\n".join(lines[:at] + second + lines[at:]) + "\n"
    assert from_mapping(StudyConfig, tomllib.loads(text)) == study, "the example must parse back"
    return text
