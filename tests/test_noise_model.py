"""The robots' noise model as a roboticist reads it: latency in seconds, which robot each
source acts on, the latency compensator's own assumption, an odometry mode in which
slip goes unseen, a predator whose speed draw changes its pace, a predator that chases
the prey's destination, and a heading loop that brakes its turns."""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import pytest

from robotsim import WorldConfig
from robotsim.config import ConfigError, from_mapping
from robotsim.physics import HeadingControl, NoiseConfig, PhysicsConfig, PhysicsWorld
from robotsim.physics.drive import RobotConfig, follow, limit_twist, twist_wheels, wheels_to_twist

OPEN = WorldConfig(map="open", max_steps=0, escape_distance=1.4)


def world(physics: PhysicsConfig, seed: int = 0, cfg: WorldConfig = OPEN) -> PhysicsWorld:
    return PhysicsWorld(cfg, physics, np.random.default_rng(seed))


def start(w: PhysicsWorld, prey: tuple[float, float] = (5.0, 5.0),
          predator: tuple[float, float] = (7.0, 5.0)) -> tuple[int, int]:  # fmt: skip
    return w.grid.pose_to_tile(*prey), w.grid.pose_to_tile(*predator)


# -- latency in seconds ---------------------------------------------------------------------------


def test_latency_is_given_in_seconds_and_counted_in_control_periods() -> None:
    assert PhysicsConfig(noise=NoiseConfig(latency_s=0.2)).latency_periods == 6  # 1/30 s periods
    assert PhysicsConfig(ctrl_dt=0.1, sim_dt=1 / 60, noise=NoiseConfig(latency_s=0.2)).latency_periods == 2
    assert PhysicsConfig(noise=NoiseConfig(latency_s=0.0667)).latency_periods == 2  # 4 digits do
    with pytest.raises(ConfigError, match=r"noise\.latency_s \(0\.05 s\) must be a whole number of control periods"):
        PhysicsConfig(noise=NoiseConfig(latency_s=0.05))


def test_the_old_latency_key_says_what_replaced_it() -> None:
    with pytest.raises(ConfigError, match=r"PhysicsConfig\.noise\.latency was replaced by latency_s"):
        from_mapping(PhysicsConfig, {"noise": {"latency": 2}})


def test_one_latency_in_seconds_means_the_same_delay_at_any_control_period() -> None:
    """The prey's wheels start turning latency_s after the command, whatever ctrl_dt."""
    for ctrl_dt in (1 / 30, 0.1):
        w = world(PhysicsConfig(ctrl_dt=ctrl_dt, sim_dt=1 / 60 if ctrl_dt == 0.1 else 1 / 120,
                                noise=NoiseConfig(latency_s=0.2)))  # fmt: skip
        w.reset(start(w))
        periods = round(0.2 / ctrl_dt)
        w.step_wheels(20.0, 20.0, periods)
        assert w.state.wheels[0, 0] == 0.0, ctrl_dt  # still waiting
        w.step_wheels(20.0, 20.0, 1)
        assert w.state.wheels[0, 0] > 0.0, ctrl_dt


# -- which robot a source acts on -------------------------------------------------------------------


def _wheels_over_a_decision(noise: NoiseConfig) -> np.ndarray:
    w = world(PhysicsConfig(noise=noise))
    w.reset(start(w))
    rows = []
    w.on_tick = lambda w: rows.append(w.state.wheels.copy())
    w.step_wheels(20.0, 15.0)
    return np.array(rows)


@pytest.mark.parametrize("source", ["wheel_speed", "slip"])
def test_a_source_acts_on_the_robots_it_names(source: str) -> None:
    level = {"wheel_speed": {"wheel_speed": 0.3},
             "slip": {"slip_longitudinal": 0.5, "slip_lateral": 0.3}}[source]  # fmt: skip
    poses = {}
    for on in ("prey", "predator", "both", None):
        noise = NoiseConfig(**level, **{f"{source}_on": on}) if on else NoiseConfig()
        w = world(PhysicsConfig(noise=noise))
        w.reset(start(w))
        w.step_wheels(20.0, 15.0)
        prey, pred = w.robot_states()
        poses[on] = (prey[:3], pred[:3])
    # a robot the source does not act on moves as without noise, bit for bit
    assert poses["predator"][0] == poses[None][0] and poses["prey"][1] == poses[None][1]
    assert poses["prey"][0] != poses[None][0] and poses["predator"][1] != poses[None][1]
    assert poses["both"][0] != poses[None][0] and poses["both"][1] != poses[None][1]


def _percepts_and_chases(chases_toward: str) -> tuple[dict, dict]:
    """Over 30 one-decision episodes, the prey's percept and the predator's chase waypoint
    without pose noise and with it on the prey alone and on the predator alone."""
    noise = dict(pose_position=0.3)
    clean, prey_only, pred_only = (
        world(PhysicsConfig(noise=NoiseConfig(**noise, pose_on=on) if on else NoiseConfig(),
                            predator_chases=chases_toward), seed=3)
        for on in (None, "prey", "predator")
    )  # fmt: skip
    percepts, chases = {}, {}
    for name, w in (("clean", clean), ("prey", prey_only), ("predator", pred_only)):
        got_p, got_c = [], []
        for _ in range(30):
            p = w.reset()
            w.step(4)
            got_p.append((p.prey_tile, p.predator_tile))
            got_c.append(tuple(w.state.waypoints[1, 0]))
        percepts[name], chases[name] = got_p, got_c
    return percepts, chases


def test_pose_noise_on_the_predator_moves_its_chase_not_the_prey_percept() -> None:
    # chasing the prey's start tile, the chase depends on the predator's sensing alone
    percepts, chases = _percepts_and_chases("start")
    assert percepts["predator"] == percepts["clean"] != percepts["prey"]
    assert chases["prey"] == chases["clean"] != chases["predator"]


def test_chasing_the_destination_the_prey_sensing_moves_the_chase_too() -> None:
    # the prey's move starts from the tile it senses, so the destination the predator
    # chases moves with the prey's pose noise too
    percepts, chases = _percepts_and_chases("destination")
    assert percepts["predator"] == percepts["clean"] != percepts["prey"]
    assert chases["prey"] != chases["clean"] != chases["predator"]


# -- the latency compensator's own assumption -------------------------------------------------------


def _trajectory(physics: PhysicsConfig, decisions: int = 6) -> list[tuple]:
    """The robots' states after each of up to ``decisions`` random decisions (fewer if the
    episode ends)."""
    w = world(physics, seed=2, cfg=WorldConfig(map="forest", max_steps=0))
    rng = np.random.default_rng(0)
    p = w.reset()
    out = []
    for _ in range(decisions):
        if p.done:
            break
        p = w.step(int(rng.integers(9)))
        out.append(w.robot_states())
    return out


def test_the_compensator_assumes_the_true_latency_unless_told_otherwise() -> None:
    lat = NoiseConfig(latency_s=0.1)
    true = _trajectory(PhysicsConfig(noise=lat))
    said = _trajectory(PhysicsConfig(noise=lat, control=HeadingControl(assumed_latency_s=0.1)))
    none = _trajectory(PhysicsConfig(noise=lat, control=HeadingControl(predict_latency=False)))
    zero = _trajectory(PhysicsConfig(noise=lat, control=HeadingControl(assumed_latency_s=0.0)))
    wrong = _trajectory(PhysicsConfig(noise=lat, control=HeadingControl(assumed_latency_s=0.2)))
    assert said == true and zero == none
    assert wrong != true and wrong != none
    # a compensator that assumes a latency that is not there predicts what is not coming
    assert _trajectory(PhysicsConfig(control=HeadingControl(assumed_latency_s=0.1))) != _trajectory(PhysicsConfig())


# -- odometry --------------------------------------------------------------------------------------


def _odometry_error(slip: float, decisions: int = 6) -> float:
    noise = NoiseConfig(slip_longitudinal=slip, slip_lateral=slip / 2, slip_on="prey")
    w = world(PhysicsConfig(noise=noise, control=HeadingControl(pose="odometry")), seed=1,
              cfg=OPEN)  # fmt: skip
    w.reset(start(w, (3.0, 3.0), (7.0, 7.0)))
    worst = 0.0

    def track(w: PhysicsWorld) -> None:
        nonlocal worst
        x, y, _ = w.prey.pose()  # type: ignore[union-attr]
        worst = max(worst, math.hypot(w.state.estimate[0] - x, w.state.estimate[1] - y))

    w.on_tick = track
    for _ in range(decisions):
        w.step(0)
    return worst


def test_odometry_tracks_the_robot_until_it_slips() -> None:
    # without slip, dead reckoning is off only by the body's lag behind its wheels (the
    # ground's joints have a finite force): under 2.5 cm within a decision
    clean = _odometry_error(0.0)
    assert clean < 0.025
    assert _odometry_error(0.5) > 3 * clean  # slip the encoders do not see


def test_odometry_is_fixed_at_each_decision_to_the_sensed_pose() -> None:
    noise = NoiseConfig(pose_position=0.2)
    w = world(PhysicsConfig(noise=noise, control=HeadingControl(pose="odometry")), seed=4)
    w.reset(start(w))
    fix = w.sensed_prey
    true = w.prey.pose()  # type: ignore[union-attr]
    seen = []
    w.on_tick = lambda w: seen.append(w.state.estimate.copy())
    w.step(0)
    assert fix[:2] != true[:2]  # the fix carries the pose noise
    first = seen[0]  # one control period of dead reckoning from the fix
    assert math.hypot(first[0] - fix[0], first[1] - fix[1]) < 0.06


# -- the predator's pace and target ------------------------------------------------------------------


def test_the_predator_speed_draw_changes_its_pace_when_asked() -> None:
    """Paced to arrive as the decision ends, a predator drawn faster arrives no sooner
    unless the draw scales its pace too; then it arrives sooner."""

    def arrivals(paces: bool) -> list[tuple[float, int]]:
        noise = NoiseConfig(predator_speed=0.6, predator_speed_paces=paces)
        w = world(PhysicsConfig(noise=noise), seed=5)
        out = []
        for _ in range(20):
            w.reset(start(w, (3.0, 5.0), (6.0, 5.0)))
            scale = w.kernel_params.wmax1 / w.physics.predator.max_wheel_speed
            gaps: list[float] = []

            def gap(w: PhysicsWorld, gaps: list[float] = gaps) -> None:
                _, pred = w.robot_states()
                aim = w.state.waypoints[1, 0]
                gaps.append(math.hypot(pred.x - aim[0], pred.y - aim[1]))

            w.on_tick = gap
            w.step(4)  # the prey stays; the predator chases one tile
            w.on_tick = None
            out.append((scale, next(i for i, g in enumerate(gaps) if g < 0.03 or i == len(gaps) - 1)))
        return out

    topped, paced = arrivals(False), arrivals(True)
    nominal = float(np.median([t for _, t in topped]))  # the arrival of the undrawn pace
    fast = [(s, t) for s, t in topped if s > 1.2]
    assert fast and all(abs(t - nominal) <= 1 for _, t in fast)  # its top speed alone does not act
    # paced, it arrives sooner, the sooner the faster it is drawn (not in exactly the
    # decision / the draw: its acceleration limit shapes the start and the stop)
    fast = sorted((s, t) for s, t in paced if s > 1.2)
    assert fast and all(t <= nominal - 3 for _, t in fast)
    assert all(a[1] >= b[1] for a, b in itertools.pairwise(fast))


def test_the_predator_chases_the_prey_destination_as_on_the_hex_grid() -> None:
    for chases in ("start", "destination"):
        w = world(PhysicsConfig(predator_chases=chases))
        prey, pred = start(w, (5.0, 5.0), (6.5, 5.0))
        p = w.reset((prey, pred))
        path = w.tables.prey_path(p.prey_tile, p.predator_tile, 3, w.prey_moves)
        w.step(3)  # away from the predator
        target = {"start": prey, "destination": path[-1]}[chases]
        chase = int(w.tables.py_chase[pred * w.grid.n_tiles + target])
        assert np.allclose(w.state.waypoints[1, 0], w.predator_geometry.aim[chase]), chases


# -- the heading loop respects the turning limit -------------------------------------------------------


def _turn_overshoot(gain: float, braking: bool, degrees: float = 90.0, accel: float = 300.0) -> float:
    """The heading past the waypoint's bearing (degrees) as the robot turns toward a
    waypoint ``degrees`` to its left, through the kernel's follower and wheel limits."""
    r = RobotConfig(max_wheel_accel=accel)
    c = HeadingControl(gain=gain, turn_braking=braking)
    dt = 1 / 30
    a = math.radians(degrees)
    wp = np.array([[10 * math.cos(a), 10 * math.sin(a)], [0.0, 0.0], [0.0, 0.0]])
    x = y = h = wl = wr = 0.0
    peak = -math.inf
    for _ in range(120):
        v, om, _ = follow(x, y, h, wp, 1, 0, 100.0, r.top_speed, r.top_turn_rate, gain,
                          c.turn_in_place, c.reach, c.arrive, False,
                          r.turn_accel if braking else 0.0, dt)  # fmt: skip
        want = twist_wheels(v, om, r.wheel_radius, r.wheel_base, r.max_wheel_speed)
        wl, wr = limit_twist(*want, wl, wr, r.wheel_radius, r.wheel_base, r.max_wheel_speed,
                             r.max_wheel_accel, dt)  # fmt: skip
        vv, ww = wheels_to_twist(wl, wr, r.wheel_radius, r.wheel_base)
        for _ in range(4):  # the physics' finer steps
            x, y, h = x + vv * dt / 4 * math.cos(h), y + vv * dt / 4 * math.sin(h), h + ww * dt / 4
        peak = max(peak, math.degrees(h - math.atan2(wp[0, 1] - y, wp[0, 0] - x)))
    return peak


@pytest.mark.parametrize("accel", [300.0, 100.0, RobotConfig().max_wheel_accel])
@pytest.mark.parametrize("gain", [10.0, 30.0])
def test_a_90_degree_turn_overshoots_by_at_most_5_degrees(gain: float, accel: float) -> None:
    assert _turn_overshoot(gain, True, accel=accel) <= 5.0


def test_without_turn_braking_a_high_gain_or_a_small_robot_overshoots() -> None:
    # what the test above guards against: gain 30 at 9 m/s^2 at the rim, and the default
    # gain at the default 2.5 m/s^2
    assert _turn_overshoot(30.0, False) > 20.0
    assert _turn_overshoot(10.0, False, accel=RobotConfig().max_wheel_accel) > 8.0


def test_turn_braking_reaches_the_kernel_and_binds_at_the_defaults_only() -> None:
    w = world(PhysicsConfig())
    w.reset(start(w))
    p = w.kernel_params
    assert p.turn_accel0 == RobotConfig().turn_accel and p.turn_accel1 > 0
    off = world(PhysicsConfig(control=HeadingControl(turn_braking=False)))
    off.reset(start(off))
    assert off.kernel_params.turn_accel0 == 0.0
    brake = HeadingControl(turn_braking=False)
    assert _trajectory(PhysicsConfig()) != _trajectory(PhysicsConfig(control=brake))
    # at the old default of 9 m/s^2 (300 rad/s^2) and 0.5 s, the default gain never asks
    # for more than the wheels can brake
    old = dict(decision_dt=0.5, prey=RobotConfig(max_wheel_accel=300.0),
               predator=RobotConfig(max_wheel_speed=25.0, max_wheel_accel=300.0))  # fmt: skip
    assert _trajectory(PhysicsConfig(**old), 12) == _trajectory(PhysicsConfig(**old, control=brake), 12)


def test_choices_are_checked_by_name() -> None:
    with pytest.raises(ConfigError, match=r"NoiseConfig\.slip_on must be one of"):
        NoiseConfig(slip_on="wheels")  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match=r"HeadingControl\.pose must be one of"):
        HeadingControl(pose="gps")  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match=r"PhysicsConfig\.predator_chases must be one of"):
        PhysicsConfig(predator_chases="prey")  # type: ignore[arg-type]
    assert not NoiseConfig(slip_on="prey", predator_speed_paces=True).any
    assert dataclasses.replace(NoiseConfig(), latency_s=0.1).any


def test_the_envs_vector_observation_senses_as_the_prey_does() -> None:
    """Pose noise on the predator alone leaves the prey's own observation exact."""
    import gymnasium as gym

    def first(pose_on: str | None) -> np.ndarray:
        noise = {"pose_position": 0.3, "pose_on": pose_on} if pose_on else {}
        env = gym.make("robotsim/PredatorAvoidance-v0", backend="physics", observation="vector",
                       physics={"noise": noise})  # fmt: skip
        obs, _ = env.reset(seed=3)
        env.close()
        return np.asarray(obs)

    assert np.array_equal(first("predator"), first(None))
    assert not np.array_equal(first("prey"), first(None))


def _touching_episodes(control: HeadingControl, episodes: int = 60) -> int:
    """Episodes of a random prey, pose noise on its sensing, in which the predator touches it."""
    noise = NoiseConfig(pose_position=0.2, pose_heading=0.2)
    w = world(PhysicsConfig(noise=noise, control=control), seed=6, cfg=WorldConfig(max_steps=40))
    rng = np.random.default_rng(1)
    touched = 0
    for _ in range(episodes):
        p = w.reset()
        while not p.done:
            p = w.step(int(rng.integers(9)))
        touched += w.touch_time > 0.0
    return touched


def test_on_odometry_the_brake_reads_the_predator_relative_to_the_body() -> None:
    # the prey steers from a belief that pose noise has moved; its brake, a proximity
    # reflex, still stops it short of the predator, as on the true pose
    assert _touching_episodes(HeadingControl()) == 0
    assert _touching_episodes(HeadingControl(pose="true")) == 0
