"""One action, one meaning: the physics world follows the hex world's moves (issue: robots
that move like the paper's prey). Fixed seeds; the figures are in docs/physics.md."""

from __future__ import annotations

import numpy as np
import pytest

from robotsim import HexWorld, WorldConfig
from robotsim.physics import PhysicsConfig
from scenarios.studies.agreement import decision_agreement, random_episodes, transfer


def test_prey_path_is_the_hex_worlds_move() -> None:
    # the waypoints' tiles are exactly the tiles HexWorld.step visits
    cfg = WorldConfig(map="forest")
    hw = HexWorld(cfg, np.random.default_rng(0))
    t, rng = hw.tables, np.random.default_rng(1)
    for start in hw.draw_starts(500):
        s = (int(start[0]), int(start[1]))
        a = int(rng.integers(9))
        hw.reset(s)
        path = t.prey_path(s[0], s[1], a, 2)
        assert hw.step(a).prey_tile == path[-1]


def test_one_decision_lands_in_the_hex_worlds_area() -> None:
    # Measured (seeds 0): 98.6% same area, 86.9% same tile; the rest one tile off.
    a = decision_agreement(WorldConfig(), PhysicsConfig(), pairs=1000, seed=0)
    assert a.same_area >= 0.90, a
    assert a.within_one_tile >= 0.98, a


def test_random_prey_rarely_touches_walls_and_never_the_predator() -> None:
    # Measured (seed 0): 0.62% of the simulated time in contact, 0 touching episodes.
    stats = random_episodes(WorldConfig(), PhysicsConfig(), episodes=1000, seed=0)
    assert stats.contact_share < 0.02, stats
    assert stats.touch_episodes == 0, stats
    assert stats.min_gap > 0.0, stats


@pytest.mark.parametrize("map_name", ["forest", "open"])
def test_no_touch_on_other_maps(map_name: str) -> None:
    stats = random_episodes(WorldConfig(map=map_name), PhysicsConfig(), episodes=150, seed=1)
    assert stats.touch_episodes == 0 and stats.contact_share < 0.02, stats


def test_hex_trained_brain_transfers_to_the_robots() -> None:
    # 20000 hex episodes (fused engine), 1000 held-out starts. Measured (seed 0): hex
    # escape 1.000, fear -2.927; robots 0.997, -3.093 (-0.3%, +5.7%).
    t = transfer(train_episodes=20000, starts=1000, seed=0, noise={})
    hex_row, robots = t.row("hex grid"), t.row("robots, no noise")
    assert abs(robots.escape_rate / hex_row.escape_rate - 1) <= 0.10, t.rows
    assert abs(robots.mean_fear / hex_row.mean_fear - 1) <= 0.10, t.rows
    assert robots.touch_episodes == 0
    # and both beat a random prey in the same world by a wide margin
    assert t.row("random prey, robots, no noise").mean_fear < robots.mean_fear - 1.0
