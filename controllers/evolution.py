"""Neuroevolution of the Pavlovian net: the paper's genetic algorithm (Sec. III-B, IV).

* value encoding, initial genes U[-0.1, 0.1], population 500, 15000 generations;
* single-point crossover with probability 0.9;
* per-gene additive mutation with probability 0.1, increment U[-0.2, 0.2];
* roulette-wheel selection with 4 elites (copied unchanged). Roulette needs
  positive weights, so the weights are the fitnesses shifted by the worst one
  (``w = f - min f``; the worst individual gets weight 0; all equal -> uniform);
* fitness = mean reward over 28 fixed episodes x 80 steps, the starts drawn once
  from the seed and kept; steps after an escape count 0.

Options that are not the paper's (the defaults are): ``episodes`` other than 28,
``starts = "redraw"`` (new starts each generation from a seeded stream). Every
``held_out_every`` generations the generation's best genome and the best-so-far
genome are also scored on ``held_out_starts`` held-out starts drawn once from a
stream of their own (``SeedSequence([seed, 2000])``): the GA's random stream,
hence its trajectory, does not depend on them, and the held-out set is neither the
training list nor the 1000-start test set of ``robotsim assess-pavlovian``
(``SeedSequence([seed, 1000])``).

Fitness is computed without torch: on a static map the net's input depends only
on the prey's and the predator's areas, so each genome is evaluated lazily as a
policy table inside a numba kernel that plays the 28 episodes with the HexWorld
kernel (both cores, one genome per task). A test proves the fitness equals a
step-by-step run of :class:`~controllers.pavlovian_net.PavlovianNet` on HexWorld.
"""

from __future__ import annotations

import csv
import dataclasses
import hashlib
import json
import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numba
import numpy as np

from controllers.pavlovian import WeightsError, genome_length, save_genome
from robotsim import hexkernel as K
from robotsim.areas import N_ACTIONS, N_AREAS
from robotsim.config import (
    MAX_COUNT,
    MAX_SEED,
    MAX_STEPS,
    ConfigError,
    check_nested,
    check_range,
    to_mapping,
)
from robotsim.files import atomic_path, load_npz
from robotsim.hexworld import HexWorld, WorldConfig, world_tables
from robotsim.progress import bar as tqdm

CHECKPOINT_FORMAT = "robotsim-ga-checkpoint/2"
HISTORY_COLUMNS = ("best", "mean", "worst", "held_out_best", "held_out_best_so_far")
"""Columns of :attr:`EvolutionState.history` (one row per generation).

``best``, ``mean``, ``worst``: training fitness of the generation; ``held_out_best``:
held-out fitness of the generation's best genome; ``held_out_best_so_far``: held-out
fitness of the best-so-far genome after that generation. The two held-out columns
are NaN on generations where held-out fitness is not measured."""
STARTS = ("fixed", "redraw")


@dataclass(frozen=True)
class EvolutionConfig:
    """The genetic algorithm of Sec. III-B."""

    population: int = 500
    """Individuals per generation (the paper: 500; more than the elites)."""
    generations: int = 15000
    """Generations to evolve for (the paper: 15000)."""
    elites: int = 4
    init_range: float = 0.1
    """Initial genes ~ U[-init_range, init_range]."""
    crossover_rate: float = 0.9
    mutation_rate: float = 0.1
    """Probability that a gene is mutated."""
    mutation_range: float = 0.2
    """Mutation increment ~ U[-mutation_range, mutation_range]."""
    episodes: int = 28
    """Evaluation episodes per genome (the paper: 28)."""
    roulette: Literal["shift", "rank"] = "shift"
    """Roulette-wheel weights (fitness is <= 0, so the paper's roulette needs a reading):
    ``shift``, w = f - min f (the worst gets 0); ``rank``, w = the rank from 1 (worst)
    to N (best), ties sharing their mean rank."""
    starts: Literal["fixed", "redraw"] = "fixed"
    """``fixed``: the starts are drawn once from the seed and kept (the paper);
    ``redraw``: each generation plays new starts from a seeded stream (the same for
    a seed). With ``redraw`` fitnesses of different generations are not comparable,
    so the best-so-far genome is the generation-best genome with the highest
    held-out fitness among the generations where it is measured (the last
    generation's best if ``held_out_every = 0``)."""
    held_out_every: int = 100
    """Generations between held-out measurements (0: none)."""
    held_out_starts: int = 200
    """Held-out starts the GA measures on (a stream of their own)."""
    steps: int = 80
    """Steps per evaluation episode."""
    hidden_layers: tuple[int, ...] = (10,)
    """Hidden layer sizes of the net (the paper: one layer; size not given)."""
    seed: int = 0
    """Seed of the GA's random stream (its starts and held-out starts have streams of their own)."""
    map: str = "paper"
    """Built-in map name or path to a map TOML file the net is evolved on."""
    world: WorldConfig = field(default_factory=WorldConfig)
    """Task settings other than the map and the step limit (taken from above)."""
    checkpoint_every: int = 250
    """Generations between checkpoints."""

    def __post_init__(self) -> None:
        check_nested(self)
        check_range(self, "population", 2, MAX_COUNT)
        check_range(self, "generations", 1, MAX_COUNT)
        check_range(self, "elites", 0, MAX_COUNT)
        if self.elites >= self.population:
            raise ConfigError(
                f"EvolutionConfig.population ({self.population}) must be larger than the "
                f"{self.elites} elites the GA keeps each generation"
            )
        check_range(self, "init_range", 0.0, 1e6, low_open=True)
        check_range(self, "crossover_rate", 0.0, 1.0)
        check_range(self, "mutation_rate", 0.0, 1.0)
        check_range(self, "mutation_range", 0.0, 1e6)
        check_range(self, "episodes", 1, MAX_COUNT)
        if self.roulette not in ("shift", "rank"):
            raise ConfigError(
                f"EvolutionConfig.roulette must be 'shift' or 'rank', got {self.roulette!r}"
            )
        if self.starts not in STARTS:
            raise ConfigError(
                f"EvolutionConfig.starts must be 'fixed' or 'redraw', got {self.starts!r}"
            )
        check_range(self, "held_out_every", 0, MAX_COUNT)
        check_range(self, "held_out_starts", 1, MAX_COUNT)
        check_range(self, "steps", 1, MAX_STEPS)
        check_range(self, "seed", 0, MAX_SEED)
        check_range(self, "checkpoint_every", 1, MAX_COUNT)
        if len(self.hidden_layers) > 2 or any(not 0 < h <= 1000 for h in self.hidden_layers):
            raise ConfigError(
                f"EvolutionConfig.hidden_layers must be 0 to 2 sizes of 1..1000 neurons, got {self.hidden_layers}"
            )

    @property
    def world_config(self) -> WorldConfig:
        """The evaluation world: the map, and ``steps`` as the step limit."""

        return dataclasses.replace(self.world, map=self.map, max_steps=self.steps)

    @property
    def genome_length(self) -> int:
        """Genes per individual for these hidden layers."""
        return genome_length(self.hidden_layers)

    @property
    def digest(self) -> str:
        """Hash of everything that determines the run except ``generations`` and checkpointing."""
        d = to_mapping(self)
        d.pop("generations")
        d.pop("checkpoint_every")
        d["map_digest"] = self.world_config.arena.digest
        return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()[:16]


# -- fitness ---------------------------------------------------------------------------------
@numba.njit(cache=True)
def _forward(g: np.ndarray, active: np.ndarray, hidden: np.ndarray, scratch: np.ndarray) -> int:
    """Argmax of the net of genome ``g`` for the input whose 9 one-hot indices are ``active``.

    Reads the weights straight from the genome in its neuron-by-neuron layout (see
    :mod:`controllers.pavlovian`), so no decoding is needed.
    """
    n_in = 27
    depth = len(hidden)
    out = scratch[:N_ACTIONS]
    if depth == 0:
        for k in range(N_ACTIONS):
            base = k * (n_in + 1)
            acc = 0.0
            for i in range(len(active)):
                acc += g[base + active[i]]
            out[k] = acc + g[base + n_in]
    elif depth == 1:
        h = hidden[0]
        block = n_in + 1 + N_ACTIONS
        for k in range(N_ACTIONS):
            out[k] = 0.0
        for j in range(h):
            base = j * block
            acc = 0.0
            for i in range(len(active)):
                acc += g[base + active[i]]
            act = 1.0 / (1.0 + math.exp(-(acc + g[base + n_in])))
            for k in range(N_ACTIONS):
                out[k] += g[base + n_in + 1 + k] * act
        for k in range(N_ACTIONS):
            out[k] += g[h * block + k]
    else:
        h1, h2 = hidden[0], hidden[1]
        first = scratch[N_ACTIONS : N_ACTIONS + h1]
        for j in range(h1):
            base = j * (n_in + 1)
            acc = 0.0
            for i in range(len(active)):
                acc += g[base + active[i]]
            first[j] = 1.0 / (1.0 + math.exp(-(acc + g[base + n_in])))
        off = h1 * (n_in + 1)
        block = h1 + 1 + N_ACTIONS
        for k in range(N_ACTIONS):
            out[k] = 0.0
        for m in range(h2):
            base = off + m * block
            acc = 0.0
            for i in range(h1):
                acc += g[base + i] * first[i]
            act = 1.0 / (1.0 + math.exp(-(acc + g[base + h1])))
            for k in range(N_ACTIONS):
                out[k] += g[base + h1 + 1 + k] * act
        for k in range(N_ACTIONS):
            out[k] += g[off + h2 * block + k]
    best = 0
    for k in range(1, N_ACTIONS):
        if out[k] > out[best]:
            best = k
    return best


@numba.njit(cache=True, parallel=True)
def _fitness(k, starts, n_steps, active, hidden, pop, out):
    tiles, pairs, centres, target, levels = k.tiles, k.pairs, k.centres, k.target, k.levels
    escape, max_steps, prey_moves, alternating = k.escape, k.max_steps, k.prey_moves, k.alternating
    n_ep = starts.shape[0]
    n_scratch = N_ACTIONS + (hidden[0] if len(hidden) > 0 else 0)
    for p in numba.prange(pop.shape[0]):
        g = pop[p]
        policy = np.full(N_AREAS * N_AREAS, -1, dtype=np.int64)
        scratch = np.empty(n_scratch)
        total = 0.0
        for e in range(n_ep):
            prey, pred = starts[e, 0], starts[e, 1]
            for t in range(n_steps):
                key = tiles[prey, 0] * N_AREAS + tiles[pred, 0]
                a = policy[key]
                if a < 0:
                    a = _forward(g, active[key], hidden, scratch)
                    policy[key] = a
                prey, pred, code, word = K.step(
                    tiles,
                    pairs,
                    centres,
                    target,
                    escape,
                    max_steps,
                    prey_moves,
                    alternating,
                    prey,
                    pred,
                    t,
                    a,
                )
                total += K.reward_of(levels, word)
                if code != 0:
                    break  # later steps count 0
        out[p] = total / (n_ep * n_steps)


class FitnessEvaluator:
    """Fitness of genomes on fixed starts (the batch world, lazily tabulated policies)."""

    def __init__(self, config: EvolutionConfig, starts: np.ndarray | None = None) -> None:
        self.config = config
        world = config.world_config
        self.world = world
        self.kernel = K.make_kernel(world)
        t = world_tables(world.grid, world.start_max_distance, world.predator_wins_area)
        nb = t.neighbourhood.reshape(N_AREAS * N_AREAS, -1)
        self.active = np.stack([np.flatnonzero(row) for row in nb]).astype(np.int64)  # (2401, 9)
        if starts is None:
            starts = evaluation_starts(config)
        self.starts = np.asarray(starts, dtype=np.int64)
        self.hidden = np.asarray(config.hidden_layers, dtype=np.int64)

    def __call__(self, population: np.ndarray) -> np.ndarray:
        pop = np.ascontiguousarray(np.atleast_2d(population), dtype=np.float64)
        if pop.shape[1] != self.config.genome_length:
            raise ValueError(
                f"genomes have {pop.shape[1]} genes, expected {self.config.genome_length}"
            )
        out = np.empty(len(pop))
        _fitness(self.kernel, self.starts, self.config.steps, self.active, self.hidden, pop, out)
        return out


def evaluation_starts(config: EvolutionConfig) -> np.ndarray:
    """The fixed evaluation starts: drawn once from the seed (Sec. III-B), ``(episodes, 2)``."""
    seq = np.random.SeedSequence([config.seed, 28])
    return HexWorld(config.world_config, np.random.default_rng(seq)).draw_starts(config.episodes)


def redrawn_starts_seed(config: EvolutionConfig, generation: int) -> np.random.SeedSequence:
    """The stream of generation ``generation``'s starts with ``starts = "redraw"``."""
    return np.random.SeedSequence([config.seed, 29], spawn_key=(generation,))


def redrawn_starts(config: EvolutionConfig, generation: int) -> np.ndarray:
    """``starts = "redraw"``: generation ``generation``'s own starts, ``(episodes, 2)``."""
    rng = np.random.default_rng(redrawn_starts_seed(config, generation))
    return HexWorld(config.world_config, rng).draw_starts(config.episodes)


def held_out_seed(config: EvolutionConfig) -> np.random.SeedSequence:
    """The held-out starts' stream: not the training starts' (fixed or redrawn) nor the GA's."""
    return np.random.SeedSequence([config.seed, 2000])


def ga_held_out_starts(config: EvolutionConfig) -> np.ndarray:
    """The held-out starts the GA measures on, ``(held_out_starts, 2)``, drawn once."""
    rng = np.random.default_rng(held_out_seed(config))
    return HexWorld(config.world_config, rng).draw_starts(config.held_out_starts)


# -- the genetic algorithm ---------------------------------------------------------------------
def roulette_weights(fitness: np.ndarray, kind: str = "shift") -> np.ndarray:
    """Selection probabilities: fitness shifted by the worst (w = f - min f), normalised;
    ``kind = "rank"``: proportional to the rank (1 = worst), ties sharing their mean rank."""
    if kind == "rank":
        order = np.argsort(fitness, kind="stable")
        ranks = np.empty(len(fitness))
        ranks[order] = np.arange(1, len(fitness) + 1)
        _, inverse = np.unique(fitness, return_inverse=True)
        ranks = (np.bincount(inverse, weights=ranks) / np.bincount(inverse))[inverse]
        return ranks / ranks.sum()
    w = fitness - fitness.min()
    total = w.sum()
    if not total > 0:
        return np.full(len(fitness), 1.0 / len(fitness))
    return w / total


def select(
    fitness: np.ndarray, n: int, rng: np.random.Generator, kind: str = "shift"
) -> np.ndarray:
    """``n`` parent indices by roulette wheel."""
    cdf = np.cumsum(roulette_weights(fitness, kind))
    cdf[-1] = 1.0
    return np.searchsorted(cdf, rng.random(n), side="right").clip(0, len(fitness) - 1)


def crossover(parents: np.ndarray, rate: float, rng: np.random.Generator) -> np.ndarray:
    """Single-point crossover of consecutive pairs (rows 0-1, 2-3, ...), each with probability ``rate``."""
    kids = parents.copy()
    n_pairs, g = len(parents) // 2, parents.shape[1]
    do = rng.random(n_pairs) < rate
    cuts = rng.integers(1, g, size=n_pairs)
    for i in np.flatnonzero(do):
        c = cuts[i]
        a, b = 2 * i, 2 * i + 1
        kids[a, c:], kids[b, c:] = parents[b, c:], parents[a, c:]
    return kids


def mutate(genes: np.ndarray, rate: float, scale: float, rng: np.random.Generator) -> np.ndarray:
    """Add U[-scale, scale] to each gene with probability ``rate`` (in place; returns the mask count).

    The mutated positions are a Bernoulli(rate) process over the flattened genes,
    drawn by geometric gaps (the same distribution, ~1/rate times fewer draws).
    """
    flat = genes.reshape(-1)
    n = len(flat)
    if rate <= 0 or n == 0:
        return np.zeros(0, dtype=np.int64)
    positions: list[np.ndarray] = []
    start = -1
    while True:
        m = int(n * rate + 6 * math.sqrt(n * rate) + 16)
        pos = start + np.cumsum(rng.geometric(rate, size=m))
        if pos[-1] >= n:
            positions.append(pos[pos < n])
            break
        positions.append(pos)
        start = int(pos[-1])
    where = np.concatenate(positions)
    flat[where] += rng.uniform(-scale, scale, size=len(where))
    return where


def next_generation(
    pop: np.ndarray, fitness: np.ndarray, cfg: EvolutionConfig, rng: np.random.Generator
) -> np.ndarray:
    """Elites unchanged, then roulette-selected pairs, crossed over and mutated."""
    order = np.argsort(-fitness, kind="stable")
    elites = pop[order[: cfg.elites]]
    n_kids = cfg.population - cfg.elites
    n_parents = n_kids + (n_kids % 2)
    parents = pop[select(fitness, n_parents, rng, cfg.roulette)]
    kids = crossover(parents, cfg.crossover_rate, rng)[:n_kids]
    mutate(kids, cfg.mutation_rate, cfg.mutation_range, rng)
    return np.concatenate([elites, kids])


# -- the run: checkpoints and resume --------------------------------------------------------
@dataclass
class EvolutionState:
    """Everything needed to continue a run after generation ``generation - 1``."""

    generation: int
    population: np.ndarray
    rng_state: dict[str, Any]
    best_genome: np.ndarray
    best_fitness: float
    history: np.ndarray
    """``(generation, 5)``: the columns of :data:`HISTORY_COLUMNS`, one row per generation."""
    best_held_out: float = -math.inf
    """Held-out fitness of the best-so-far genome at the last measurement (-inf: none yet)."""


def _save_checkpoint(path: Path, cfg: EvolutionConfig, state: EvolutionState) -> None:
    with atomic_path(path) as tmp, tmp.open("wb") as fh:
        np.savez(
            fh,
            format=np.array(CHECKPOINT_FORMAT),
            digest=np.array(cfg.digest),
            generation=np.array(state.generation),
            population=state.population,
            rng_state=np.array(json.dumps(state.rng_state)),
            best_genome=state.best_genome,
            best_fitness=np.array(state.best_fitness),
            best_held_out=np.array(state.best_held_out),
            history=state.history,
        )
        fh.flush()
        os.fsync(fh.fileno())


def load_checkpoint(path: Path, cfg: EvolutionConfig) -> EvolutionState:
    """Read a checkpoint and check that it belongs to ``cfg``; clear errors otherwise."""
    if not Path(path).exists():
        raise WeightsError(f"no checkpoint at {path}")
    d = load_npz(path, "GA checkpoint", WeightsError)
    needed = {
        "format",
        "digest",
        "generation",
        "population",
        "rng_state",
        "best_genome",
        "best_fitness",
        "history",
    }
    fmt = str(d.get("format", ""))
    if fmt.startswith("robotsim-ga-checkpoint/") and fmt != CHECKPOINT_FORMAT:
        raise WeightsError(
            f"{path} is a GA checkpoint of another format ({fmt}; this version reads "
            f"{CHECKPOINT_FORMAT}, which records held-out fitness): start a new run in another folder"
        )
    needed.add("best_held_out")
    if fmt != CHECKPOINT_FORMAT or not needed <= set(d):
        raise WeightsError(f"{path} is not a GA checkpoint")
    stored = d["population"]
    if stored.ndim == 2 and stored.shape != (cfg.population, cfg.genome_length):
        raise WeightsError(
            f"checkpoint {path} holds a population of {stored.shape[0]} genomes of {stored.shape[1]} "
            f"genes; this run asks for {cfg.population} of {cfg.genome_length}: resume with the "
            "--population and --hidden it was started with"
        )
    if str(d["digest"]) != cfg.digest:
        raise WeightsError(
            f"checkpoint {path} belongs to another evolution config (digest {d['digest']}, this run {cfg.digest}); "
            "use another --out folder or the same settings"
        )

    def real(name: str, shape: tuple[int, ...]) -> np.ndarray:
        arr = d[name]
        if arr.dtype.kind not in "fiu" or arr.shape != shape or not np.isfinite(arr).all():
            raise WeightsError(
                f"checkpoint {path}: {name!r} must be finite real numbers of shape {shape}, "
                f"got {arr.dtype} {arr.shape}"
            )
        return arr.astype(np.float64)

    pop = real("population", (cfg.population, cfg.genome_length))
    gen_arr = d["generation"]
    if gen_arr.dtype.kind not in "iu" or gen_arr.shape != () or int(gen_arr) < 0:
        raise WeightsError(
            f"checkpoint {path}: 'generation' must be a non-negative integer, got {gen_arr!r}"
        )
    if int(gen_arr) > cfg.generations:
        raise WeightsError(
            f"checkpoint {path} is at generation {int(gen_arr)}, past the {cfg.generations} "
            f"generations asked for; resume with --generations {int(gen_arr)} or more"
        )
    gen = int(gen_arr)
    n_cols = len(HISTORY_COLUMNS)
    hist_arr = d["history"]
    if (
        hist_arr.dtype.kind != "f"
        or hist_arr.shape != (gen, n_cols)
        or not np.isfinite(hist_arr[:, :3]).all()
        or np.isinf(hist_arr[:, 3:]).any()
    ):
        raise WeightsError(
            f"checkpoint {path}: 'history' must be real numbers of shape {(gen, n_cols)} "
            f"(training columns finite, held-out columns finite or NaN), got {hist_arr.dtype} "
            f"{hist_arr.shape}"
        )
    hist = hist_arr.astype(np.float64)
    best = real("best_genome", (cfg.genome_length,))
    raw_best = d["best_fitness"]
    if (
        raw_best.shape != ()
        or raw_best.dtype.kind != "f"
        or np.isnan(raw_best)
        or raw_best == np.inf
    ):
        raise WeightsError(f"checkpoint {path}: 'best_fitness' must be a number, got {raw_best!r}")
    best_fitness = float(raw_best)  # -inf before the first generation is scored
    raw_ho = d["best_held_out"]
    if raw_ho.shape != () or raw_ho.dtype.kind != "f" or np.isnan(raw_ho) or raw_ho == np.inf:
        raise WeightsError(f"checkpoint {path}: 'best_held_out' must be a number, got {raw_ho!r}")
    try:
        rng_state = json.loads(str(d["rng_state"]))
        np.random.PCG64(0).state = rng_state  # refuses a malformed state (the GA's generator)
    except (ValueError, TypeError, KeyError, OverflowError) as exc:
        raise WeightsError(f"checkpoint {path}: unreadable generator state ({exc})") from None
    return EvolutionState(gen, pop, rng_state, best, best_fitness, hist, float(raw_ho))


def write_history(path: Path, history: np.ndarray) -> None:
    """One row per generation, the columns of :data:`HISTORY_COLUMNS`; empty = not measured."""
    with atomic_path(path) as tmp, tmp.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["generation", *HISTORY_COLUMNS])
        for g, row in enumerate(history):
            w.writerow([g, *("" if math.isnan(v) else repr(float(v)) for v in row)])


def evolve(
    cfg: EvolutionConfig,
    out: Path,
    resume: bool = False,
    progress: bool = True,
    stop_after: int | None = None,
    on_generation: Callable[[int, np.ndarray], None] | None = None,
) -> EvolutionState:
    """Run the GA, checkpointing into ``out``; ``resume`` continues from the last checkpoint.

    The best-so-far genome: with ``starts = "fixed"`` (the paper) the genome of the
    highest training fitness over all generations (the first on ties); with
    ``starts = "redraw"`` training fitnesses of different generations were measured
    on different starts, so it is the generation-best genome of the highest held-out
    fitness over the generations where held-out fitness is measured (the earliest on
    ties), or, with ``held_out_every = 0``, the last generation's best genome.
    Held-out fitness never feeds back into selection, so it leaves the GA's random
    stream and population untouched.

    ``stop_after`` stops (after checkpointing) once that many generations are done,
    as an interruption would; tests use it.
    """

    ckpt = out / "checkpoint.npz"
    evaluator = FitnessEvaluator(cfg)
    held_eval = FitnessEvaluator(cfg, ga_held_out_starts(cfg)) if cfg.held_out_every else None
    if resume:
        if not ckpt.exists():
            raise WeightsError(
                f"--resume: no checkpoint in {out} (nothing to resume; run without --resume)"
            )
        state = load_checkpoint(ckpt, cfg)
        rng = np.random.default_rng(np.random.SeedSequence([cfg.seed, 500]))
        rng.bit_generator.state = state.rng_state  # continue exactly where the run stopped
    else:
        if ckpt.exists():
            raise WeightsError(
                f"{out} already holds a checkpoint; pass --resume to continue it or choose another folder"
            )
        ss = np.random.SeedSequence([cfg.seed, 500])
        rng = np.random.default_rng(ss)
        pop = rng.uniform(-cfg.init_range, cfg.init_range, (cfg.population, cfg.genome_length))
        state = EvolutionState(
            0,
            pop,
            dict(rng.bit_generator.state),
            pop[0].copy(),
            -math.inf,
            np.zeros((0, len(HISTORY_COLUMNS))),
        )
    out.mkdir(parents=True, exist_ok=True)  # only now: a refused run leaves no folder behind
    history = list(state.history)
    pop, best_g, best_f = state.population, state.best_genome, state.best_fitness
    best_ho = state.best_held_out
    bar = tqdm(
        total=cfg.generations,
        initial=state.generation,
        desc="evolve",
        unit="gen",
        disable=not progress,
    )
    t0 = time.perf_counter()
    gen = state.generation
    redraw = cfg.starts == "redraw"
    nan = math.nan

    def held(genome: np.ndarray) -> float:
        assert held_eval is not None
        return float(held_eval(genome[None, :])[0])

    def snapshot() -> EvolutionState:
        hist = np.asarray(history, dtype=np.float64).reshape(-1, len(HISTORY_COLUMNS))
        return EvolutionState(
            gen, pop, dict(rng.bit_generator.state), best_g, best_f, hist, best_ho
        )

    while gen < cfg.generations:
        if redraw:
            evaluator.starts = redrawn_starts(cfg, gen)
        fit = evaluator(pop)
        i = int(np.argmax(fit))
        measure = held_eval is not None and gen % cfg.held_out_every == 0
        ho_gen = ho_so_far = nan
        if not redraw:
            if fit[i] > best_f:
                best_f, best_g = float(fit[i]), pop[i].copy()
            if measure:
                ho_gen = held(pop[i])
                ho_so_far = ho_gen if np.array_equal(best_g, pop[i]) else held(best_g)
                best_ho = ho_so_far
        elif measure:
            ho_gen = held(pop[i])
            if ho_gen > best_ho:
                best_ho, best_f, best_g = ho_gen, float(fit[i]), pop[i].copy()
            ho_so_far = best_ho
        elif held_eval is None:
            best_f, best_g = float(fit[i]), pop[i].copy()  # the last generation's best
        history.append((float(fit.max()), float(fit.mean()), float(fit.min()), ho_gen, ho_so_far))
        if on_generation is not None:
            on_generation(gen, fit)
        pop = next_generation(pop, fit, cfg, rng)
        gen += 1
        bar.update(1)
        if gen % 10 == 0 or gen == cfg.generations:
            bar.set_postfix(best=f"{best_f:.4f}", mean=f"{history[-1][1]:.4f}")
        stopping = stop_after is not None and gen >= stop_after
        if gen % cfg.checkpoint_every == 0 or gen == cfg.generations or stopping:
            state = snapshot()
            _save_checkpoint(ckpt, cfg, state)
            write_history(out / "history.csv", state.history)
        if stopping:
            break
    bar.close()
    state = snapshot()
    if gen == cfg.generations:
        meta: dict[str, Any] = {
            "fitness": best_f,
            "generations": cfg.generations,
            "population": cfg.population,
            "seed": cfg.seed,
            "map": cfg.map,
            "digest": cfg.digest,
            "episodes": cfg.episodes,
            "starts": cfg.starts,
            "seconds_this_session": round(time.perf_counter() - t0, 1),
        }
        if held_eval is not None:
            meta["held_out_fitness"] = held(best_g)
            meta["held_out_starts"] = cfg.held_out_starts
        save_genome(out / "best_genome.npz", best_g, cfg.hidden_layers, meta)
    return state
