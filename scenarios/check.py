"""``robotsim check SUITE.toml``: headless predator-avoidance scenarios with thresholds, for CI.

A suite is a TOML file of scenarios. Each scenario trains a prey (on the hex grid,
fused engine), then evaluates it for some episodes in its world (hex or physics,
learning continuing) and computes metrics; each threshold is a ``min`` and/or
``max`` on one metric. The command prints a table, writes JUnit XML and exits
non-zero when any threshold fails::

    name = "ci"
    [[scenario]]
    name = "paper, three systems"
    world = "hex"                    # or "physics"
    map = "paper"
    systems = ["pav", "mf", "mb"]
    train_episodes = 2000
    eval_episodes = 200
    [scenario.thresholds]
    escape_rate = { min = 0.8 }
    mean_fear = { min = -3.6 }
    nan_count = { max = 0 }

A scenario can set everything ``robotsim train --config`` can, in tables named as
there: ``[scenario.brain]`` (BrainConfig: ``pavlovian``, ``actor_critic``, ``planner``,
``arbitrator``; the systems come from ``systems``), ``[scenario.task]`` (WorldConfig:
``tiles_across``, ``escape_distance``, ``schedule``, ...; the map and the step limit
come from ``map`` and ``max_steps``) and ``[scenario.physics]`` (PhysicsConfig: the
robots, time steps, sensor, ``noise``). Every scenario needs a ``[scenario.thresholds]``
table; ``thresholds = {}`` runs a scenario unjudged (with a warning). The packaged
suite ``scenarios/ci.toml`` (:func:`default_suite`) is the annotated example.
"""

from __future__ import annotations

import dataclasses
import math
import time
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

from controllers.agent import Agent, BrainConfig, agent_rngs
from robotsim.config import (
    MAX_EPISODES,
    MAX_SEED,
    MAX_STEPS,
    ConfigError,
    check_nested,
    check_range,
    from_mapping,
    load_toml,
)
from robotsim.files import atomic_path
from robotsim.hexworld import HexWorld, WorldConfig, world_tables
from robotsim.maps import MapError
from robotsim.percept import Percept, Termination
from robotsim.physics import NoiseConfig, PhysicsConfig, PhysicsWorld
from robotsim.progress import bar as tqdm
from scenarios.engines.objects import StepHook, play_objects
from scenarios.engines.play import play, split_seed

PHYSICS_METRICS = frozenset({"arena_escapes", "max_penetration", "obstacle_contacts"})
METRICS = {
    "escape_rate": "share of evaluation episodes that ended by an escape",
    "hidden_rate": "share that ended with the prey hidden",
    "distance_rate": "share that ended by distance",
    "timeout_rate": "share that hit the step limit",
    "mean_fear": "mean fear (reward) per step, averaged over episodes (-5..0)",
    "mean_steps": "mean decisions per episode",
    "time_to_escape": "mean decisions to escape, over escaped episodes",
    "nan_count": "non-finite values seen in rewards, TD errors and poses",
    "arena_escapes": "robot positions outside the arena (physics)",
    "max_penetration": "deepest overlap of a robot with an obstacle or wall, m (physics)",
    "obstacle_contacts": "prey-obstacle contacts per episode (physics)",
}


@dataclass(frozen=True)
class Threshold:
    """Bounds on one metric."""

    min: float | None = None
    max: float | None = None

    def __post_init__(self) -> None:
        if self.min is None and self.max is None:
            raise ConfigError("a threshold needs min and/or max")
        for name in ("min", "max"):
            if getattr(self, name) is not None:
                check_range(self, name)  # finite
        if self.min is not None and self.max is not None and self.min > self.max:
            raise ConfigError(f"a threshold's min ({self.min:g}) is above its max ({self.max:g})")

    def passes(self, value: float) -> bool:
        """Whether ``value`` is within the bounds (NaN never is)."""
        if math.isnan(value):
            return False
        return (self.min is None or value >= self.min) and (self.max is None or value <= self.max)

    def text(self) -> str:
        """The bounds as text, e.g. ``>= 0.9 and <= 1``."""
        parts = []
        if self.min is not None:
            parts.append(f">= {self.min:g}")
        if self.max is not None:
            parts.append(f"<= {self.max:g}")
        return " and ".join(parts)


@dataclass(frozen=True)
class Scenario:
    """One headless scenario."""

    name: str
    """Shown in the table and as the JUnit test case's name (unique in a suite)."""
    world: Literal["hex", "physics"] = "hex"
    """Where the evaluation episodes run: the hex grid or the pymunk robots."""
    map: str = "paper"
    """Built-in map name or path to a map TOML file."""
    systems: tuple[str, ...] = ("pav", "mf", "mb")
    """The prey's systems: a non-empty subset of ``pav``, ``mf``, ``mb``."""
    train_episodes: int = 1000
    """Episodes of learning on the hex grid before the evaluation."""
    eval_episodes: int = 100
    """Episodes played (learning on) in ``world``; the metrics are computed over them."""
    max_steps: int = 200
    """Decisions before an episode times out (training and evaluation)."""
    seed: int = 0
    """Seed of everything random in the scenario."""
    predator_speed: float = 1.0
    """Physics: the predator's top speed as a multiple of its default (half the prey's)."""
    noise: NoiseConfig = field(default_factory=NoiseConfig)
    """Physics: disturbances."""
    coarse_time: bool = True
    """Physics: 60 Hz physics and 10 Hz control (faster, for CI) instead of the
    ``[physics]`` table's time steps (120/30 Hz by default)."""
    thresholds: dict[str, Threshold] = field(default_factory=dict)
    brain: BrainConfig = field(default_factory=BrainConfig)
    """Brain parameters (its ``systems`` are replaced by the scenario's ``systems``)."""
    task: WorldConfig = field(default_factory=WorldConfig)
    """Task parameters (its ``map`` and ``max_steps`` by the scenario's)."""
    physics: PhysicsConfig = field(default_factory=PhysicsConfig)
    """Physics world: robots, time steps, sensor; ``noise`` and ``predator_speed`` above
    apply on top (``noise`` replaces this table's ``noise``)."""

    @property
    def brain_config(self) -> BrainConfig:
        """The brain the scenario trains: ``brain`` with the scenario's systems."""
        return dataclasses.replace(self.brain, systems=self.systems)

    @property
    def world_config(self) -> WorldConfig:
        """The task of both worlds: ``task`` with the scenario's map and step limit."""
        return dataclasses.replace(self.task, map=self.map, max_steps=self.max_steps)

    @property
    def physics_config(self) -> PhysicsConfig:
        """The physics world's configuration, with the scenario's predator speed, noise and
        (when ``coarse_time``) CI time steps."""
        ph = self.physics
        pred = dataclasses.replace(
            ph.predator, max_wheel_speed=ph.predator.max_wheel_speed * self.predator_speed
        )
        ph = dataclasses.replace(ph, predator=pred, noise=self.noise)
        if self.coarse_time:
            ph = dataclasses.replace(ph, sim_dt=1 / 60, ctrl_dt=0.1)
        return ph

    def __post_init__(self) -> None:
        check_nested(self)
        check_range(self, "train_episodes", 0, MAX_EPISODES)
        check_range(self, "eval_episodes", 1, MAX_EPISODES)
        check_range(self, "max_steps", 1, MAX_STEPS)
        check_range(self, "seed", 0, MAX_SEED)
        check_range(self, "predator_speed", 0.0, 10.0, low_open=True)
        if self.world not in ("hex", "physics"):
            raise ConfigError(
                f"scenario {self.name!r}: world must be 'hex' or 'physics', got {self.world!r}"
            )
        for metric in self.thresholds:
            if self.world == "hex" and metric in PHYSICS_METRICS:
                raise ConfigError(
                    f"scenario {self.name!r}: {metric!r} is measured in the physics world only "
                    '(set world = "physics")'
                )
            if metric not in METRICS:
                raise ConfigError(
                    f"scenario {self.name!r}: unknown metric {metric!r} (known: {', '.join(METRICS)})"
                )
        try:
            self.brain_config  # noqa: B018  (validates the systems)
            self.world_config  # noqa: B018  (validates the map)
            self.physics_config  # noqa: B018
        except MapError as exc:
            raise ConfigError(f"scenario {self.name!r}: {exc}") from None


@dataclass(frozen=True)
class Suite:
    name: str
    scenarios: tuple[Scenario, ...]


def load_suite(path: str | Path) -> Suite:
    """Read and validate a suite; errors name the scenario and the key."""
    p = Path(path)
    data = load_toml(p, "suite file")
    unknown = set(data) - {"name", "scenario"}
    if unknown:
        raise ConfigError(f"{p.name}: unknown key {sorted(unknown)[0]!r} (known: name, scenario)")
    raw = data.get("scenario")
    if not isinstance(raw, list) or not raw:
        raise ConfigError(f"{p.name}: a suite needs at least one [[scenario]]")
    scenarios: list[Scenario] = []
    for i, sc in enumerate(raw):
        if not isinstance(sc, Mapping):
            raise ConfigError(f"{p.name}: scenario[{i}] must be a table")
        where = f"{p.name}: scenario[{i}] ({sc.get('name', '?')})"
        sc = dict(sc)
        _check_shorthands(sc, where)
        judged = "thresholds" in sc
        th = sc.pop("thresholds", {})
        if not isinstance(th, Mapping):
            raise ConfigError(
                f"{where}.thresholds must be a table of metric = {{ min = .., max = .. }}"
            )
        thresholds = {}
        for metric, bounds in th.items():
            if not isinstance(bounds, Mapping):
                raise ConfigError(
                    f"{where}.thresholds.{metric} must be a table like {{ min = 0.5 }}, got {bounds!r}"
                )
            thresholds[metric] = from_mapping(
                Threshold, bounds, where=f"{where}.thresholds.{metric}"
            )
        try:
            scenario = from_mapping(Scenario, sc, where=where)
        except ConfigError:
            raise
        if not judged:
            raise ConfigError(
                f"{where}: no [scenario.thresholds] table: a scenario without thresholds always "
                "passes (write thresholds = {} to run it unjudged)"
            )
        names = [s.name for s in scenarios]
        if scenario.name in names:
            raise ConfigError(f"{where}: duplicate scenario name {scenario.name!r}")
        try:
            scenarios.append(Scenario(**{**scenario.__dict__, "thresholds": thresholds}))
        except ConfigError as exc:
            msg = str(exc).removeprefix(f"scenario {scenario.name!r}: ")  # named once
            raise ConfigError(f"{where}: {msg}") from None
        _check_starts(scenarios[-1], where)
    return Suite(str(data.get("name", p.stem)), tuple(scenarios))


def _check_starts(sc: Scenario, where: str) -> None:
    """A scenario whose map has no valid episode start under its task (and, in the
    physics world, its robots) is an error at load, naming the scenario and the map,
    not at run time (the tables are cached: the run does not build them again)."""
    wc = sc.world_config
    try:
        if sc.world == "physics":
            PhysicsWorld(wc, sc.physics_config, np.random.default_rng(0))
        else:
            world_tables(wc.grid, wc.start_max_distance, wc.predator_wins_area)
    except (MapError, ConfigError) as exc:
        raise ConfigError(f"{where}: {exc}") from None


#: Keys of the nested tables that the scenario's own keys set (one place for each).
_SHORTHANDS = {
    "brain": {"systems": "systems"},
    "task": {"map": "map", "max_steps": "max_steps"},
    "physics": {"noise": "noise", "sim_dt": "coarse_time", "ctrl_dt": "coarse_time"},
}


def _check_shorthands(sc: Mapping[str, object], where: str) -> None:
    """A value given twice (a scenario key and the same field in a nested table) is an error."""
    for table, keys in _SHORTHANDS.items():
        sub = sc.get(table)
        if not isinstance(sub, Mapping):
            continue  # from_mapping reports the wrong type
        for key, own in keys.items():
            if key not in sub:
                continue
            if own == "coarse_time":
                if sc.get("coarse_time", True):
                    raise ConfigError(
                        f"{where}.{table}.{key}: the time steps are set by coarse_time "
                        "(true by default); write coarse_time = false to use the table's"
                    )
                continue
            raise ConfigError(
                f"{where}.{table}.{key}: set it with the scenario's own key {own!r} instead"
            )


def default_suite() -> Path:
    """The packaged default suite (``scenarios/ci.toml``), found from any folder."""
    return Path(__file__).resolve().with_name("ci.toml")


class _Invariants(StepHook):
    """The physical invariants a check watches at every decision: non-finite numbers,
    robots outside the arena, the deepest penetration, contacts per episode."""

    def __init__(self, world: HexWorld | PhysicsWorld) -> None:
        self.world = world
        self.nan = 0
        self.outside = 0
        self.penetration = 0.0
        self.contacts: list[int] = []

    def after_step(self, percept: Percept, action: int, nxt: Percept, delta: float) -> None:
        self.nan += (not math.isfinite(nxt.reward)) + (not math.isfinite(delta))
        world = self.world
        if isinstance(world, PhysicsWorld):
            side = world.side
            for robot in world.robot_states():
                if not all(math.isfinite(v) for v in robot):
                    self.nan += 1
                elif not (0.0 <= robot.x <= side and 0.0 <= robot.y <= side):
                    self.outside += 1
            self.penetration = max(self.penetration, world.penetration())

    def episode_end(self, world: HexWorld | PhysicsWorld, last: Percept) -> None:
        if isinstance(world, PhysicsWorld):
            self.contacts.append(world.contacts)


def evaluate(sc: Scenario) -> dict[str, float]:
    """Train (hex grid), then play ``eval_episodes`` in the scenario's world; the metrics."""
    world_ss, agent_ss, eval_ss = split_seed(sc.seed, extra=1)
    agent = Agent(sc.brain_config, agent_rngs(agent_ss), record=False)
    world_cfg = sc.world_config
    if sc.train_episodes:
        play(agent, HexWorld(world_cfg, np.random.default_rng(world_ss)), sc.train_episodes)
    rng = np.random.default_rng(eval_ss)
    world: HexWorld | PhysicsWorld
    if sc.world == "physics":
        world = PhysicsWorld(world_cfg, sc.physics_config, rng)
    else:
        world = HexWorld(world_cfg, rng)
    watch = _Invariants(world)
    ep, _ = play_objects(agent, world, sc.eval_episodes, hook=watch)
    r = ep.reason
    esc = (r == Termination.ESCAPED_DISTANCE) | (r == Termination.ESCAPED_HIDDEN)
    st = ep.steps.astype(float)
    return {
        "escape_rate": float(esc.mean()),
        "hidden_rate": float((r == Termination.ESCAPED_HIDDEN).mean()),
        "distance_rate": float((r == Termination.ESCAPED_DISTANCE).mean()),
        "timeout_rate": float((r == Termination.TIMEOUT).mean()),
        "mean_fear": float(np.mean(ep.reward_sum / ep.steps)),
        "mean_steps": float(st.mean()),
        "time_to_escape": float(st[esc].mean()) if esc.any() else math.nan,
        "nan_count": float(watch.nan),
        "arena_escapes": float(watch.outside),
        "max_penetration": float(watch.penetration),
        "obstacle_contacts": float(np.mean(watch.contacts)) if watch.contacts else 0.0,
    }


@dataclass
class ScenarioResult:
    scenario: Scenario
    metrics: dict[str, float]
    seconds: float
    failures: list[str]
    error: str | None = None


def run_suite(suite: Suite, progress: bool = True) -> list[ScenarioResult]:
    """Evaluate every scenario of ``suite`` (a progress bar per scenario); an error in
    one scenario is its result, not the end of the suite."""

    out = []
    for sc in tqdm(
        suite.scenarios,
        desc=f"check {suite.name}",
        unit="scenario",
        disable=not progress,
        leave=False,
    ):
        t0 = time.perf_counter()
        try:
            metrics = evaluate(sc)
            failures = [
                f"{m} = {metrics[m]:.4g}, want {t.text()}"
                for m, t in sc.thresholds.items()
                if not t.passes(metrics[m])
            ]
            out.append(ScenarioResult(sc, metrics, time.perf_counter() - t0, failures))
        except Exception as exc:
            out.append(
                ScenarioResult(sc, {}, time.perf_counter() - t0, [f"error: {exc}"], error=repr(exc))
            )
    return out


def table(results: list[ScenarioResult]) -> str:
    """The console table: one line per scenario (names in full), failures below it."""
    w = max([len("scenario"), *(len(r.scenario.name) for r in results)])
    lines = [f"{'scenario':{w}s} {'result':6s} {'time':>6s}  metrics (threshold)"]
    for r in results:
        status = "FAIL" if r.failures else "pass"
        shown = []
        for m, t in r.scenario.thresholds.items():
            v = r.metrics.get(m, math.nan)
            shown.append(f"{m}={v:.3g} ({t.text()})")
        if not r.scenario.thresholds and not r.failures:
            status, shown = "ran", ["no thresholds (unjudged)"]
        lines.append(f"{r.scenario.name:{w}s} {status:6s} {r.seconds:5.1f}s  " + ", ".join(shown))
        for f in r.failures:
            lines.append(f"{'':{w}s}   - {f}")
    return "\n".join(lines)


def junit_xml(suite: Suite, results: list[ScenarioResult], path: Path) -> None:
    """Write JUnit XML (testsuites > testsuite > testcase [> failure | error])."""
    failures = sum(1 for r in results if r.failures and r.error is None)
    errors = sum(1 for r in results if r.error is not None)
    total_time = sum(r.seconds for r in results)
    root = ET.Element("testsuites", name="robotsim check", tests=str(len(results)), failures=str(failures),
                      errors=str(errors), time=f"{total_time:.3f}")  # fmt: skip
    ts = ET.SubElement(root, "testsuite", name=suite.name, tests=str(len(results)), failures=str(failures),
                       errors=str(errors), skipped="0", time=f"{total_time:.3f}")  # fmt: skip
    for r in results:
        tc = ET.SubElement(ts, "testcase", classname=f"robotsim.check.{suite.name}", name=r.scenario.name,
                           time=f"{r.seconds:.3f}")  # fmt: skip
        props = ET.SubElement(tc, "properties")
        for k, v in sorted(r.metrics.items()):
            ET.SubElement(props, "property", name=k, value=f"{v:.6g}")
        if r.error is not None:
            ET.SubElement(tc, "error", message=r.error, type="error").text = r.error
        elif r.failures:
            el = ET.SubElement(tc, "failure", message="; ".join(r.failures), type="threshold")
            el.text = "\n".join(r.failures)
    with atomic_path(path) as tmp:
        ET.ElementTree(root).write(tmp, encoding="utf-8", xml_declaration=True)


def check(
    path: str | Path | None, junit: str | Path | None = None, progress: bool = True
) -> tuple[int, str]:
    """Run a suite (``None``: the packaged default suite); returns (exit code, table)."""
    suite = load_suite(default_suite() if path is None else path)
    for sc in suite.scenarios:
        if not sc.thresholds:
            print(f"warning: scenario {sc.name!r} has thresholds = {{}}: it is run, not judged")
    results = run_suite(suite, progress)
    if junit is not None:
        junit_xml(suite, results, Path(junit))
    return (1 if any(r.failures for r in results) else 0), table(results)
