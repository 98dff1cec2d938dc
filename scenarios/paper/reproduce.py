"""``robotsim paper``: every experiment of the paper's Sec. IV, resumable, with a report."""

from __future__ import annotations

import dataclasses
import json
import os
import platform
import time
from collections.abc import Callable
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from controllers.evolution import EvolutionConfig
from controllers.evolution import evolve as run_ga
from robotsim.config import ConfigError
from robotsim.files import folder_lock, write_text_atomic
from robotsim.version import commit, version
from robotsim.video import is_valid_video
from scenarios.analysis.report import write_report
from scenarios.analysis.verdict import Check, Outcome
from scenarios.paper.analyses import (
    analyse_comparison,
    analyse_convergence,
    analyse_ocd,
    analyse_shares,
    cap_note,
)
from scenarios.paper.experiments import (
    EXPERIMENTS,
    ExperimentConfig,
    arm_brain,
    arm_specs,
    experiment_specs,
    load_experiment,
    sweep_arms,
)
from scenarios.paper.mechanism import fig4_mechanism, fig7_mechanism
from scenarios.runs.backends import run_all
from scenarios.runs.spec import RunSpec
from scenarios.runs.store import RunStore
from scenarios.video.config import NoEpisodeFound, VideoConfig
from scenarios.video.record import make_video


def parse_only(only: str | None) -> list[str]:
    """The experiments ``--only`` names, in the paper's order; unknown names are an error."""
    if not only:
        return list(EXPERIMENTS)
    names = [s.strip() for s in only.split(",") if s.strip()]
    if not names:
        raise ConfigError(f"--only {only!r} names no experiment; choose from {', '.join(EXPERIMENTS)}")
    for n in names:
        if n not in EXPERIMENTS:
            raise ConfigError(
                f"--only: unknown experiment {n!r}; choose from {', '.join(EXPERIMENTS)}"
            )
    return names


def shipped_evolution_history() -> np.ndarray:
    """The shipped paper-scale GA run, ``(rows, 5)``; one row per 10th generation, and the last.

    Columns: 0 best, 1 mean, 2 worst training fitness of the generation; 3 held-out
    fitness of the generation's best genome, 4 held-out fitness of the best-so-far
    genome (both on the GA's 200 held-out starts, every 100th generation; NaN on the
    other rows). Row ``i`` is generation ``10 * i`` except the last (generation
    14999). The columns are those of ``EvolutionState.history``, which has a row
    for every generation.
    """
    text = (resources.files("controllers") / "weights" / "evolution_history.csv").read_text()
    lines = text.strip().splitlines()
    header = lines[0].split(",")
    names = ("best", "mean", "worst", "held_out_best", "held_out_best_so_far")
    cols = [header.index(n) if n in header else -1 for n in names]
    rows = [line.split(",") for line in lines[1:]]
    return np.array(
        [[float(r[c]) if c >= 0 and r[c] else np.nan for c in cols] for r in rows]
    ).reshape(-1, len(names))


def shipped_evolution_generations() -> np.ndarray:
    """The generation of each row of :func:`shipped_evolution_history`."""
    text = (resources.files("controllers") / "weights" / "evolution_history.csv").read_text()
    return np.array([int(line.split(",")[0]) for line in text.strip().splitlines()[1:]])


def check_manifest(out: Path, configs: dict[str, ExperimentConfig], quick: bool) -> None:
    """Refuse an output folder that holds results of another config of the same experiment."""
    path = out / "manifest.json"
    old: dict[str, Any] = {}
    if path.exists():
        try:
            old = json.loads(path.read_text())
        except (ValueError, OSError):
            old = None  # type: ignore[assignment]
        if not (
            isinstance(old, dict)
            and isinstance(old.get("experiments", {}), dict)
            and all(isinstance(v, str) for v in old.get("experiments", {}).values())
        ):
            raise ConfigError(
                f"{path} is corrupted (not this program's manifest); remove it or use another "
                "--out folder"
            ) from None
    for name, cfg in configs.items():
        prev = old.get("experiments", {}).get(name)
        if prev is not None and prev != cfg.digest:
            raise ConfigError(
                f"{out} holds results of another configuration of {name} ({prev}, now {cfg.digest}); "
                "use another --out folder"
            )
    merged = {**old.get("experiments", {}), **{n: c.digest for n, c in configs.items()}}
    write_text_atomic(
        path, json.dumps({"experiments": merged, "quick": quick}, indent=1, sort_keys=True)
    )


def reproduce(
    out: Path, quick: bool = False, only: str | None = None, backend: str = "local", address: str | None = None,
    workers: int | None = None, progress: bool = True, video: bool = True, evolve: bool = False,
    config_dir: Path | None = None,
) -> list[Outcome]:  # fmt: skip
    """Run the paper's experiments into ``out`` (resumable, locked), analyse them, write
    the figures, CSVs, ``verdicts.json`` and ``report.html``; returns the outcomes."""
    t0 = time.perf_counter()
    names = parse_only(only)
    stems = sorted({"fig6" if n == "table1" else n for n in names}, key=EXPERIMENTS.index)
    configs = {s: load_experiment(s, config_dir).scaled(quick) for s in stems}
    with folder_lock(out):
        return _reproduce(
            out, names, configs, quick, backend, address, workers, progress, video, evolve, t0
        )


def _reproduce(
    out: Path, names: list[str], configs: dict[str, Any], quick: bool, backend: str, address: str | None,
    workers: int | None, progress: bool, video: bool, evolve: bool, t0: float,
) -> list[Outcome]:  # fmt: skip
    runs = out / "runs"
    if runs.exists() and not runs.is_dir():  # before the manifest is written
        raise OSError(f"cannot store runs in {runs}: it exists and is not a folder")
    check_manifest(out, configs, quick)
    store = RunStore(out)
    specs = [s for cfg in configs.values() for s in experiment_specs(cfg)]
    report = run_all(
        specs, store, backend=backend, address=address, workers=workers, progress=progress
    )
    evolution = shipped_evolution_history()
    if evolve and "fig3" in configs:

        ga = EvolutionConfig(population=100, generations=300) if quick else EvolutionConfig()
        evolution = run_ga(
            ga,
            out / "evolution",
            resume=(out / "evolution" / "checkpoint.npz").exists(),
            progress=progress,
        ).history
    outcomes = analyse_all(configs, names, store, out, evolution,
                           generations=None if evolve else shipped_evolution_generations())  # fmt: skip
    video_name = None
    if video:
        video_name = _sample_video(out, quick, progress)
    elapsed = time.perf_counter() - t0

    meta = {
        "description": f"Every run is seeded; rerunning this command reuses the stored runs ({out / 'runs'}) and reproduces these numbers bit for bit.",
        "mode": "quick" if quick else "full (paper scale)",
        "scale": scale_text(configs),
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "version": version() + (f", commit {sha}" if (sha := commit()) else ""),
        "experiments": ", ".join(names),
        "runs computed / reused / failed": f"{len(report.computed)} / {len(report.reused)} / {len(report.failed)}",
        "backend": backend,
        "wall time this invocation (s)": f"{elapsed:.0f}",
        "machine": f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}",
    }

    write_report(out, outcomes, meta, video_name)
    _save_outcomes(out, outcomes, meta, video_name)
    summary = {
        o.name: {"holds": o.holds, "checks": [c.__dict__ for c in o.checks], "table": o.table}
        for o in outcomes
    }
    write_text_atomic(out / "verdicts.json", json.dumps(summary, indent=1, default=float))
    report.check()  # after the report of what finished: the command exits 1
    return outcomes


def scale_text(configs: dict[str, Any]) -> str:
    """Runs per arm and episodes per run of each experiment, e.g.
    ``fig3: 10 runs per arm x 20000 episodes; fig8: ... + 5000 after the reversal``."""
    parts = []
    for stem, cfg in configs.items():
        text = f"{stem}: {cfg.seeds} runs per arm x {cfg.episodes} episodes"
        if cfg.reversal_episodes:
            text += f" + {cfg.reversal_episodes} after the reversal"
        parts.append(text)
    return "; ".join(parts)


def add_mechanism(
    stem: str, cfg: ExperimentConfig, results: dict[str, list[dict[str, np.ndarray]]],
    outcomes: list[Outcome], out: Path | None,
) -> None:  # fmt: skip
    """The cap note for every outcome of ``stem``; for Figs. 4 and 7 the mechanism figure."""

    note = cap_note(cfg, results)
    for o in outcomes:
        o.notes.append(note)
    by_systems = {frozenset(a.systems): a for a in cfg.arms}
    arbitrator = arm_brain(cfg.arms[0]).arbitrator
    target = next((o for o in outcomes if o.name == stem), None)
    if target is None:
        return
    if stem == "fig4" and frozenset({"pav", "mf"}) in by_systems:
        arm = by_systems[frozenset({"pav", "mf"})]
        target.mechanism, target.mechanism_notes = fig4_mechanism(arbitrator, results[arm.name], out)
    if stem == "fig7":
        three = by_systems.get(frozenset({"pav", "mf", "mb"}))
        alone = by_systems.get(frozenset({"mf"}))
        if three is not None:
            target.mechanism, target.mechanism_notes = fig7_mechanism(
                arbitrator, results[three.name], results[alone.name] if alone else [], out
            )


def analyse_all(
    configs: dict[str, ExperimentConfig], names: list[str], store: RunStore, out: Path | None,
    evolution: np.ndarray | None, transform: Callable[[RunSpec], RunSpec] | None = None,
    quiet: bool = False, generations: np.ndarray | None = None,
) -> list[Outcome]:  # fmt: skip
    """Every asked-for outcome from the stored runs (``transform``: how each run spec is
    changed, e.g. by a reading of the paper); figures and CSVs go to ``out`` (``None``:
    the verdicts only, nothing written)."""
    outcomes: list[Outcome] = []
    for stem, cfg in configs.items():
        results: dict[str, list[dict[str, np.ndarray]]] = {}
        missing = False
        for arm in (*cfg.arms, *sweep_arms(cfg)):
            seeds = range(cfg.sweep_seeds) if arm not in cfg.arms else range(cfg.seeds)
            arm_runs = arm_specs(cfg, arm, seeds)
            if transform is not None:
                arm_runs = [transform(r) for r in arm_runs]
            if not all(store.has(s) for s in arm_runs):
                missing = True
                continue
            results[arm.name] = [store.load(s) for s in arm_runs]
        if missing:
            if not quiet:
                print(f"{stem}: some runs failed; its analysis is skipped")
            continue
        first = len(outcomes)
        if cfg.kind == "convergence":
            outcomes.append(analyse_convergence(cfg, results, out, evolution, generations))
        elif cfg.kind == "comparison":
            o, table = analyse_comparison(cfg, results, out)
            if stem in names or stem != "fig6" or "fig6" in names:
                outcomes.append(o)
            if table is not None and "table1" in names:
                outcomes.append(table)
        elif cfg.kind == "shares":
            outcomes.append(analyse_shares(cfg, results, out))
        elif cfg.kind == "ocd":
            outcomes.append(analyse_ocd(cfg, results, out))
        add_mechanism(stem, cfg, results, outcomes[first:], out)
    if "fig6" not in names:
        outcomes = [o for o in outcomes if o.name != "fig6"]
    return outcomes


def _sample_video(out: Path, quick: bool, progress: bool) -> str | None:

    target = out / "escape.mp4"
    if target.exists():
        if is_valid_video(target):
            return target.name
        target.unlink()  # a damaged sample (an earlier run's): record it again
    cfg = VideoConfig(
        train_episodes=500 if quick else 3000,
        episodes=1 if quick else 2,
        max_steps=40 if quick else 60,
        select="escapes",
    )
    try:
        make_video(cfg, target, progress=progress)
    except NoEpisodeFound:  # (a quick run's prey may not escape yet) show what it does
        make_video(dataclasses.replace(cfg, select="all"), target, progress=progress)
    return target.name


def _save_outcomes(
    out: Path, outcomes: list[Outcome], meta: dict[str, Any], video: str | None
) -> None:
    data = {"meta": meta, "video": video, "outcomes": [
        {"name": o.name, "title": o.title, "claim": o.claim, "figure": o.figure, "csv": o.csv, "table": o.table,
         "notes": o.notes, "checks": [c.__dict__ for c in o.checks], "mechanism": o.mechanism,
         "mechanism_notes": o.mechanism_notes, "keys": o.keys} for o in outcomes]}  # fmt: skip
    write_text_atomic(out / "outcomes.json", json.dumps(data, indent=1, default=float))


def refresh_report(out: Path) -> Path:
    """Rewrite ``out/report.html`` from the stored outcomes (e.g. to add the robustness section)."""

    data = json.loads((out / "outcomes.json").read_text())
    outcomes = []
    for d in data["outcomes"]:
        o = Outcome(
            d["name"],
            d["title"],
            d["claim"],
            [Check(**c) for c in d["checks"]],
            d["figure"],
            d["csv"],
            d["table"],
            d["notes"],
            d.get("mechanism", ""),
            d.get("mechanism_notes", []),
            d.get("keys", []),
        )
        outcomes.append(o)
    return write_report(out, outcomes, data["meta"], data["video"])
