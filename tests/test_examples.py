"""Smoke tests of examples/ppo_physics.py (Stable-Baselines3 comes with the dev extra)."""

from __future__ import annotations

import importlib.util
import json
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "examples" / "ppo_physics.py"


@pytest.fixture(scope="module")
def ppo() -> Iterator[ModuleType]:
    spec = importlib.util.spec_from_file_location("ppo_physics", SCRIPT)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up there
    spec.loader.exec_module(module)
    yield module
    sys.modules.pop(spec.name, None)


def test_arguments_and_their_checks(ppo, capsys):
    args = ppo.parse_args([])
    assert (args.steps, args.seed, args.out) == (200_000, 0, Path("results/ppo"))
    assert ppo.max_episode_steps(args.hold_time, args.episode_seconds) == 500
    for bad in (["--steps", "0"], ["--seed", str(ppo.EVAL_SEED)], ["--episode-seconds", "0.1"]):
        with pytest.raises(SystemExit):
            ppo.parse_args(bad)
    assert "must" in capsys.readouterr().err


def test_random_prey_evaluation_is_seeded_and_summarised(ppo):
    def play():
        return ppo.run_episodes(ppo.random_policy(3), 0.2, 6.0, 3)

    episodes = play()
    assert episodes == play()  # same seeds, same episodes
    assert [e.seed for e in episodes] == [ppo.EVAL_SEED + i for i in range(3)]
    for e in episodes:
        assert 1 <= e.steps <= 30 and e.seconds == pytest.approx(0.2 * e.steps)
        assert -5.0 <= e.mean_fear <= 0.0
        assert e.escaped == e.reason.startswith("escaped")
    row = ppo.summarise(episodes)
    assert row["mean_fear_per_step"] == pytest.approx(np.mean([e.mean_fear for e in episodes]))
    assert row["escape_rate"] == np.mean([e.escaped for e in episodes])
    assert "random" in ppo.format_table({"random": row})


def test_missing_stable_baselines3_names_the_extra(ppo, monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "stable_baselines3", None)  # import raises ImportError
    with pytest.raises(SystemExit, match=r"pip install -e '\.\[rl\]'"):
        ppo.main(["--steps", "64", "--out", str(tmp_path)])


def test_tiny_training_run_writes_model_and_results(ppo, tmp_path, capsys, monkeypatch):
    temp = tmp_path / "temp"
    temp.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(temp))  # where SB3's default logger writes
    argv = ["--steps", "256", "--eval-episodes", "2", "--episode-seconds", "6", "--out"]
    argv += [str(tmp_path), "--n-envs", "2", "--n-steps", "64", "--batch-size", "64"]
    result = ppo.main(argv)
    printed = capsys.readouterr().out
    assert "mean fear/step" in printed and "training took" in printed
    on_disk = json.loads((tmp_path / "results.json").read_text())
    assert on_disk["table"] == result["table"]
    assert set(result["table"]) == {"random", "ppo"}
    assert all(r["episodes"] == 2 for r in result["table"].values())
    assert (tmp_path / "ppo_model.zip").stat().st_size > 0
    assert (tmp_path / "vecnormalize.pkl").stat().st_size > 0
    assert result["ppo_beats_random"] == (result["ppo_minus_random_mean_fear_per_step"] > 0)
    # seeded: a rerun plays the same, and SB3's DummyVecEnv over single envs trains the same
    # policy as the native vector env (every observation, reward and reset equal)
    dummy = ppo.main([*argv, "--vec-env", "dummy"])
    assert dummy["episodes"] == result["episodes"]
    assert result["settings"]["vec_env"] == "native" and dummy["settings"]["vec_env"] == "dummy"
    assert 0.0 < result["wall_seconds"]["training_in_env"] < result["wall_seconds"]["training"]
    assert not list(temp.glob("SB3-*"))  # no empty SB3-<date> folders left in the temp dir
