"""Running a study (``robotsim robustness``): its runs, its analysis and its transfer section.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from robotsim.config import (
    to_mapping,
)
from robotsim.files import folder_lock, write_text_atomic
from scenarios.analysis.verdict import Outcome
from scenarios.runs.backends import ray_session, run_all
from scenarios.runs.execute import tables_of
from scenarios.runs.spec import RunSpec
from scenarios.runs.store import RunStore
from scenarios.studies.analyse import analyse, write_summary
from scenarios.studies.config import DEFAULT_STUDY, StudyConfig, load_study
from scenarios.studies.plan import study_runs
from scenarios.studies.transfer import transfer, transfer_outcome


def run_study(
    study: StudyConfig,
    out: Path,
    backend: str = "local",
    workers: int | None = None,
    address: str | None = None,
    progress: bool = True,
) -> list[Outcome]:
    """Run ``study`` into ``out`` (locked, resumable: finished runs are kept) and judge it."""

    plan = study_runs(study)  # reads and checks the arms' tables files, before any folder
    with folder_lock(out), ray_session(backend, address, workers):
        store = RunStore(out)
        write_text_atomic(out / "study_config.json", json.dumps(to_mapping(study), indent=1))
        if plan.pretrain:
            stage = run_all(list(plan.pretrain.values()), store, backend, workers, address,
                            progress, desc="pretraining")  # fmt: skip
            stage.check("pretraining runs")  # the study's runs start from their tables
        cache: dict[str, dict[str, np.ndarray]] = dict(plan.files)
        by_key = {s.key: s for s in plan.pretrain.values()}

        def initial_of(spec: RunSpec) -> dict[str, np.ndarray]:
            if spec.initial not in cache:
                cache[spec.initial] = tables_of(store.load(by_key[spec.initial]))
            return cache[spec.initial]

        report = run_all(list(plan.runs.values()), store, backend, workers, address, progress,
                         initial_of=initial_of)  # fmt: skip
        report.check("study runs")  # its verdicts need every run
        outcomes = [analyse(study, store, plan, out)]
        if study.transfer is not None:
            outcomes.append(transfer_outcome(transfer(study.transfer, study.robot, out, progress)))
    write_summary(study, outcomes, out)
    return outcomes


def run_robustness(out: Path, quick: bool = False, backend: str = "local", address: str | None = None,
                   workers: int | None = None, progress: bool = True, config: Path | None = None) -> list[Outcome]:  # fmt: skip
    """Run a study file (default: the shipped ``early_advantage``) into ``out``."""
    study = load_study(config or DEFAULT_STUDY).scaled(quick)
    return run_study(study, out, backend, workers, address, progress)
