"""A study's analysis: metrics per run, degradation and grid figures, comparisons and the
sentences of ``study.md``, from the stored runs only.
"""

from __future__ import annotations

import csv
import gzip
import json
import math
import textwrap
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from robotsim.files import atomic_path, write_text_atomic
from robotsim.percept import Termination
from scenarios.analysis.figures import pyplot, save_figure
from scenarios.analysis.stats import better, fmt_ci, mean_ci, t95, tied
from scenarios.analysis.verdict import Check, Outcome
from scenarios.runs.store import RunStore
from scenarios.studies.config import (
    INTEGER_SOURCES,
    METRICS,
    SOURCES,
    Comparison,
    Condition,
    StudyConfig,
    axis_label,
    level_text,
)
from scenarios.studies.plan import StudyRuns


# -- analysis -------------------------------------------------------------------------------------
def measured(study: StudyConfig) -> slice:
    """The episodes of a run the metrics come from: the evaluation's, else all."""
    return slice(study.episodes, None) if study.eval_episodes else slice(0, None)


ESCAPES = (Termination.ESCAPED_DISTANCE, Termination.ESCAPED_HIDDEN)


def run_metrics(res: dict[str, np.ndarray], part: slice, decision_dt: float) -> dict[str, float]:
    """The four metrics of one run over its episodes ``part``."""
    steps, reason = res["steps"][part], res["reason"][part]
    esc = np.isin(reason, ESCAPES)
    return {
        "escape_rate": float(esc.mean()),
        "mean_fear": float(np.mean(res["reward_sum"][part] / np.maximum(steps, 1))),
        "time_to_escape": float(steps[esc].mean() * decision_dt) if esc.any() else math.nan,
        "contacts": float(np.mean(res["contacts"][part])),
    }


def _band(values: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean and 95% t band over axis 0, NaN-aware (time to escape is NaN without escapes)."""
    m = np.full(values.shape[1:], math.nan)
    lo, hi = m.copy(), m.copy()
    for j in np.ndindex(values.shape[1:]):
        v = values[(slice(None), *j)]
        v = v[np.isfinite(v)]
        if len(v):
            m[j] = v.mean()
        if len(v) > 1:
            half = t95(len(v)) * v.std(ddof=1) / math.sqrt(len(v))
            lo[j], hi[j] = m[j] - half, m[j] + half
    return m, lo, hi


def analyse(study: StudyConfig, store: RunStore, plan: StudyRuns, out: Path) -> Outcome:
    """The figures, the tidy CSVs and the comparisons' verdicts, from the stored runs."""
    o = Outcome("study", f"{study.name}: robustness study ({study.n_runs} runs)", study.question)
    conditions = study.conditions
    decision_dt = study.robot.decision_dt
    part = measured(study)
    # metrics[map][arm][condition] -> (seeds,) per metric
    values: dict[str, dict[str, dict[str, dict[str, np.ndarray]]]] = {}
    varied = sorted({s for c in conditions for s, _ in c.levels}, key=list(SOURCES).index)
    run_rows: list[list[Any]] = []
    with atomic_path(out / "study_episodes.csv.gz") as tmp:
        with gzip.open(tmp, "wt", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["study", "map", "arm", "condition", *varied, "seed", "phase", "episode",
                        "decisions", "mean_fear", "termination", "escaped", "time_to_escape_s",
                        "contacts", "share_pavlovian", "share_model_free", "share_model_based"])  # fmt: skip
            for map_name in study.maps:
                for arm in study.arms:
                    for c in conditions:
                        per = {m: np.zeros(study.seeds) for m in METRICS}
                        for seed in range(study.seeds):
                            res = store.load(plan.runs[(map_name, arm.name, c.name, seed)])
                            met = run_metrics(res, part, decision_dt)
                            for m, v in met.items():
                                per[m][seed] = v
                            levels = [level_text(s, c.level(s)) for s in varied]
                            run_rows.append([study.name, map_name, arm.name, c.name, *levels, seed,
                                             *(met[m] for m in METRICS)])  # fmt: skip
                            for row in _episode_rows(res, study, decision_dt):
                                w.writerow(
                                    [study.name, map_name, arm.name, c.name, *levels, seed, *row]
                                )
                        values.setdefault(map_name, {}).setdefault(arm.name, {})[c.name] = per
    with atomic_path(out / "study_runs.csv") as tmp, tmp.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["study", "map", "arm", "condition", *varied, "seed",
                    *(f"{m}_s" if m == "time_to_escape" else m for m in METRICS)])  # fmt: skip
        w.writerows(run_rows)
    o.csv = "study_runs.csv"
    figures = []
    for map_name in study.maps:
        suffix = "" if len(study.maps) == 1 else f"-{Path(map_name).stem}"
        if study.noise.one_at_a_time and study.noise.levels.varied:
            figures.append(
                _degradation_figure(
                    study, values[map_name], out / f"degradation{suffix}.png", map_name
                )
            )
        if study.noise.grid is not None:
            figures.append(
                _grid_figure(study, values[map_name], out / f"grid{suffix}.png", map_name)
            )
    o.figure = figures[0] if figures else ""
    o.notes = [f"figure: {f}" for f in figures[1:]]
    for i, comp in enumerate(study.compare):
        for map_name in study.maps:
            check, key = _judge(study, comp, values[map_name], map_name, i)
            o.checks.append(check)
            o.keys.append(key)
    o.table = [
        {"map": m, "arm": a, "condition": c.name,
         **{k: band_numbers(values[m][a][c.name][k], METRICS[k].bounds) for k in METRICS}}
        for m in study.maps for a in (x.name for x in study.arms) for c in conditions
    ]  # fmt: skip
    o.mechanism_notes = summary_sentences(study, values, o.keys)
    return o


def band_numbers(v: np.ndarray, bounds: tuple[float, float]) -> dict[str, float | int | None]:
    """Mean and 95% interval (clipped to the metric's range) over the seeds with a value
    (``None`` where there are too few: an interval needs two)."""
    v = v[np.isfinite(v)]
    if not len(v):
        return {"mean": None, "low": None, "high": None, "seeds": 0}
    m, lo, hi = mean_ci(v)
    if len(v) < 2:
        return {"mean": m, "low": None, "high": None, "seeds": 1}
    return {"mean": m, "low": max(lo, bounds[0]), "high": min(hi, bounds[1]), "seeds": len(v)}


def _episode_rows(
    res: dict[str, np.ndarray], study: StudyConfig, decision_dt: float
) -> Iterator[list[Any]]:
    steps, reason, total = res["steps"], res["reason"], res["reward_sum"]
    shares = res["system_steps"] / np.maximum(steps, 1)[:, None]
    for e in range(len(steps)):
        n = int(steps[e])
        why = Termination(int(reason[e]))
        escaped = why in ESCAPES
        yield [
            "learning" if e < study.episodes else "evaluation", e, n, repr(float(total[e] / max(n, 1))),
            why.label, int(escaped), repr(n * decision_dt) if escaped else "",
            int(res["contacts"][e]), *(repr(float(x)) for x in shares[e]),
        ]  # fmt: skip


ARM_COLOURS = ("#2171b5", "#e6550d", "#31a354", "#756bb1", "#636363", "#d6616b")


ARM_STYLES = ("o-", "s--", "^:", "D-.")


def _degradation_figure(study: StudyConfig, values: dict[str, dict[str, dict[str, np.ndarray]]],
                        path: Path, map_name: str) -> str:  # fmt: skip
    """One column per varied source, one row per metric, a line per arm with its 95% band."""
    from matplotlib.ticker import MaxNLocator  # matplotlib: only when a figure is drawn

    plt = pyplot()
    sources = study.noise.levels.varied
    fig, axes = plt.subplots(len(METRICS), len(sources), figsize=(2.9 * len(sources) + 0.6, 2.2 * len(METRICS)),
                             squeeze=False, sharex="col")  # fmt: skip
    for col, source in enumerate(sources):
        levels = (0.0, *study.noise.levels.of(source))
        names = [Condition(((source, v),) if v else ()).name for v in levels]
        for row, (metric, meta) in enumerate(METRICS.items()):
            ax = axes[row, col]
            for k, arm in enumerate(study.arms):
                colour = ARM_COLOURS[k % len(ARM_COLOURS)]
                v = np.stack(
                    [values[arm.name][n][metric] for n in names], axis=1
                )  # (seeds, levels)
                m, lo, hi = _band(v)
                lo, hi = (
                    np.clip(lo, *meta.bounds),
                    np.clip(hi, *meta.bounds),
                )  # a rate stays in [0, 1]
                style = ARM_STYLES[k % len(ARM_STYLES)]  # identical arms stay visible
                ax.plot(levels, m, style, color=colour, lw=1.2, ms=3, label=arm.name)
                ax.fill_between(levels, lo, hi, color=colour, alpha=0.15, lw=0)
            if row == 0 and SOURCES[source].note:
                ax.set_title(SOURCES[source].note, fontsize=7)
            if source in INTEGER_SOURCES:
                ax.xaxis.set_major_locator(MaxNLocator(integer=True))
            if row == len(METRICS) - 1:
                ax.set_xlabel(axis_label(source))
            if col == 0:
                ax.set_ylabel(f"{meta.label}\n({meta.unit})", fontsize=8)
            ax.tick_params(labelsize=7)
    axes[0, 0].legend(fontsize=7, loc="best")
    phase = (
        f"{study.eval_episodes} evaluation episodes"
        if study.eval_episodes
        else f"{study.episodes} learning episodes"
    )
    title = f"{study.name}: {Path(map_name).stem} map, {phase}, {study.seeds} seeds, 95% bands"
    fig.suptitle(textwrap.fill(title, int(fig.get_figwidth() * 11)), fontsize=9)
    fig.tight_layout()
    return save_figure(fig, path)


def _grid_figure(study: StudyConfig, values: dict[str, dict[str, dict[str, np.ndarray]]],
                 path: Path, map_name: str) -> str:  # fmt: skip
    """Heat maps of the grid: one row per arm, one column per metric (mean over seeds)."""
    plt = pyplot()
    assert study.noise.grid is not None
    a, b = study.noise.grid
    la, lb = (0.0, *study.noise.levels.of(a)), (0.0, *study.noise.levels.of(b))
    arms = study.arms
    fig, axes = plt.subplots(
        len(arms), len(METRICS), figsize=(3.2 * len(METRICS), 2.7 * len(arms)), squeeze=False
    )
    for col, (metric, meta) in enumerate(METRICS.items()):
        grids = {}
        for arm in arms:
            g = np.full((len(lb), len(la)), math.nan)
            for i, vb in enumerate(lb):
                for j, va in enumerate(la):
                    name = Condition(tuple((s, v) for s, v in ((a, va), (b, vb)) if v)).name
                    v = values[arm.name][name][metric]
                    v = v[np.isfinite(v)]
                    g[i, j] = v.mean() if len(v) else math.nan
            grids[arm.name] = g
        finite = np.concatenate([g[np.isfinite(g)] for g in grids.values()])
        vmin, vmax = (float(finite.min()), float(finite.max())) if len(finite) else (0.0, 1.0)
        cmap = "viridis" if meta.higher_is_better else "viridis_r"
        for row, arm in enumerate(arms):
            ax = axes[row, col]
            g = grids[arm.name]
            im = ax.imshow(g, origin="lower", cmap=cmap, vmin=vmin, vmax=vmax, aspect="auto")
            ax.grid(False)
            for i, j in np.ndindex(g.shape):
                if np.isfinite(g[i, j]):
                    r, gr, bl, _ = im.cmap(im.norm(g[i, j]))
                    ink = "black" if 0.299 * r + 0.587 * gr + 0.114 * bl > 0.5 else "white"
                    ax.text(j, i, f"{g[i, j]:.2f}", ha="center", va="center", fontsize=6, color=ink)
            ax.set_xticks(range(len(la)), [f"{v:g}" for v in la], fontsize=7)
            ax.set_yticks(range(len(lb)), [f"{v:g}" for v in lb], fontsize=7)
            ax.set_xlabel(axis_label(a), fontsize=8)
            ax.set_ylabel(axis_label(b), fontsize=8)
            ax.set_title(f"{arm.name}: {meta.label}", fontsize=8)
            fig.colorbar(im, ax=ax, label=meta.unit, shrink=0.85)
    title = (f"{study.name}: {Path(map_name).stem} map, {a.replace('_', ' ')} x {b.replace('_', ' ')} "
             f"(mean of {study.seeds} seeds)")  # fmt: skip
    fig.suptitle(textwrap.fill(title, int(fig.get_figwidth() * 11)), fontsize=9)
    fig.tight_layout()
    return save_figure(fig, path)


def _judge(study: StudyConfig, comp: Comparison, values: dict[str, dict[str, dict[str, np.ndarray]]],
           map_name: str, index: int) -> tuple[Check, dict[str, Any]]:  # fmt: skip
    """``a`` better than ``b`` on the metric (paired by seed; 95% interval of the difference
    on the better side of 0) at every judged condition."""
    meta = METRICS[comp.metric]
    sign = 1.0 if meta.higher_is_better else -1.0
    judged = study.conditions if comp.where == "every" else study.conditions[:1]
    parts, wins = [], 0
    for c in judged:
        d = values[comp.a][c.name][comp.metric] - values[comp.b][c.name][comp.metric]
        d = d[np.isfinite(d)]
        if len(d) < 2:
            parts.append(f"{c.name}: {len(d)} seeds with a value (needs 2)")
            continue
        m, lo, hi = mean_ci(d)
        won = better(d, sign)
        wins += won
        tie = " (all seeds equal)" if tied(d) else ""
        parts.append(f"{c.name}: {fmt_ci(m, lo, hi)}{tie}")
    where = "at every condition" if comp.where == "every" else "at the baseline"
    claim = (f"compare[{index}]: {comp.a} does better than {comp.b} on {meta.label} "
             f"({'higher' if sign > 0 else 'lower'} is better) {where}"
             + (f", {Path(map_name).stem} map" if len(study.maps) > 1 else ""))  # fmt: skip
    numbers = (f"{comp.a} minus {comp.b} ({meta.unit}), paired by seed, {study.seeds} seeds: "
               + "; ".join(parts) + f" -> better at {wins} of {len(judged)}")  # fmt: skip
    base = values[comp.a]["baseline"][comp.metric] - values[comp.b]["baseline"][comp.metric]
    base = base[np.isfinite(base)]
    key = {"label": claim, "baseline": mean_ci(base) if len(base) >= 2 else None,
           "better_at": wins, "judged": len(judged)}  # fmt: skip
    return Check(claim, wins == len(judged), numbers), key


def plural(n: int, word: str) -> str:
    """``n word`` or ``n words``."""
    return f"{n} {word}{'' if n == 1 else 's'}"


def _degradation_sentence(study: StudyConfig, vals: dict[str, dict[str, dict[str, np.ndarray]]]) -> str:
    """How the escape rate (averaged over the arms) moves on one map."""
    arms = [a.name for a in study.arms]

    def rate(name: str) -> float:
        return float(np.mean([np.nanmean(vals[a][name]["escape_rate"]) for a in arms]))

    base = rate("baseline")
    lv = study.noise.levels
    if study.noise.one_at_a_time and lv.varied:
        moves = sorted((rate(Condition(((src, lv.of(src)[-1]),)).name) - base, src) for src in lv.varied)
        worst, mild = moves[0], moves[-1]

        def said(move: tuple[float, str]) -> str:
            src = move[1]
            verb = "falls to" if move[0] < 0 else ("rises to" if move[0] > 0 else "stays at")
            return (f"{verb} {base + move[0]:.2f} at {src.replace('_', ' ')} {lv.of(src)[-1]:g} "
                    f"({SOURCES[src].unit})")  # fmt: skip

        if len(moves) == 1:
            return f"the escape rate, {base:.2f} with no varied noise, {said(worst)}"
        return (f"the escape rate, {base:.2f} with no varied noise, {said(worst)}, the most harmful "
                f"of the {len(moves)} sources at their highest levels, and {said(mild)}, the least")  # fmt: skip
    if study.noise.grid is not None:
        a, b = study.noise.grid
        corner = Condition(((a, lv.of(a)[-1]), (b, lv.of(b)[-1])))
        return (f"the escape rate goes from {base:.2f} with no varied noise to {rate(corner.name):.2f} "
                f"with both {a.replace('_', ' ')} = {lv.of(a)[-1]:g} {SOURCES[a].unit} and "
                f"{b.replace('_', ' ')} = {lv.of(b)[-1]:g} {SOURCES[b].unit}")  # fmt: skip
    best = max(arms, key=lambda x: float(np.nanmean(vals[x]["baseline"]["escape_rate"])))
    return f"{best} escapes most often ({np.nanmean(vals[best]['baseline']['escape_rate']):.2f} of episodes)"


def summary_sentences(study: StudyConfig, values: dict[str, dict[str, dict[str, dict[str, np.ndarray]]]],
                      judged: list[dict[str, Any]]) -> list[str]:  # fmt: skip
    """What the data say, in two sentences computed from the runs: how the escape rate
    moves (averaged over the arms: the most and the least harmful varied source, or the
    grid's far corner; per map) and how the comparisons came out (``judged``: what
    the comparisons' judgement found, per comparison and map, in that order)."""
    if len(study.maps) == 1:
        first = "Averaged over the arms, " + _degradation_sentence(study, values[study.maps[0]]) + "."
    else:
        first = "Averaged over the arms, " + "; ".join(
            f"on the {Path(m).stem} map {_degradation_sentence(study, values[m])}" for m in study.maps
        ) + "."
    if not study.compare:
        return [first, "The study names no comparisons to judge."]
    said = []
    per = len(study.maps)
    for i, comp in enumerate(study.compare):
        keys = judged[i * per : (i + 1) * per]
        wins, total = sum(k["better_at"] for k in keys), sum(k["judged"] for k in keys)
        unit = "condition" if per == 1 else "(map, condition) pair"
        said.append(
            f"{comp.a} does better than {comp.b} on {METRICS[comp.metric].label} at {wins} of "
            f"{total} {unit}" + ("s" if total != 1 else "")
        )
    return [first, "Of the comparisons (95% intervals of the seed-paired differences): " + "; ".join(said) + "."]


def write_summary(study: StudyConfig, outcomes: list[Outcome], out: Path) -> None:
    """``study.json`` (read by the report) and ``study.md`` (to paste into a page)."""
    o = outcomes[0]
    data = {
        "kind": "robotsim-study/1",
        "name": study.name,
        "question": study.question,
        "runs": study.n_runs,
        "conditions": [c.name for c in study.conditions],
        "summary": o.mechanism_notes,
        "outcomes": {
            x.name: {"title": x.title, "holds": x.holds, "checks": [c.__dict__ for c in x.checks],
                     "table": x.table, "figure": x.figure, "comparisons": x.keys,
                     "figures": [x.figure, *(n.removeprefix("figure: ") for n in x.notes if n.startswith("figure: "))]
                     if x.figure else []}
            for x in outcomes
        },
    }  # fmt: skip
    write_text_atomic(out / "study.json", json.dumps(data, indent=1, default=float))
    lines = [
        f"**{study.name}** ({study.n_runs} runs). {study.question}",
        "",
        " ".join(o.mechanism_notes),
        "",
    ]
    if o.keys:  # the comparisons at a glance
        lines += ["| comparison | holds | difference at the baseline (95% interval) | better at |",
                  "|---|---|---|---|"]  # fmt: skip
        for c, k in zip(o.checks, o.keys, strict=True):
            at = fmt_ci(*k["baseline"]) if k["baseline"] else "too few seeds"
            lines.append(f"| {c.claim} | {'yes' if c.holds else 'no'} | {at} | "
                         f"{k['better_at']} of {k['judged']} conditions |")  # fmt: skip
        lines.append("")
    checks = [c for x in outcomes for c in x.checks]  # the transfer study's too
    if checks:
        lines += ["| claim | verdict | numbers |", "|---|---|---|"]
        lines += [
            f"| {c.claim} | {'holds' if c.holds else 'does not hold'} | {c.numbers} |"
            for c in checks
        ]
    write_text_atomic(out / "study.md", "\n".join(lines) + "\n")
