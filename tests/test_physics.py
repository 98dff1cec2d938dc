"""The physics world: kinematics, determinism, invariants under noise, walls, discretisation."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import robotsim
from robotsim import HexWorld, MapError, WorldConfig
from robotsim.config import ConfigError
from robotsim.maps import Map
from robotsim.physics import CT_PREY, NoiseConfig, PhysicsConfig, PhysicsWorld, Robot, build_space
from robotsim.physics.drive import RobotConfig, limit_twist, twist_to_wheels, wheels_to_twist

MAX_NOISE = NoiseConfig(
    wheel_speed=0.3, slip_longitudinal=0.5, slip_lateral=0.3, pose_position=0.2, pose_heading=0.3,
    latency=3, predator_speed=0.5,
)  # fmt: skip


@pytest.mark.parametrize(
    ("wl", "wr", "v", "omega"),
    [
        (10, 10, 0.3, 0.0),
        (-10, 10, 0.0, 3.0),
        (0, 10, 0.15, 1.5),
        (10, 0, 0.15, -1.5),
        (0, 0, 0, 0),
    ],
)
def test_diff_drive_kinematics(wl: float, wr: float, v: float, omega: float) -> None:
    got = wheels_to_twist(wl, wr, 0.03, 0.2)
    assert got == pytest.approx((v, omega))
    assert twist_to_wheels(*got, 0.03, 0.2) == pytest.approx((wl, wr))


def test_twist_limits() -> None:
    # r = 0.03, b = 0.2: the speed limit scales both wheels together (the turn is kept)
    assert limit_twist(100.0, -100.0, 0.0, 0.0, 0.03, 0.2, 30.0, 1e6, 1.0) == pytest.approx(
        (30.0, -30.0)
    )
    assert limit_twist(100.0, 50.0, 0.0, 0.0, 0.03, 0.2, 30.0, 1e6, 1.0) == pytest.approx(
        (30.0, 15.0)
    )
    # acceleration acts on the twist: from rest, forward speed may change by a r dt
    # (60 x 0.03 x 0.1 = 0.18 m/s = 6 rad/s per wheel), turn rate by 2 a r dt / b
    assert limit_twist(30.0, 30.0, 0.0, 0.0, 0.03, 0.2, 30.0, 60.0, 0.1) == pytest.approx(
        (6.0, 6.0)
    )
    # braking while turning harder: the forward speed falls by the full step (it would not
    # if each wheel were clamped alone), the turn rate reaches the wanted 3 rad/s
    wl, wr = limit_twist(-10.0, 10.0, 20.0, 30.0, 0.03, 0.2, 50.0, 60.0, 0.1)
    v, omega = wheels_to_twist(wl, wr, 0.03, 0.2)
    assert v == pytest.approx(0.75 - 0.18) and omega == pytest.approx(3.0)


@pytest.mark.parametrize(
    "kw", [{}, {"action": "wheels", "observation": "pose"}, {"action": "wheels"}]
)
def test_check_env_physics(kw: dict[str, str]) -> None:
    env = gym.make(robotsim.ENV_ID, backend="physics", **kw)
    check_env(env.unwrapped, skip_render_check=True)


def physics_rollout(seed: int, steps: int, noise: NoiseConfig) -> list[tuple]:
    env = gym.make(
        robotsim.ENV_ID, backend="physics", physics=PhysicsConfig(noise=noise), observation="pose"
    )
    obs, _ = env.reset(seed=seed)
    env.action_space.seed(seed)
    out = []
    for _ in range(steps):
        obs, r, term, trunc, _ = env.step(env.action_space.sample())
        out.append((obs["pose"].tobytes(), int(obs["state"]), r, term, trunc))
        if term or trunc:
            obs, _ = env.reset()
    return out


def test_same_seed_bitwise_identical_with_noise() -> None:
    a = physics_rollout(5, 2000, MAX_NOISE)
    assert a == physics_rollout(5, 2000, MAX_NOISE)
    assert a != physics_rollout(6, 2000, MAX_NOISE)


def check_invariants(world: PhysicsWorld) -> None:
    side = world.side
    for robot in (world.prey, world.predator):
        assert robot is not None
        x, y, h = robot.pose()
        assert all(math.isfinite(v) for v in (x, y, h)), "NaN pose"
        r = robot.cfg.radius
        tol = world.physics.penetration_tolerance
        assert -tol <= x - r and x + r <= side + tol and -tol <= y - r and y + r <= side + tol, (
            x,
            y,
        )
    for robot, wheels in (
        (world.prey, world.state.wheels[0]),
        (world.predator, world.state.wheels[1]),
    ):
        assert robot is not None
        for w in wheels:
            assert math.isfinite(w) and abs(w) <= robot.cfg.max_wheel_speed * 1.5 + 1e-9
    assert world.penetration() <= world.physics.penetration_tolerance


def run_invariants(substeps: int, map_name: str, seed: int) -> int:
    # One control period per decision, so that the invariants are checked every period.
    physics = PhysicsConfig(decision_dt=1 / 30, noise=MAX_NOISE)
    world = PhysicsWorld(
        WorldConfig(map=map_name, max_steps=600), physics, np.random.default_rng(seed)
    )
    rng = np.random.default_rng(seed + 1)
    world.reset()
    done = 0
    while done < substeps:
        if world.reason:
            world.reset()
        world.step(int(rng.integers(9)))
        check_invariants(world)
        done += physics.substeps
    return done


@pytest.mark.parametrize("map_name", ["paper", "forest"])
def test_invariants_under_max_noise(map_name: str) -> None:
    assert run_invariants(60_000, map_name, 1) >= 60_000  # 1.2e5 physics steps over both maps


@pytest.mark.slow
@pytest.mark.parametrize("map_name", ["paper", "forest", "open"])
def test_invariants_under_max_noise_long(map_name: str) -> None:
    assert run_invariants(400_000, map_name, 2) >= 400_000  # 1.2e6 over the three maps


def push_into_wall(mode: str) -> float:
    arena = Map(
        name="wall", side=4.0, obstacles=(((2.0, 0.2), (2.1, 0.2), (2.1, 3.8), (2.0, 3.8)),)
    )
    space = build_space(arena, 10)
    cfg = RobotConfig()
    robot = Robot(space, cfg, 1.0, 2.0, 0.0, CT_PREY)
    for _ in range(120 * 5):
        if mode == "constraint":
            robot.drive(cfg.top_speed, 0.0)
        else:
            robot.body.velocity = (cfg.top_speed, 0.0)  # the way NOT to drive a robot
        space.step(1 / 120)
    return float(robot.body.position.x)


def test_constraint_control_cannot_be_pushed_through_a_wall() -> None:
    # Full speed into a 10 cm wall at x = 2.0 for 5 s.
    assert push_into_wall("constraint") == pytest.approx(2.0 - RobotConfig().radius, abs=0.03)
    assert push_into_wall("overwrite") > 2.1  # velocity overwriting tunnels through


def test_robot_at_tile_centre_maps_to_that_tile_and_percepts_match() -> None:
    cfg = WorldConfig()
    pw = PhysicsWorld(cfg, PhysicsConfig(), np.random.default_rng(0))
    hw = HexWorld(cfg, np.random.default_rng(0))
    for start in hw.draw_starts(200):
        s = (int(start[0]), int(start[1]))
        if not (pw.clear[s[0]] and pw.clear[s[1]]):
            continue
        p_phys, p_hex = pw.reset(start=s), hw.reset(start=s)
        assert (p_phys.prey_tile, p_phys.predator_tile) == s
        for name in ("state", "reward", "prey_area", "predator_area", "reason", "step"):
            assert getattr(p_phys, name) == getattr(p_hex, name), name
        assert p_phys.distance == pytest.approx(p_hex.distance)
        assert np.array_equal(p_phys.neighbourhood, p_hex.neighbourhood)


def test_pose_noise_changes_percept_not_physics() -> None:
    base = PhysicsWorld(WorldConfig(), PhysicsConfig(), np.random.default_rng(3))
    noisy = PhysicsWorld(
        WorldConfig(), PhysicsConfig(noise=NoiseConfig(pose_position=0.5)), np.random.default_rng(3)
    )
    start = (int(base.reset().prey_tile), int(base.percept.predator_tile))  # type: ignore[union-attr]
    base.reset(start=start)
    noisy.reset(start=start)
    tiles = [noisy.step(4).prey_tile for _ in range(5)]
    assert len(set(tiles)) > 1 or tiles[0] != base.step(4).prey_tile


@pytest.mark.parametrize(
    ("kw", "needle"),
    [
        ({"sim_dt": 0.0}, "sim_dt must be > 0.0"),
        ({"sim_dt": -0.01}, "sim_dt must be > 0.0"),
        ({"ctrl_dt": 0.0}, "ctrl_dt must be > 0.0"),
        ({"sim_dt": 0.01, "ctrl_dt": 0.025}, "ctrl_dt (0.025) must be a whole multiple of sim_dt"),
        ({"decision_dt": 0.05}, "decision_dt (0.05) must be a whole multiple of ctrl_dt"),
    ],
)
def test_bad_time_steps(kw: dict[str, float], needle: str) -> None:
    with pytest.raises(ConfigError) as err:
        PhysicsConfig(**kw)
    assert needle in str(err.value)


def test_map_without_room_for_the_robot(tmp_path: Path) -> None:
    # 20 cm bars every 40 cm: free strips narrower than the 24 cm robot.
    bars = "\n".join(
        f"[[obstacles]]\nvertices = [[{x:.2f}, 0.0], [{x + 0.2:.2f}, 0.0], [{x + 0.2:.2f}, 4.0], [{x:.2f}, 4.0]]"
        for x in np.arange(0.1, 3.8, 0.4)
    )
    path = tmp_path / "bars.toml"
    path.write_text(f'name = "bars"\nside = 4.0\n{bars}\n')
    with pytest.raises(MapError, match="no start for robots of radius"):
        PhysicsWorld(WorldConfig(map=str(path)), PhysicsConfig(), np.random.default_rng(0))


@pytest.mark.parametrize(
    "bad",
    [np.array([1.0]), np.array([0.1, 0.2, 0.3]), np.array([np.nan, 0.0]), np.array([0.0, np.inf])],
)
def test_bad_wheel_action(bad: np.ndarray) -> None:
    env = gym.make(robotsim.ENV_ID, backend="physics", action="wheels").unwrapped
    env.reset(seed=0)
    with pytest.raises(ValueError, match="wheels action"):
        env.step(bad)


def test_bad_area_action_in_physics() -> None:
    world = PhysicsWorld(WorldConfig(), PhysicsConfig(), np.random.default_rng(0))
    world.reset()
    with pytest.raises(ValueError, match=r"0\.\.8"):
        world.step(9)


def test_brain_runs_unchanged_in_physics() -> None:
    from controllers.agent import BrainConfig, PavlovianConfig
    from scenarios.train import TrainConfig, train

    cfg = TrainConfig(
        backend="physics",
        world=WorldConfig(max_steps=60),
        brain=BrainConfig(pavlovian=PavlovianConfig(weights="random")),
        episodes=40,
        seed=0,
    )
    r = train(cfg, log_steps=True)
    counts = np.bincount(r.steps.system, minlength=3)  # type: ignore[union-attr]
    assert counts.sum() == r.episodes.steps.sum() > 0
    assert counts[1] > 0 and counts[2] > 0
    assert dataclasses.replace(cfg, seed=0) == cfg


def test_agent_trained_on_hex_continues_in_physics_with_all_systems() -> None:
    from controllers.agent import Agent, BrainConfig, agent_rngs
    from scenarios.engine import run_hex
    from scenarios.train import _python_world

    # The same Agent object: 3000 episodes on the hex grid, then 200 on the robots.
    agent = Agent(BrainConfig(), agent_rngs(np.random.SeedSequence(0)))
    run_hex(agent, WorldConfig(), np.random.default_rng(1), 3000)
    world = PhysicsWorld(
        WorldConfig(max_steps=60),
        PhysicsConfig(sim_dt=1 / 60, ctrl_dt=0.1),
        np.random.default_rng(2),
    )
    _, log = _python_world(agent, world, 200, log_steps=True)
    counts = np.bincount(log.system, minlength=3)  # type: ignore[union-attr]
    # Measured (seed 0): Pavlovian 5, model-free 253, model-based 6788 steps.
    assert (counts > 0).all(), counts
    assert np.isfinite(log.delta).all()  # type: ignore[union-attr]


def test_model_free_agent_learns_in_physics() -> None:
    from controllers.agent import BrainConfig
    from scenarios.train import TrainConfig, train

    # The default world code with coarser time steps (60 Hz physics, 10 Hz control) to fit CI.
    cfg = TrainConfig(
        backend="physics",
        physics=PhysicsConfig(sim_dt=1 / 60, ctrl_dt=0.1),
        world=WorldConfig(max_steps=60),
        brain=BrainConfig(systems=("mf",)),
        episodes=6000,
        seed=0,
    )
    f = train(cfg, chunk=500).episodes.mean_fear
    first, last = f[:600].mean(), f[-600:].mean()
    # Measured (seed 0): first 10% -4.57, last 10% -4.21 mean fear per step.
    assert last - first > 0.2, (first, last)
