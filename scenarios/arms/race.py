"""``robotsim arms-race``: every (world, seed) race as a job, local or on Ray, then the report."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from robotsim.config import to_mapping
from robotsim.progress import bar as tqdm
from scenarios.arms.analyse import write_outputs
from scenarios.arms.config import ArmsRaceConfig
from scenarios.arms.run import check_settings, race, race_seconds
from scenarios.runs.backends import RunReport, RunsFailed, run_calls


def run_arms_race(config: ArmsRaceConfig, out: Path, backend: str = "local", workers: int | None = None,
                  address: str | None = None) -> tuple[list[dict[str, Any]], list[Path]]:  # fmt: skip
    """Run (or resume) every race of ``config`` into ``out`` and write the report; returns
    the measurement rows and the files written. A failed job is reported after the
    others finish (its finished rounds are kept)."""
    jobs = [(w, s) for w in config.worlds for s in range(config.seeds)]
    for w, s in jobs:  # a folder of other settings is refused here, before any work
        if (out / "runs" / w / f"seed{s}" / "settings.json").exists():
            check_settings(config, out / "runs" / w / f"seed{s}")
    rows: list[dict[str, Any]] = []
    failed: dict[str, str] = {}
    bar = tqdm(total=len(jobs), desc="arms race (world x seed)", unit="race")

    def finish(job: tuple[str, int], result: Any, error: str | None) -> None:
        bar.update(1)
        if error is not None:
            failed[f"{job[0]} seed {job[1]}"] = error
        else:
            rows.extend(result)

    run_calls(jobs, race, lambda job: (config, job[0], job[1], out / "runs" / job[0] / f"seed{job[1]}"),
              finish, backend, workers, address)  # fmt: skip
    bar.close()
    if failed:  # the finished rounds of every race are kept: a rerun resumes
        done = [f"{w} seed {s}" for w, s in jobs if f"{w} seed {s}" not in failed]
        raise RunsFailed(RunReport(computed=done, failed=failed), "races")
    seconds: dict[str, float] = {
        w: float(sum(race_seconds(out / "runs" / w / f"seed{s}") for s in range(config.seeds)))
        for w in config.worlds
    }
    paths = write_outputs(out, to_mapping(config), rows, seconds, config.worlds, config.rounds)
    return rows, paths
