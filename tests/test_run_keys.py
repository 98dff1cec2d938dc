"""Stored runs stay reusable: the keys of every run that `make paper`, `make readings`,
`robotsim paper --world physics` (both scales) and the shipped studies ask for are the
keys they had when the layer was reorganised (issue 24). A change here orphans every
stored run of users' result folders, so it must be on purpose (and say so)."""

from __future__ import annotations

import hashlib

from scenarios.paper.experiments import EXPERIMENTS, experiment_specs, load_experiment
from scenarios.paper.physics import FULL, QUICK, all_specs
from scenarios.paper.readings import READINGS, study_configs
from scenarios.studies.config import STUDIES, load_study
from scenarios.studies.plan import study_runs

#: 3724 run keys in 154 groups, at c1ce67b (before the reorganisation) and after it.
DIGEST = "aefc01bfb7567a9fa4f8bbf2f575c66813f3117d240c88f58bed44c052c95a49"


def every_key() -> dict[str, list[str]]:
    keys: dict[str, list[str]] = {}
    for stem in sorted({"fig6" if n == "table1" else n for n in EXPERIMENTS}):
        keys[f"paper/{stem}"] = [s.key for s in experiment_specs(load_experiment(stem))]
    for quick in (False, True):
        for stem, cfg in study_configs(quick).items():
            for r in READINGS:
                if r.evolution:  # a GA reading's runs depend on the net it evolves
                    continue
                keys[f"readings/{quick}/{stem}/{r.name}"] = [
                    r.apply(s).key for s in experiment_specs(cfg)
                ]
    for name, scale in (("full", FULL), ("quick", QUICK)):
        keys[f"physics/{name}"] = [s.key for s in all_specs(scale)]
    for path in sorted(STUDIES.glob("*.toml")):
        plan = study_runs(load_study(path))
        keys[f"study/{path.stem}"] = sorted(
            s.key for s in [*plan.pretrain.values(), *plan.runs.values()]
        )
    return keys


def test_every_stored_run_keeps_its_key() -> None:
    keys = every_key()
    assert sum(len(v) for v in keys.values()) == 3724 and len(keys) == 154
    assert hashlib.sha256(repr(sorted(keys.items())).encode()).hexdigest() == DIGEST
