"""The native vector env equals SyncVectorEnv over single envs, step for step; its batch world."""

from __future__ import annotations

import copy
import math
import pickle
import warnings
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import data_equivalence
from gymnasium.vector import AutoresetMode, SyncVectorEnv, VectorEnv

import robotsim
from robotsim import HexWorld, WorldConfig
from robotsim.batch import BatchHexWorld, py_hypot
from robotsim.physics.vector_env import PhysicsVectorEnv
from robotsim.vector_env import HexVectorEnv

N = 8


def sync_env(n: int = N, autoreset_mode: AutoresetMode = AutoresetMode.NEXT_STEP, **kwargs: Any):
    """The reference: SyncVectorEnv over ``n`` envs from ``gymnasium.make``."""
    return SyncVectorEnv(
        [lambda: gym.make(robotsim.ENV_ID, **kwargs) for _ in range(n)],
        autoreset_mode=autoreset_mode,
    )


def native_env(n: int = N, **kwargs: Any) -> VectorEnv:
    return gym.make_vec(
        robotsim.ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", **kwargs
    )


def assert_same(a: Any, b: Any, what: str) -> None:
    # exact=True: same types, dtypes, shapes and bits (infos and their masks included)
    assert data_equivalence(a, b, exact=True), f"{what} differ:\n{a}\n{b}"


# -- construction ----------------------------------------------------------------------------------
def test_make_vec_returns_the_native_env() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # make_vec warns about a missing autoreset_mode
        envs = native_env(4, map="forest")
    assert type(envs) is HexVectorEnv and isinstance(envs, VectorEnv)
    assert envs.num_envs == 4
    assert envs.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP
    assert envs.spec is not None and envs.spec.id == robotsim.ENV_ID
    assert envs.spec.kwargs["map"] == "forest" and envs.max_episode_steps == 200
    ref = sync_env(4, map="forest")
    assert envs.observation_space == ref.observation_space
    assert envs.action_space == ref.action_space
    assert envs.single_observation_space == ref.single_observation_space
    assert envs.single_action_space == ref.single_action_space
    # with a vector entry point registered, make_vec picks it by default
    assert type(gym.make_vec(robotsim.ENV_ID, num_envs=2)) is HexVectorEnv
    assert native_env(2, max_episode_steps=7).max_episode_steps == 7


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"backend": "nope"}, "backend"),
        ({"action": "wheels"}, "action"),
        ({"observation": "pose"}, "observation"),
        ({"physics": object()}, "physics"),
        ({"render_mode": "human"}, "render_mode"),
        ({"max_episode_steps": 0}, "max_episode_steps"),
        ({"autoreset_mode": "Sometimes"}, "autoreset_mode"),
    ],
)
def test_unsupported_arguments_are_refused(kwargs: dict[str, Any], name: str) -> None:
    with pytest.raises(ValueError, match=name):
        native_env(2, **kwargs)


def test_physics_backend_gets_the_native_physics_vector_env() -> None:
    # the entry point hands the physics world to its own native env (tests/test_physics_vector_env.py)
    env = native_env(2, backend="physics", observation="vector", action="wheels")
    assert isinstance(env, PhysicsVectorEnv)
    obs, _ = env.reset(seed=3)
    single = gym.make(robotsim.ENV_ID, backend="physics", observation="vector", action="wheels")
    assert np.array_equal(obs[1], single.reset(seed=4)[0])
    with pytest.raises(ValueError, match="backend"):
        HexVectorEnv(num_envs=2, backend="physics")


def test_num_envs_must_be_positive_and_not_absurd() -> None:
    for n in (0, -3, 10**9):
        with pytest.raises(ValueError, match=r"num_envs must be an integer in 1\.\.1048576"):
            HexVectorEnv(num_envs=n)
    with pytest.raises(ValueError, match=r"num_envs must be an integer in 1\.\.1048576, got 1000000000"):
        gym.make_vec(robotsim.ENV_ID, num_envs=10**9, vectorization_mode="vector_entry_point")


def test_an_unknown_backend_is_named_as_the_single_env_names_it() -> None:
    with pytest.raises(ValueError, match="unknown backend 'foo'; choose one of hex, physics"):
        gym.make_vec(robotsim.ENV_ID, num_envs=2, vectorization_mode="vector_entry_point", backend="foo")


# -- identical to SyncVectorEnv --------------------------------------------------------------------
def run_both(
    native: VectorEnv,
    ref: VectorEnv,
    steps: int,
    seed: int,
    between: Callable[[int, Any], dict[str, Any] | None] | None = None,
) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Step both with the same random actions, asserting identical results; returns
    (rewards, terminated, truncated) per step of the native env."""
    assert_same(native.reset(seed=seed), ref.reset(seed=seed), "reset")
    rng = np.random.default_rng(seed + 1000)
    out = []
    for t in range(steps):
        actions = rng.integers(0, 9, size=native.num_envs)
        a, b = native.step(actions), ref.step(actions)
        assert_same(a, b, f"step {t}")
        assert native.observation_space.contains(a[0])
        out.append((a[1], a[2], a[3]))
        if between is not None:
            options = between(t, a)
            if options is not None:  # SyncVectorEnv pops reset_mask: give each its own dict
                assert_same(
                    native.reset(options=dict(options)), ref.reset(options=dict(options)), "reset"
                )
    return out


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
@pytest.mark.parametrize(("limit", "map_name"), [(None, "paper"), (25, "forest")])
def test_trajectories_equal_sync_vector_env(
    mode: AutoresetMode, limit: int | None, map_name: str
) -> None:
    kwargs: dict[str, Any] = {"map": map_name}
    if limit is not None:  # None: the registration's 200
        kwargs["max_episode_steps"] = limit
    native = native_env(autoreset_mode=mode, **kwargs)
    assert native.metadata["autoreset_mode"] is mode
    steps = 1200
    trace = run_both(native, sync_env(autoreset_mode=mode, **kwargs), steps, seed=7)
    rewards = np.array([r for r, _, _ in trace])
    terminated = np.array([x for _, x, _ in trace])
    truncated = np.array([x for _, _, x in trace])
    # The run covered both episode ends, and truncation at exactly the limit.
    assert terminated.sum() >= 10 and truncated.sum() >= 5
    assert (rewards < 0).any()
    if mode is AutoresetMode.NEXT_STEP:
        # A step after an end is the autoreset: reward 0, neither end.
        after = (terminated | truncated)[:-1]
        assert (rewards[1:][after] == 0.0).all()
        assert not (terminated[1:][after] | truncated[1:][after]).any()
    lengths = episode_lengths(terminated | truncated, mode)
    assert max(lengths) == (limit or 200)


def episode_lengths(done: np.ndarray, mode: AutoresetMode) -> list[int]:
    """Steps per finished episode in each column of ``done`` (steps x envs)."""
    out = []
    for col in done.T:
        n = 0
        skip = False
        for d in col:
            if skip:  # NEXT_STEP: the autoreset step is no step of an episode
                skip = False
                continue
            n += 1
            if d:
                out.append(n)
                n = 0
                skip = mode is AutoresetMode.NEXT_STEP
    return out


def test_disabled_autoreset_with_reset_mask_equals_sync() -> None:
    mode = AutoresetMode.DISABLED
    native = native_env(autoreset_mode=mode, max_episode_steps=30)
    ref = sync_env(autoreset_mode=mode, max_episode_steps=30)

    def reset_ended(_: int, result: Any) -> dict[str, Any] | None:
        done = result[2] | result[3]
        return {"reset_mask": done} if done.any() else None

    run_both(native, ref, 1000, seed=3, between=reset_ended)
    # stepping an ended sub-env without resetting it is an error
    native.reset(seed=0)
    with pytest.raises(RuntimeError, match="reset_mask"):
        for _ in range(31):
            native.step(np.zeros(N, dtype=np.int64))


def test_partial_reset_and_seed_lists_equal_sync() -> None:
    native, ref = native_env(), sync_env()
    run_both(native, ref, 50, seed=11)
    mask = np.zeros(N, dtype=np.bool_)
    mask[[1, 4, 5]] = True
    seeds: list[int | None] = [None] * N
    seeds[4] = 99
    assert_same(
        native.reset(seed=seeds, options={"reset_mask": mask.copy()}),
        ref.reset(seed=seeds, options={"reset_mask": mask.copy()}),
        "partial reset",
    )
    rng = np.random.default_rng(0)
    for t in range(300):
        actions = rng.integers(0, 9, size=N)
        assert_same(native.step(actions), ref.step(actions), f"step {t}")
    assert native.np_random_seed[4] == ref.np_random_seed[4]
    assert_same(
        native.reset(seed=[5 * i for i in range(N)]), ref.reset(seed=[5 * i for i in range(N)]), ""
    )


def test_start_option_equals_sync() -> None:
    native, ref = native_env(), sync_env()
    grid = WorldConfig().grid
    start = (grid.pose_to_tile(5, 5), grid.pose_to_tile(4, 5))
    assert_same(
        native.reset(seed=0, options={"start": start}),
        ref.reset(seed=0, options={"start": start}),
        "reset at start",
    )
    obs, _ = native.reset(seed=0, options={"start": np.array([start] * N)})
    assert (obs["state"] == obs["state"][0]).all()
    with pytest.raises(ValueError, match="not a free tile"):
        native.reset(options={"start": (int(np.flatnonzero(grid.obstacle)[0]), 0)})
    with pytest.raises(ValueError, match="share a tile"):
        native.reset(options={"start": (start[0], start[0])})
    with pytest.raises(ValueError, match="unknown reset option"):
        native.reset(options={"begin": start})


def test_bad_reset_masks_are_refused_as_sync_refuses_them() -> None:
    native = native_env(4)
    native.reset(seed=0)
    with pytest.raises(TypeError, match="numpy array"):
        native.reset(options={"reset_mask": [True] * 4})
    with pytest.raises(ValueError, match="shape"):
        native.reset(options={"reset_mask": np.ones(3, dtype=np.bool_)})
    with pytest.raises(TypeError, match="dtype"):
        native.reset(options={"reset_mask": np.ones(4, dtype=np.int64)})
    with pytest.raises(ValueError, match="at least one True"):
        native.reset(options={"reset_mask": np.zeros(4, dtype=np.bool_)})
    with pytest.raises(ValueError, match="length must match"):
        native.reset(seed=[1, 2])


def test_gymnasium_vector_wrappers_see_the_same_episodes() -> None:
    from gymnasium.wrappers.vector import DictInfoToList, RecordEpisodeStatistics

    native = DictInfoToList(RecordEpisodeStatistics(native_env(max_episode_steps=40)))
    ref = DictInfoToList(RecordEpisodeStatistics(sync_env(max_episode_steps=40)))
    native.reset(seed=1)
    ref.reset(seed=1)
    rng = np.random.default_rng(1)
    episodes = 0
    for _ in range(400):
        actions = rng.integers(0, 9, size=N)
        a, b = native.step(actions), ref.step(actions)
        assert_same(a[:4], b[:4], "wrapped step")
        # the same infos, episode returns and lengths; "t" is wall-clock time, never equal
        for info_a, info_b in zip(a[4], b[4], strict=True):
            for info in (info_a, info_b):
                info.get("episode", {}).pop("t", None)
                info.get("_episode", {}).pop("t", None)
            assert_same(info_a, info_b, "wrapped info")
        episodes += sum("episode" in info for info in a[4])
    assert episodes >= 20


# -- errors, seeding, pickling, rendering ---------------------------------------------------------
def test_bad_actions_raise_and_change_nothing() -> None:
    envs = native_env(4)
    with pytest.raises(gym.error.ResetNeeded):
        envs.step(np.zeros(4, dtype=np.int64))
    envs.reset(seed=0)
    before = copy.deepcopy(envs.unwrapped.world)
    for bad, match in (
        (np.array([0, 1, 9, 2]), r"0\.\.8, got 9 at index 2"),
        (np.array([0, -1, 2, 2]), r"0\.\.8, got -1 at index 1"),
        (np.array([0, 1, 2]), r"shape \(4,\).*got int64 \(3,\)"),
        (np.zeros((4, 1), dtype=np.int64), r"got int64 \(4, 1\)"),
        (np.array([0.0, 1.0, 2.0, 3.0]), r"integer array.*got float64 \(4,\)"),
        (np.array([True, False, True, False]), r"integer array.*got bool \(4,\)"),
        ("1234", r"integer array.*got <U4 \(\)"),
    ):
        with pytest.raises(ValueError, match=match):
            envs.step(bad)
    world = envs.unwrapped.world
    for name in ("prey", "predator", "steps", "reason"):
        assert (getattr(world, name) == getattr(before, name)).all()
    envs.step([0, 1, 2, 8])  # a list of ints is fine, as are other integer dtypes
    envs.step(np.array([3, 4, 5, 6], dtype=np.uint8))


def test_seeding_per_sub_env() -> None:
    a, b = native_env(), native_env()
    obs_a, _ = a.reset(seed=42)
    obs_b, _ = b.reset(seed=42)
    assert_same(obs_a, obs_b, "same seed")
    assert a.unwrapped.np_random_seed == tuple(42 + i for i in range(N))
    ref = sync_env()
    ref.reset(seed=42)
    assert a.unwrapped.np_random_seed == ref.np_random_seed
    obs_c, _ = b.reset(seed=43)  # sub-env i now starts as sub-env i + 1 did
    assert (obs_c["state"][:-1] == obs_a["state"][1:]).all()
    unseeded = native_env()
    unseeded.reset()
    assert len(set(unseeded.unwrapped.np_random_seed)) == N  # fresh entropy for each
    assert all(isinstance(g, np.random.Generator) for g in unseeded.unwrapped.np_random)


def test_pickles_small_and_continues_identically() -> None:
    envs = native_env(max_episode_steps=30)
    envs.reset(seed=5)
    rng = np.random.default_rng(5)
    for _ in range(37):  # mid-episode for some, just autoreset for others
        envs.step(rng.integers(0, 9, size=N))
    blob = pickle.dumps(envs)
    assert len(blob) < 50_000  # the kernel tables (tens of MB) are rebuilt, not pickled
    twin = pickle.loads(blob)
    clone = copy.deepcopy(envs)
    for t in range(200):
        actions = rng.integers(0, 9, size=N)
        ref = envs.step(actions)
        assert_same(twin.step(actions), ref, f"unpickled, step {t}")
        assert_same(clone.step(actions), ref, f"deep copy, step {t}")
    envs.close()
    assert envs.closed
    envs.close()  # closing twice is harmless


def test_render_matches_sync() -> None:
    native = native_env(2, render_mode="rgb_array", map="forest")
    ref = sync_env(2, render_mode="rgb_array", map="forest")
    assert native.render_mode == "rgb_array"
    native.reset(seed=2)
    ref.reset(seed=2)
    for _ in range(3):
        frames, expected = native.render(), ref.render()
        assert len(frames) == 2
        assert all((f == e).all() for f, e in zip(frames, expected, strict=True))
        actions = np.array([1, 7])
        native.step(actions)
        ref.step(actions)
    assert native_env(2).render() is None


# -- the batch world underneath --------------------------------------------------------------------
def test_py_hypot_is_math_hypot_on_every_tile_pair() -> None:
    c = WorldConfig().grid.centres
    dx = (c[:, None, 0] - c[None, :, 0]).ravel()
    dy = (c[:, None, 1] - c[None, :, 1]).ravel()
    expected = np.array(list(map(math.hypot, dx.tolist(), dy.tolist())))
    got = _hypot_all(dx, dy)
    assert (got == expected).all()  # bit for bit, not approximately
    rng = np.random.default_rng(0)
    x, y = rng.normal(0, 100, 100_000), rng.normal(0, 1e-3, 100_000)
    assert (_hypot_all(x, y) == np.array(list(map(math.hypot, x.tolist(), y.tolist())))).all()
    assert py_hypot(0.0, 0.0) == 0.0


def _hypot_all(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    import numba

    @numba.njit
    def run(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        out = np.empty(len(x))
        for i in range(len(x)):
            out[i] = py_hypot(x[i], y[i])
        return out

    return run(x, y)


def test_batch_observe_and_advance_equal_hexworld() -> None:
    cfg = WorldConfig(map="forest", max_steps=0)
    n = 64
    seeds = np.random.SeedSequence(0).spawn(n)
    worlds = [HexWorld(cfg, np.random.default_rng(s)) for s in seeds]
    draws = [HexWorld(cfg, np.random.default_rng(s)) for s in seeds]  # same generators' twins
    batch = BatchHexWorld(cfg, np.array([d.draw_starts(1)[0] for d in draws]))
    percepts = [w.reset() for w in worlds]  # reset draws as draw_starts did
    rng = np.random.default_rng(1)
    o = batch.observe()
    for _ in range(300):
        for i, p in enumerate(percepts):
            assert o.state[i] == p.state and o.distance[i] == p.distance
            assert o.fear[i] == p.reward
            assert (o.neighbourhood[i] == p.neighbourhood).all()
        ended = [i for i, w in enumerate(worlds) if w.reason]
        starts = np.array([batch.draw_start(draws[i].rng) for i in ended], dtype=np.int64)
        actions = rng.integers(0, 9, size=n)
        rewards, o = batch.advance(actions, np.array(ended, dtype=np.int64), starts)
        for i, w in enumerate(worlds):
            if i in ended:
                percepts[i] = w.reset()  # the twin generator drew the same start
                assert rewards[i] == 0.0
            else:
                percepts[i] = w.step(int(actions[i]))
                assert rewards[i] == percepts[i].reward
            assert (batch.prey[i], batch.predator[i]) == (
                percepts[i].prey_tile,
                percepts[i].predator_tile,
            )
            assert batch.reason[i] == int(percepts[i].reason)
    assert batch.steps.max() > 20


def test_batch_step_with_active_mask_and_restart() -> None:
    cfg = WorldConfig()
    starts = HexWorld(cfg, np.random.default_rng(0)).draw_starts(6)
    a, b = BatchHexWorld(cfg, starts), BatchHexWorld(cfg, starts)
    active = np.array([True, False, True, False, True, True])
    actions = np.array([1, 2, 3, 4, 5, 6])
    a.step(actions, active)
    b.step(actions)
    assert (a.prey[active] == b.prey[active]).all()
    assert (a.prey[~active] == starts[~active, 0]).all() and (a.reward[~active] == 0).all()
    a.restart(np.array([0]), starts[:1])
    assert a.prey[0] == starts[0, 0] and a.steps[0] == 0 and a.reason[0] == 0
    with pytest.raises(ValueError, match="free tiles"):
        a.restart(np.array([0]), np.array([[starts[0, 0], starts[0, 0]]]))
    with pytest.raises(ValueError, match="active"):
        a.step(actions, np.ones(3, dtype=np.bool_))
    assert len(pickle.dumps(a)) < 10_000
    c = pickle.loads(pickle.dumps(a))
    assert (c.step(actions) == a.step(actions)).all()
