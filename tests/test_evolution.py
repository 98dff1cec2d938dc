"""The batch world and the GA: equality with the step-by-step objects, operators, resume."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from controllers.evolution import (
    HISTORY_COLUMNS,
    EvolutionConfig,
    FitnessEvaluator,
    crossover,
    evaluation_starts,
    evolve,
    ga_held_out_starts,
    held_out_seed,
    load_checkpoint,
    mutate,
    next_generation,
    redrawn_starts,
    redrawn_starts_seed,
    roulette_weights,
    select,
)
from controllers.pavlovian import WeightsError, genome_length
from controllers.pavlovian_net import PavlovianNet
from robotsim import HexWorld, WorldConfig
from robotsim.batch import BatchHexWorld
from robotsim.config import ConfigError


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
    assert np.array_equal(resumed.history, full.history, equal_nan=True)
    assert resumed.best_held_out == full.best_held_out
    assert (tmp_path / "part" / "history.csv").read_bytes() == (
        tmp_path / "full" / "history.csv"
    ).read_bytes()
    assert (tmp_path / "full" / "best_genome.npz").exists()


@pytest.mark.parametrize("starts", ["fixed", "redraw"])
def test_resume_is_bit_identical_with_held_out(tmp_path: Path, starts: str) -> None:
    # held-out measured at generations 0, 3, 6, 9; the stop (7) falls between two
    cfg = dataclasses.replace(SMALL, held_out_every=3, held_out_starts=30, starts=starts)  # type: ignore[arg-type]
    full = evolve(cfg, tmp_path / "full", progress=False)
    evolve(cfg, tmp_path / "part", progress=False, stop_after=7)
    ck = load_checkpoint(tmp_path / "part" / "checkpoint.npz", cfg)
    assert ck.history.shape == (7, len(HISTORY_COLUMNS))
    assert np.array_equal(ck.history, full.history[:7], equal_nan=True)
    resumed = evolve(cfg, tmp_path / "part", resume=True, progress=False)
    assert np.array_equal(resumed.population, full.population)
    assert np.array_equal(resumed.best_genome, full.best_genome)
    assert np.array_equal(resumed.history, full.history, equal_nan=True)
    assert resumed.best_held_out == full.best_held_out and np.isfinite(full.best_held_out)
    assert (tmp_path / "part" / "history.csv").read_bytes() == (
        tmp_path / "full" / "history.csv"
    ).read_bytes()
    # the held-out settings are part of the config's identity
    other = dataclasses.replace(cfg, held_out_starts=31)
    with pytest.raises(WeightsError, match="another evolution config"):
        evolve(other, tmp_path / "part", resume=True, progress=False)


# Recorded before held-out fitness and redraw were added (same code path, default
# settings): they must not change the GA's trajectory.
BEFORE_HELD_OUT = {
    "small": (
        "cbc0ca2a745fc166d4d099cb9249e1fe0dfc7c34fa6f7e297a8c6b0c917d43c3",
        "c6fa642b2316cf0e188452e1cef001eb9cb8db1b7ef470392f5650f1195bdab3",
        "df578cb35edb732cd14ab1c1d053e8c1e292d708da66ac460020b79d57b17f2f",
    ),
    "linear": (
        "51fdbca466753c09fe6c3b9896db4c78f120419a57aecd1fb403c424ad159f6d",
        "98f1a766ac2a27a7d82fc8ada3629c64aec5c55fd61b136ae8019994909db85b",
        "7a2f21cd9c62f9b6cb54d58830e894a0e9754b76a5595f6c96a3b8bccff841ee",
    ),
}


@pytest.mark.parametrize("every", [100, 1, 0])
def test_default_settings_keep_the_trajectory(tmp_path: Path, every: int) -> None:
    import hashlib

    def sha(a: np.ndarray) -> str:
        return hashlib.sha256(np.ascontiguousarray(a).tobytes()).hexdigest()

    for name, cfg in (
        ("small", SMALL),
        ("linear", EvolutionConfig(population=30, generations=20, seed=0, hidden_layers=())),
    ):
        cfg = dataclasses.replace(cfg, held_out_every=every)
        s = evolve(cfg, tmp_path / f"{name}{every}", progress=False)
        got = (sha(s.best_genome), sha(s.population), sha(s.history[:, :3]))
        assert got == BEFORE_HELD_OUT[name]


def test_history_columns(tmp_path: Path) -> None:
    import csv

    cfg = dataclasses.replace(SMALL, held_out_every=5, held_out_starts=40)
    s = evolve(cfg, tmp_path, progress=False)
    h = s.history
    assert h.shape == (12, 5) and HISTORY_COLUMNS[3:] == ("held_out_best", "held_out_best_so_far")
    measured = np.flatnonzero(~np.isnan(h[:, 3]))
    assert measured.tolist() == [0, 5, 10]
    assert np.array_equal(np.isnan(h[:, 3]), np.isnan(h[:, 4]))
    assert np.isfinite(h[:, :3]).all()
    held = FitnessEvaluator(cfg, ga_held_out_starts(cfg))
    assert held.starts.shape == (40, 2)
    # the held-out value of the best-so-far genome, recomputed, is the last one recorded
    assert h[10, 4] == s.best_held_out == held(s.best_genome[None, :])[0]
    with (tmp_path / "history.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == ["generation", *HISTORY_COLUMNS]
    assert rows[5]["held_out_best"] != "" and rows[6]["held_out_best"] == ""
    assert float(rows[10]["held_out_best_so_far"]) == h[10, 4]
    from controllers.pavlovian import load_genome

    meta = load_genome(tmp_path / "best_genome.npz")[2]
    assert meta["held_out_fitness"] == s.best_held_out
    assert meta["starts"] == "fixed" and meta["episodes"] == 28


def test_no_held_out(tmp_path: Path) -> None:
    cfg = dataclasses.replace(SMALL, held_out_every=0)
    s = evolve(cfg, tmp_path, progress=False)
    assert np.isnan(s.history[:, 3:]).all() and s.best_held_out == -np.inf


def test_held_out_starts_are_their_own_stream() -> None:
    cfg = EvolutionConfig(held_out_starts=200)
    held = ga_held_out_starts(cfg)
    assert held.shape == (200, 2) and np.array_equal(held, ga_held_out_starts(cfg))
    assert not np.array_equal(held, ga_held_out_starts(dataclasses.replace(cfg, seed=1)))
    # other seed streams than the training draws (fixed and every redrawn generation)
    streams = [np.random.SeedSequence([cfg.seed, 28])] + [
        redrawn_starts_seed(cfg, g) for g in range(50)
    ]
    held_state = held_out_seed(cfg).generate_state(8).tolist()
    assert all(s.generate_state(8).tolist() != held_state for s in streams)
    # the first training draws are not the held-out list (pairs may coincide by chance)
    for train in (evaluation_starts(cfg), *(redrawn_starts(cfg, g) for g in range(5))):
        assert not np.array_equal(train, held[: len(train)])
        assert (train != held[: len(train)]).any(axis=1).mean() > 0.8
    # and not the 1000-start test set of assess-pavlovian
    from scenarios.studies.pavlovian import held_out_starts

    test = held_out_starts(cfg.world_config, 200, cfg.seed)
    assert (test != held).any(axis=1).mean() > 0.8


def test_redraw_draws_new_starts_deterministically(tmp_path: Path) -> None:
    cfg = dataclasses.replace(SMALL, starts="redraw", held_out_every=4, held_out_starts=30)
    a, b = redrawn_starts(cfg, 0), redrawn_starts(cfg, 1)
    assert a.shape == (28, 2) and not np.array_equal(a, b)
    assert np.array_equal(a, redrawn_starts(cfg, 0))
    assert not np.array_equal(a, evaluation_starts(cfg))
    seen: list[np.ndarray] = []

    def record(gen: int, fit: np.ndarray) -> None:
        seen.append(fit.copy())

    s1 = evolve(cfg, tmp_path / "a", progress=False, on_generation=record)
    s2 = evolve(cfg, tmp_path / "b", progress=False)
    assert np.array_equal(s1.best_genome, s2.best_genome)
    assert np.array_equal(s1.population, s2.population)
    assert np.array_equal(s1.history, s2.history, equal_nan=True)
    # the first generation's fitness is the one on generation 0's redrawn starts
    ev = FitnessEvaluator(cfg, redrawn_starts(cfg, 0))
    init = np.random.default_rng(np.random.SeedSequence([cfg.seed, 500]))
    pop0 = init.uniform(-cfg.init_range, cfg.init_range, (cfg.population, cfg.genome_length))
    assert np.array_equal(seen[0], ev(pop0))
    # another seed, another run
    s3 = evolve(dataclasses.replace(cfg, seed=4), tmp_path / "c", progress=False)
    assert not np.array_equal(s1.best_genome, s3.best_genome)
    # best so far: the generation-best genome of the highest held-out fitness (earliest on ties)
    h = s1.history
    measured = np.flatnonzero(~np.isnan(h[:, 3]))
    assert measured.tolist() == [0, 4, 8]
    assert s1.best_held_out == np.nanmax(h[:, 3]) == h[measured[-1], 4]
    assert np.array_equal(h[measured, 4], np.maximum.accumulate(h[measured, 3]))
    held = FitnessEvaluator(cfg, ga_held_out_starts(cfg))
    assert held(s1.best_genome[None, :])[0] == s1.best_held_out


def test_checkpoint_of_the_old_format_is_refused_by_name(tmp_path: Path) -> None:
    evolve(SMALL, tmp_path, progress=False, stop_after=5)
    ck = tmp_path / "checkpoint.npz"
    with np.load(ck) as z:
        arrays = {k: np.array(z[k]) for k in z.files}
    arrays["format"] = np.array("robotsim-ga-checkpoint/1")
    np.savez(ck, **arrays)  # type: ignore[arg-type]
    with pytest.raises(WeightsError, match="another format"):
        load_checkpoint(ck, SMALL)


def test_assessment_replays_the_genome_s_own_training_starts(tmp_path: Path) -> None:
    from scenarios.studies.pavlovian import genome_summary

    cfg = dataclasses.replace(SMALL, episodes=40, generations=3)
    s = evolve(cfg, tmp_path / "fixed40", progress=False)
    res = genome_summary(tmp_path / "fixed40" / "best_genome.npz", n=20)
    assert res["check"]["training_fitness_recomputed"] == s.best_fitness
    assert res["pavlovian_training"]["fitness"] == pytest.approx(s.best_fitness)
    red = dataclasses.replace(cfg, starts="redraw", episodes=28)
    evolve(red, tmp_path / "redraw", progress=False)
    res = genome_summary(tmp_path / "redraw" / "best_genome.npz", n=20)
    assert "pavlovian_training" not in res and "check" not in res
    assert res["meta"]["starts"] == "redraw"


def test_redraw_without_held_out_keeps_the_last_best(tmp_path: Path) -> None:
    cfg = dataclasses.replace(SMALL, starts="redraw", held_out_every=0)
    last: list[np.ndarray] = []
    s = evolve(cfg, tmp_path, progress=False, on_generation=lambda g, f: last.append(f.copy()))
    assert s.best_fitness == last[-1].max() == s.history[-1, 0]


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
        ({"population": 10, "elites": 10}, "population (10) must be larger than the 10 elites"),
        ({"mutation_rate": 1.5}, "mutation_rate must be <= 1.0"),
        ({"starts": "random"}, "EvolutionConfig.starts must be 'fixed' or 'redraw'"),
        ({"starts": 1}, "EvolutionConfig.starts must be 'fixed' or 'redraw'"),
        ({"episodes": 0}, "EvolutionConfig.episodes must be >= 1"),
        ({"held_out_every": -1}, "EvolutionConfig.held_out_every must be >= 0"),
        ({"held_out_every": 1.5}, "EvolutionConfig.held_out_every must be an integer"),
        ({"held_out_starts": 0}, "EvolutionConfig.held_out_starts must be >= 1"),
    ],
)
def test_bad_evolution_config(kw: dict[str, int], needle: str) -> None:
    from robotsim.config import ConfigError

    with pytest.raises(ConfigError) as err:
        EvolutionConfig(**kw)  # type: ignore[arg-type]
    assert needle in str(err.value)


def test_rank_roulette_weights_and_option() -> None:
    from controllers.evolution import roulette_weights

    w = roulette_weights(np.array([-3.0, -1.0, -1.0, -2.0]), "rank")
    # ranks 1 (worst), 3.5 and 3.5 (a tie shares the mean of ranks 3 and 4), 2
    assert np.allclose(w, np.array([1.0, 3.5, 3.5, 2.0]) / 10.0)
    assert np.allclose(roulette_weights(np.array([-3.0, -1.0])), [0.0, 1.0])
    with pytest.raises(ConfigError, match=r"EvolutionConfig\.roulette must be"):
        EvolutionConfig(roulette="tournament")  # type: ignore[arg-type]
    a = EvolutionConfig(population=12, generations=3, episodes=3, steps=20, roulette="rank")
    assert a.digest != dataclasses.replace(a, roulette="shift").digest
