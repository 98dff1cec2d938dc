"""``robotsim reliability``: what decides the reliability arbitrator in this task.

The reliability-based arbitrator (Lee, Shimojo and O'Doherty 2014;
:class:`~controllers.arbitration.ReliabilityConfig`) has two settings that are this
task's rather than their model's, and this study measures both:

1. **chi_MF's normaliser** ``delta_max``, swept over :data:`DELTA_MAX` (5, the largest
   fear, to the bound on abs(delta), 500): per value the model-based share of steps (the
   whole run and its first 1000 episodes) and Fig. 5's early gain (model-free +
   model-based minus model-free over the first 1000 episodes, the verdict code of
   ``robotsim paper``), 10 seeds at paper scale. The model-free arm is the paper's own.
2. **The time step** ``dt`` over which P_MB is integrated: P_MB at the end of each of the
   first 2000 episodes with Lee's 0.1 and with 1 (one unit per transition), at the bound
   and at ``delta_max = 5``, 10 seeds.

Runs go through the run store (resumable; in the folder of ``robotsim paper`` its runs
are reused). Writes ``reliability.md``, ``.json``, ``reliability_delta_max.png`` and
``reliability_dt.png``.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from controllers.agent import BrainConfig
from controllers.arbitration import (
    ArbitratorConfig,
    ReliabilityArbitrator,
    ReliabilityConfig,
    td_error_bound,
)
from robotsim.files import folder_lock, write_text_atomic
from robotsim.hexworld import HexWorld
from robotsim.percept import Percept
from scenarios.analysis.figures import pyplot, save_figure
from scenarios.analysis.matrix import key_text
from scenarios.analysis.stats import mean_ci
from scenarios.engines.objects import StepHook
from scenarios.engines.play import HexTables, fresh_brain, play
from scenarios.paper.experiments import arm_specs, experiment_specs, experiment_world
from scenarios.paper.readings import Reading, study_configs
from scenarios.paper.reproduce import analyse_all
from scenarios.runs.backends import run_all
from scenarios.runs.spec import RunSpec
from scenarios.runs.store import RunStore

#: chi_MF's normalisers swept: from the largest fear (this project's old default) to the
#: bound on abs(delta) (``None``: :func:`~controllers.arbitration.td_error_bound`, 500).
DELTA_MAX: tuple[float | None, ...] = (5.0, 10.0, 20.0, 50.0, 100.0, None)

#: P_MB's time steps compared: Lee's lab code (0.1) and one unit per transition.
DT = (0.1, 1.0)

#: Episodes and seeds of the P_MB dynamics (paper scale; ``quick``: 200 and 2).
DYNAMICS_EPISODES, DYNAMICS_SEEDS = 2000, 10

MODEL_BASED = 2


def _label(delta_max: float | None) -> str:
    return "the bound" if delta_max is None else f"{delta_max:g}"


def normaliser_reading(delta_max: float | None) -> Reading:
    """The reliability arbitrator (its defaults) with chi_MF's normaliser ``delta_max``."""
    return Reading(
        f"reliability delta_max={_label(delta_max)}",
        f"the reliability arbitrator with delta_max = {_label(delta_max)}",
        arbitrator={"kind": "reliability", "reliability": ReliabilityConfig(delta_max=delta_max)},
        not_paper=True,
    )


def _share(runs: list[dict[str, np.ndarray]], episodes: int | None = None) -> list[float]:
    """The model-based share of steps per run (over its first ``episodes``, or all)."""
    out = []
    for r in runs:
        rows = r["system_steps"][:episodes].astype(np.float64)
        out.append(float(rows[:, MODEL_BASED].sum() / max(1.0, rows.sum())))
    return out


def normaliser_sweep(
    out: Path, quick: bool, backend: str, address: str | None, workers: int | None,
    progress: bool,
) -> list[dict[str, Any]]:  # fmt: skip
    """Part 1: per delta_max, the model-based share and Fig. 5's early gain."""
    cfg = study_configs(quick)["fig5"]
    readings = [normaliser_reading(d) for d in DELTA_MAX]
    store = RunStore(out)
    specs: dict[str, RunSpec] = {}
    for reading in readings:
        for spec in experiment_specs(cfg):
            s = reading.apply(spec)
            specs.setdefault(s.key, s)
    report = run_all(list(specs.values()), store, backend=backend, address=address,
                     workers=workers, progress=progress)  # fmt: skip
    report.check()
    early = min(1000, cfg.episodes)
    both = next(a for a in cfg.arms if set(a.systems) == {"mf", "mb"})
    rows = []
    for d, reading in zip(DELTA_MAX, readings, strict=True):
        (o,) = analyse_all({"fig5": cfg}, ["fig5"], store, None, None, transform=reading.apply,
                           quiet=True)  # fmt: skip
        runs = [store.load(reading.apply(s)) for s in arm_specs(cfg, both, range(cfg.seeds))]
        rows.append({
            "early_episodes": early,
            "delta_max": td_error_bound(BrainConfig().actor_critic.gamma) if d is None else d,
            "is_bound": d is None,
            "mb_share": mean_ci(_share(runs)),
            "mb_share_early": mean_ci(_share(runs, early)),
            "fig5_holds": o.holds,
            "fig5_early_gain": o.keys[0],
        })  # fmt: skip
    return rows


#: Transitions over which P_MB is also traced step by step (the first episodes).
STEP_TRACE = 300


class _PmbRecorder(StepHook):
    """P_MB after each transition (the objects loop, which gives the fused engine's numbers)."""

    def __init__(self, arbitrator: ReliabilityArbitrator) -> None:
        self.arbitrator = arbitrator
        self.values: list[float] = []

    def after_step(self, percept: Percept, action: int, nxt: Percept, delta: float) -> None:
        self.values.append(self.arbitrator.p_mb)


def p_mb_trace(
    delta_max: float | None, dt: float, episodes: int, seed: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """P_MB of Fig. 5's model-free + model-based prey at the end of each episode and after
    each of its first :data:`STEP_TRACE` transitions, and abs(delta) of every transition
    (one episode at a time: the same run as one call)."""
    cfg = study_configs(False)["fig5"]
    rel = ReliabilityConfig(delta_max=delta_max, dt=dt)
    arb = ArbitratorConfig(kind="reliability", reliability=rel)
    brain = BrainConfig(systems=("mf", "mb"), arbitrator=arb)
    world_cfg = experiment_world(cfg)
    agent, rng = fresh_brain(brain, seed)  # as `robotsim train` and the run store split a seed
    assert isinstance(agent.arbitrator, ReliabilityArbitrator)
    world = HexWorld(world_cfg, rng)
    tables = HexTables(agent, world_cfg)
    recorder = _PmbRecorder(agent.arbitrator)
    trace = np.empty(episodes)
    for e in range(episodes):
        early = len(recorder.values) < STEP_TRACE
        play(agent, world, 1, tables=tables, hook=recorder if early else None)
        trace[e] = agent.arbitrator.p_mb
    steps = np.array([rel.p0, *recorder.values[:STEP_TRACE]])
    # the TD errors: the same run again in one call with its step log (a step log per
    # one-episode call would allocate the engine's log block each time)
    agent, rng = fresh_brain(brain, seed)
    _, log = play(agent, HexWorld(world_cfg, rng), episodes, log_steps=True)
    assert log is not None and agent.arbitrator.p_mb == trace[-1]  # type: ignore[attr-defined]
    return trace, steps, np.abs(log.delta)


def dynamics(quick: bool) -> dict[str, Any]:
    """Part 2: P_MB per episode and per early transition for each dt, at the bound and at
    delta_max = 5."""
    episodes, seeds = (200, 2) if quick else (DYNAMICS_EPISODES, DYNAMICS_SEEDS)
    out: dict[str, Any] = {"episodes": episodes, "seeds": seeds, "traces": {}}
    for d in (None, 5.0):
        for dt in DT:
            runs = [p_mb_trace(d, dt, episodes, s) for s in range(seeds)]
            traces = np.stack([r[0] for r in runs])
            n = min(len(r[1]) for r in runs)
            steps = np.stack([r[1][:n] for r in runs])
            deltas = np.concatenate([r[2] for r in runs])
            out["traces"][f"{_label(d)}|{dt:g}"] = {
                "delta_max": _label(d), "dt": dt, "mean": traces.mean(axis=0).tolist(),
                "low": np.percentile(traces, 10, axis=0).tolist(),
                "high": np.percentile(traces, 90, axis=0).tolist(),
                "steps_mean": steps.mean(axis=0).tolist(),
                "abs_delta": {"mean": float(deltas.mean()), "p99": float(np.percentile(deltas, 99)),
                              "max": float(deltas.max())},
            }  # fmt: skip
    return out


def run_reliability(
    out: Path, quick: bool = False, backend: str = "local", address: str | None = None,
    workers: int | None = None, progress: bool = True,
) -> dict[str, Any]:  # fmt: skip
    """Run the study into ``out`` (resumable) and write its files; returns the summary."""
    t0 = time.perf_counter()
    with folder_lock(out):
        sweep = normaliser_sweep(out, quick, backend, address, workers, progress)
        dyn = dynamics(quick)
        result = {
            "scale": "quick (300 episodes, 2 seeds)" if quick else "paper scale (Fig. 5: 20000 "
            "episodes, 10 seeds per value)",
            "delta_max": sweep,
            "dt": dyn,
            "wall time (s)": round(time.perf_counter() - t0, 1),
            "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        }
        write_text_atomic(out / "reliability.json", json.dumps(result, indent=1, default=float))
        write_text_atomic(out / "reliability.md", markdown(result))
        plot_sweep(sweep, out / "reliability_delta_max.png", str(result["scale"]))
        plot_dynamics(dyn, out / "reliability_dt.png")
    return result


def markdown(result: dict[str, Any]) -> str:
    """The study's tables as Markdown."""
    early = result["delta_max"][0]["early_episodes"]
    lines = [
        "# What decides the reliability arbitrator (`robotsim reliability`)",
        "",
        f"Scale: {result['scale']}. Defaults otherwise (dt = 0.1, Lee's bins, the systems "
        "sampled by P_MB, the lab code's initial rates).",
        "",
        f"| delta_max | model-based share of steps | in the first {early} episodes | Fig. 5's "
        f"early gain (model-free + model-based minus model-free, first {early} episodes) | Fig. 5 |",
        "|---|---|---|---|---|",
    ]
    for r in result["delta_max"]:
        name = f"{r['delta_max']:g}" + (" (the bound, default)" if r["is_bound"] else "")
        m, lo, hi = r["mb_share"]
        me, loe, hie = r["mb_share_early"]
        lines.append(
            f"| {name} | {m:.1%} [{lo:.1%}, {hi:.1%}] | {me:.1%} [{loe:.1%}, {hie:.1%}] | "
            f"{key_text(r['fig5_early_gain'], label=False)} | "
            f"{'holds' if r['fig5_holds'] else 'no'} |"
        )
    dyn = result["dt"]
    lines += ["", f"P_MB after transition t and at the end of episode e (mean of {dyn['seeds']} "
              f"seeds; the figure's band: 10-90% of them), and the TD errors of those "
              f"{dyn['episodes']} episodes:", "",
              "| delta_max | dt | t = 10 | t = 100 | e = 1 | e = 10 | e = 100 | e = 1000 | last "
              "| mean abs(delta) | 99th percentile | largest |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for t in dyn["traces"].values():
        mean, steps = t["mean"], t["steps_mean"]
        at = [mean[i] if i < len(mean) else None for i in (0, 9, 99, 999)]
        early = [steps[i] if i < len(steps) else None for i in (10, 100)]
        cells = " | ".join("-" if v is None else f"{v:.3f}" for v in (*early, *at))
        d = t["abs_delta"]
        lines.append(f"| {t['delta_max']} | {t['dt']:g} | {cells} | {mean[-1]:.3f} | "
                     f"{d['mean']:.2f} | {d['p99']:.1f} | {d['max']:.1f} |")  # fmt: skip
    return "\n".join(lines) + "\n"


def plot_sweep(rows: list[dict[str, Any]], path: Path, scale: str) -> None:
    """The model-based share and Fig. 5's early gain against delta_max (log axis)."""
    plt = pyplot()
    x = np.array([r["delta_max"] for r in rows])
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(9.0, 3.3))
    early = rows[0]["early_episodes"]
    for key, colour, label in (("mb_share", "#c0392b", "whole run"),
                               ("mb_share_early", "#555555", f"first {early} episodes")):  # fmt: skip
        v = np.array([r[key] for r in rows])
        ax1.plot(x, v[:, 0], "o-", color=colour, label=label)
        ax1.fill_between(x, v[:, 1], v[:, 2], color=colour, alpha=0.2)
    ax1.set_ylabel("model-based share of steps")
    ax1.legend(fontsize=7)
    g = np.array([[r["fig5_early_gain"][k] for k in ("mean", "low", "high")] for r in rows])
    ax2.plot(x, g[:, 0], "o-", color="#3b6fb6")
    ax2.fill_between(x, g[:, 1], g[:, 2], color="#3b6fb6", alpha=0.25)
    ax2.axhline(0.0, color="#999999", lw=0.8)
    ax2.set_ylabel(f"Fig. 5's early gain (first {early} episodes):\nmean fear per step, "
                   "model-free + model-based\nminus model-free")
    from matplotlib.ticker import NullFormatter  # matplotlib: only when a figure is drawn

    for ax in (ax1, ax2):
        ax.set_xscale("log")
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_xticks(x, [f"{v:g}" + ("\n(bound)" if r["is_bound"] else "") for v, r in zip(x, rows, strict=True)])
        ax.set_xlabel("delta_max (chi_MF's normaliser)")
    fig.suptitle(f"Reliability arbitrator: chi_MF's normaliser decides the split ({scale}; 95% intervals)",
                 fontsize=9)  # fmt: skip
    fig.tight_layout()
    save_figure(fig, path)


def plot_dynamics(dyn: dict[str, Any], path: Path) -> None:
    """P_MB over the first transitions (both normalisers), then per episode for each
    normaliser (log episode axis), for each dt."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(12.0, 3.3), sharey=True)
    colours = {0.1: "#3b6fb6", 1.0: "#c0392b"}
    for t in dyn["traces"].values():
        colour = colours.get(t["dt"], "#333333")
        style = "-" if t["delta_max"] == "the bound" else "--"
        axes[0].plot(np.arange(len(t["steps_mean"])), t["steps_mean"], style, color=colour,
                     lw=1.1, label=f"dt = {t['dt']:g}, delta_max = {t['delta_max']}")  # fmt: skip
    axes[0].set_xlabel("transition")
    axes[0].set_title(f"the first {STEP_TRACE} transitions (mean of seeds)", fontsize=8)
    axes[0].legend(fontsize=6)
    for ax, d in zip(axes[1:], ("the bound", "5"), strict=True):
        for t in dyn["traces"].values():
            if t["delta_max"] != d:
                continue
            e = np.arange(1, len(t["mean"]) + 1)
            label = f"dt = {t['dt']:g}" + (" (Lee's code, default)" if t["dt"] == 0.1 else "")
            ax.plot(e, t["mean"], color=colours.get(t["dt"], "#333333"), lw=1.2, label=label)
            ax.fill_between(e, t["low"], t["high"], color=colours.get(t["dt"], "#333333"), alpha=0.2)
        ax.set_xscale("log")
        ax.set_xlabel("episode")
        ax.set_title(f"at each episode's end, delta_max = {d}" + (" (500, default)" if d == "the bound" else ""), fontsize=8)
        ax.legend(fontsize=7)
    axes[0].set_ylabel("P_MB")
    fig.suptitle(f"P_MB over the first {dyn['episodes']} episodes (mean, 10-90% of "
                 f"{dyn['seeds']} seeds), model-free + model-based prey", fontsize=9)  # fmt: skip
    fig.tight_layout()
    save_figure(fig, path)
