"""The PettingZoo ParallelEnv (robotsim.multi): PettingZoo's own tests, the scripted chase
against the Gymnasium env bit for bit, captures, predators as agents, bad input."""

from __future__ import annotations

import tempfile
import warnings
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils import seeding
from gymnasium.utils.env_checker import data_equivalence
from pettingzoo.test import parallel_api_test, parallel_seed_test  # imports deprecated envs

import robotsim
from robotsim import HexWorld, WorldConfig
from robotsim.multi import PREY, MultiHexWorld, parallel_env
from robotsim.multi.hex import STAY

NOISY = {"noise": {"wheel_speed": 0.05, "slip_lateral": 0.02, "pose_position": 0.02,
                   "pose_heading": 0.02, "range_sensor": 0.01}}  # fmt: skip

CONFIGS = [
    {},
    {"predators": 2},
    {"predators": 4, "predator_reward": "capture"},
    {"predator": "chase"},
    {"backend": "physics"},
    {"backend": "physics", "predator_action": "wheels", "observation": "vector", "physics": NOISY},
    {"backend": "physics", "predator": "chase", "observation": "vector", "physics": NOISY},
]


@pytest.mark.parametrize("kwargs", CONFIGS, ids=lambda k: ",".join(f"{a}={b}" for a, b in k.items() if a != "physics") or "default")
def test_pettingzoo_api_and_seed_tests_pass(kwargs: dict[str, Any]) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the API test only warns about some defects
        cycles = 300 if kwargs.get("backend") != "physics" else 120
        parallel_api_test(parallel_env(**kwargs), num_cycles=cycles)
        parallel_seed_test(lambda: parallel_env(**kwargs), num_cycles=cycles)


def _gym_stream(kwargs: dict[str, Any], seed: int, episodes: int, actions: np.ndarray) -> list[tuple[Any, ...]]:
    env = gym.make(robotsim.ENV_ID, **kwargs)
    out, k = [], 0
    for e in range(episodes):
        obs, info = env.reset(seed=seed if e == 0 else None)
        out.append(("reset", obs, info))
        while True:
            obs, r, term, trunc, info = env.step(int(actions[k]))
            k += 1
            out.append(("step", obs, r, term, trunc, info))
            if term or trunc:
                break
    return out


def _multi_stream(kwargs: dict[str, Any], seed: int, episodes: int, actions: np.ndarray) -> list[tuple[Any, ...]]:
    env = parallel_env(predator="chase", **kwargs)
    out, k = [], 0
    for e in range(episodes):
        obs, infos = env.reset(seed=seed if e == 0 else None)
        assert env.agents == [PREY]
        out.append(("reset", obs[PREY], infos[PREY]))
        while env.agents:
            obs, r, term, trunc, infos = env.step({PREY: int(actions[k])})
            k += 1
            info = dict(infos[PREY])
            if trunc[PREY]:  # the world says "timeout"; Gymnasium's TimeLimit leaves "running"
                assert info["reason"] == "timeout"
                info["reason"] = "running"
            out.append(("step", obs[PREY], r[PREY], term[PREY], trunc[PREY], info))
    return out


@pytest.mark.parametrize(
    "kwargs",
    [{"backend": "hex"}, {"backend": "physics", "observation": "vector", "physics": NOISY}],
    ids=["hex", "robots-noisy"],
)
def test_scripted_chase_reproduces_the_gymnasium_env(kwargs: dict[str, Any]) -> None:
    """With the paper's chase the ParallelEnv's prey sees, feels and ends exactly what the
    Gymnasium env's does, over episodes with resets, captures on (the chase keeps its
    standoff and the prey brakes short of it: they never touch)."""
    episodes = 12 if kwargs["backend"] == "hex" else 4
    actions = np.random.default_rng(5).integers(0, 9, 5000)
    ref = _gym_stream(kwargs, 3, episodes, actions)
    got = _multi_stream(kwargs, 3, episodes, actions)
    assert len(got) == len(ref) > 2 * episodes
    for a, b in zip(got, ref, strict=True):
        assert data_equivalence(a, b, exact=True), (a, b)


def chase_action(world: MultiHexWorld, i: int) -> int:
    """Predator ``i``'s hex move that is the paper's chase tile."""
    t, q, grid = world.tables, world.predators[i], world.grid
    nxt = t.py_chase[q * t.n_tiles + world.prey]
    return STAY if nxt == q else int(np.flatnonzero(grid.neighbours[q] == nxt)[0])


@pytest.mark.parametrize("k", [1, 3])
def test_agent_predators_move_as_told_after_the_prey(k: int) -> None:
    """Each agent predator moves to the neighbour its action names (a blocked move stays),
    after the prey's move, which steps around the predators' tiles of the decision's start."""
    rng = np.random.default_rng(k)
    env = parallel_env(predators=k)
    env.reset(seed=0)
    w, grid = env.world, env.world.grid
    steps = 0
    for _ in range(30):
        while env.agents:
            prey, before = w.prey, list(w.predators)
            act = int(rng.integers(9))
            moves = [int(m) for m in rng.integers(0, 7, k)]
            env.step({PREY: act, **{f"predator_{i}": moves[i] for i in range(k)}})
            if k == 1:
                assert w.prey == w.tables.prey_path(prey, before[0], act, 2)[-1]
            assert w.prey not in before or w.prey == prey
            for i, (q, m) in enumerate(zip(before, moves, strict=True)):
                nb = grid.neighbours[q, m] if m < STAY else q
                assert w.predators[i] == (q if nb < 0 or grid.obstacle[nb] else nb)
            steps += 1
        env.reset()
    assert steps > 100


def test_one_scripted_predator_is_the_hex_world() -> None:
    """MultiHexWorld with one scripted predator: HexWorld's draws, moves and percepts."""
    cfg = WorldConfig(max_steps=50)
    one, ref = MultiHexWorld(cfg, np.random.default_rng(4)), HexWorld(cfg, np.random.default_rng(4))
    acts = np.random.default_rng(1).integers(0, 9, 3000)
    k = 0
    for _ in range(40):
        assert data_equivalence(tuple(one.reset()), tuple(ref.reset()), exact=True)
        while not ref.reason:
            assert data_equivalence(tuple(one.step(int(acts[k]))), tuple(ref.step(int(acts[k]))), exact=True)
            k += 1


def test_a_predator_on_the_prey_tile_captures_it() -> None:
    env = parallel_env(predators=2, predator_reward="capture", capture_reward=7.0)
    env.reset(seed=1)
    w = env.world
    prey = w.prey
    # put predator 0 next to the prey, and have the prey stay in its area
    slot = next(s for s in range(6) if w.grid.neighbours[prey, s] >= 0 and not w.grid.obstacle[w.grid.neighbours[prey, s]])
    w.predators[0] = int(w.grid.neighbours[prey, slot])
    for _ in range(50):
        if not env.agents:
            break
        moves = {f"predator_{i}": chase_action(w, i) for i in range(2)}
        step = np.flatnonzero(w.grid.neighbours[w.predators[0]] == w.prey)
        if len(step):
            moves["predator_0"] = int(step[0])
        _, r, term, trunc, infos = env.step({PREY: 4, **moves})
    assert infos[PREY]["reason"] == "captured" and term[PREY] and not trunc[PREY]
    assert r == {PREY: -5.0, "predator_0": 7.0, "predator_1": 7.0}
    assert env.agents == []


def test_a_wheeled_predator_driving_at_the_prey_captures_it() -> None:
    """A predator that turns toward the prey, then drives at it (wheels held for a decision),
    catches a prey that stays in its area; the prey's fear is then the closest band's."""
    env = parallel_env(backend="physics", predator_action="wheels", max_steps=400)
    turn_rate = env.physics_config.predator.top_turn_rate * env.physics_config.decision_dt
    for seed in range(3):
        env.reset(seed=seed)
        while env.agents:
            w = env.world.world
            (x, y, _), (qx, qy, qh) = w.prey.pose(), w.predator.pose()
            turn = float(np.angle(np.exp(1j * (np.arctan2(y - qy, x - qx) - qh))))
            a = np.clip(turn / turn_rate, -1, 1)
            wheels = [-a, a] if abs(turn) > 0.2 else [1.0, 1.0]
            _, r, term, _, infos = env.step({PREY: 4, "predator_0": np.array(wheels, dtype=np.float32)})
        assert infos[PREY]["reason"] == "captured" and term == {PREY: True, "predator_0": True}
        assert infos[PREY]["touch_time"] > 0 and r[PREY] == -5.0 and r["predator_0"] == 5.0


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"predators": 0}, "predators must be an integer in 1..4"),
        ({"predators": 5}, "predators must be an integer in 1..4"),
        ({"predator": "brain"}, "unknown predator 'brain'"),
        ({"predator_action": "wheels"}, "needs the robots"),
        ({"observation": "vector"}, "needs the robots"),
        ({"predator_reward": "capture", "capture": False}, "could never earn it"),
        ({"predator_reward": "capture", "predator": "chase"}, "the scripted chase stops short"),
        ({"capture_reward": float("nan")}, "capture_reward must be a finite number"),
        ({"max_steps": 0}, "max_steps must be an integer"),
        ({"predator": "chase", "predator_action": "area"}, "the scripted chase takes no actions"),
        ({"world": {"max_steps": 50}, "max_steps": 100}, "disagree; give the limit once"),
        ({"backend": "physics", "predators": 2, "physics": NOISY}, "not supported with more than one"),
    ],
)
def test_bad_settings_are_named(kwargs: dict[str, Any], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        parallel_env(**kwargs)


def test_bad_actions_are_named() -> None:
    env = parallel_env(predators=2)
    with pytest.raises(RuntimeError, match="call reset"):
        env.step({PREY: 0})
    env.reset(seed=0)
    with pytest.raises(ValueError, match="no action for 'predator_1'"):
        env.step({PREY: 0, "predator_0": 0})
    with pytest.raises(ValueError, match="'predator_7', which is not an agent"):
        env.step({PREY: 0, "predator_0": 0, "predator_1": 0, "predator_7": 0})
    with pytest.raises(ValueError, match=r"predator_1's action must be an integer in 0\.\.6"):
        env.step({PREY: 0, "predator_0": 0, "predator_1": 7})
    with pytest.raises(ValueError, match=r"prey action must be an integer in 0\.\.8"):
        env.step({PREY: 9, "predator_0": 0, "predator_1": 0})
    while env.agents:
        env.step({a: 6 if a != PREY else 0 for a in env.agents})
    with pytest.raises(RuntimeError, match="the episode has ended"):
        env.step({PREY: 0, "predator_0": 0, "predator_1": 0})
    robots = parallel_env(backend="physics", predator_action="wheels")
    robots.reset(seed=0)
    with pytest.raises(ValueError, match="predator_0's wheels action must be finite"):
        robots.step({PREY: 0, "predator_0": np.array([np.nan, 0.0], dtype=np.float32)})
    with pytest.raises(ValueError, match="predator_0's wheels action must be 2 real numbers"):
        robots.step({PREY: 0, "predator_0": np.zeros(3, dtype=np.float32)})


# -- predators as policies; the prey's and a predator's views -----------------------------------
def test_the_prey_view_plays_a_brain_in_the_project_s_episode_loop() -> None:
    """play_objects plays the prey brain in PreyView: against the env's chase it gives the
    hex world's episodes (same seed: same starts, moves and percepts); against a brain
    predator (area actions) and a random one it runs, capturing now and then."""
    from controllers.agent import BrainConfig
    from controllers.predator import BrainPredator
    from robotsim.multi.policies import RandomPolicy
    from scenarios.engines.multi import PreyView
    from scenarios.engines.objects import play_objects
    from scenarios.engines.play import fresh_brain

    brain = BrainConfig()
    rng, _ = seeding.np_random(7)  # what the env's reset(seed=7) draws from
    ref, _ = play_objects(fresh_brain(brain, 0)[0], HexWorld(WorldConfig(), rng), 30)
    got, _ = play_objects(fresh_brain(brain, 0)[0], PreyView(parallel_env(predator="chase"), seed=7), 30)
    for name in ("steps", "reward_sum", "reason", "system_steps"):
        assert np.array_equal(getattr(got, name), getattr(ref, name)), name
    for policy in ("brain", "random"):
        e = parallel_env(predator_action="area")
        pol = (BrainPredator(fresh_brain(brain, 1)[0]) if policy == "brain"
               else RandomPolicy(e.action_space("predator_0"), 1))  # fmt: skip
        table, _ = play_objects(fresh_brain(brain, 0)[0], PreyView(e, {"predator_0": pol}, seed=3), 80)
        assert table.steps.min() >= 1 and set(table.reason.tolist()) <= {1, 2, 3, 4}
        assert (table.reason == 4).any()  # captures happen against an agent predator


def test_the_predator_view_is_a_checked_gymnasium_env_that_sb3_trains() -> None:
    """PredatorView passes Gymnasium's checker (determinism included: a seeded reset
    restores the frozen prey) and SB3's; a model trained in it loads as a predator policy
    of the matching env and is refused, by name, for another."""
    pytest.importorskip("stable_baselines3")
    import torch
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3 import PPO

    from controllers.agent import BrainConfig
    from robotsim.multi.policies import SB3Policy
    from scenarios.engines.multi import PredatorView
    from scenarios.engines.play import fresh_brain

    torch.set_num_threads(1)
    prey, _ = fresh_brain(BrainConfig(), 0)
    prey.learning = False
    view = PredatorView(parallel_env(), prey)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*not having a spec")
        check_env(view)
    model = PPO("MultiInputPolicy", view, seed=0, n_steps=64, batch_size=32, n_epochs=1, device="cpu")
    model.learn(128)
    path = Path(tempfile.mkdtemp()) / "predator.zip"
    model.save(path)
    e = parallel_env()
    policy = SB3Policy.load(path, e.observation_space("predator_0"), e.action_space("predator_0"))
    obs, infos = e.reset(seed=0)
    assert e.action_space("predator_0").contains(np.int64(policy.act(obs["predator_0"], infos["predator_0"])))
    other = parallel_env(predator_action="area")
    with pytest.raises(ValueError, match=r"action space Discrete\(7\) is not this agent's Discrete\(9\)"):
        SB3Policy.load(path, other.observation_space("predator_0"), other.action_space("predator_0"))
    with pytest.raises(FileNotFoundError, match="no such file"):
        SB3Policy.load(path.with_name("nope.zip"), e.observation_space("predator_0"), e.action_space("predator_0"))
    path.with_name("junk.zip").write_text("not a zip")
    with pytest.raises(ValueError, match="not a Stable-Baselines3 model"):
        SB3Policy.load(path.with_name("junk.zip"), e.observation_space("predator_0"), e.action_space("predator_0"))


def test_a_brain_predator_sees_the_prey_as_the_prey_sees_a_predator() -> None:
    """The brain predator's percept is the prey's table read from its tile, its reward
    the closeness; it learns (its critic's values change) and never hands control to
    the Pavlovian reflex (closeness is never below -3)."""
    from controllers.agent import BrainConfig
    from controllers.predator import BrainPredator, percept_of
    from scenarios.engines.play import fresh_brain

    env = parallel_env(predator_action="area")
    obs, infos = env.reset(seed=2)
    p = percept_of(obs["predator_0"], infos["predator_0"], 0)
    mirrored = env.world.percept_of(0)
    assert (p.state, p.prey_tile, p.predator_tile) == (mirrored.state, mirrored.prey_tile, mirrored.predator_tile)
    assert p.reward == -mirrored.reward >= 0
    agent = fresh_brain(BrainConfig(), 4)[0]
    pred = BrainPredator(agent)
    before = agent.actor_critic.v.copy()
    systems = set()
    for _ in range(20):
        obs, infos = env.reset()
        pred.reset()
        while env.agents:
            a = pred.act(obs["predator_0"], infos["predator_0"])
            systems.add(int(agent.last_system))
            obs, r, term, trunc, infos = env.step({PREY: 4, "predator_0": a})
            pred.observe(obs["predator_0"], r["predator_0"], term["predator_0"], trunc["predator_0"], infos["predator_0"])
    assert not np.array_equal(agent.actor_critic.v, before)
    assert 0 not in systems  # System.PAVLOVIAN
    with pytest.raises(ValueError, match="needs the discrete observation"):
        percept_of(np.zeros(49, np.float32), infos["predator_0"], 0)


def test_robotsim_train_learns_against_played_predators_and_repeats_itself(tmp_path: Path) -> None:
    """``robotsim train --predator brain --predators 2``: a run against two brain predators
    (captures among its episodes' reasons), the same numbers on a rerun, and its
    config.toml runs again to the same table."""
    from scenarios.cli import main
    from scenarios.engines.multi import PredatorConfig
    from scenarios.train import TrainConfig, train

    cfg = TrainConfig(episodes=60, predator=PredatorConfig(policy="brain", count=2))
    a, b = train(cfg).rows(), train(cfg).rows()
    assert a == b and {r["reason"] for r in a} & {"captured"}
    assert main(["train", "--episodes", "60", "--predator", "brain", "--predators", "2",
                 "--out", str(tmp_path / "t")]) == 0  # fmt: skip
    assert main(["train", "--config", str(tmp_path / "t" / "config.toml"), "--out", str(tmp_path / "u")]) == 0
    assert (tmp_path / "t" / "episodes.csv").read_text() == (tmp_path / "u" / "episodes.csv").read_text()
    assert main(["train", "--predator", str(tmp_path / "none.zip"), "--out", str(tmp_path / "v")]) == 2
    assert main(["train", "--predators", "2", "--world", "physics", "--episodes", "5",
                 "--out", str(tmp_path / "w")]) == 0  # fmt: skip


# -- several predators on the robots ---------------------------------------------------------
@pytest.mark.parametrize("action", ["chase", "area", "wheels"])
def test_the_k_robot_world_with_one_predator_is_the_physics_world(action: str) -> None:
    """MultiRobotWorld's own kernel, at k = 1, gives the physics world's episodes bit for
    bit: the scripted chase against PhysicsWorld, area and wheels actions against the
    physics world driven by the same actions (captures off: the reference has none)."""
    from robotsim.multi.robots import MultiPhysicsWorld, MultiRobotWorld
    from robotsim.physics import PhysicsConfig

    cfg, ph = WorldConfig(), PhysicsConfig()
    scripted = (action == "chase",)
    kind = "area" if action == "chase" else action
    ref = MultiPhysicsWorld(cfg, ph, np.random.default_rng(3), 1, scripted, kind, capture=False)
    new = MultiRobotWorld(cfg, ph, np.random.default_rng(3), 1, scripted, kind, capture=False)
    rng = np.random.default_rng(0)
    steps = 0
    for _ in range(40):
        if steps >= 150:
            break
        assert data_equivalence(tuple(ref.reset()), tuple(new.reset()), exact=True)
        while not ref.reason:
            a = int(rng.integers(9))
            move = [] if scripted[0] else [int(rng.integers(9))] if kind == "area" else [rng.uniform(-1, 1, 2)]
            p, q = ref.step(a, move), new.step(a, move)
            assert data_equivalence(tuple(p), tuple(q), exact=True), (p, q)
            steps += 1
        assert ref.world.prey.pose() == new.prey_robot.pose()
    assert steps >= 150


@pytest.mark.parametrize("kwargs", [
    {"predators": 2}, {"predators": 4, "predator_action": "wheels", "observation": "vector"},
    {"predators": 3, "predator": "chase"},
], ids=["2-area", "4-wheels-vector", "3-chase"])
def test_several_predators_on_the_robots_pass_pettingzoo_s_tests(kwargs: dict[str, Any]) -> None:
    kwargs = {"backend": "physics", **kwargs}
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        parallel_api_test(parallel_env(**kwargs), num_cycles=100)
        parallel_seed_test(lambda: parallel_env(**kwargs), num_cycles=100)


def test_several_predators_on_the_robots_refuse_noise_by_name() -> None:
    with pytest.raises(ValueError, match=r"physics\.noise is not supported with more than one predator"):
        parallel_env(backend="physics", predators=2, physics=NOISY).reset(seed=0)


def test_the_world_s_step_limit_is_the_env_s() -> None:
    env = parallel_env(world={"max_steps": 5})
    env.reset(seed=0)
    steps = 0
    while env.agents:
        *_, infos = env.step({a: 6 if a != PREY else 4 for a in env.agents})
        steps += 1
    assert steps <= 5 and (infos[PREY]["reason"] != "timeout" or steps == 5)
    assert env.max_steps == 5 and parallel_env().max_steps == 200


@pytest.mark.parametrize("backend", ["hex", "physics"])
def test_every_predator_is_drawn(backend: str) -> None:
    """render() draws each predator: the frame of the prey and the nearest predator gains a
    shape per other predator, each where that one stands (the pixels they change are the
    union of what each changes alone, apart)."""
    from robotsim.render import render_rgb

    env = parallel_env(backend=backend, predators=3, render_mode="rgb_array")
    env.reset(seed=1)
    env.step({a: 4 if a == PREY else (6 if backend == "hex" else 4) for a in env.agents})
    w = env.world
    base = w.view() if isinstance(w, MultiHexWorld) else w
    fields = w.frame_fields()
    others, tiles = fields["others"], fields.get("other_tiles", ())
    assert len(others) == 2
    alone = render_rgb(base)

    def changed(i: tuple[int, ...]) -> np.ndarray:
        extra = {"others": tuple(others[j] for j in i)}
        if tiles:
            extra["other_tiles"] = tuple(tiles[j] for j in i)
        return np.any(render_rgb(base, **extra) != alone, axis=2)

    one, two, both = changed((0,)), changed((1,)), changed((0, 1))
    assert one.sum() > 20 and two.sum() > 20 and not (one & two).any()
    assert np.array_equal(both, one | two)
    assert np.array_equal(np.any(env.render() != alone, axis=2), both)
