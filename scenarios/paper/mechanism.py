"""What the arbitrator sees: compact summaries of a run's step log (stored with each run).

The paper's Figs. 4 and 7 are explained by signals the per-episode table does not
hold: the filtered surprise against the kappa thresholds (Eq. 5), how often a step
leaves the aggregated state unchanged (there the TD error is about the reward
itself), and which system holds control at each step position within an episode.
:func:`~scenarios.runs.summary.summarise` reduces a run's full step log to these, in bins of episodes, so
every stored run carries them (a few kB) and the analyses never need the raw log.

Every quantity is a mean over the steps of a bin (NaN where a bin has none):

* ``d_neg``, ``d_pos``: the filters after each step's update (Eq. 4), which is what
  the next decision reads;
* ``gate_pav``: share of steps after which Eq. 5's Pavlovian test passes
  (``d_neg < kappa_pav_dneg`` and reward ``< kappa_pav_r``); ``dneg_below_pav`` and
  ``fear_below_pav`` are its two halves;
* ``dpos_above_mb``, ``dneg_below_mb``: the two halves of the model-based test;
* ``same``: share of steps with ``s' == s`` (the episode going on);
  ``delta_same`` and ``reward_same``: the mean TD error and reward on those steps;
* ``delta_pos``, ``delta_neg``: ``E[max(delta, 0)]`` and ``E[min(delta, 0)]``, the
  inputs of the two filters (their long-run means are what the filters track).

``position_system`` counts, for ``POSITION_BINS`` equal bins of episodes and the first
``POSITIONS`` step positions of each episode, the steps controlled by each system.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from controllers.arbitration import ArbitratorConfig
from scenarios.analysis.figures import DARK, LIGHT, pyplot, save_figure
from scenarios.analysis.stats import t95
from scenarios.analysis.tables import target
from scenarios.runs.summary import EPISODE_BIN, POSITION_BINS, POSITIONS

"""Episodes per row of the binned signals."""


"""Step positions within an episode kept in ``position_system``."""


"""Bins of episodes of ``position_system``."""


def pooled(runs: list[dict[str, np.ndarray]], name: str) -> np.ndarray:
    """One signal of several runs, ``(runs, bins)``."""
    return np.stack([r[f"mech_{name}"] for r in runs])


def position_shares(runs: list[dict[str, np.ndarray]], system: int) -> np.ndarray:
    """Share of control of ``system`` by episode bin and step position, pooled over runs."""
    counts = np.sum([r["mech_position_system"] for r in runs], axis=0).astype(np.float64)
    total = counts.sum(axis=2)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(total > 0, counts[..., system] / np.maximum(total, 1), np.nan)


# -- the analyses: figures and measured sentences ---------------------------------------------
def _tight(fig: Any) -> None:
    """``tight_layout`` without its warning when tiny runs leave a panel without data."""

    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="Tight layout not applied")
        fig.tight_layout()


def _band_bins(ax: Any, runs: list[dict[str, np.ndarray]], name: str, colour: str, label: str,
               scale: float = 1.0) -> None:  # fmt: skip

    v = pooled(runs, name) * scale
    x = (np.arange(v.shape[1]) + 0.5) * EPISODE_BIN
    m = np.nanmean(v, axis=0)
    ax.plot(x, m, color=colour, lw=1.1, label=label)
    if len(v) > 1:
        half = t95(len(v)) * np.nanstd(v, axis=0, ddof=1) / math.sqrt(len(v))
        ax.fill_between(x, m - half, m + half, color=colour, alpha=0.2, lw=0)


def _nanmean(v: Any) -> float:
    """Mean of the finite values; NaN (quietly) when there are none, as with too few episodes."""
    a = np.asarray(v, float)
    a = a[np.isfinite(a)]
    return float(a.mean()) if a.size else math.nan


def _mean_over(runs: list[dict[str, np.ndarray]], name: str, lo: int, hi: int | None) -> float:
    """Mean over runs of a signal's mean over episode bins [lo, hi) (bins of EPISODE_BIN)."""
    return _nanmean([_nanmean(r[f"mech_{name}"][lo:hi]) for r in runs])


def fig4_mechanism(
    arbitrator: ArbitratorConfig, runs: list[dict[str, np.ndarray]], out: Path | None, stem: str = "fig4"
) -> tuple[str, list[str]]:
    """Eq. 5's Pavlovian gate over learning in the Pavlovian + model-free runs."""

    plt = pyplot()
    c = arbitrator
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(9.5, 3.0))
    _band_bins(ax1, runs, "d_neg", DARK, "d_neg (filtered negative surprise)")
    ax1.axhline(c.kappa_pav_dneg, color="k", ls="--", lw=0.8)
    ax1.text(
        EPISODE_BIN / 2, c.kappa_pav_dneg, f" kappa_pav_dneg = {c.kappa_pav_dneg:g}", fontsize=7, va="bottom"
    )
    ax1.set_xscale("log")
    ax1.set_xlabel("episode (bins of 100)")
    ax1.set_ylabel("mean over the bin's steps")
    ax1.set_title("the gate's first test")
    ax1.legend(fontsize=7, loc="upper left")
    for name, colour, label in (
        ("fear_below_pav", LIGHT, f"fear < {c.kappa_pav_r:g}"),
        ("dneg_below_pav", DARK, f"d_neg < {c.kappa_pav_dneg:g}"),
        ("gate_pav", "#e6550d", "both: the Pavlovian system acts"),
    ):
        _band_bins(ax2, runs, name, colour, label, scale=100.0)
    ax2.set_xscale("log")
    ax2.set_xlabel("episode (bins of 100)")
    ax2.set_ylabel("% of steps")
    ax2.set_title("Eq. 5's Pavlovian test")
    ax2.legend(fontsize=7)
    _tight(fig)
    name = save_figure(fig, target(out, f"{stem}_mechanism.png"))
    n_bins = len(runs[0]["mech_d_neg"])
    early, late = (0, max(1, n_bins // 20)), (n_bins - max(1, n_bins // 4), None)
    lowest = float(np.nanmin(np.nanmean(pooled(runs, "d_neg"), axis=0)))
    notes = [
        f"Mechanism (Pavlovian + model-free, {len(runs)} runs): the mean of d_neg over a bin of "
        f"100 episodes is at its lowest {lowest:+.2f}, against kappa_pav_dneg = {c.kappa_pav_dneg:g}. "
        f"In the first {early[1] * EPISODE_BIN} episodes fear < {c.kappa_pav_r:g} on "
        f"{_mean_over(runs, 'fear_below_pav', *early):.1%} of steps, d_neg < {c.kappa_pav_dneg:g} on "
        f"{_mean_over(runs, 'dneg_below_pav', *early):.2%}, both (the Pavlovian system acts) on "
        f"{_mean_over(runs, 'gate_pav', *early):.2%}; in the last quarter "
        f"{_mean_over(runs, 'fear_below_pav', *late):.1%}, {_mean_over(runs, 'dneg_below_pav', *late):.2%} "
        f"and {_mean_over(runs, 'gate_pav', *late):.2%}."
    ]
    return name, notes


def fig7_mechanism(
    arbitrator: ArbitratorConfig,
    three: list[dict[str, np.ndarray]],
    mf_only: list[dict[str, np.ndarray]],
    out: Path | None,
    stem: str = "fig7",
) -> tuple[str, list[str]]:
    """Why the planner keeps control: the surprise filters against Eq. 5's model-based
    thresholds, self-transitions of a converged model-free run, and the model-free
    share by step position within an episode."""

    plt = pyplot()
    c = arbitrator
    fig, (ax1, ax2, ax3) = plt.subplots(1, 3, figsize=(12.5, 3.1))
    _band_bins(ax1, three, "d_pos", DARK, "d_pos (all three)")
    _band_bins(ax1, three, "d_neg", LIGHT, "d_neg (all three)")
    ax1.axhline(c.kappa_modb_pos, color=DARK, ls="--", lw=0.8)
    ax1.axhline(c.kappa_modb_neg, color=LIGHT, ls="--", lw=0.8)
    ax1.text(
        0, c.kappa_modb_pos, f" kappa_modb_pos = {c.kappa_modb_pos:g}", fontsize=7, va="bottom"
    )
    ax1.text(0, c.kappa_modb_neg, f" kappa_modb_neg = {c.kappa_modb_neg:g}", fontsize=7, va="top")
    ax1.set_xlabel("episode (bins of 100)")
    ax1.set_ylabel("filtered surprise")
    ax1.set_title("the model-based test (Eq. 5)")
    ax1.legend(fontsize=7, loc="center right")
    if mf_only:
        _band_bins(ax2, mf_only, "delta_pos", DARK, "E[max(delta, 0)]")
        _band_bins(ax2, mf_only, "delta_neg", LIGHT, "E[min(delta, 0)]")
        _band_bins(ax2, mf_only, "delta_same", "#e6550d", "mean delta when s' = s")
        ax2.axhline(c.kappa_modb_pos, color=DARK, ls="--", lw=0.8)
        ax2.axhline(c.kappa_modb_neg, color=LIGHT, ls="--", lw=0.8)
        ax2.set_xlabel("episode (bins of 100)")
        ax2.set_ylabel("TD error")
        ax2.set_title("model-free alone: the filters' inputs")
        ax2.legend(fontsize=7, loc="center right")
    shares = position_shares(three, 1) * 100
    pos = np.arange(POSITIONS) + 1
    for i, colour in ((0, LIGHT), (POSITION_BINS // 2, "#9ecae1"), (POSITION_BINS - 1, DARK)):
        ax3.plot(pos, shares[i], "o-", ms=2, lw=1, color=colour,
                 label=f"episodes {i * 10}-{(i + 1) * 10}% of the run")  # fmt: skip
    ax3.set_xlabel("step position within the episode")
    ax3.set_ylabel("% of steps under model-free control")
    ax3.set_title("all three: model-free share by position")
    ax3.legend(fontsize=7)
    _tight(fig)
    name = save_figure(fig, target(out, f"{stem}_mechanism.png"))
    n_bins = len(three[0]["mech_d_pos"])
    late = (n_bins - max(1, n_bins // 4), None)
    notes = []
    if mf_only:
        notes.append(
            f"Mechanism, model-free alone ({len(mf_only)} runs, last quarter of the episodes): "
            f"{_mean_over(mf_only, 'same', *late):.1%} of steps leave the aggregated state unchanged; "
            f"on them the mean TD error is {_mean_over(mf_only, 'delta_same', *late):+.2f} and the mean "
            f"reward {_mean_over(mf_only, 'reward_same', *late):+.2f}. Over all steps "
            f"E[max(delta, 0)] = {_mean_over(mf_only, 'delta_pos', *late):+.2f} (kappa_modb_pos = "
            f"{c.kappa_modb_pos:g}) and E[min(delta, 0)] = {_mean_over(mf_only, 'delta_neg', *late):+.2f} "
            f"(kappa_modb_neg = {c.kappa_modb_neg:g}): these are the long-run means the filters track."
        )
    notes.append(
        f"Mechanism, all three ({len(three)} runs, last quarter): d_pos > {c.kappa_modb_pos:g} after "
        f"{_mean_over(three, 'dpos_above_mb', *late):.1%} of steps and d_neg < {c.kappa_modb_neg:g} after "
        f"{_mean_over(three, 'dneg_below_mb', *late):.1%}. Model-free share by step position: "
        f"first tenth of the run {_nanmean(shares[0, :3]):.0f}% at positions 1-3 and "
        f"{_nanmean(shares[0, 9:]):.0f}% at 10-{POSITIONS}; last tenth {_nanmean(shares[-1, :3]):.0f}% and "
        f"{_nanmean(shares[-1, 9:]):.0f}%."
    )
    return name, notes
