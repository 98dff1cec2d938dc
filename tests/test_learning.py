"""Learning on the paper map with fixed seeds; fused engine == objects; determinism."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from controllers.agent import BrainConfig, PavlovianConfig
from controllers.base import RandomController
from robotsim import HexWorld, WorldConfig
from scenarios.engines.objects import play_objects
from scenarios.train import TrainConfig, train, train_to_folder

RANDOM_PAV = PavlovianConfig(weights="random")


def cfg(systems: tuple[str, ...], episodes: int, seed: int = 0, **kw: object) -> TrainConfig:
    return TrainConfig(
        brain=BrainConfig(systems=systems, pavlovian=RANDOM_PAV), episodes=episodes, seed=seed, **kw
    )  # type: ignore[arg-type]


def random_fear(episodes: int, seed: int = 0) -> float:
    world = HexWorld(WorldConfig(), np.random.default_rng(seed))
    ep, _ = play_objects(RandomController(np.random.default_rng(seed + 1)), world, episodes, learn=False)
    return float(np.mean(ep.mean_fear))


def test_model_free_alone_improves() -> None:
    f = train(cfg(("mf",), 3000)).episodes.mean_fear
    first, last = f[:300].mean(), f[-300:].mean()
    # Measured (seed 0): first 10% -4.21, last 10% -3.52.
    assert last - first > 0.4, (first, last)


def test_model_based_alone_beats_random_early() -> None:
    # One seed's 200 episodes vary by about 0.1 in mean fear: 4 seeds, and a random
    # prey over 2000 episodes.
    f = np.mean([train(cfg(("mb",), 200, seed=s)).episodes.mean_fear.mean() for s in range(4)])
    rnd = random_fear(2000)
    # Measured (seeds 0-3): planner -4.17 over its first 200 episodes, random -4.26;
    # over 8 seeds the planner's early gain is +0.17 (sd 0.12 per seed).
    assert f - rnd > 0.05, (f, rnd)


def test_three_systems_all_act() -> None:
    r = train(cfg(("pav", "mf", "mb"), 3000), log_steps=True)
    counts = np.bincount(r.steps.system, minlength=3)  # type: ignore[union-attr]
    assert (counts > 0).all(), counts
    assert counts.sum() == r.episodes.steps.sum()
    assert np.isfinite(r.steps.delta).all()  # type: ignore[union-attr]


@pytest.mark.parametrize(
    "systems",
    [("mf",), ("mb",), ("pav",), ("pav", "mf"), ("mf", "mb"), ("pav", "mb"), ("pav", "mf", "mb")],
)
def test_fused_engine_equals_objects(systems: tuple[str, ...]) -> None:
    a = train(cfg(systems, 120, seed=3), log_steps=True)
    b = train(cfg(systems, 120, seed=3, engine="python"), log_steps=True)
    assert a.rows() == b.rows()
    for name in ("system", "delta", "d_pos", "d_neg", "reward", "same"):
        assert np.array_equal(getattr(a.steps, name), getattr(b.steps, name)), name
    assert np.array_equal(a.agent.actor_critic.v, b.agent.actor_critic.v)
    assert np.array_equal(a.agent.actor_critic.pref, b.agent.actor_critic.pref)


def test_step_log_in_blocks_equals_one_block(monkeypatch: pytest.MonkeyPatch) -> None:
    """The fused engine fills its step log in bounded blocks: the numbers do not change."""
    import scenarios.engines.hex as E

    one = train(cfg(("pav", "mf", "mb"), 60, seed=2), log_steps=True)
    monkeypatch.setattr(E, "LOG_BLOCK", 1)  # a block per max_steps (200) steps
    many = train(cfg(("pav", "mf", "mb"), 60, seed=2), log_steps=True)
    assert one.rows() == many.rows()
    for f in dataclasses.fields(E.StepTable):
        assert np.array_equal(getattr(one.steps, f.name), getattr(many.steps, f.name)), f.name
    assert one.steps is not None and 0 < one.steps.same.mean() < 1


def test_fused_engine_equals_objects_with_options() -> None:
    brain = BrainConfig(pavlovian=RANDOM_PAV)
    brain = dataclasses.replace(
        brain,
        arbitrator=dataclasses.replace(brain.arbitrator, second_test="literal", reset_filters=True),
    )
    world = WorldConfig(map="forest", schedule="alternating", reward="reversed", max_steps=60)
    a = train(TrainConfig(world=world, brain=brain, episodes=80, seed=5))
    b = train(TrainConfig(world=world, brain=brain, episodes=80, seed=5, engine="python"))
    assert a.rows() == b.rows()


@pytest.mark.parametrize(
    "reading",
    [
        {"arbitrator": {"pavlovian_gate": "fear_only"}},
        {"actor_critic": {"terminal_value": "bootstrap"}},
        {"world": {"start_sampling": "pairs"}},
    ],
    ids=["fear-only gate", "bootstrapped escapes", "uniform start pairs"],
)
def test_fused_engine_equals_objects_under_each_reading(reading: dict[str, dict[str, str]]) -> None:
    brain = BrainConfig(pavlovian=RANDOM_PAV)
    for part in ("arbitrator", "actor_critic"):
        if part in reading:
            brain = dataclasses.replace(
                brain, **{part: dataclasses.replace(getattr(brain, part), **reading[part])}
            )
    world = WorldConfig(max_steps=80, **reading.get("world", {}))
    a = train(TrainConfig(world=world, brain=brain, episodes=150, seed=4), log_steps=True)
    b = train(
        TrainConfig(world=world, brain=brain, episodes=150, seed=4, engine="python"), log_steps=True
    )
    assert a.rows() == b.rows()
    default = train(TrainConfig(world=WorldConfig(max_steps=80), brain=BrainConfig(pavlovian=RANDOM_PAV),
                                episodes=150, seed=4), log_steps=True)  # fmt: skip
    assert a.rows() != default.rows()  # the reading changes something
    if "arbitrator" in reading:  # fear alone opens the gate early: the net acts
        assert a.steps is not None and (a.steps.system[:2000] == 0).mean() > 0.05


def test_uniform_pairs_weights_prey_tiles_by_their_predator_tiles() -> None:
    from robotsim.hexworld import HexWorld

    rng = np.random.default_rng(0)
    world = HexWorld(WorldConfig(start_sampling="pairs"), rng)
    t = world.tables
    pool = t.start_prey_for("pairs")
    counts = t.start_ok.sum(axis=1)
    assert len(pool) == int(t.start_ok.sum())
    assert np.array_equal(np.bincount(pool, minlength=t.n_tiles), counts)
    starts = world.draw_starts(20000)
    assert t.start_ok[starts[:, 0], starts[:, 1]].all()
    # prey tiles with many valid predator tiles are drawn more often than under prey_first
    busy = counts[starts[:, 0]].mean()
    first = HexWorld(WorldConfig(), np.random.default_rng(0)).draw_starts(20000)
    assert busy > counts[first[:, 0]].mean() * 1.02


def test_chunking_does_not_change_results() -> None:
    c = cfg(("pav", "mf", "mb"), 300, seed=2)
    assert train(c, chunk=300).rows() == train(c, chunk=37).rows()


def test_same_config_and_seed_same_csv(tmp_path: Path) -> None:
    c = cfg(("pav", "mf", "mb"), 400, seed=7)
    train_to_folder(c, tmp_path / "a", progress=False)
    train_to_folder(c, tmp_path / "b", progress=False)
    a = (tmp_path / "a" / "episodes.csv").read_bytes()
    assert a == (tmp_path / "b" / "episodes.csv").read_bytes()
    assert a.splitlines()[0] == b"seed,episode,steps,mean_fear,reason,share_pav,share_mf,share_mb"
    assert len(a.splitlines()) == 401
    train_to_folder(dataclasses.replace(c, seed=8), tmp_path / "c", progress=False)
    assert a != (tmp_path / "c" / "episodes.csv").read_bytes()
