"""The mechanism summaries a run stores: its step log condensed per block of episodes.

The step log (system, TD error, filters, reward per step) of a paper-scale run is too
large to keep; these binned means and shares are what the mechanism figures
(:mod:`scenarios.paper.mechanism`) and the sweeps read.
"""

from __future__ import annotations

import numpy as np

from controllers.arbitration import ArbitratorConfig

EPISODE_BIN = 100


POSITIONS = 30


POSITION_BINS = 10


SIGNALS = (
    "d_neg", "d_pos", "gate_pav", "dneg_below_pav", "fear_below_pav", "dpos_above_mb",
    "dneg_below_mb", "same", "delta_same", "reward_same", "delta_pos", "delta_neg",
)  # fmt: skip


def _bin_means(
    values: np.ndarray, bins: np.ndarray, n_bins: int, where: np.ndarray | None = None
) -> np.ndarray:
    w = np.ones(len(values)) if where is None else where.astype(np.float64)
    total = np.bincount(bins, weights=values * w, minlength=n_bins)
    count = np.bincount(bins, weights=w, minlength=n_bins)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count > 0, total / np.maximum(count, 1e-300), np.nan)


def summarise(
    episode_steps: np.ndarray,
    system: np.ndarray,
    delta: np.ndarray,
    d_pos: np.ndarray,
    d_neg: np.ndarray,
    reward: np.ndarray,
    same: np.ndarray,
    arbitrator: ArbitratorConfig,
) -> dict[str, np.ndarray]:
    """The ``mech_*`` arrays of one run (see the module docstring)."""
    steps = np.asarray(episode_steps, dtype=np.int64)
    n_eps = len(steps)
    if int(steps.sum()) != len(system):
        raise ValueError(f"step log has {len(system)} steps, the episodes {int(steps.sum())}")
    episode_of = np.repeat(np.arange(n_eps), steps)
    position = np.arange(len(system)) - np.repeat(np.cumsum(steps) - steps, steps)
    n_bins = max(1, -(-n_eps // EPISODE_BIN))
    b = episode_of // EPISODE_BIN
    c = arbitrator
    same_b = same.astype(bool)
    fear_low = reward < c.kappa_pav_r
    dneg_low = d_neg < c.kappa_pav_dneg
    gate = (d_neg < c.pav_dneg_threshold) & fear_low
    out = {
        "d_neg": _bin_means(d_neg, b, n_bins),
        "d_pos": _bin_means(d_pos, b, n_bins),
        "gate_pav": _bin_means(gate.astype(np.float64), b, n_bins),
        "dneg_below_pav": _bin_means(dneg_low.astype(np.float64), b, n_bins),
        "fear_below_pav": _bin_means(fear_low.astype(np.float64), b, n_bins),
        "dpos_above_mb": _bin_means((d_pos > c.kappa_modb_pos).astype(np.float64), b, n_bins),
        "dneg_below_mb": _bin_means((d_neg < c.kappa_modb_neg).astype(np.float64), b, n_bins),
        "same": _bin_means(same_b.astype(np.float64), b, n_bins),
        "delta_same": _bin_means(delta, b, n_bins, same_b),
        "reward_same": _bin_means(reward, b, n_bins, same_b),
        "delta_pos": _bin_means(np.maximum(delta, 0.0), b, n_bins),
        "delta_neg": _bin_means(np.minimum(delta, 0.0), b, n_bins),
    }
    arrays = {f"mech_{k}": v for k, v in out.items()}
    pb = np.minimum(episode_of * POSITION_BINS // max(n_eps, 1), POSITION_BINS - 1)
    keep = position < POSITIONS
    counts = np.zeros((POSITION_BINS, POSITIONS, 3), dtype=np.int32)
    np.add.at(counts, (pb[keep], position[keep], system[keep].astype(np.int64)), 1)
    arrays["mech_position_system"] = counts
    return arrays
