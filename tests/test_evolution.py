"""The batch world and the GA: equality with the step-by-step objects, operators, resume."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from controllers.evolution import (
    EvolutionConfig,
    FitnessEvaluator,
    crossover,
    evolve,
    load_checkpoint,
    mutate,
    next_generation,
    roulette_weights,
    select,
)
from controllers.pavlovian import PavlovianNet, WeightsError, genome_length
from robotsim import HexWorld, WorldConfig
from robotsim.batch import BatchHexWorld


def test_batch_world_equals_hexworld() -> None:
    cfg = WorldConfig(max_steps=100)
    starts = HexWorld(cfg, np.random.default_rng(0)).draw_starts(600)
    actions = np.random.default_rng(1).integers(0, 9, size=(100, 600))
    batch = BatchHexWorld(cfg, starts)
    worlds = [HexWorld(cfg, np.random.default_rng(0)) for _ in range(600)]
    percepts = [w.reset(start=tuple(s)) for w, s in zip(worlds, starts, strict=True)]
    assert batch.states().tolist() == [p.state for p in percepts]
    for t in range(100):
        rewards = batch.step(actions[t]).copy()
        states = batch.states()
        for i, w in enumerate(worlds):
            if w.reason:
                assert rewards[i] == 0.0 and batch.reason[i] == int(w.reason)
                continue
            p = w.step(int(actions[t, i]))
            assert (batch.prey[i], batch.predator[i]) == (p.prey_tile, p.predator_tile)
            assert rewards[i] == p.reward and states[i] == p.state
            assert batch.reason[i] == int(p.reason)
    assert batch.done.all()


def test_batch_world_rejects_bad_input() -> None:
    cfg = WorldConfig()
    with pytest.raises(ValueError, match="shape"):
        BatchHexWorld(cfg, np.zeros(3))
    batch = BatchHexWorld(cfg, HexWorld(cfg, np.random.default_rng(0)).draw_starts(4))
    with pytest.raises(ValueError, match=r"0\.\.8"):
        batch.step(np.array([0, 1, 9, 2]))
    with pytest.raises(ValueError, match="shape"):
        batch.step(np.array([0, 1]))


def step_by_step_fitness(genome: np.ndarray, cfg: EvolutionConfig, starts: np.ndarray) -> float:
    net = PavlovianNet(genome, cfg.hidden_layers)
    world = HexWorld(cfg.world_config, np.random.default_rng(0))
    total = 0.0
    for s in starts:
        p = world.reset(start=tuple(s))
        while not p.done:
            p = world.step(net.act(p))
            total += p.reward
    return total / (cfg.episodes * cfg.steps)


@pytest.mark.parametrize(("hidden", "n"), [((10,), 40), ((), 10), ((6, 5), 10)])
def test_fast_fitness_equals_step_by_step(hidden: tuple[int, ...], n: int) -> None:
    cfg = EvolutionConfig(hidden_layers=hidden)
    ev = FitnessEvaluator(cfg)
    pop = np.random.default_rng(2).uniform(-1, 1, (n, genome_length(hidden)))
    fast = ev(pop)
    slow = [step_by_step_fitness(g, cfg, ev.starts) for g in pop]
    assert fast.tolist() == slow
    assert len(set(slow)) > 1


def test_evaluation_starts_are_fixed_and_valid() -> None:
    cfg = EvolutionConfig()
    a, b = FitnessEvaluator(cfg).starts, FitnessEvaluator(cfg).starts
    assert a.shape == (28, 2) and np.array_equal(a, b)
    assert not np.array_equal(a, FitnessEvaluator(dataclasses.replace(cfg, seed=1)).starts)


# -- operators ----------------------------------------------------------------------------------
def test_elites_survive_unchanged() -> None:
    cfg = EvolutionConfig(population=50, elites=4)
    rng = np.random.default_rng(0)
    pop = rng.uniform(-1, 1, (50, cfg.genome_length))
    fit = rng.normal(size=50)
    nxt = next_generation(pop, fit, cfg, rng)
    assert nxt.shape == pop.shape
    best = np.argsort(-fit)[:4]
    assert np.array_equal(nxt[:4], pop[best])


def test_crossover_keeps_gene_multiset_per_position() -> None:
    rng = np.random.default_rng(1)
    parents = rng.uniform(-1, 1, (40, 379))
    kids = crossover(parents, 0.9, rng)
    for i in range(0, 40, 2):
        pair, kid_pair = parents[i : i + 2], kids[i : i + 2]
        assert np.array_equal(np.sort(pair, axis=0), np.sort(kid_pair, axis=0))
        # single point: each child is a prefix of one parent and a suffix of the other
        diff = np.flatnonzero(kid_pair[0] != pair[0])
        if len(diff):
            assert np.array_equal(diff, np.arange(diff[0], 379))
    changed = np.mean([not np.array_equal(kids[i], parents[i]) for i in range(0, 40, 2)])
    assert changed > 0.6


def test_crossover_rate() -> None:
    rng = np.random.default_rng(2)
    parents = np.arange(2000 * 20, dtype=float).reshape(2000, 20)
    kids = crossover(parents, 0.9, rng)
    crossed = np.mean([not np.array_equal(kids[i], parents[i]) for i in range(0, 2000, 2)])
    assert crossed == pytest.approx(0.9, abs=0.04)


def test_mutation_rate_and_range() -> None:
    rng = np.random.default_rng(3)
    genes = np.zeros((500, 379))
    where = mutate(genes, 0.1, 0.2, rng)
    n = genes.size
    changed = genes != 0
    assert changed.sum() == len(where) == len(np.unique(where))
    # binomial(n, 0.1): mean 18950, sd ~130
    assert abs(changed.sum() - 0.1 * n) < 5 * np.sqrt(n * 0.1 * 0.9)
    vals = genes[changed]
    assert vals.min() >= -0.2 and vals.max() <= 0.2
    assert abs(vals.mean()) < 0.01 and vals.std() == pytest.approx(0.4 / np.sqrt(12), rel=0.03)
    # positions are spread evenly (no bias to the front)
    assert abs(changed[:, :190].mean() - changed[:, 190:].mean()) < 0.01


def test_roulette_shift_and_selection() -> None:
    w = roulette_weights(np.array([-3.0, -1.0, -2.0]))
    assert w.tolist() == pytest.approx([0.0, 2 / 3, 1 / 3])
    assert roulette_weights(np.array([-1.0, -1.0])).tolist() == [0.5, 0.5]
    picks = select(np.array([-3.0, -1.0, -2.0]), 30000, np.random.default_rng(0))
    assert np.bincount(picks, minlength=3)[0] == 0
    assert np.mean(picks == 1) == pytest.approx(2 / 3, abs=0.01)


# -- runs, checkpoints, resume -------------------------------------------------------------------
SMALL = EvolutionConfig(population=24, generations=12, checkpoint_every=5, seed=3)


def test_resume_is_bit_identical(tmp_path: Path) -> None:
    full = evolve(SMALL, tmp_path / "full", progress=False)
    part = evolve(SMALL, tmp_path / "part", progress=False, stop_after=7)
    assert part.generation == 7
    resumed = evolve(SMALL, tmp_path / "part", resume=True, progress=False)
    assert resumed.generation == full.generation == 12
    assert np.array_equal(resumed.population, full.population)
    assert np.array_equal(resumed.best_genome, full.best_genome)
    assert np.array_equal(resumed.history, full.history)
    assert (tmp_path / "part" / "history.csv").read_bytes() == (
        tmp_path / "full" / "history.csv"
    ).read_bytes()
    assert (tmp_path / "full" / "best_genome.npz").exists()


def test_evolution_improves_fitness(tmp_path: Path) -> None:
    cfg = dataclasses.replace(SMALL, population=60, generations=40, checkpoint_every=100)
    state = evolve(cfg, tmp_path, progress=False)
    h = state.history
    assert h[-5:, 0].max() > h[0, 0] and h[-5:, 1].mean() > h[:5, 1].mean() + 0.1


def test_resume_errors(tmp_path: Path) -> None:
    with pytest.raises(WeightsError, match="nothing to resume"):
        evolve(SMALL, tmp_path / "empty", resume=True, progress=False)
    evolve(SMALL, tmp_path / "a", progress=False, stop_after=5)
    with pytest.raises(WeightsError, match="already holds a checkpoint"):
        evolve(SMALL, tmp_path / "a", progress=False)  # never silently starts over
    other = dataclasses.replace(SMALL, mutation_rate=0.2)
    with pytest.raises(WeightsError, match="another evolution config"):
        evolve(other, tmp_path / "a", resume=True, progress=False)
    ck = tmp_path / "a" / "checkpoint.npz"
    ck.write_bytes(ck.read_bytes()[:500])
    with pytest.raises(WeightsError, match="corrupted"):
        load_checkpoint(ck, SMALL)


@pytest.mark.parametrize(
    ("kw", "needle"),
    [
        ({"population": 0}, "population must be >= 2"),
        ({"generations": 0}, "generations must be >= 1"),
        ({"population": 10, "elites": 10}, "elites (10) must be smaller"),
        ({"mutation_rate": 1.5}, "mutation_rate must be <= 1.0"),
    ],
)
def test_bad_evolution_config(kw: dict[str, int], needle: str) -> None:
    from robotsim.config import ConfigError

    with pytest.raises(ConfigError) as err:
        EvolutionConfig(**kw)  # type: ignore[arg-type]
    assert needle in str(err.value)
