"""How good is an evolved Pavlovian net? Held-out starts, baselines, the fitness curve, depth.

* :func:`held_out` plays the net, a random prey and the hand-written heuristic on
  the same held-out starts (``SeedSequence([seed, 1000])``: neither the GA's
  training starts nor the held-out starts the GA itself measures on), episodes of
  the GA's length, and reports the GA's fitness (mean reward over all 80 step
  slots, slots after an escape count 0) and the mean fear per step actually played.
  The heuristic is an upper reference, not a peer of the net: it reads the exact
  tiles and simulates each move with the world's own rules, while the net sees the
  27 category bits of its 3x3 neighbourhood.
* :func:`plot_history` draws the GA's convergence like the left panel of Fig. 3,
  with the held-out fitness the GA records beside the training fitness.
* :func:`depth_study` evolves nets without a hidden layer, with the default one and
  with two, at one scale, and compares them on training and held-out starts (the
  paper's two side remarks at the end of Sec. III-B).
"""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from controllers.base import Controller, RandomController
from controllers.evolution import (
    HISTORY_COLUMNS,
    EvolutionConfig,
    FitnessEvaluator,
    evaluation_starts,
    evolve,
)
from controllers.heuristic import EscapeHeuristic
from controllers.pavlovian import WeightsError, load_genome
from controllers.pavlovian_net import PavlovianNet
from robotsim.files import atomic_path
from robotsim.hexworld import HexWorld, WorldConfig
from robotsim.maps import builtin_maps
from robotsim.percept import Termination
from scenarios.engines.objects import play_objects


def held_out_starts(config: WorldConfig, n: int, seed: int) -> np.ndarray:
    """``n`` starts drawn from a stream distinct from the GA's training starts."""
    return HexWorld(
        config, np.random.default_rng(np.random.SeedSequence([seed, 1000]))
    ).draw_starts(n)


def play(controller: Controller, config: WorldConfig, starts: np.ndarray) -> dict[str, float]:
    """Play one episode from each start; the GA's fitness and plain episode statistics."""
    world = HexWorld(config, np.random.default_rng(0))
    ep, _ = play_objects(controller, world, len(starts), starts=starts, learn=False)
    escaped = int(np.isin(ep.reason, (int(Termination.ESCAPED_DISTANCE), int(Termination.ESCAPED_HIDDEN))).sum())
    return {
        "fitness": float(ep.reward_sum.sum()) / (len(starts) * config.max_steps),
        "mean_fear_per_step": float(np.mean(ep.reward_sum / ep.steps)),
        "escape_rate": escaped / len(starts),
        "mean_steps": int(ep.steps.sum()) / len(starts),
    }


def held_out(
    genome: np.ndarray, hidden: Sequence[int], cfg: EvolutionConfig, n: int = 1000
) -> dict[str, dict[str, float]]:
    """The net against a random prey and the heuristic on ``n`` held-out starts, plus its training fitness."""
    world = cfg.world_config
    starts = held_out_starts(world, n, cfg.seed)
    net = PavlovianNet(genome, hidden)
    out = {
        "pavlovian": play(net, world, starts),
        "random": play(RandomController(np.random.default_rng(cfg.seed + 7)), world, starts),
        "heuristic": play(EscapeHeuristic(world), world, starts),
    }
    if cfg.starts == "fixed":  # redrawn starts have no one training list to replay
        out["pavlovian_training"] = play(net, world, evaluation_starts(cfg))
    return out


def read_history(path: Path) -> np.ndarray:
    """A GA ``history.csv`` as ``(rows, 6)``: generation, then :data:`~controllers.evolution.HISTORY_COLUMNS`.

    Held-out columns are NaN where not measured (or absent, in an older file).
    """

    def num(text: str | None) -> float:
        return float(text) if text else math.nan

    with path.open() as fh:
        rows = list(csv.DictReader(fh))
    return np.array(
        [[float(r["generation"]), *(num(r.get(c)) for c in HISTORY_COLUMNS)] for r in rows]
    ).reshape(-1, 1 + len(HISTORY_COLUMNS))


def plot_history(
    history: np.ndarray, out: Path, title: str = "Pavlovian module (neuroevolution)"
) -> None:
    """Fitness per generation, like the left panel of Fig. 3, with held-out fitness beside it.

    ``history``: rows of :func:`read_history` (generation first) or of
    :attr:`~controllers.evolution.EvolutionState.history` (one row per generation).
    """
    import matplotlib  # only when a figure is drawn

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # (see above)

    if history.shape[1] == 1 + len(HISTORY_COLUMNS):
        gens, cols = history[:, 0], history[:, 1:]
    else:
        gens, cols = np.arange(len(history)), history
    fig, ax = plt.subplots(figsize=(4.2, 3.2), dpi=110)
    ax.plot(gens, cols[:, 1], color="#9ecae1", lw=1.0, label="population mean (training)")
    ax.plot(gens, cols[:, 0], color="#08519c", lw=1.2, label="best (training)")
    if cols.shape[1] > 3:
        m = ~np.isnan(cols[:, 3])
        if m.any():
            ax.plot(gens[m], cols[m, 3], color="#d94801", lw=1.2, label="best, held-out starts")
    ax.set_xlabel("generation")
    ax.set_ylabel("fitness (mean reward per step)")
    ax.set_title(title, fontsize=10)
    ax.legend(loc="lower right", fontsize=8, frameon=False)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    with atomic_path(out) as tmp:
        fig.savefig(tmp)
        plt.close(fig)


def depth_study(
    out: Path, population: int, generations: int, seed: int = 0, progress: bool = True
) -> list[dict[str, Any]]:
    """Evolve linear, one-hidden-layer and two-hidden-layer nets at one scale and compare them."""
    rows = []
    for name, hidden in (
        ("linear (no hidden layer)", ()),
        ("1 hidden layer (10)", (10,)),
        ("2 hidden layers (10, 10)", (10, 10)),
    ):
        cfg = EvolutionConfig(
            population=population, generations=generations, seed=seed, hidden_layers=hidden
        )
        folder = out / ("h" + "-".join(map(str, hidden)) if hidden else "linear")
        resume = (folder / "checkpoint.npz").exists()
        state = evolve(cfg, folder, resume=resume, progress=progress)
        res = held_out(state.best_genome, hidden, cfg)
        rows.append(
            {
                "net": name,
                "genes": cfg.genome_length,
                "training_fitness": state.best_fitness,
                "held_out_fitness": res["pavlovian"]["fitness"],
                "held_out_mean_fear": res["pavlovian"]["mean_fear_per_step"],
                "held_out_escape_rate": res["pavlovian"]["escape_rate"],
            }
        )
    return rows


def genome_summary(path: Path, n: int = 1000) -> dict[str, Any]:
    """An evolved genome on ``n`` held-out starts against a random prey and the heuristic."""

    genome, hidden, meta = load_genome(path)
    seed, map_name = meta.get("seed", 0), meta.get("map", "paper")
    # the file's own metadata must not make us open arbitrary paths or fail later
    if map_name not in builtin_maps():
        raise WeightsError(f"{path}: its meta names map {map_name!r}, not a built-in map")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise WeightsError(f"{path}: its meta seed must be a non-negative integer, got {seed!r}")
    episodes, starts = meta.get("episodes", 28), meta.get("starts", "fixed")
    if isinstance(episodes, bool) or not isinstance(episodes, int) or not 1 <= episodes <= 10**6:
        raise WeightsError(
            f"{path}: its meta episodes must be an integer in 1..10^6, got {episodes!r}"
        )
    if starts not in ("fixed", "redraw"):
        raise WeightsError(f"{path}: its meta starts must be 'fixed' or 'redraw', got {starts!r}")
    cfg = EvolutionConfig(
        hidden_layers=hidden, seed=seed, map=map_name, episodes=episodes, starts=starts
    )
    res = held_out(genome, hidden, cfg, n)
    res["meta"] = meta
    if cfg.starts == "fixed":
        fit = FitnessEvaluator(cfg)(genome[None, :])[0]
        res["check"] = {"training_fitness_recomputed": float(fit)}
    return res
