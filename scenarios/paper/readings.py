"""Which of the paper's claims hold under which reading of its ambiguities.

The paper leaves choices open (docs/paper-vs-implementation.md); some can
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

import dataclasses
import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from controllers.arbitration import ArbitratorConfig, ReliabilityConfig
from controllers.evolution import EvolutionConfig, evolve
from robotsim.config import ConfigError
from robotsim.files import folder_lock, write_text_atomic
from scenarios.analysis.matrix import (
    CLAIMS,
    matrix_cell,
    matrix_markdown,
    not_applicable,
    plot_matrix,
    write_matrix_csv,
)
from scenarios.paper.experiments import (
    EXPERIMENTS,
    ExperimentConfig,
    arm_brain,
    arm_specs,
    experiment_specs,
    load_experiment,
)
from scenarios.paper.mechanism import fig4_mechanism, fig7_mechanism
from scenarios.paper.reproduce import (
    analyse_all,
    shipped_evolution_generations,
    shipped_evolution_history,
)
from scenarios.runs.backends import run_all
from scenarios.runs.spec import RunSpec
from scenarios.runs.store import RunStore

#: Seeds per arm, as in the paper (with 5, verdicts near their threshold, Fig. 8's and
#: Table I's, changed with the random stream; 10 fit the study's 30-minute budget).
SEEDS = 10


#: Arbitrator fields that only act through the Pavlovian branch of Eq. 5.
PAVLOVIAN_FIELDS = frozenset({"kappa_pav_dneg", "kappa_pav_r", "pavlovian_gate"})


#: Arbitrator fields that only act between the model-based and model-free systems (the
#: reliability-based arbitrator decides like the paper's without one of them).
PLANNER_FIELDS = frozenset({"kind", "reliability"})


#: Fig. 8's analogue under the reliability arbitrator: the "OCD" prey's B_alpha. B_alpha
#: is the one rate parameter whose sweep moves control (A_alpha 0.3-100 and B_beta -4-20
#: leave the planner at 0-2% of the steps; B_alpha 0-2 gives it 30-63%); raised from the
#: lab code's 10 to 20, the model-free -> model-based rate falls faster as the habits grow
#: reliable: a weaker pull to goal-directed control, Gillan et al.'s reading of OCD.
OCD_LEVER = {"b_alpha": 20.0}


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
    ocd_reliability: dict[str, Any] = field(default_factory=dict)
    """Fig. 8's analogue under the reliability arbitrator, which never reads the paper's
    lever (kappa_modb_pos: its healthy and "OCD" prey are one run and the claim is not
    applicable): the reliability parameters of the "OCD" prey (empty: no analogue)."""

    @property
    def fig8_applies(self) -> bool:
        """Whether Fig. 8's claim (raising kappa_modb_pos) can act under this reading."""
        return self.arbitrator.get("kind", "paper") != "reliability"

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
        ocd = spec.brain.arbitrator.kappa_modb_pos != ArbitratorConfig().kappa_modb_pos
        if self.ocd_reliability and ocd and arb.get("kind") == "reliability":
            rel = arb.get("reliability", spec.brain.arbitrator.reliability)
            arb = {**arb, "reliability": dataclasses.replace(rel, **self.ocd_reliability)}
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
        "NOT the paper's: model-based vs model-free by reliability (Lee et al. 2014) as their "
        "lab's code (dt 0.1, its SPE bins, chi_MF over the TD-error bound), the system sampled "
        "with probability P_MB; Eq. 5's Pavlovian test kept; rates: the lab code's initial "
        "values. Fig. 8 n/a; its analogue: the OCD prey with B_alpha 20 (habits kept longer)",
        arbitrator={"kind": "reliability"},
        not_paper=True,
        ocd_reliability=OCD_LEVER,
    ),
    Reading(
        "reliability threshold",
        "NOT the paper's: the reliability arbitrator with the model-based system in control "
        "whenever P_MB > 0.5 instead of with probability P_MB",
        arbitrator={"kind": "reliability", "reliability": ReliabilityConfig(choice="threshold")},
        not_paper=True,
        ocd_reliability=OCD_LEVER,
    ),
)


#: What a ``--quick`` matrix says first (console, readings.md, readings.png).
QUICK_BANNER = (
    "QUICK SMOKE RUN: 300 episodes and 2 seeds per arm; its verdicts are not the paper-scale "
    "matrix's (docs/results-readings.md; drop --quick for 10 seeds at paper scale)."
)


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

        evolution = shipped_evolution_history()
        generations = shipped_evolution_generations()
        matrix: dict[str, Any] = {"readings": [], "claims": list(CLAIMS), "cells": {}}
        for reading in readings:
            own = histories.get(reading.name)  # a GA reading: its own GA's history
            outcomes = analyse_all(
                configs,
                list(CLAIMS),
                store,
                None,  # the verdicts only: this study writes its own files
                evolution if own is None else own,
                transform=reading.apply,
                quiet=True,
                generations=generations if own is None else None,
            )
            matrix["readings"].append(dataclasses.asdict(reading))
            cells = {o.name: matrix_cell(o) for o in outcomes}
            if not reading.fig8_applies and "fig8" in cells:
                analogue = cells["fig8"] if reading.ocd_reliability else None
                if analogue is not None:
                    analogue["lever"] = dict(reading.ocd_reliability)
                cells["fig8"] = not_applicable(analogue)
            matrix["cells"][reading.name] = cells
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
        write_matrix_csv(out / "readings.csv", matrix)
        md = matrix_markdown(matrix)
        title = "Which claims hold under which reading (green: holds; number: the first key figure)"
        if quick:
            md = f"**{QUICK_BANNER}**\n\n{md}"
            title = f"QUICK SMOKE RUN, not the paper's scale. {title}"
        write_text_atomic(out / "readings.md", md)
        plot_matrix(matrix, out / "readings.png", title=title)
    report.check()  # after the outputs of what finished: the command exits 1
    return matrix


def _evolve(reading: Reading, out: Path, quick: bool, progress: bool) -> tuple[Path, Any]:
    """The net of a GA reading (resumable; quick: a tiny GA): its genome file and history."""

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

    def runs(stem: str, systems: set[str]) -> tuple[Any, list[dict[str, Any]]]:
        cfg = configs[stem]
        arm = next(a for a in cfg.arms if set(a.systems) == systems)
        specs = [reading.apply(s) for s in arm_specs(cfg, arm, range(cfg.seeds))]
        if not all(store.has(s) for s in specs):
            return None, []
        return specs[0].brain.arbitrator, [store.load(s) for s in specs]

    slug = "".join(c if c.isalnum() else "_" for c in reading.name)
    out: dict[str, Any] = {}
    if reading.arbitrator.get("kind") == "reliability":
        return out  # Eq. 5's surprise test, which these figures show, is not read (see `robotsim reliability`)
    arb4, pav = runs("fig4", {"pav", "mf"})
    arb7, three = runs("fig7", {"pav", "mf", "mb"})
    _, alone = runs("fig7", {"mf"})
    if pav:
        name, notes = fig4_mechanism(arb4, pav, folder, stem=f"{slug}_fig4")
        out["fig4"] = {"figure": f"readings_mechanism/{name}", "notes": notes}
    if three:
        name, notes = fig7_mechanism(arb7 or arm_brain(configs["fig7"].arms[0]).arbitrator, three, alone,
                                     folder, stem=f"{slug}_fig7")  # fmt: skip
        steps = np.stack([r["steps"] for r in three]).astype(np.float64)
        tenth = steps.shape[1] // 10
        out["fig7"] = {
            "figure": f"readings_mechanism/{name}",
            "notes": notes,
            "episode_steps_by_tenth": [float(steps[:, i * tenth : (i + 1) * tenth].mean()) for i in range(10)],
        }  # fmt: skip
    return out
