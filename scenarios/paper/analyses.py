"""The paper's experiments (Sec. IV): Figures 3 to 8 and Table I, with computed verdicts.

Each experiment is one TOML file in ``scenarios/paper/`` (an :class:`~scenarios.paper.experiments.ExperimentConfig`)
and one analysis that turns the stored runs into a tidy CSV, a figure laid out like
the paper's and a list of checks: the paper's claim as a test on the data, with the
numbers it used. Nothing here is tuned to the paper's figures.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any

import numpy as np

from robotsim.files import atomic_path
from robotsim.percept import Termination
from scenarios.analysis.figures import DARK, LIGHT, moving_curves, pyplot, save_figure, seed_band
from scenarios.analysis.stats import fmt_ci, mean_ci, moving_average
from scenarios.analysis.tables import (
    fear_matrix,
    save_csv,
    target,
    write_rows,
    write_table_csv,
)
from scenarios.analysis.verdict import Check, Outcome
from scenarios.paper.experiments import PAPER_TABLE1, ExperimentConfig, sweep_arms


def cap_note(cfg: ExperimentConfig, results: dict[str, list[dict[str, np.ndarray]]]) -> str:
    """The share of episodes the caps cut, per arm (the paper has none)."""

    timeout = int(Termination.TIMEOUT)
    learning, reversed_ = [], []
    for arm in cfg.arms:
        runs = results[arm.name]
        cut = np.mean([(r["reason"][: cfg.episodes] == timeout).mean() for r in runs])
        learning.append(f"{arm.name} {cut:.2%}")
        if cfg.reversal_episodes:
            after = np.mean([(r["reason"][cfg.episodes :] == timeout).mean() for r in runs])
            reversed_.append(f"{arm.name} {after:.1%}")
    text = f"Episodes cut by the safety cap of {cfg.max_steps} decisions: " + ", ".join(learning) + "."
    if reversed_:
        text += (
            f" After the reversal, episodes that reach the {cfg.reversal_max_steps or cfg.max_steps}-decision "
            "window (the prey stopped escaping, which is what Fig. 8 measures): "
            + ", ".join(reversed_) + "."
        )  # fmt: skip
    return text


# -- analyses -------------------------------------------------------------------------------------
def analyse_convergence(
    cfg: ExperimentConfig,
    results: dict[str, list[dict[str, np.ndarray]]],
    out: Path | None,
    evolution: np.ndarray | None,
    generations: np.ndarray | None = None,
) -> Outcome:
    """Fig. 3. ``evolution``: the GA's history (columns best, mean, worst training
    fitness, then held-out fitness of the generation's best and of the best so far,
    NaN where not measured); ``generations``: the generation of each row (default:
    one row per generation)."""
    plt = pyplot()
    o = Outcome(cfg.name, cfg.title, cfg.claim)
    fig, axes = plt.subplots(1, 3, figsize=(10.5, 3.0))
    if evolution is not None and len(evolution):
        g = np.arange(len(evolution)) if generations is None else np.asarray(generations)
        axes[0].plot(g, evolution[:, 1], color=LIGHT, lw=1, label="population mean")
        axes[0].plot(g, evolution[:, 0], color=DARK, lw=1.2, label="best (28 training starts)")
        if evolution.shape[1] > 3 and np.isfinite(evolution[:, 3]).any():
            ok = np.isfinite(evolution[:, 3])
            axes[0].plot(g[ok], evolution[ok, 3], color="#e6550d", lw=1, marker=".", ms=2,
                         label="the same genome, 200 held-out starts")  # fmt: skip
            peak = int(np.nanargmax(np.where(ok, evolution[:, 3], np.nan)))
            o.notes.append(
                f"Generalisation of the evolved net (Fig. 3, left): the generation's best genome scores "
                f"{evolution[-1, 0]:+.3f} on the GA's training starts and {evolution[ok, 3][-1]:+.3f} on "
                f"200 held-out starts at the end; held-out fitness peaks at {evolution[peak, 3]:+.3f} "
                f"in generation {int(g[peak])}. The training curve alone cannot show this gap."
            )
        axes[0].set_xlabel("generation")
        axes[0].set_ylabel("fitness (mean reward per step)")
        axes[0].legend(loc="lower right", fontsize=6)
        n = int(g[-1]) + 1
        total = evolution[-1, 0] - evolution[0, 0]
        late = evolution[-1, 0] - evolution[int(np.searchsorted(g, 0.8 * n)), 0]
        o.checks.append(Check(
            "the neuroevolution converges (best fitness rises, then flattens: < 10% of the gain in the last 20% of generations)",
            total > 0 and late <= 0.1 * total,
            f"best fitness {evolution[0, 0]:.4f} -> {evolution[-1, 0]:.4f} over {n} generations; last 20%: {late:+.4f} of {total:+.4f}",
        ))  # fmt: skip
    axes[0].set_title("Pavlovian (neuroevolution)")
    rows: list[list[Any]] = []
    for ax, arm in zip(axes[1:], cfg.arms, strict=False):
        res = results[arm.name]
        fear = fear_matrix(res)
        rows += write_rows(out, cfg.name, arm.name, res, range(len(res)))
        seed_band(ax, moving_curves(fear, cfg.window), cfg.window, DARK, arm.name)
        ax.set_title(arm.name)
        ax.set_xlabel("episode")
        ax.set_ylabel(f"mean fear per step (moving average {cfg.window})")
        n = fear.shape[1]
        k = max(1, n // 10)  # a tenth of the episodes, at least one (tiny test scales)
        lo = int(0.7 * n)
        first = mean_ci(fear[:, :k].mean(axis=1))
        last = mean_ci(fear[:, -k:].mean(axis=1))
        mid = fear[:, lo : max(int(0.8 * n), lo + 1)].mean(axis=1)
        late = mean_ci(fear[:, -k:].mean(axis=1) - mid)
        gain = last[0] - first[0]
        o.key(f"{arm.name}: gain", mean_ci(fear[:, -k:].mean(axis=1) - fear[:, :k].mean(axis=1)))
        o.checks.append(Check(
            f"{arm.name}: learning improves (last 10% of episodes better than the first 10%) and converges "
            "(the change from 70-80% to the last 10% is under a fifth of the gain)",
            last[1] > first[2] and abs(late[0]) < 0.2 * abs(gain),
            f"first 10% {fmt_ci(*first)}, last 10% {fmt_ci(*last)}; late change {fmt_ci(*late)} (gain {gain:+.3f}); {len(res)} runs x {n} episodes",
        ))  # fmt: skip
    fig.tight_layout()
    o.figure = save_figure(fig, target(out, f"{cfg.name}.png"))
    o.csv = f"{cfg.name}.csv"
    save_csv(target(out, o.csv), rows)
    return o


def analyse_comparison(
    cfg: ExperimentConfig, results: dict[str, list[dict[str, np.ndarray]]], out: Path | None
) -> tuple[Outcome, Outcome | None]:
    """Figs. 4-6: the two arms' learning curves, the early advantage and the long-run
    cost, paired by seed; for Fig. 6 also Table I."""
    plt = pyplot()
    base, other = cfg.arms[0], cfg.arms[1]
    fb, fo = fear_matrix(results[base.name]), fear_matrix(results[other.name])
    o = Outcome(cfg.name, cfg.title, cfg.claim)
    z = cfg.zoom_episodes
    zoom = z < fb.shape[1]  # a zoom on all the episodes would repeat the main panel
    fig, axes = plt.subplots(1, 2 if zoom else 1, figsize=(9.0 if zoom else 5.0, 3.2))
    ax1 = axes[0] if zoom else axes
    # the paper: the baseline darker, the added system lighter (Fig. 6: the reverse)
    dark_first = cfg.name != "fig6"
    cb, co = (DARK, LIGHT) if dark_first else (LIGHT, DARK)
    seed_band(ax1, moving_curves(fb, cfg.window), cfg.window, cb, base.name)
    seed_band(ax1, moving_curves(fo, cfg.window), cfg.window, co, other.name)
    ax1.set_xlabel("episode")
    ax1.set_ylabel(f"mean fear per step (moving average {cfg.window})")
    ax1.legend(loc="lower right", fontsize=7)
    if zoom:
        ax2 = axes[1]
        seed_band(ax2, moving_curves(fb[:, :z], cfg.zoom_window), cfg.zoom_window, cb, base.name)
        seed_band(ax2, moving_curves(fo[:, :z], cfg.zoom_window), cfg.zoom_window, co, other.name)
        ax2.set_xlabel("episode")
        ax2.set_title(f"first {z} episodes (moving average {cfg.zoom_window})")
    fig.suptitle(cfg.title, fontsize=9)
    fig.tight_layout()
    o.figure = save_figure(fig, target(out, f"{cfg.name}.png"))
    n = fb.shape[1]
    diff = fo - fb  # paired by seed: same seeds for both arms
    early_n = min(1000, n)
    early = mean_ci(diff[:, :early_n].mean(axis=1))
    late = mean_ci(diff[:, -n // 5 :].mean(axis=1))
    o.key("early", early)
    o.key("late", late)
    o.checks.append(Check(
        f"early advantage: over the first {early_n} episodes {other.name} feels less fear per step than {base.name}",
        early[1] > 0,
        f"difference (added - baseline) {fmt_ci(*early)} mean fear per step, {len(diff)} paired runs",
    ))  # fmt: skip
    o.checks.append(Check(
        f"long-run cost: over the last 20% of episodes {other.name} does worse than {base.name}",
        late[2] < 0,
        f"difference {fmt_ci(*late)} over episodes {n - n // 5}-{n}",
    ))  # fmt: skip
    rows = write_rows(out, cfg.name, base.name, results[base.name], range(len(fb)))
    rows += write_rows(out, cfg.name, other.name, results[other.name], range(len(fo)))
    o.csv = f"{cfg.name}.csv"
    save_csv(target(out, o.csv), rows)
    table = None
    if cfg.table_e:
        table = Outcome(
            "table1",
            "Table I: advantage of adding the goal-based subsystem",
            "Gain in average reward for the first e episodes, averaged over 10 independent runs: +0.1375 (100), +0.1723 (200), +0.1891 (300), +0.1772 (500), +0.1565 (750), +0.1283 (1000).",
        )
        for e in cfg.table_e:
            e_ = min(e, n)
            m, lo, hi = mean_ci(diff[:, :e_].mean(axis=1))
            table.table.append(
                {
                    "e": e,
                    "paper": PAPER_TABLE1.get(e, math.nan),
                    "ours": m,
                    "ci_low": lo,
                    "ci_high": hi,
                    "runs": len(diff),
                }
            )
        for r in table.table:
            if r["e"] in (100, 300):
                table.key(f"e={r['e']}", (r["ours"], r["ci_low"], r["ci_high"]))
        gains = [r["ours"] for r in table.table]
        lows = [r["ci_low"] for r in table.table]
        table.checks.append(Check(
            "the gain is positive for every e, with the 95% CI above 0",
            all(lo > 0 for lo in lows),
            "; ".join(f"e={r['e']}: {fmt_ci(r['ours'], r['ci_low'], r['ci_high'], 4)} (paper {r['paper']:+.4f})" for r in table.table),
        ))  # fmt: skip
        peak = int(np.argmax(gains))
        table.checks.append(Check(
            "the gain first grows, then shrinks with e (the paper peaks at e = 300)",
            0 < peak < len(gains) - 1,
            f"largest gain at e = {table.table[peak]['e']} ({gains[peak]:+.4f})",
        ))  # fmt: skip
        write_table_csv(target(out, "table1.csv"), table.table)
        table.csv = "table1.csv"
    return o, table


#: Fig. 7's claim needs control to pass: the other systems' least share of the first tenth
#: of steps (under the reliability arbitrator the model-free system holds 99.9% from the
#: start, and a rise of its share by 0.1 points met the other checks).
CONTROL_TO_PASS = 0.05


def analyse_shares(
    cfg: ExperimentConfig, results: dict[str, list[dict[str, np.ndarray]]], out: Path | None
) -> Outcome:
    """Fig. 7: each system's share of steps over learning and the checks on who gains control."""
    plt = pyplot()
    res = results[cfg.arms[0].name]
    sample = res[0]["step_system"]
    o = Outcome(cfg.name, cfg.title, cfg.claim)
    fig, axes = plt.subplots(1, 3, figsize=(10.5, 3.0), sharey=True)
    names = ("model-based", "model-free", "Pavlovian")
    codes = (2, 1, 0)
    w = min(cfg.share_window, len(sample))
    for ax, name, code in zip(axes, names, codes, strict=True):
        ax.plot(
            np.arange(len(sample) - w + 1) + w,
            100 * moving_average(sample == code, w),
            color=DARK,
            lw=1,
        )
        ax.set_title(name)
        ax.set_xlabel("step")
    axes[0].set_ylabel(f"% of steps in control (moving average {w})")
    fig.tight_layout()
    o.figure = save_figure(fig, target(out, f"{cfg.name}.png"))
    # the claim on all runs: the model-free share grows and ends the largest
    early, late = [], []
    for r in res:
        s = r["step_system"]
        k = len(s) // 10
        early.append([(s[:k] == c).mean() for c in range(3)])
        late.append([(s[-k:] == c).mean() for c in range(3)])
    early_a, late_a = np.array(early), np.array(late)
    # (t intervals of shares near 0 or 1 can leave their range with 10 runs: clipped)
    m, lo, hi = mean_ci(late_a[:, 1] - early_a[:, 1])
    mf_gain = (m, max(lo, -1.0), min(hi, 1.0))
    m, lo, hi = mean_ci(late_a[:, 1])
    o.key("model-free share, last - first 10%", mf_gain)
    o.key("model-free share, last 10%", (m, max(lo, 0.0), min(hi, 1.0)))
    o.checks.append(Check(
        "control passes to the model-free system: its share of steps grows from the first to the last 10% of steps, and ends above 50%",
        mf_gain[1] > 0 and late_a[:, 1].mean() > 0.5,
        f"model-free share: first 10% {early_a[:, 1].mean():.1%}, last 10% {late_a[:, 1].mean():.1%} (change {fmt_ci(*mf_gain)}); "
        f"model-based {early_a[:, 2].mean():.1%} -> {late_a[:, 2].mean():.1%}; Pavlovian {early_a[:, 0].mean():.2%} -> {late_a[:, 0].mean():.2%}; {len(res)} runs",
    ))  # fmt: skip
    others_early, others_late = (early_a[:, 2] + early_a[:, 0]).mean(), (late_a[:, 2] + late_a[:, 0]).mean()
    o.checks.append(Check(
        "the model-based and Pavlovian systems act more early than late",
        others_early > others_late,
        f"model-based + Pavlovian share: first 10% {others_early:.1%}, last 10% {others_late:.1%}",
    ))  # fmt: skip
    o.checks.append(Check(
        "there is control to pass: the model-based and Pavlovian systems hold at least "
        f"{CONTROL_TO_PASS:.0%} of the first 10% of steps (else the model-free system has it from the start)",
        others_early >= CONTROL_TO_PASS,
        f"model-based + Pavlovian share of the first 10%: {others_early:.2%}",
    ))  # fmt: skip
    rows = []
    for seed, r in enumerate(res):
        s = r["step_system"]
        k = len(s) // 10
        rows.append([cfg.name, cfg.arms[0].name, seed, len(s), *(repr(float((s[:k] == c).mean())) for c in range(3)),
                     *(repr(float((s[-k:] == c).mean())) for c in range(3))])  # fmt: skip
    if out is None:
        return o
    with atomic_path(out / f"{cfg.name}.csv") as tmp, tmp.open("w", newline="") as fh:
        wr = csv.writer(fh)
        wr.writerow(
            [
                "experiment",
                "arm",
                "seed",
                "steps",
                "first10_pav",
                "first10_mf",
                "first10_mb",
                "last10_pav",
                "last10_mf",
                "last10_mb",
            ]
        )
        wr.writerows(rows)
    o.csv = f"{cfg.name}.csv"
    return o


def analyse_ocd(
    cfg: ExperimentConfig, results: dict[str, list[dict[str, np.ndarray]]], out: Path | None
) -> Outcome:
    """Fig. 8: time to escape around the reward reversal, healthy vs OCD prey."""
    plt = pyplot()

    o = Outcome(cfg.name, cfg.title, cfg.claim)
    healthy, ocd = cfg.arms[0], cfg.arms[1]

    def time_to_escape(r: dict[str, np.ndarray]) -> np.ndarray:
        # an episode that timed out counts as its phase's cap (censored there)
        return r["steps"].astype(np.float64)

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(9.5, 3.2), gridspec_kw={"width_ratios": [2, 1]})
    n1 = cfg.episodes
    tte = {arm.name: np.stack([time_to_escape(r) for r in results[arm.name]]) for arm in cfg.arms}
    seed_band(
        ax1,
        moving_curves(tte[healthy.name], cfg.window),
        cfg.window,
        DARK,
        f"healthy (kappa_modb_pos={healthy.kappa_modb_pos:g})",
    )
    seed_band(
        ax1,
        moving_curves(tte[ocd.name], cfg.window),
        cfg.window,
        LIGHT,
        f"OCD (kappa_modb_pos={ocd.kappa_modb_pos:g})",
    )
    ax1.axvline(n1, color="k", lw=0.8, ls="--")
    ax1.text(n1, ax1.get_ylim()[1] * 0.95, " rewards reversed", fontsize=7, va="top")
    ax1.set_xlabel("episode")
    cap_after = cfg.reversal_max_steps or cfg.max_steps
    ax1.set_ylabel(f"steps to escape (moving average {cfg.window};\ncensored at {cap_after} after the reversal)")
    ax1.legend(loc="center left", fontsize=7)
    k = min(500, cfg.reversal_episodes)
    before = {a: tte[a][:, max(0, n1 - 500) : n1].mean(axis=1) for a in tte}
    after = {a: tte[a][:, n1 : n1 + k].mean(axis=1) for a in tte}
    diff = mean_ci(after[healthy.name] - after[ocd.name])
    o.key("healthy - OCD, steps", diff)
    o.checks.append(Check(
        f"after the reversal the healthy prey takes longer to escape than the OCD prey (first {k} reversed episodes)",
        diff[1] > 0,
        f"healthy {after[healthy.name].mean():.1f}, OCD {after[ocd.name].mean():.1f} steps; difference {fmt_ci(*diff, 1)}, {len(after[ocd.name])} paired runs",
    ))  # fmt: skip
    o.checks.append(Check(
        "before the reversal both escape quickly, and both take longer after it",
        all(after[a].mean() > before[a].mean() for a in tte),
        "; ".join(f"{a}: last 500 before {before[a].mean():.1f} -> first {k} after {after[a].mean():.1f} steps" for a in tte),
    ))  # fmt: skip
    # the sweep of kappa_modb_pos
    xs, ys, lo, hi = [], [], [], []
    for arm in sweep_arms(cfg):
        vals = np.stack([time_to_escape(r) for r in results[arm.name]])[:, n1 : n1 + k].mean(axis=1)
        m, a, b = mean_ci(vals)
        xs.append(arm.kappa_modb_pos)
        ys.append(m)
        lo.append(a)
        hi.append(b)
        o.table.append(
            {
                "kappa_modb_pos": arm.kappa_modb_pos,
                "steps_to_escape_after_reversal": m,
                "ci_low": a,
                "ci_high": b,
                "runs": len(vals),
            }
        )
    if xs:
        ax2.errorbar(
            xs,
            ys,
            yerr=[np.array(ys) - np.array(lo), np.array(hi) - np.array(ys)],
            fmt="o-",
            color=DARK,
            capsize=3,
        )
        ax2.set_xscale("log")
        ax2.set_xlabel("kappa_modb_pos")
        ax2.set_ylabel(f"steps to escape, first {k} reversed episodes")
        ax2.set_title("sweep of the OCD threshold")
        o.notes.append(
            "Sweep of kappa_modb_pos (not a claim of the paper; steps to escape over the first "
            f"{k} reversed episodes, {cfg.sweep_seeds} runs each): "
            + "; ".join(
                f"{x:g}: {y:.1f} [{a:.1f}, {b:.1f}]"
                for x, y, a, b in zip(xs, ys, lo, hi, strict=True)
            )
        )
    whole = mean_ci(tte[healthy.name][:, n1:].mean(axis=1) - tte[ocd.name][:, n1:].mean(axis=1))
    o.notes.append(
        f"Over all {cfg.reversal_episodes} reversed episodes the healthy prey takes {fmt_ci(*whole, 1)} steps longer to escape than the OCD prey."
    )
    fig.tight_layout()
    o.figure = save_figure(fig, target(out, f"{cfg.name}.png"))
    rows = []
    for arm in cfg.arms:
        rows += write_rows(
            out, cfg.name, arm.name, results[arm.name], range(len(results[arm.name]))
        )
    save_csv(target(out, f"{cfg.name}.csv"), rows)
    o.csv = f"{cfg.name}.csv"
    return o

