"""A study's runs: the pretraining runs and one run per (map, arm, condition, seed).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from scenarios.runs.spec import RunSpec
from scenarios.studies.config import Condition, StudyConfig, read_arm_tables


# -- runs -----------------------------------------------------------------------------------------
@dataclass
class StudyRuns:
    """Every run of a study: the pretraining runs, then the measured runs by key."""

    pretrain: dict[tuple[str, str, int], RunSpec]
    """(map, arm, seed) -> the run whose tables the arm's runs start from."""
    runs: dict[tuple[str, str, str, int], RunSpec]
    """(map, arm, condition name, seed) -> run."""
    files: dict[str, dict[str, np.ndarray]]
    """``initial`` digest -> tables read from an arm's ``tables`` file."""




def study_runs(study: StudyConfig) -> StudyRuns:
    """The runs of ``study`` (reads and checks the arms' tables files)."""
    pretrain: dict[tuple[str, str, int], RunSpec] = {}
    runs: dict[tuple[str, str, str, int], RunSpec] = {}
    files: dict[str, dict[str, np.ndarray]] = {}
    conditions = study.conditions
    for arm in study.arms:
        file_key = ""
        if arm.tables:
            file_key, files[file_key] = read_arm_tables(arm)
        for map_name in study.maps:
            world = study.world_of(map_name)
            for seed in range(study.seeds):
                initial = file_key
                if arm.pretrain.episodes:
                    spec = RunSpec(
                        arm.config, world, arm.pretrain.episodes, seed,
                        physics=None if arm.pretrain.world == "hex" else study.physics_of(Condition(())),
                        keep_tables=True, label=f"{study.name}/pretrain/{map_name}/{arm.name}/{seed}",
                    )  # fmt: skip
                    pretrain[(map_name, arm.name, seed)] = spec
                    initial = spec.key
                for c in conditions:
                    runs[(map_name, arm.name, c.name, seed)] = RunSpec(
                        arm.config, world, study.episodes, seed, physics=study.physics_of(c, arm),
                        eval_episodes=study.eval_episodes, evaluation=study.evaluation,
                        initial=initial, label=f"{study.name}/{map_name}/{arm.name}/{c.name}/{seed}",
                    )  # fmt: skip
    return StudyRuns(pretrain, runs, files)
