"""``robotsim sweep``: parameter names, the stop-avoiding measure, a tiny sweep end to end."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from robotsim.config import ConfigError
from robotsim.percept import Termination
from scenarios.cli import main
from scenarios.studies.sweep import SweepConfig, brain_for, measure, resolve, run_sweep


def test_parameter_names_resolve_or_are_named() -> None:
    assert resolve("kappa_modb_pos") == ("arbitrator.kappa_modb_pos", float)
    assert resolve("a_alpha")[0] == "arbitrator.reliability.a_alpha"
    assert resolve("planner.memory") == ("planner.memory", int)
    assert resolve("alpha")[0] == "actor_critic.alpha"  # a whole last part, not a suffix
    assert resolve("reliability.a_alpha")[0] == "arbitrator.reliability.a_alpha"
    with pytest.raises(ConfigError, match="unknown parameter 'kappa'"):
        resolve("kappa")


def test_bad_values_are_named_before_any_run() -> None:
    cfg = SweepConfig(("planner.memory",), ((2.5,),))
    with pytest.raises(ConfigError, match=r"planner\.memory takes integers"):
        brain_for(cfg, (2.5,))
    with pytest.raises(ConfigError, match=r"sweep: arbitrator\.reliability\.p0 must be <= 1\.0, got 2\.0"):
        brain_for(SweepConfig(("p0",), ((2.0,),), arbitrator="reliability"), (2.0,))
    with pytest.raises(ConfigError, match="repeated values"):
        SweepConfig(("kappa_modb_pos",), ((1.0, 1.0),))
    with pytest.raises(ConfigError, match=r"arbitrator\.kappa_modb_pos is given twice"):
        SweepConfig(("kappa_modb_pos", "arbitrator.kappa_modb_pos"), ((1.0,), (2.0,)))
    with pytest.raises(ConfigError, match="one or two parameters"):
        SweepConfig(("a", "b", "c"), ((1.0,), (1.0,), (1.0,)))
    with pytest.raises(ConfigError, match="window"):
        SweepConfig(("kappa_modb_pos",), ((1.0,),), episodes=50, window=100)


def test_measure_by_hand(monkeypatch: pytest.MonkeyPatch) -> None:
    import scenarios.studies.sweep as sweep_module

    monkeypatch.setattr(sweep_module, "STOP_WINDOW", 2)
    cfg = SweepConfig(("kappa_modb_pos",), ((1.0,),), episodes=4, after=6, window=2)
    esc, out = Termination.ESCAPED_HIDDEN, Termination.TIMEOUT
    reason = np.array([esc] * 4 + [esc, esc, esc, out, out, esc], dtype=np.int8)
    steps = np.array([5, 5, 5, 5, 10, 30, 40, 100, 100, 20])
    system_steps = np.zeros((10, 3), dtype=np.int32)
    system_steps[:4] = [0, 3, 1]  # before: model-based 1 of 4 steps
    system_steps[4:] = [0, 0, 2]  # after: all model-based
    run = {"reason": reason, "system_steps": system_steps, "steps": steps}
    m = measure(run, cfg)
    assert m["steps_after"] == 20.0  # the first 2 episodes after the change: 10 and 30
    # 2-episode windows after the change: [1, 1], [1, 0] -> 0.5 <= 0.5 at episode 2
    assert m["stop_episodes"] == 2.0 and m["censored"] == 0.0
    assert m["mb_share_before"] == pytest.approx(0.25) and m["mb_share_after"] == 1.0
    never = measure({**run, "reason": np.full(10, esc, np.int8)}, cfg)
    assert never["stop_episodes"] == 6.0 and never["censored"] == 1.0


@pytest.mark.parametrize("two", [False, True])
def test_tiny_sweep_end_to_end_and_resume(tmp_path: Path, two: bool) -> None:
    params = ("kappa_modb_pos", "planner.memory") if two else ("b_alpha",)
    values = ((1.0, 10.0), (2.0, 4.0)) if two else ((2.0, 20.0),)
    cfg = SweepConfig(params, values, arbitrator="paper" if two else "reliability",
                      change="neutral" if two else "reversed", episodes=40, after=30, seeds=2,
                      window=10)  # fmt: skip
    res = run_sweep(cfg, tmp_path, progress=False)
    assert len(res["points"]) == (4 if two else 2) and all(p["runs"] == 2 for p in res["points"])
    assert res["runs computed / reused / failed"] == f"{4 * len(res['points']) // 2} / 0 / 0"
    rows = list(csv.DictReader((tmp_path / "sweep.csv").open()))
    assert len(rows) == 2 * len(res["points"]) and {"steps_after", "stop_episodes"} <= set(rows[0])
    assert (tmp_path / "sweep.png").stat().st_size > 5000
    again = run_sweep(cfg, tmp_path, progress=False)
    assert again["runs computed / reused / failed"].startswith("0 / ")
    assert json.loads((tmp_path / "sweep.json").read_text())["points"] == json.loads(
        json.dumps(again["points"], default=float)
    )


def test_cli_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["sweep", "--param", "kappa", "--values", "1", "--out", str(tmp_path)]) == 2
    assert "unknown parameter 'kappa'" in capsys.readouterr().err
    with pytest.raises(SystemExit):  # --values is required
        main(["sweep", "--param", "kappa_modb_pos", "--out", str(tmp_path)])
    capsys.readouterr()
    argv = ["sweep", "--param", "kappa_modb_pos", "--values", "1", "--param", "rho"]
    assert main([*argv, "--out", str(tmp_path)]) == 2
    assert "one --values after each --param" in capsys.readouterr().err
    assert (
        main(["sweep", "--param", "kappa_modb_pos", "--values", "1,x", "--out", str(tmp_path)]) == 2
    )
    assert "must be numbers" in capsys.readouterr().err
    assert not (tmp_path / "sweep.json").exists()
