"""Which of the paper's claims hold under which reading of its ambiguities.

The paper leaves choices open (README, "Paper vs this implementation"); some can
change a verdict. For each reading this study reruns the experiments of Figs. 3-8 and
Table I with that one choice changed, 10 seeds per arm at paper scale, and evaluates
the same verdict code as ``robotsim paper``. The result is a matrix (claims x
readings), the paper's reading first.

A reading changes only the runs it can affect: arbitrator options only arms with more
than one system, the Pavlovian gate only arms with the Pavlovian system, the
reliability-based arbitrator only arms with both the model-free and model-based systems. Every other
run is the same run (by its content hash) as under the paper's reading, stored once;
run in the folder of ``robotsim paper`` the paper's own runs are reused, so the paper's
reading gives exactly the verdicts of ``robotsim paper``.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from robotsim.config import ConfigError
from robotsim.files import atomic_path, folder_lock, write_text_atomic
from scenarios.paper import (
    DARK,
    EXPERIMENTS,
    ExperimentConfig,
    Outcome,
    _plt,
    experiment_specs,
    load_experiment,
    verdicts_only,
)
from scenarios.runner import RunSpec, RunStore, run_all

#: Seeds per arm, as in the paper (with 5, verdicts near their threshold, Fig. 8's and
#: Table I's, changed with the random stream; 10 fit the study's 30-minute budget).
SEEDS = 10

#: Arbitrator fields that only act through the Pavlovian branch of Eq. 5.
PAVLOVIAN_FIELDS = frozenset({"kappa_pav_dneg", "kappa_pav_r", "pavlovian_gate"})

#: Arbitrator fields that only act between the model-based and model-free systems (the
#: reliability-based arbitrator decides like the paper's without one of them).
PLANNER_FIELDS = frozenset({"kind", "reliability"})


@dataclass(frozen=True)
class Reading:
    """One reading of the paper: the options it changes from this implementation's defaults."""

    name: str
    label: str
    world: dict[str, Any] = field(default_factory=dict)
    arbitrator: dict[str, Any] = field(default_factory=dict)
    actor_critic: dict[str, Any] = field(default_factory=dict)
    pavlovian: dict[str, Any] = field(default_factory=dict)
    """Options of the Pavlovian net (arms with the Pavlovian system only)."""
    evolution: dict[str, Any] = field(default_factory=dict)
    """A GA reading: the net is evolved anew with these options (paper scale) and used
    by every arm with the Pavlovian system."""
    paper: bool = False
    """This implementation's reading of the paper (the defaults)."""
    not_paper: bool = False
    """Not a reading of the paper at all (a diagnostic), marked as such."""

    def apply(self, spec: RunSpec) -> RunSpec:
        """``spec`` under this reading (unchanged where the reading cannot act)."""
        systems = set(spec.brain.systems)
        world = dataclasses.replace(spec.world, **self.world)
        reversal = spec.reversal
        if reversal is not None:  # the reversal's own window stays (Fig. 8)
            keep = {k: v for k, v in self.world.items() if k != "max_steps"}
            reversal = dataclasses.replace(reversal, **keep)
        arb = {
            k: v
            for k, v in self.arbitrator.items()
            if len(systems) > 1
            and (k not in PAVLOVIAN_FIELDS or "pav" in systems)
            and (k not in PLANNER_FIELDS or {"mf", "mb"} <= systems)
        }
        pav = self.pavlovian if "pav" in systems else {}
        brain = dataclasses.replace(
            spec.brain,
            arbitrator=dataclasses.replace(spec.brain.arbitrator, **arb),
            actor_critic=dataclasses.replace(spec.brain.actor_critic, **self.actor_critic),
            pavlovian=dataclasses.replace(spec.brain.pavlovian, **pav),
        )
        return dataclasses.replace(
            spec, world=world, reversal=reversal, brain=brain, label=f"{self.name}: {spec.label}"
        )


READINGS = (
    Reading("paper", "this implementation's reading (the defaults)", paper=True),
    Reading(
        "cap 200", "a 200-decision cap on episodes (not in the paper)", world={"max_steps": 200}
    ),
    Reading(
        "filters reset",
        "surprise filters reset to 0 at each episode start",
        arbitrator={"reset_filters": True},
    ),
    Reading(
        "Eq. 5 as printed",
        "the model-based test as printed: kappa_modb_neg < d_neg",
        arbitrator={"second_test": "literal"},
    ),
    Reading(
        "alternating moves",
        "one prey move per decision, the predator every second one",
        world={"schedule": "alternating"},
    ),
    Reading(
        "escapes bootstrapped",
        "the critic bootstraps through escapes (no V = 0 at the end)",
        actor_critic={"terminal_value": "bootstrap"},
    ),
    Reading(
        "28 tiles across",
        "a coarser grid: 28 tiles per row (areas 4 tiles across)",
        world={"tiles_across": 28},
    ),
    Reading(
        "uniform start pairs",
        "starts uniform over valid (prey, predator) pairs",
        world={"start_sampling": "pairs"},
    ),
    Reading(
        "rank roulette",
        "the GA's roulette weighted by rank instead of f - min f (the net evolved anew)",
        evolution={"roulette": "rank"},
    ),
    Reading(
        "kappa_pav_dneg = -5", "Pavlovian gate at d_neg < -5", arbitrator={"kappa_pav_dneg": -5.0}
    ),
    Reading(
        "kappa_pav_dneg = -4", "Pavlovian gate at d_neg < -4", arbitrator={"kappa_pav_dneg": -4.0}
    ),
    Reading(
        "fear-only gate",
        "NOT the paper's: the Pavlovian gate on fear alone",
        arbitrator={"pavlovian_gate": "fear_only"},
        not_paper=True,
    ),
    Reading(
        "reliability arbitrator",
        "NOT the paper's: model-based vs model-free by reliability (Lee et al. 2014), "
        "Eq. 5's Pavlovian test kept; its defaults are Lee et al.'s",
        arbitrator={"kind": "reliability"},
        not_paper=True,
    ),
)

#: The claims of the matrix, in the report's order (outcome names).
CLAIMS = ("fig3", "fig4", "fig5", "fig6", "table1", "fig7", "fig8")


def study_configs(quick: bool) -> dict[str, ExperimentConfig]:
    """The experiments at the study's scale: ``SEEDS`` seeds, no kappa sweep; ``quick``:
    a smoke scale (300 episodes, 2 seeds) that runs the same code in about a minute."""
    out = {}
    for stem in dict.fromkeys("fig6" if n == "table1" else n for n in EXPERIMENTS):
        cfg = load_experiment(stem)
        cfg = dataclasses.replace(cfg, seeds=min(cfg.seeds, SEEDS), sweep=())
        if quick:
            cfg = dataclasses.replace(
                cfg, episodes=300, seeds=2, reversal_episodes=100 if cfg.reversal_episodes else 0,
                window=50, zoom_episodes=300, zoom_window=25, share_window=500,
            )  # fmt: skip
        out[stem] = cfg
    return out


def parse_only(only: str | None) -> list[Reading]:
    """The readings ``--only`` names (the paper's reading always first); unknown names are
    an error listing the known ones."""
    if not only:
        return list(READINGS)
    names = [s.strip() for s in only.split(",") if s.strip()]
    known = {r.name: r for r in READINGS}
    if not names:
        raise ConfigError(f"--only {only!r} names no reading; choose from {', '.join(known)}")
    for n in names:
        if n not in known:
            raise ConfigError(f"--only: unknown reading {n!r}; choose from {', '.join(known)}")
    return [known["paper"], *(known[n] for n in names if n != "paper")]


def run_readings(
    out: Path, quick: bool = False, only: str | None = None, backend: str = "local",
    address: str | None = None, workers: int | None = None, progress: bool = True,
) -> dict[str, Any]:  # fmt: skip
    """Run the study into ``out`` (resumable) and write ``readings.json``, ``.csv``, ``.md``
    and ``.png``; returns the matrix."""
    readings = parse_only(only)
    configs = study_configs(quick)
    t0 = time.perf_counter()
    with folder_lock(out):
        histories: dict[str, Any] = {}
        for i, reading in enumerate(readings):
            if reading.evolution:
                genome, history = _evolve(reading, out, quick, progress)
                readings[i] = dataclasses.replace(
                    reading, pavlovian={**reading.pavlovian, "weights": str(genome)}
                )
                histories[reading.name] = history
        store = RunStore(out)
        specs: dict[str, RunSpec] = {}
        for reading in readings:
            for cfg in configs.values():
                for spec in experiment_specs(cfg):
                    s = reading.apply(spec)
                    specs.setdefault(s.key, s)
        report = run_all(
            list(specs.values()), store, backend=backend, address=address, workers=workers,
            progress=progress,
        )  # fmt: skip
        if report.failed:
            print(
                f"{len(report.failed)} run(s) failed; the others are stored. Rerun to retry them."
            )
        from scenarios.reproduce import (
            analyse_all,
            shipped_evolution_generations,
            shipped_evolution_history,
        )

        evolution = shipped_evolution_history()
        generations = shipped_evolution_generations()
        matrix: dict[str, Any] = {"readings": [], "claims": list(CLAIMS), "cells": {}}
        for reading in readings:
            own = histories.get(reading.name)  # a GA reading: its own GA's history
            with verdicts_only():
                outcomes = analyse_all(
                    configs,
                    list(CLAIMS),
                    store,
                    out,
                    evolution if own is None else own,
                    transform=reading.apply,
                    quiet=True,
                    generations=generations if own is None else None,
                )
            matrix["readings"].append(dataclasses.asdict(reading))
            matrix["cells"][reading.name] = {o.name: _cell(o) for o in outcomes}
            matrix.setdefault("mechanism", {})[reading.name] = _mechanism(
                reading, configs, store, out / "readings_mechanism"
            )
        matrix["meta"] = {
            "scale": "quick (300 episodes, 2 seeds per arm)" if quick
            else f"paper scale: {SEEDS} seeds per arm, episodes as in `robotsim paper`",
            "runs computed / reused / failed": f"{len(report.computed)} / {len(report.reused)} / {len(report.failed)}",
            "wall time (s)": round(time.perf_counter() - t0, 1),
            "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        }  # fmt: skip
        write_text_atomic(out / "readings.json", json.dumps(matrix, indent=1, default=float))
        _write_csv(out / "readings.csv", matrix)
        write_text_atomic(out / "readings.md", markdown(matrix))
        plot_matrix(matrix, out / "readings.png")
    return matrix


def _evolve(reading: Reading, out: Path, quick: bool, progress: bool) -> tuple[Path, Any]:
    """The net of a GA reading (resumable; quick: a tiny GA): its genome file and history."""
    from controllers.evolution import EvolutionConfig, evolve

    scale = {"population": 20, "generations": 30} if quick else {}
    cfg = EvolutionConfig(**{**reading.evolution, **scale})
    folder = out / "readings_ga" / "".join(c if c.isalnum() else "_" for c in reading.name)
    state = evolve(cfg, folder, resume=(folder / "checkpoint.npz").exists(), progress=progress)
    return folder / "best_genome.npz", state.history


def _mechanism(
    reading: Reading, configs: dict[str, ExperimentConfig], store: RunStore, folder: Path
) -> dict[str, Any]:
    """Figs. 4 and 7's mechanism figures and sentences under ``reading`` (what the
    arbitrator saw), plus the mean episode length by tenth of the run (all three)."""
    import numpy as np

    from scenarios.mechanism import fig4_mechanism, fig7_mechanism
    from scenarios.paper import _brain, arm_specs

    def runs(stem: str, systems: set[str]) -> tuple[Any, list[dict[str, Any]]]:
        cfg = configs[stem]
        arm = next(a for a in cfg.arms if set(a.systems) == systems)
        specs = [reading.apply(s) for s in arm_specs(cfg, arm, range(cfg.seeds))]
        if not all(store.has(s) for s in specs):
            return None, []
        return specs[0].brain.arbitrator, [store.load(s) for s in specs]

    slug = "".join(c if c.isalnum() else "_" for c in reading.name)
    out: dict[str, Any] = {}
    arb4, pav = runs("fig4", {"pav", "mf"})
    arb7, three = runs("fig7", {"pav", "mf", "mb"})
    _, alone = runs("fig7", {"mf"})
    if pav:
        name, notes = fig4_mechanism(arb4, pav, folder, stem=f"{slug}_fig4")
        out["fig4"] = {"figure": f"readings_mechanism/{name}", "notes": notes}
    if three:
        name, notes = fig7_mechanism(arb7 or _brain(configs["fig7"].arms[0]).arbitrator, three, alone,
                                     folder, stem=f"{slug}_fig7")  # fmt: skip
        steps = np.stack([r["steps"] for r in three]).astype(np.float64)
        tenth = steps.shape[1] // 10
        out["fig7"] = {
            "figure": f"readings_mechanism/{name}",
            "notes": notes,
            "episode_steps_by_tenth": [float(steps[:, i * tenth : (i + 1) * tenth].mean()) for i in range(10)],
        }  # fmt: skip
    return out


def _cell(o: Outcome) -> dict[str, Any]:
    return {
        "holds": o.holds,
        "checks": [{"claim": c.claim, "holds": c.holds} for c in o.checks],
        "keys": o.keys,
    }


def _fmt_key(k: dict[str, Any], label: bool = True) -> str:
    m, lo, hi = k["mean"], k["low"], k["high"]
    name = f"{k['label']} " if label else ""
    if "share" in k["label"]:
        return f"{name}{m:+.0%} [{lo:+.0%}, {hi:+.0%}]"
    digits = 1 if "steps" in k["label"] else 3
    if math.isnan(lo):
        return f"{name}{m:+.{digits}f}"
    return f"{name}{m:+.{digits}f} [{lo:+.{digits}f}, {hi:+.{digits}f}]"


def _write_csv(
    path: Path, matrix: dict[str, Any], rows: str = "readings", header: str = "reading"
) -> None:
    with atomic_path(path) as tmp, tmp.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow([header, "claim", "holds", "key", "mean", "ci_low", "ci_high"])
        for r in matrix[rows]:
            for claim in matrix["claims"]:
                cell = matrix["cells"][r["name"]].get(claim)
                if cell is None:
                    continue
                for k in cell["keys"] or [{"label": "", "mean": "", "low": "", "high": ""}]:
                    w.writerow(
                        [
                            r["name"],
                            claim,
                            cell["holds"],
                            k["label"],
                            k["mean"],
                            k["low"],
                            k["high"],
                        ]
                    )


TITLES = {
    "fig3": "Fig. 3: each system learns alone",
    "fig4": "Fig. 4: Pavlovian helps early, costs late",
    "fig5": "Fig. 5: planner helps early, costs late",
    "fig6": "Fig. 6: three systems vs Pavlovian + model-free",
    "table1": "Table I: early gain of the planner",
    "fig7": "Fig. 7: control passes to model-free",
    "fig8": "Fig. 8: healthy prey stops avoiding sooner",
}


def reading_title(r: dict[str, Any]) -> str:
    """A reading's name, marked ``(paper)`` or ``(not the paper's)``."""
    return r["name"] + (
        " (paper)" if r["paper"] else " (not the paper's)" if r["not_paper"] else ""
    )


def cell_text(c: dict[str, Any] | None) -> str:
    """``holds`` / ``no`` and the first key number with its 95% interval."""
    if c is None:
        return "-"
    word = "holds" if c["holds"] else "no"
    return f"{word} {_fmt_key(c['keys'][0], label=False)}" if c["keys"] else word


def markdown(matrix: dict[str, Any], rows: str = "readings", header: str = "reading") -> str:
    """The matrix as a Markdown table: a row per entry of ``matrix[rows]`` (readings, or
    the worlds of the physics study), a column per claim."""
    claims = matrix["claims"]
    lines = [
        f"| {header} | " + " | ".join(TITLES.get(c, c) for c in claims) + " |",
        "|---|" + "---|" * len(claims),
    ]
    for r in matrix[rows]:
        cells = [cell_text(matrix["cells"][r["name"]].get(c)) for c in claims]
        name = reading_title(r) if "paper" in r else r["name"]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    lines.append("")
    lines.append("Key numbers: " + "; ".join(
        f"{TITLES.get(c, c)}: {KEY_MEANING[c]}" for c in claims))  # fmt: skip
    return "\n".join(lines) + "\n"


KEY_MEANING = {
    "fig3": "model-free alone, mean fear per step of the last minus the first 10% of episodes",
    "fig4": "Pavlovian + model-free minus model-free, first 1000 episodes",
    "fig5": "model-free + model-based minus model-free, first 1000 episodes",
    "fig6": "three systems minus Pavlovian + model-free, first 1000 episodes",
    "table1": "the gain for e = 100",
    "fig7": "model-free share of steps, last minus first 10%",
    "fig8": "steps to escape after the reversal, healthy minus OCD",
}


def plot_matrix(
    matrix: dict[str, Any], path: Path,
    title: str = "Which claims hold under which reading (green: holds; number: the first key figure)",
) -> None:  # fmt: skip
    """Claims x readings, green where the claim holds, each cell's first key number in it."""
    plt = _plt()
    readings = matrix["readings"]
    claims = matrix["claims"]
    fig, ax = plt.subplots(figsize=(1.25 * len(readings) + 2.6, 0.62 * len(claims) + 1.6))
    for i, claim in enumerate(claims):
        for j, r in enumerate(readings):
            c = matrix["cells"][r["name"]].get(claim)
            colour = "#eeeeee" if c is None else ("#b7e1b5" if c["holds"] else "#f4b6b6")
            ax.add_patch(plt.Rectangle((j, i), 1, 1, color=colour, ec="white", lw=2))
            if c is not None and c["keys"]:
                k = c["keys"][0]
                text = f"{k['mean']:+.0%}" if "share" in k["label"] else (
                    f"{k['mean']:+.1f}" if "steps" in k["label"] else f"{k['mean']:+.2f}")  # fmt: skip
                ax.text(j + 0.5, i + 0.5, text, ha="center", va="center", fontsize=7)
    ax.set_xlim(0, len(readings))
    ax.set_ylim(len(claims), 0)
    ax.set_xticks([j + 0.5 for j in range(len(readings))])
    ax.set_xticklabels(
        [r["name"] + ("\n(paper)" if r["paper"] else "\n(not paper)" if r["not_paper"] else "")
         for r in readings], rotation=40, ha="right", fontsize=7,
    )  # fmt: skip
    ax.set_yticks([i + 0.5 for i in range(len(claims))])
    ax.set_yticklabels([TITLES.get(c, c) for c in claims], fontsize=7)
    ax.tick_params(length=0)
    ax.grid(False)
    ax.set_title(title, fontsize=8, color=DARK)
    fig.tight_layout()
    from scenarios.paper import _save

    _save(fig, path)
