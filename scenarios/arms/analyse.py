"""Judging an arms race: the tidy rows, the intervals over seeds, the verdicts, a figure.

Every comparison is paired by seed (the same race's prey against two opponents, or
before and after its training) and reported as the mean difference with its 95% t
interval over the seeds; a verdict follows the interval's sign (``lower`` when the
whole interval is below 0, ``higher`` when above, else ``no detectable difference``).
"""

from __future__ import annotations

import csv
import io
import json
from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from robotsim.files import atomic_path, write_text_atomic
from scenarios.analysis.figures import pyplot, save_figure
from scenarios.analysis.stats import fmt_ci, mean_ci
from scenarios.arms.run import ROW_FIELDS

METRICS = ("escape_rate", "capture_rate", "mean_fear", "share_pavlovian", "share_model_free",
           "share_model_based")  # fmt: skip


def write_rows(rows: Sequence[dict[str, Any]], path: Path) -> None:
    """The measurement rows as a tidy CSV (one row per world, seed, round, phase, opponent)."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(ROW_FIELDS), lineterminator="\n")
    w.writeheader()
    for r in sorted(rows, key=lambda r: (r["world"], r["seed"], r["round"], r["phase"] != "before", r["opponent"])):
        w.writerow(r)
    write_text_atomic(path, buf.getvalue())


def _by(rows: Sequence[dict[str, Any]]) -> dict[tuple[str, int, str, str], dict[int, dict[str, Any]]]:
    out: dict[tuple[str, int, str, str], dict[int, dict[str, Any]]] = defaultdict(dict)
    for r in rows:
        out[(r["world"], r["round"], r["phase"], r["opponent"])][r["seed"]] = r
    return out


def summary(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per (world, round, phase, opponent): every metric's mean and 95% interval over seeds."""
    out = []
    for (world, rnd, phase, opp), seeds in sorted(_by(rows).items()):
        entry: dict[str, Any] = {"world": world, "round": rnd, "phase": phase, "opponent": opp,
                                 "seeds": len(seeds)}  # fmt: skip
        for m in METRICS:
            entry[m] = list(mean_ci([seeds[s][m] for s in sorted(seeds)]))
        out.append(entry)
    return out


def paired(rows: Sequence[dict[str, Any]], a: tuple[str, int, str, str], b: tuple[str, int, str, str],
           metric: str) -> tuple[float, float, float] | None:  # fmt: skip
    """Mean and 95% interval over seeds of ``metric`` of ``a`` minus that of ``b``."""
    by = _by(rows)
    sa, sb = by.get(a, {}), by.get(b, {})
    seeds = sorted(set(sa) & set(sb))
    if len(seeds) < 2:
        return None
    m, lo, hi = mean_ci([sa[s][metric] - sb[s][metric] for s in seeds])
    return m, lo, hi


def word(ci: tuple[float, float, float] | None) -> str:
    """``lower``, ``higher`` or ``no detectable difference`` from an interval's sign."""
    if ci is None or not np.isfinite(ci[1]):
        return "not measured"
    if ci[2] < 0:
        return "lower"
    if ci[1] > 0:
        return "higher"
    return "no detectable difference"


def verdicts(rows: Sequence[dict[str, Any]], rounds: int, worlds: Sequence[str]) -> list[dict[str, Any]]:
    """Per world and round: the learned predator against the chase, the prey's recovery,
    what it kept against the chase, and who controlled the prey against the new predator."""
    out = []
    for world in worlds:
        for r in range(1, rounds + 1):
            cur = f"predator{r}"
            vs_chase = paired(rows, (world, r, "before", cur), (world, r, "before", "chase"), "escape_rate")
            fear_vs_chase = paired(rows, (world, r, "before", cur), (world, r, "before", "chase"), "mean_fear")
            recovery = paired(rows, (world, r, "after", cur), (world, r, "before", cur), "escape_rate")
            kept = paired(rows, (world, r, "after", "chase"), (world, r, "before", "chase"), "escape_rate")
            by = _by(rows)
            shares = {}
            for phase in ("before", "after"):
                seeds = by.get((world, r, phase, cur), {})
                shares[phase] = {m.removeprefix("share_"): float(np.mean([v[m] for v in seeds.values()]))
                                 for m in METRICS if m.startswith("share_")} if seeds else {}  # fmt: skip
            out.append({
                "world": world, "round": r,
                "escape_vs_chase": vs_chase, "escape_vs_chase_word": word(vs_chase),
                "fear_vs_chase": fear_vs_chase,
                "recovery": recovery, "recovery_word": word(recovery),
                "kept_vs_chase": kept, "kept_vs_chase_word": word(kept),
                "shares": shares,
            })  # fmt: skip
    return out


def _ci_text(ci: tuple[float, float, float] | None, pct: bool = True) -> str:
    """A difference with its interval (signed; percentage points when ``pct``)."""
    if ci is None:
        return "n/a"
    k = 100.0 if pct else 1.0
    return fmt_ci(ci[0] * k, ci[1] * k, ci[2] * k, digits=1 if pct else 3)


def _rate_text(ci: tuple[float, float, float]) -> str:
    """A rate in percent with its interval, clipped to 0..100 (a t interval over a few
    seeds can reach past the bounds a rate cannot)."""
    m, lo, hi = (100.0 * v for v in ci)
    if not np.isfinite(lo):
        return f"{m:.1f}%"
    return f"{m:.1f}% [{max(lo, 0.0):.1f}, {min(hi, 100.0):.1f}]"


def markdown(config: dict[str, Any], verdict_rows: list[dict[str, Any]], summ: list[dict[str, Any]],
             seconds: dict[str, float]) -> str:  # fmt: skip
    """The verdict table and the summary as Markdown."""
    lines = ["# Arms race: the prey brain against PPO predators", ""]
    lines.append(f"{config['seeds']} seeds per world, {config['rounds']} rounds; the prey trains "
                 f"{config['prey_episodes']} episodes per round, a predator {config['predator_steps']} "
                 f"decisions of PPO; each measurement {config['eval_episodes']} episodes. Differences are "
                 "paired by seed, in percentage points of escape rate, mean and 95% interval.")  # fmt: skip
    lines += ["", "| world | round | escape vs predator r minus vs chase | prey's recovery after training vs r "
              "| kept vs chase | control vs predator r before -> after (pav/mf/mb) |", "|---|---|---|---|---|---|"]  # fmt: skip
    for v in verdict_rows:
        sh = v["shares"]
        ctl = " -> ".join("/".join(f"{sh[p].get(k, float('nan')):.0%}" for k in ("pavlovian", "model_free", "model_based"))
                          for p in ("before", "after") if sh.get(p))  # fmt: skip
        lines.append(
            f"| {v['world']} | {v['round']} | {_ci_text(v['escape_vs_chase'])} ({v['escape_vs_chase_word']}) "
            f"| {_ci_text(v['recovery'])} ({v['recovery_word']}) | {_ci_text(v['kept_vs_chase'])} "
            f"({v['kept_vs_chase_word']}) | {ctl} |"
        )
    lines += ["", "## Every measurement (mean over seeds, 95% interval)", "",
              "| world | round | phase | opponent | escape rate | capture rate | mean fear |", "|---|---|---|---|---|---|---|"]  # fmt: skip
    for e in summ:
        lines.append(f"| {e['world']} | {e['round']} | {e['phase']} | {e['opponent']} | {_rate_text(tuple(e['escape_rate']))} "
                     f"| {_rate_text(tuple(e['capture_rate']))} | {_ci_text(tuple(e['mean_fear']), pct=False)} |")  # fmt: skip
    lines += ["", "Wall time per world (the jobs' own seconds, summed over seeds): "
              + ", ".join(f"{w} {s / 60:.1f} min" for w, s in seconds.items()), ""]  # fmt: skip
    return "\n".join(lines)


def figure(summ: list[dict[str, Any]], worlds: Sequence[str], rounds: int, path: Path) -> str:
    """Escape rate and mean fear per round: against the chase, against the round's new
    predator before and after the prey trains against it (95% bands over seeds)."""
    plt = pyplot()
    fig, axes = plt.subplots(2, len(worlds), figsize=(5.5 * len(worlds), 7), squeeze=False)
    get = {(e["world"], e["round"], e["phase"], e["opponent"]): e for e in summ}
    for j, world in enumerate(worlds):
        for i, metric in enumerate(("escape_rate", "mean_fear")):
            ax = axes[i, j]
            series = {
                "prey vs the chase (after its training)": ([0, *range(1, rounds + 1)],
                    [get.get((world, r, "after", "chase")) for r in range(rounds + 1)], "tab:blue"),
                "prey vs the round's new predator, before training against it": (list(range(1, rounds + 1)),
                    [get.get((world, r, "before", f"predator{r}")) for r in range(1, rounds + 1)], "tab:red"),
                "... after training against it": (list(range(1, rounds + 1)),
                    [get.get((world, r, "after", f"predator{r}")) for r in range(1, rounds + 1)], "tab:green"),
            }  # fmt: skip
            for label, (xs, entries, colour) in series.items():
                pts = [(x, e[metric]) for x, e in zip(xs, entries, strict=True) if e is not None]
                if not pts:
                    continue
                x = np.array([p[0] for p in pts])
                m = np.array([p[1][0] for p in pts])
                lo = np.array([p[1][1] for p in pts])
                hi = np.array([p[1][2] for p in pts])
                ax.plot(x, m, "o-", color=colour, label=label)
                ax.fill_between(x, lo, hi, color=colour, alpha=0.2)
            ax.set_xlabel("round")
            ax.set_ylabel("escape rate" if metric == "escape_rate" else "mean fear per step")
            ax.set_title(f"{'hex grid' if world == 'hex' else 'robots'}: {ax.get_ylabel()}")
            ax.set_xticks(range(rounds + 1))
            if metric == "escape_rate":
                ax.set_ylim(0, 1.02)
            if i == 0 and j == 0:
                ax.legend(fontsize=8, loc="lower left")
    fig.tight_layout()
    return save_figure(fig, path)


def write_outputs(out: Path, config: dict[str, Any], rows: list[dict[str, Any]], seconds: dict[str, float],
                  worlds: Sequence[str], rounds: int) -> list[Path]:  # fmt: skip
    """arms_race.csv, arms_race.json, arms_race.md and arms_race.png in ``out``."""
    summ = summary(rows)
    ver = verdicts(rows, rounds, worlds)
    write_rows(rows, out / "arms_race.csv")
    doc = {"config": config, "seconds": seconds, "verdicts": ver, "summary": summ}
    with atomic_path(out / "arms_race.json") as tmp:
        tmp.write_text(json.dumps(doc, indent=1, allow_nan=True), encoding="utf-8")
    write_text_atomic(out / "arms_race.md", markdown(config, ver, summ, seconds))
    figure(summ, worlds, rounds, out / "arms_race.png")
    return [out / f"arms_race.{s}" for s in ("png", "md", "json", "csv")]
