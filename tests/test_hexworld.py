"""HexWorld dynamics, episode rules and determinism (Sec. III-A)."""

from __future__ import annotations

import numpy as np
import pytest

from robotsim import HexWorld, Termination, WorldConfig, hex_grid, load_map
from robotsim.areas import action_target


def random_walk(world: HexWorld, rng: np.random.Generator, steps: int):
    percept = world.reset()
    out = [percept]
    for _ in range(steps):
        if percept.done:
            percept = world.reset()
        percept = world.step(int(rng.integers(9)))
        out.append(percept)
    return out


def test_same_seed_same_trajectory() -> None:
    a = random_walk(
        HexWorld(WorldConfig(), np.random.default_rng(7)), np.random.default_rng(1), 3000
    )
    b = random_walk(
        HexWorld(WorldConfig(), np.random.default_rng(7)), np.random.default_rng(1), 3000
    )
    assert [p[:3] + p[4:] for p in a] == [p[:3] + p[4:] for p in b]
    c = random_walk(
        HexWorld(WorldConfig(), np.random.default_rng(8)), np.random.default_rng(1), 3000
    )
    assert [p.prey_tile for p in a] != [p.prey_tile for p in c]


@pytest.mark.parametrize("bad", [-1, 9, 100, 2.5, "3", None, True, np.array([1, 2])])
def test_bad_action_is_value_error(paper_world: HexWorld, bad: object) -> None:
    paper_world.reset()
    with pytest.raises(ValueError, match=r"action must be an integer in 0\.\.8"):
        paper_world.step(bad)  # type: ignore[arg-type]


def test_numpy_integer_action_accepted(paper_world: HexWorld) -> None:
    paper_world.reset()
    paper_world.step(np.int64(3))
    paper_world.step(np.array(5))


def test_step_after_end_is_an_error() -> None:
    world = HexWorld(WorldConfig(max_steps=1), np.random.default_rng(0))
    world.reset()
    assert world.step(4).done
    with pytest.raises(RuntimeError, match="reset"):
        world.step(4)


def test_starts_are_valid(paper_world: HexWorld) -> None:
    grid = paper_world.grid
    for _ in range(500):
        p = paper_world.reset()
        assert not grid.obstacle[p.prey_tile] and not grid.obstacle[p.predator_tile]
        assert p.prey_tile != p.predator_tile
        assert 0 < p.distance <= 0.5 * grid.side
        assert grid.line_of_sight(p.prey_tile, p.predator_tile)
        assert p.reason == Termination.NONE and p.step == 0


@pytest.mark.parametrize(
    ("name", "expected"),
    [
        ("paper", {Termination.ESCAPED_HIDDEN, Termination.TIMEOUT}),
        ("open", {Termination.ESCAPED_DISTANCE, Termination.TIMEOUT}),
        ("forest", {Termination.ESCAPED_HIDDEN}),
    ],
)
def test_move_rules_hold_on_random_play(name: str, expected: set[Termination]) -> None:
    paper_world = HexWorld(WorldConfig(map=name), np.random.default_rng(5))
    grid = paper_world.grid
    rng = np.random.default_rng(3)
    prev = paper_world.reset()
    reasons = set()
    for _ in range(20000):
        if prev.done:
            prev = paper_world.reset()
        p = paper_world.step(int(rng.integers(9)))
        assert grid.hex_distance(prev.prey_tile, p.prey_tile) <= 2
        assert grid.hex_distance(prev.predator_tile, p.predator_tile) <= 1
        assert p.prey_tile != p.predator_tile
        assert not grid.obstacle[p.prey_tile] and not grid.obstacle[p.predator_tile]
        # The predator never moves away from the prey.
        assert (
            grid.distance(p.predator_tile, p.prey_tile)
            <= grid.distance(prev.predator_tile, p.prey_tile) + 1e-9
        )
        if p.reason == Termination.ESCAPED_DISTANCE:
            assert p.distance > 0.5 * grid.side
        elif p.reason == Termination.ESCAPED_HIDDEN:
            assert not grid.line_of_sight(p.prey_tile, p.predator_tile)
            assert p.distance <= 0.5 * grid.side
        elif p.reason == Termination.NONE:
            assert grid.line_of_sight(p.prey_tile, p.predator_tile)
        reasons.add(p.reason)
        prev = p
    assert expected <= reasons


def test_prey_heads_for_target_on_open_map() -> None:
    cfg = WorldConfig(map="open")
    grid = hex_grid(load_map("open"))
    world = HexWorld(cfg, np.random.default_rng(0))
    prey = grid.pose_to_tile(5.0, 5.0)
    predator = grid.pose_to_tile(3.0, 5.0)
    p = world.reset(start=(prey, predator))
    p2 = world.step(5)  # east
    assert grid.centres[p2.prey_tile][0] == pytest.approx(grid.centres[prey][0] + 2 * grid.width)
    assert grid.centres[p2.prey_tile][1] == pytest.approx(grid.centres[prey][1])
    # the predator stepped one tile toward the prey
    assert grid.hex_distance(predator, p2.predator_tile) == 1
    assert grid.distance(p2.predator_tile, p2.prey_tile) < grid.distance(predator, p2.prey_tile)
    # heading for its own area's centre, the prey stops there
    world.reset(start=(prey, predator))
    tx, ty = action_target(p.prey_area, 4, grid.side)
    for _ in range(10):
        q = world.step(4)
    assert (
        grid.pose_to_tile(tx, ty) == q.prey_tile
        or grid.distance(q.prey_tile, grid.pose_to_tile(tx, ty)) <= grid.width + 1e-9
    )


def test_timeout_reason() -> None:
    world = HexWorld(WorldConfig(max_steps=3, map="open"), np.random.default_rng(0))
    grid = world.grid
    world.reset(start=(grid.pose_to_tile(5, 5), grid.pose_to_tile(4, 5)))
    reasons = [world.step(4).reason for _ in range(3)]
    assert reasons == [Termination.NONE, Termination.NONE, Termination.TIMEOUT]


def test_reward_modes() -> None:
    starts = HexWorld(WorldConfig(), np.random.default_rng(0)).draw_starts(50)
    for mode, sign in (("fear", 1.0), ("reversed", -1.0), ("neutral", 0.0)):
        w = HexWorld(WorldConfig(reward=mode), np.random.default_rng(0))
        base = HexWorld(WorldConfig(), np.random.default_rng(0))
        for s in starts:
            a, b = w.reset(start=tuple(s)), base.reset(start=tuple(s))
            assert a.reward == sign * b.reward
            assert w.step(2).reward == sign * base.step(2).reward


def test_alternating_schedule() -> None:
    world = HexWorld(WorldConfig(schedule="alternating"), np.random.default_rng(2))
    grid = world.grid
    rng = np.random.default_rng(0)
    prev = world.reset()
    for _ in range(3000):
        if prev.done:
            prev = world.reset()
        p = world.step(int(rng.integers(9)))
        assert grid.hex_distance(prev.prey_tile, p.prey_tile) <= 1
        if p.step % 2 == 1:  # the predator moves on every second decision only
            assert p.predator_tile == prev.predator_tile
        prev = p


def test_escape_distance_parameter() -> None:
    world = HexWorld(
        WorldConfig(escape_distance=0.25, start_max_distance=0.25), np.random.default_rng(0)
    )
    rng = np.random.default_rng(0)
    p = world.reset()
    for _ in range(5000):
        if p.done:
            assert p.reason != Termination.ESCAPED_DISTANCE or p.distance > 2.5
            p = world.reset()
            assert p.distance <= 2.5
        p = world.step(int(rng.integers(9)))


def test_bad_start_is_rejected(paper_world: HexWorld) -> None:
    blocked = int(np.flatnonzero(paper_world.grid.obstacle)[0])
    with pytest.raises(ValueError, match="not a free tile"):
        paper_world.reset(start=(blocked, 0))


def test_step_before_reset_is_refused() -> None:
    world = HexWorld(WorldConfig(), np.random.default_rng(0))
    with pytest.raises(RuntimeError, match="reset"):
        world.step(4)
