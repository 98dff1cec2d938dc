"""The paper's experiments on the robots: the verdicts of Figs. 3-8 and Table I in the
physics world, beside the hex grid's, from the same verdict code.

Each *condition* reruns the experiments with one change to every run: the hex grid
(the paper's world, at the same scale as the robots, so the columns compare like with
like), the pymunk robots without noise, the robots with :data:`DEFAULT_NOISE`, and the
robots with that noise driven by a brain that first learned on the hex grid
(:attr:`Scale.pretrain_episodes` episodes, the fused engine) and then goes on learning on the
robots. The first three learn from scratch. Runs are content-hashed like
``robotsim paper``'s, so an interrupted study resumes without repeating finished runs
and ``--backend ray`` runs the same runs on a cluster.

Outputs in the folder: ``physics.json`` / ``.md`` / ``.csv`` (conditions x claims, each
cell's verdict and key numbers with 95% intervals), ``physics.png`` (the matrix), and
``physics_episodes.csv.gz``: one tidy row per episode of every run (pandas reads it
with no options).
"""

from __future__ import annotations

import csv
import dataclasses
import functools
import gzip
import html
import json
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from robotsim.files import atomic_path, folder_lock, write_text_atomic
from robotsim.percept import Termination
from robotsim.physics import NoiseConfig, PhysicsConfig
from scenarios.analysis.matrix import (
    KEY_MEANING,
    TITLES,
    key_text,
    matrix_cell,
    matrix_table,
    plot_matrix,
    write_matrix_csv,
)
from scenarios.analysis.matrix import matrix_markdown as table
from scenarios.analysis.report import STYLE
from scenarios.analysis.stats import mean_ci
from scenarios.paper.experiments import (
    ExperimentConfig,
    arm_specs,
    experiment_specs,
    load_experiment,
)
from scenarios.paper.reproduce import (
    analyse_all,
    shipped_evolution_generations,
    shipped_evolution_history,
)
from scenarios.runs.backends import run_all
from scenarios.runs.spec import RunSpec
from scenarios.runs.store import RunStore

#: The noise of the "default noise" rows: small, realistic disturbances of a wheeled
#: robot, every source at once (a tenth to a half of the CI suite's "noisy robots").
DEFAULT_NOISE = NoiseConfig(
    wheel_speed=0.05,
    slip_longitudinal=0.05,
    slip_lateral=0.02,
    pose_position=0.02,
    pose_heading=0.02,
    latency_s=1 / 30,
    predator_speed=0.1,
)


#: The experiments run on the robots (Fig. 4 comes free: its arms are Fig. 5's and 6's).
STEMS = ("fig3", "fig4", "fig5", "fig6", "fig7", "fig8")


CLAIMS = ("fig3", "fig4", "fig5", "fig6", "table1", "fig7", "fig8")


@dataclass(frozen=True)
class Scale:
    """How long the runs are: a decision on the robots costs ~370 us at the 1.5 s pace
    (180 Chipmunk steps, most of it stepping, in the fused physics engine) against
    0.6-10 us on the hex grid, so the paper's 20000 episodes per run are out of reach
    (docs/results-physics.md, "Scale")."""

    episodes: int
    """Episodes per run of the 20000-episode experiments (Figs. 3-7)."""
    fig8_episodes: int
    """Fig. 8: episodes before the reward reversal ..."""
    fig8_reversal: int
    """... and after it."""
    pretrain_episodes: int
    """The hex-trained rows: episodes on the hex grid before the robots."""
    seeds: int = 10

    def configs(self) -> dict[str, ExperimentConfig]:
        """The experiments at this scale (the kappa sweep left out)."""
        out = {}
        for stem in STEMS:
            cfg = load_experiment(stem)
            n = self.fig8_episodes if cfg.reversal_episodes else self.episodes
            out[stem] = dataclasses.replace(
                cfg,
                episodes=n,
                reversal_episodes=self.fig8_reversal if cfg.reversal_episodes else 0,
                seeds=self.seeds,
                sweep=(),
                window=max(10, min(cfg.window, n // 10)),
                zoom_episodes=min(cfg.zoom_episodes, n),
                zoom_window=max(5, min(cfg.zoom_window, n // 20)),
                share_window=max(10, min(cfg.share_window, n // 4)),
                table_e=tuple(e for e in cfg.table_e if e <= n),
            )
        return out


#: The study's scale (docs/results-physics.md, with its time on 2 cores): at
#: 2500 episodes the model-free curve was still rising on the robots; at 5000 no change
#: is detectable at the end, on the robots or the hex grid.
FULL = Scale(episodes=5000, fig8_episodes=2000, fig8_reversal=1000, pretrain_episodes=5000)


#: A smoke scale that runs the same code in about a minute (verdicts not expected to hold).
QUICK = Scale(episodes=40, fig8_episodes=30, fig8_reversal=20, pretrain_episodes=200, seeds=2)


@dataclass(frozen=True)
class Condition:
    """One row of the comparison: how every run of the experiments is changed."""

    name: str
    label: str
    physics: PhysicsConfig | None = None
    """The robots' config (``None``: the hex grid)."""
    pretrained: bool = False
    """The brain first learns ``Scale.pretrain_episodes`` episodes on the hex grid."""

    def apply(self, spec: RunSpec, scale: Scale) -> RunSpec:
        """``spec`` in this condition."""
        return dataclasses.replace(
            spec,
            physics=self.physics,
            pretrain_episodes=scale.pretrain_episodes if self.pretrained else 0,
            label=f"{self.name}: {spec.label}",
        )


CONDITIONS = (
    Condition("hex grid", "the paper's hex grid, same scale as the robots"),
    Condition(
        "robots, no noise", "pymunk robots, no noise, learning from scratch", PhysicsConfig()
    ),
    Condition(
        "robots, default noise",
        "pymunk robots with DEFAULT_NOISE, learning from scratch",
        PhysicsConfig(noise=DEFAULT_NOISE),
    ),
    Condition(
        "robots, hex-trained",
        "pymunk robots with DEFAULT_NOISE; the brain first learned on the hex grid",
        PhysicsConfig(noise=DEFAULT_NOISE),
        pretrained=True,
    ),
)


#: Fig. 8 with one source of ``DEFAULT_NOISE`` at a time, learning from scratch on
#: the robots: which source makes the healthy-vs-OCD difference hold "with noise".
FIG8_SOURCES: dict[str, NoiseConfig] = {
    "wheel speed": NoiseConfig(wheel_speed=DEFAULT_NOISE.wheel_speed),
    "slip": NoiseConfig(
        slip_longitudinal=DEFAULT_NOISE.slip_longitudinal, slip_lateral=DEFAULT_NOISE.slip_lateral
    ),
    "pose": NoiseConfig(
        pose_position=DEFAULT_NOISE.pose_position, pose_heading=DEFAULT_NOISE.pose_heading
    ),
    "latency": NoiseConfig(latency_s=DEFAULT_NOISE.latency_s),
    "predator speed": NoiseConfig(predator_speed=DEFAULT_NOISE.predator_speed),
}
FIG8_CONDITIONS = tuple(
    Condition(
        f"robots, {name} only",
        f"pymunk robots with DEFAULT_NOISE's {name} alone, Fig. 8 only",
        PhysicsConfig(noise=noise),
    )
    for name, noise in FIG8_SOURCES.items()
)


def condition_specs(scale: Scale) -> list[tuple[Condition, RunSpec]]:
    """Every run of the study with its condition, each once (a run several experiments
    share is one run): every experiment in ``CONDITIONS``, Fig. 8 alone in
    ``FIG8_CONDITIONS``."""
    found: dict[str, tuple[Condition, RunSpec]] = {}
    configs = scale.configs()
    for conds, stems in ((CONDITIONS, tuple(configs)), (FIG8_CONDITIONS, ("fig8",))):
        for cond in conds:
            for stem in stems:
                for spec in experiment_specs(configs[stem]):
                    s = cond.apply(spec, scale)
                    found.setdefault(s.key, (cond, s))
    return list(found.values())


def all_specs(scale: Scale) -> list[RunSpec]:
    """Every run of the study, each once."""
    return [s for _, s in condition_specs(scale)]


def run_physics_paper(
    out: Path,
    quick: bool = False,
    backend: str = "local",
    address: str | None = None,
    workers: int | None = None,
    progress: bool = True,
) -> dict[str, Any]:
    """Run the study into ``out`` (resumable, locked) and write its outputs; returns the matrix."""
    scale = QUICK if quick else FULL
    configs = scale.configs()
    t0 = time.perf_counter()
    with folder_lock(out):
        store = RunStore(out)
        specs = all_specs(scale)
        report = run_all(
            specs, store, backend=backend, address=address, workers=workers, progress=progress
        )

        matrix: dict[str, Any] = {"rows": [], "claims": list(CLAIMS), "cells": {}}
        for cond in CONDITIONS:
            outcomes = analyse_all(
                configs,
                list(CLAIMS),
                store,
                None,  # the verdicts only: this study writes its own files
                shipped_evolution_history(),
                transform=functools.partial(cond.apply, scale=scale),
                quiet=True,
                generations=shipped_evolution_generations(),
            )
            matrix["rows"].append(
                {
                    "name": cond.name,
                    "label": cond.label,
                    "noise": dataclasses.asdict(cond.physics.noise) if cond.physics else None,
                    "pretrained": cond.pretrained,
                }
            )
            matrix["cells"][cond.name] = {o.name: matrix_cell(o) for o in outcomes}
        matrix["fig8_breakdown"] = {}
        for cond in FIG8_CONDITIONS:
            (o,) = analyse_all({"fig8": configs["fig8"]}, ["fig8"], store, None, None,
                               transform=functools.partial(cond.apply, scale=scale), quiet=True)  # fmt: skip
            matrix["fig8_breakdown"][cond.name] = matrix_cell(o)
        seconds = {c.name: 0.0 for c in (*CONDITIONS, *FIG8_CONDITIONS)}
        for cond, s in condition_specs(scale):
            if store.has(s):
                seconds[cond.name] += float(store.load(s)["seconds"])
        matrix["meta"] = {
            "scale": scale_text(scale, quick),
            "default noise": dataclasses.asdict(DEFAULT_NOISE),
            "runs computed / reused / failed": f"{len(report.computed)} / {len(report.reused)} / {len(report.failed)}",
            "wall time this invocation (s)": round(time.perf_counter() - t0, 1),
            "compute seconds per condition (summed over runs)": {
                k: round(v, 1) for k, v in seconds.items()
            },
            "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        }
        ends = episode_ends(store, scale)
        matrix["episode_ends"] = ends
        write_text_atomic(out / "physics.json", json.dumps(matrix, indent=1, default=float))
        write_text_atomic(out / "physics.md", matrix["meta"]["scale"] + ".\n\n" + markdown(matrix)
                          + "\n" + breakdown_markdown(matrix)
                          + "\n" + ends_markdown(ends))  # fmt: skip
        _write_matrix_csv(out / "physics.csv", matrix)
        plot(matrix, out / "physics.png")
        write_episodes(out / "physics_episodes.csv.gz", store, scale)
        write_html(out, matrix)
    report.check()  # after the outputs of what finished: the command exits 1
    return matrix


def scale_text(scale: Scale, quick: bool) -> str:
    """The study's scale in words."""
    return (
        ("QUICK SMOKE RUN, not the study's scale: " if quick else "")
        + f"{scale.seeds} runs per arm x {scale.episodes} episodes (Figs. 3-7), Fig. 8: "
        f"{scale.fig8_episodes} + {scale.fig8_reversal} after the reversal; hex-trained "
        f"rows: {scale.pretrain_episodes} hex episodes first"
    )


def markdown(matrix: dict[str, Any]) -> str:
    """Conditions x claims as a Markdown table (verdict and first key number per cell)."""

    return table(matrix, rows="rows", header="world")


def _write_matrix_csv(path: Path, matrix: dict[str, Any]) -> None:

    write_matrix_csv(path, matrix, rows="rows", header="world")


def plot(matrix: dict[str, Any], path: Path) -> None:
    """The matrix: a column per world, a row per claim, green where it holds."""

    shaped = {
        **matrix,
        "readings": [{**r, "paper": False, "not_paper": False} for r in matrix["rows"]],
    }
    plot_matrix(
        shaped,
        path,
        title="Which claims hold in which world (green: holds; number: the first key figure)",
    )


#: The columns of ``physics_episodes.csv.gz``.
EPISODE_FIELDS = (
    "world",
    "systems",
    "kappa_modb_pos",
    "seed",
    "phase",
    "episode",
    "decisions",
    "mean_fear",
    "termination",
    "escaped",
    "time_to_escape_s",
    "contacts",
    "share_pavlovian",
    "share_model_free",
    "share_model_based",
)


def write_episodes(path: Path, store: RunStore, scale: Scale) -> int:
    """One tidy row per episode of every stored run (pandas reads it with no options);
    returns the number of rows. Time to escape is in simulated seconds on the robots
    (decisions x the decision period), in decisions on the hex grid; empty when the
    episode timed out."""
    rows = 0
    with atomic_path(path) as tmp, gzip.open(tmp, "wt", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(EPISODE_FIELDS)
        for cond, s in condition_specs(scale):
            if store.has(s):
                rows += _episode_rows(w, cond, s, store.load(s))
    return rows


def _episode_rows(w: Any, cond: Condition, spec: RunSpec, r: dict[str, np.ndarray]) -> int:
    steps = r["steps"].astype(np.int64)
    reason = r["reason"].astype(np.int64)
    fear = r["reward_sum"] / np.maximum(steps, 1)
    shares = r["system_steps"] / np.maximum(steps, 1)[:, None]
    contacts = r.get("contacts", np.zeros_like(steps))
    dt = cond.physics.decision_dt if cond.physics is not None else 1.0
    systems = "+".join(spec.brain.systems)
    kappa = spec.brain.arbitrator.kappa_modb_pos
    escaped = (reason == int(Termination.ESCAPED_DISTANCE)) | (
        reason == int(Termination.ESCAPED_HIDDEN)
    )
    for e in range(len(steps)):
        phase = "reversed" if e >= spec.episodes else "learning"
        tte = f"{steps[e] * dt:g}" if escaped[e] else ""
        w.writerow(
            [
                cond.name,
                systems,
                f"{kappa:g}",
                spec.seed,
                phase,
                e,
                int(steps[e]),
                f"{fear[e]:.6g}",
                Termination(int(reason[e])).label,
                bool(escaped[e]),
                tte,
                int(contacts[e]),
                f"{shares[e, 0]:.4g}",
                f"{shares[e, 1]:.4g}",
                f"{shares[e, 2]:.4g}",
            ]
        )
    return len(steps)


def episode_ends(store: RunStore, scale: Scale) -> list[dict[str, Any]]:
    """How episodes end, per world, brain and phase: the share escaped within the cap,
    the time-out share (the episodes the cap cuts) and the restricted mean time to
    escape (decisions; simulated seconds on the robots), each the mean over seeds with
    a 95% interval; and who was in control (``control``: the decision-weighted share of
    the Pavlovian, model-free and model-based systems, mean over seeds), the
    mechanism behind a difference in how they end. The experiments: Fig. 8 (close starts, a reward reversal) and the
    others (Figs. 3-7); the phases: the last 10% of the learning episodes, and the
    episodes after Fig. 8's reversal."""
    groups: dict[tuple[str, str, str, float, str], list[tuple[float, ...]]] = {}
    dts: dict[str, float] = {}
    for cond, spec in condition_specs(scale):
        if not store.has(spec):
            continue
        r = store.load(spec)
        steps, reason = r["steps"].astype(np.int64), r["reason"].astype(np.int64)
        control = r["system_steps"].astype(np.int64)
        dts[cond.name] = cond.physics.decision_dt if cond.physics is not None else 0.0
        parts = {"learning, last 10%": (slice(int(spec.episodes * 0.9), spec.episodes),
                                        spec.world.max_steps)}  # fmt: skip
        if len(steps) > spec.episodes and spec.reversal is not None:
            parts["after the reversal"] = (slice(spec.episodes, None), spec.reversal.max_steps)
        for phase, (part, cap) in parts.items():
            st, why = steps[part], reason[part]
            if not len(st):
                continue
            escaped = np.isin(why, (int(Termination.ESCAPED_DISTANCE), int(Termination.ESCAPED_HIDDEN)))
            key = (cond.name, "Fig. 8" if spec.reversal is not None else "Figs. 3-7",
                   "+".join(spec.brain.systems), spec.brain.arbitrator.kappa_modb_pos,
                   f"{phase} (cap {cap})")  # fmt: skip
            shares = control[part].sum(axis=0) / max(int(st.sum()), 1)
            groups.setdefault(key, []).append(
                (float(escaped.mean()), float(np.mean(why == int(Termination.TIMEOUT))), float(st.mean()),
                 *(float(x) for x in shares))
            )  # fmt: skip
    rows = []
    for (world, experiment, systems, kappa, phase), per_seed in groups.items():
        v = np.array(per_seed)
        row: dict[str, Any] = {"world": world, "experiment": experiment, "systems": systems,
                               "kappa_modb_pos": kappa, "phase": phase, "seeds": len(v)}  # fmt: skip
        for j, name in enumerate(("escaped", "timeout_share", "rmst_decisions")):
            row[name] = mean_ci(v[:, j]) if len(v) > 1 else (float(v[0, j]), math.nan, math.nan)
        row["control"] = {name: float(v[:, 3 + j].mean())
                          for j, name in enumerate(("pavlovian", "model_free", "model_based"))}  # fmt: skip
        dt = dts[world]
        row["rmst_s"] = tuple(x * dt for x in row["rmst_decisions"]) if dt else None
        rows.append(row)
    return rows


def breakdown_markdown(matrix: dict[str, Any]) -> str:
    """Fig. 8 with each noise source alone beside the noiseless and the all-sources rows."""
    lines = ["Fig. 8 (healthy prey stops avoiding sooner), one noise source at a time:", "",
             "| world | holds | key number |", "|---|---|---|"]  # fmt: skip
    cells = {**{n: matrix["cells"][n]["fig8"] for n in ("robots, no noise", "robots, default noise")
                if "fig8" in matrix["cells"].get(n, {})}, **matrix["fig8_breakdown"]}  # fmt: skip
    for name, cell in cells.items():
        key = key_text(cell["keys"][0]) if cell["keys"] else "-"
        lines.append(f"| {name} | {'yes' if cell['holds'] else 'no'} | {key} |")
    return "\n".join(lines) + "\n"


def ends_markdown(rows: list[dict[str, Any]]) -> str:
    """:func:`episode_ends` as a Markdown table."""
    lines = ["How episodes end (the cap in decisions; mean over seeds, 95% interval; in control: "
             "the share of the decisions each system made):", "",
             "| world | experiment | brain | kappa_modb_pos | phase | escaped within the cap "
             "| time-out share | restricted mean time to escape | in control: Pavlovian / "
             "model-free / planner |",
             "|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
    def share(v: tuple[float, float, float]) -> str:
        m, lo, hi = v
        return f"{m:.3f}" if math.isnan(lo) else f"{m:.3f} [{max(lo, 0.0):.3f}, {min(hi, 1.0):.3f}]"

    def time(v: tuple[float, float, float], unit: str) -> str:
        m, lo, hi = v
        return f"{m:.1f} {unit}" if math.isnan(lo) else f"{m:.1f} [{max(lo, 0.0):.1f}, {hi:.1f}] {unit}"

    for r in rows:
        rm = time(r["rmst_decisions"], "decisions")
        if r["rmst_s"] is not None:
            rm += f" ({time(r['rmst_s'], 's')})"
        lines.append(f"| {r['world']} | {r['experiment']} | {r['systems']} | {r['kappa_modb_pos']:g} "
                     f"| {r['phase']} | {share(r['escaped'])} | {share(r['timeout_share'])} | {rm} "
                     f"| {' / '.join(f'{x:.0%}' for x in r['control'].values())} |")  # fmt: skip
    return "\n".join(lines) + "\n" + reversal_scale_text(rows)


def reversal_scale_text(rows: list[dict[str, Any]]) -> str:
    """Whether Fig. 8's reversal cap (the paper's 100 decisions, the same in every world)
    is scaled to each world's episode length: per world, the decisions per episode of
    Fig. 8's last 10% of learning (both arms) against the hex grid's."""
    length: dict[str, list[float]] = {}
    for r in rows:
        if r["experiment"] == "Fig. 8" and r["phase"].startswith("learning"):
            length.setdefault(r["world"], []).append(r["rmst_decisions"][0])
    if "hex grid" not in length:
        return ""
    hex_len = float(np.mean(length["hex grid"]))
    parts = [f"{w} {float(np.mean(v)):.1f} ({float(np.mean(v)) / hex_len:.2f}x)"
             for w, v in length.items() if w != "hex grid"]  # fmt: skip
    return (
        f"\nFig. 8's reversal cap against episode length: in the last 10% of learning before "
        f"the reversal (both arms), an episode takes {hex_len:.1f} decisions on the hex grid; "
        + "; ".join(parts)
        + ". The cap after the reversal is the hex grid's in every world.\n"
    )


#: The worlds of the Fig. 8 window check by default: the hex grid, the robots without
#: noise, with the default noise, and with its latency alone (which decides "with noise").
WINDOW_CONDITIONS = ("hex grid", "robots, no noise", "robots, default noise", "robots, latency only")


def fig8_window(
    out: Path,
    windows: tuple[int, ...] = (100, 300),
    seeds: int = 10,
    conditions: tuple[str, ...] = WINDOW_CONDITIONS,
    quick: bool = False,
    backend: str = "local",
    address: str | None = None,
    workers: int | None = None,
    progress: bool = True,
) -> list[dict[str, Any]]:
    """Does Fig. 8's verdict depend on its window? Fig. 8 alone at each reversal window
    (``reversal_max_steps``, in decisions: time to escape is "theoretically infinite"
    after the reversal, so the window is a choice, not the paper's) in each of
    ``conditions``, ``seeds`` runs per arm at the full scale (``quick``: the smoke scale),
    into the same content-hashed
    store as the study (runs it already has are reused). Writes ``fig8_window.json`` and
    ``.md``; returns one row per (world, window): the verdict, its key number and each
    arm's time-out share in the verdict's episodes (the share the window cuts)."""
    by_name = {c.name: c for c in (*CONDITIONS, *FIG8_CONDITIONS)}
    unknown = [c for c in conditions if c not in by_name]
    if unknown:
        raise ValueError(f"fig8_window: unknown world(s) {unknown}; known: {list(by_name)}")
    if not windows or min(windows) < 1:
        raise ValueError(f"fig8_window: windows must be positive numbers of decisions, got {windows}")
    scale = dataclasses.replace(QUICK if quick else FULL, seeds=seeds)
    base = scale.configs()["fig8"]
    cfgs = {w: dataclasses.replace(base, reversal_max_steps=w, sweep=()) for w in windows}
    k = min(500, base.reversal_episodes)  # the verdict's episodes (analyse_ocd)
    with folder_lock(out):
        store = RunStore(out)
        specs = [by_name[c].apply(sp, scale) for c in conditions for cfg in cfgs.values()
                 for sp in experiment_specs(cfg)]  # fmt: skip
        report = run_all(specs, store, backend=backend, address=address, workers=workers,
                         progress=progress)  # fmt: skip
        rows = []
        for name in conditions:
            cond = by_name[name]
            for w, cfg in cfgs.items():
                transform = functools.partial(cond.apply, scale=scale)
                found = analyse_all({"fig8": cfg}, ["fig8"], store, None, None, transform=transform,
                                    quiet=True)  # fmt: skip
                if not found:
                    continue
                cell = matrix_cell(found[0])
                timeouts = {}
                for arm in cfg.arms:
                    per_seed = []
                    for sp in arm_specs(cfg, arm, range(cfg.seeds)):
                        why = store.load(transform(sp))["reason"][cfg.episodes : cfg.episodes + k]
                        per_seed.append(float(np.mean(why == int(Termination.TIMEOUT))))
                    timeouts[arm.name] = float(np.mean(per_seed))
                dt = cond.physics.decision_dt if cond.physics is not None else None
                rows.append({"world": name, "window": w, "window_s": w * dt if dt else None,
                             "seeds": seeds, "holds": cell["holds"], "keys": cell["keys"],
                             "timeout_share": timeouts})  # fmt: skip
        lines = [
            ("QUICK SMOKE RUN, not the study's scale (verdicts not expected to hold): " if quick else "")
            + f"Fig. 8 against its window after the reversal ({seeds} runs per arm, the first {k} "
            "reversed episodes; the time-out share is the share of those episodes the window "
            "cuts):",
            "",
            "| world | window (decisions) | holds | healthy - OCD, steps (95% interval) "
            "| time-out share: healthy / OCD |",
            "|---|---|---|---|---|",
        ]
        for r in rows:
            key = key_text(r["keys"][0], label=False) if r["keys"] else "-"
            secs = f" ({r['window_s']:g} s)" if r["window_s"] else ""
            t = " / ".join(f"{v:.3f}" for v in r["timeout_share"].values())
            lines.append(f"| {r['world']} | {r['window']}{secs} | {'yes' if r['holds'] else 'no'} "
                         f"| {key} | {t} |")  # fmt: skip
        write_text_atomic(out / "fig8_window.json", json.dumps(rows, indent=1, default=float))
        write_text_atomic(out / "fig8_window.md", "\n".join(lines) + "\n")
    report.check()
    return rows


def write_html(out: Path, matrix: dict[str, Any]) -> Path:
    """``out/physics_report.html``: the scale, the worlds, the conditions x claims table
    (each cell's verdict and key numbers with their 95% intervals) and the matrix figure."""

    e = html.escape
    meta = matrix["meta"]
    quick = str(meta["scale"]).startswith("QUICK")
    rows = "".join(f"<li><b>{e(r['name'])}</b>: {e(r['label'])}</li>" for r in matrix["rows"])
    facts = "".join(f"<tr><th>{e(k)}</th><td>{e(str(v))}</td></tr>" for k, v in meta.items())
    meaning = "".join(
        f"<li>{e(TITLES.get(c, c))}: {e(KEY_MEANING[c])}</li>" for c in matrix["claims"]
    )
    banner = (
        (
            "<p style='background:#fff3b0;padding:8px'><b>Quick smoke run</b>: a tiny scale "
            "that checks everything runs; the verdicts are not expected to hold (Table I, "
            "judged at e = 100 episodes, is '-' in its 40).</p>"
        )
        if quick
        else ""
    )
    page = (
        "<!doctype html><html><head><meta charset='utf-8'><title>robotsim: the paper on the "
        f"robots</title><style>{STYLE}</style></head><body><h1>The paper's claims on the robots"
        f"</h1>{banner}<table class='summary'>{facts}</table><p>Every cell comes from the same "
        "verdict code as <code>robotsim paper</code>, on runs stored in "
        f"<code>{e(str(out / 'runs'))}</code>; per-episode rows in "
        "<code>physics_episodes.csv.gz</code>.</p><ul>" + rows + "</ul>"
        + matrix_table(matrix)
        + f"<p>Key numbers:</p><ul>{meaning}</ul><p><img src='physics.png' alt='claims x worlds'>"
        "</p></body></html>"
    )
    path = out / "physics_report.html"
    write_text_atomic(path, page)
    return path
