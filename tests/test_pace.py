"""The pace sweep: whether a moving robot prey reaches the hex move's tile in time."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from robotsim.physics import PhysicsConfig
from scenarios.studies import pace as P

ROOT = Path(__file__).parents[1]


def test_the_acceleration_is_set_at_the_rim_for_both_robots() -> None:
    ph = P.physics_at(PhysicsConfig(), 1.0, 2.5)
    assert ph.decision_dt == 1.0 and ph.ticks == 30
    for robot in (ph.prey, ph.predator):
        assert robot.max_wheel_accel * robot.wheel_radius == pytest.approx(2.5)
    assert ph.predator.max_wheel_speed == PhysicsConfig().predator.max_wheel_speed


def test_a_robot_with_time_and_grip_lands_where_a_slow_one_does_not() -> None:
    data = P.sweep(decision_dts=(0.5, 2.0), accels=(0.5, 9.0), seeds=1, train_episodes=60,
                   starts=6, progress=False)  # fmt: skip
    cells = {(c["decision_dt"], c["accel"]): c for c in data["cells"]}
    assert set(cells) == {(0.5, 0.5), (0.5, 9.0), (2.0, 0.5), (2.0, 9.0)}
    for c in cells.values():
        assert 0.0 <= c["landing"] <= c["near"] <= 1.0
        assert c["escape_rate"] + c["timeout_share"] == pytest.approx(1.0)
        assert c["rmst"] == pytest.approx(c["decisions"] * c["decision_dt"])
    assert cells[(2.0, 9.0)]["landing"] > cells[(0.5, 0.5)]["landing"] + 0.3
    text = P.markdown(data)
    assert "| 2 | 9 |" in text and "at 2.5 m/s^2" in text


def test_the_command_writes_the_sweep(tmp_path: Path) -> None:
    out = tmp_path / "pace"
    p = subprocess.run([sys.executable, "-m", "scenarios.cli", "agreement", "--pace", "--quick",
                        "--out", str(out)], cwd=ROOT, capture_output=True, text=True, timeout=900)  # fmt: skip
    assert p.returncode == 0, p.stderr
    data = json.loads((out / "pace.json").read_text())
    assert len(data["cells"]) == 4 and data["cited_accel"] == 2.5
    assert {c["decision_dt"] for c in data["cells"]} == {0.5, 1.5}  # the chosen pace is in it
    assert (out / "pace.png").stat().st_size > 10_000 and "pace.md" in p.stdout
