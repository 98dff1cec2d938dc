"""The arms race (robotsim arms-race): its outputs, resuming a killed race to the same
numbers, and its bad input."""

from __future__ import annotations

import csv
import dataclasses
import importlib.util
import json
import shutil
from pathlib import Path

import pytest

from robotsim.config import ConfigError
from scenarios.arms.config import ArmsRaceConfig, PPOConfig
from scenarios.arms.race import run_arms_race
from scenarios.arms.run import ROW_FIELDS

pytest.importorskip("stable_baselines3")

TINY = ArmsRaceConfig(worlds=("hex",), seeds=2, rounds=2, prey_episodes=20, predator_steps=128,
                      eval_episodes=8, ppo=PPOConfig(n_steps=64, batch_size=32, n_epochs=2))  # fmt: skip


def test_a_race_writes_its_report_and_resumes_to_the_same_numbers(tmp_path: Path) -> None:
    """A race on Ray (when installed) writes the report; killed in its last round, with a
    seed never started, and run again on local processes, it ends with the same numbers
    (so Ray's jobs measure what local ones measure)."""
    out = tmp_path / "race"
    backend = "ray" if importlib.util.find_spec("ray") else "local"
    rows, paths = run_arms_race(TINY, out, backend=backend, workers=2)
    assert {p.name for p in paths} == {"arms_race.png", "arms_race.md", "arms_race.json", "arms_race.csv"}
    assert all(p.stat().st_size > 0 for p in paths)
    # per seed: round 0 against the chase, then per round r both phases against the chase
    # and predators 1..r
    assert len(rows) == 2 * (1 + 2 * 2 + 2 * 3)
    with (out / "arms_race.csv").open() as fh:
        table = list(csv.DictReader(fh))
    assert list(table[0]) == list(ROW_FIELDS) and len(table) == len(rows)
    doc = json.loads((out / "arms_race.json").read_text())
    assert [v["round"] for v in doc["verdicts"]] == [1, 2]
    assert doc["verdicts"][0]["escape_vs_chase_word"] in ("lower", "higher", "no detectable difference")
    assert doc["seconds"]["hex"] > 0
    # a race killed in its last round (the round's file and the prey's tables never
    # written) and run again gives the same numbers
    before = (out / "arms_race.csv").read_text()
    seed1 = out / "runs" / "hex" / "seed1"
    (seed1 / "round2.json").unlink()
    (seed1 / "prey2.npz").unlink()
    shutil.rmtree(out / "runs" / "hex" / "seed0")  # and one never started
    run_arms_race(TINY, out, workers=1)
    assert (out / "arms_race.csv").read_text() == before
    # other settings in the same folder are refused by name, before any work
    with pytest.raises(ValueError, match=r"other settings \(predator_steps 128 -> 256\)"):
        run_arms_race(dataclasses.replace(TINY, predator_steps=256), out, workers=1)


@pytest.mark.parametrize(
    ("fields", "message"),
    [
        ({"seeds": 1}, "seeds must be >= 2"),
        ({"worlds": ("hex", "hex")}, "worlds must be distinct names"),
        ({"worlds": ("mars",)}, "worlds must be distinct names among hex, physics"),
        ({"rounds": 0}, "rounds must be >= 1"),
        ({"predator_reward": "money"}, "predator_reward must be one of closeness, capture"),
        ({"predator_action_hex": "wheels"}, "predator_action_hex must be 'hex' or 'area'"),
        ({"ppo": PPOConfig(n_steps=32, batch_size=64)}, "batch_size .64. must not exceed n_steps"),
        ({"capture_reward": float("nan")}, "capture_reward must be a finite number"),
    ],
)
def test_bad_settings_are_named(fields: dict[str, object], message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        ArmsRaceConfig(**fields)  # type: ignore[arg-type]
