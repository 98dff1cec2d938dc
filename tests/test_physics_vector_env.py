"""The native physics vector env equals SyncVectorEnv over single envs, step for step,
noise and faults on; the compiled step and range sensor equal the Python code they replace."""

from __future__ import annotations

import math
import pickle
from typing import Any

import gymnasium as gym
import numba
import numpy as np
import pytest
from gymnasium.utils.env_checker import data_equivalence
from gymnasium.vector import AutoresetMode, SyncVectorEnv, VectorEnv

import robotsim
from robotsim import WorldConfig
from robotsim.config import from_mapping
from robotsim.physics import PhysicsConfig, PhysicsWorld
from robotsim.physics import step as S
from robotsim.physics.sensors import range_readings
from robotsim.physics.vector_env import MAX_ENVS, PhysicsVectorEnv

N = 4
#: Every disturbance the vector observation and the step draw for: pose, wheel and range
#: noise, latency, a randomised plant, scheduled faults (pose, range, wheel).
DISTURBED = {
    "noise": {"pose_position": 0.05, "pose_heading": 0.05, "wheel_speed": 0.1,
              "slip_longitudinal": 0.1, "slip_lateral": 0.05, "predator_speed": 0.2,
              "range_sensor": 0.02, "latency_s": 1 / 15},
    "randomise": {"mass": [0.8, 1.2], "wheel_radius": [0.95, 1.05]},
    "faults": [{"kind": "range_dropout", "onset": 0.0, "magnitude": 0.3},
               {"kind": "pose_freeze", "onset": [0.5, 2.0], "duration": 1.0},
               {"kind": "wheel_stuck", "onset": [1.0, 4.0], "duration": 2.0}],
}  # fmt: skip
CASES = {
    "wheels-vector": dict(action="wheels", observation="vector", hold_time=0.2, max_episode_steps=40),
    "area-discrete": dict(action="area", observation="discrete", max_episode_steps=12),
    "wheels-pose-disturbed": dict(action="wheels", observation="pose", hold_time=0.1,
                                  max_episode_steps=40, physics=DISTURBED),
    "wheels-vector-disturbed": dict(action="wheels", observation="vector", hold_time=0.2,
                                    max_episode_steps=30, physics=DISTURBED),
    "area-vector-disturbed": dict(action="area", observation="vector", max_episode_steps=12,
                                  physics=DISTURBED),
}  # fmt: skip


def sync_env(n: int = N, mode: AutoresetMode = AutoresetMode.NEXT_STEP, **kwargs: Any) -> VectorEnv:
    """The reference: SyncVectorEnv over ``n`` envs from ``gymnasium.make``."""
    return SyncVectorEnv(
        [lambda: gym.make(robotsim.ENV_ID, backend="physics", **kwargs) for _ in range(n)],
        autoreset_mode=mode,
    )


def native_env(n: int = N, mode: AutoresetMode = AutoresetMode.NEXT_STEP, **kwargs: Any) -> VectorEnv:
    return gym.make_vec(
        robotsim.ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", backend="physics",
        autoreset_mode=mode, **kwargs,
    )  # fmt: skip


def actions_for(env: VectorEnv, rng: np.random.Generator) -> np.ndarray:
    if isinstance(env.single_action_space, gym.spaces.Discrete):
        return rng.integers(0, 9, size=env.num_envs)
    return rng.uniform(-1.2, 1.2, size=(env.num_envs, 2)).astype(np.float32)


def assert_same(a: Any, b: Any, what: str) -> None:
    # exact=True: same types, dtypes, shapes and bits (infos and their masks included)
    assert data_equivalence(a, b, exact=True), f"{what} differ:\n{a}\n{b}"


def run_both(native: VectorEnv, ref: VectorEnv, steps: int, seed: int) -> int:
    """Step both with the same random actions, asserting identical results; returns the
    number of episode ends seen."""
    assert_same(native.reset(seed=seed), ref.reset(seed=seed), "reset")
    rng = np.random.default_rng(seed + 1000)
    ends = 0
    for t in range(steps):
        a = actions_for(native, rng)
        x, y = native.step(a), ref.step(a)
        assert_same(x, y, f"step {t}")
        assert native.observation_space.contains(x[0])
        ends += int((x[2] | x[3]).sum())
    return ends


# -- construction ----------------------------------------------------------------------------------
def test_make_vec_returns_the_native_physics_env() -> None:
    env = native_env(action="wheels", observation="vector", hold_time=0.2)
    assert isinstance(env.unwrapped, PhysicsVectorEnv)
    assert env.action_space.shape == (N, 2)
    assert env.observation_space.shape == (N, len(env.unwrapped.single_observation_space.low))


@pytest.mark.parametrize(
    ("kwargs", "words"),
    [
        ({"num_envs": 0}, "num_envs must be an integer in 1..65536"),
        ({"num_envs": MAX_ENVS + 1}, "num_envs must be an integer in 1..65536"),
        ({"num_envs": 2.0}, "num_envs"),
        ({"num_envs": True}, "num_envs"),
        ({"num_envs": 2, "action": "legs"}, "unknown action mode 'legs'"),
        ({"num_envs": 2, "observation": "lidar"}, "unknown observation mode 'lidar'"),
        ({"num_envs": 2, "hold_time": 0.2}, "hold_time applies to action='wheels' only"),
        ({"num_envs": 2, "physics": {"sim_dt": "fast"}}, "sim_dt"),
        ({"num_envs": 2, "render_mode": "human"}, "unknown render_mode 'human'"),
        ({"num_envs": 2, "autoreset_mode": "later"}, "unknown autoreset_mode 'later'"),
        ({"num_envs": 2, "max_episode_steps": 0}, "max_episode_steps must be a positive integer"),
        ({"num_envs": 2, "threads": 0}, "threads must be an integer in 1.."),
        ({"num_envs": 2, "threads": 1.5}, "threads must be an integer in 1.."),
    ],
)
def test_bad_arguments_are_refused_by_name(kwargs: dict[str, Any], words: str) -> None:
    with pytest.raises((ValueError, robotsim.ConfigError), match=words.replace("(", r"\(")):
        PhysicsVectorEnv(**kwargs)


# -- the same as SyncVectorEnv ------------------------------------------------------------------------
@pytest.mark.parametrize("case", sorted(CASES))
@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_trajectories_equal_sync_vector_env(case: str, mode: AutoresetMode) -> None:
    kwargs = CASES[case]
    ends = run_both(native_env(mode=mode, **kwargs), sync_env(mode=mode, **kwargs), 300, seed=3)
    assert ends >= 8  # the run crossed episode ends (autoresets) in several sub-envs


def test_disabled_autoreset_partial_resets_seed_lists_and_starts_equal_sync() -> None:
    kwargs = dict(CASES["wheels-vector-disturbed"])
    native = native_env(mode=AutoresetMode.DISABLED, **kwargs)
    ref = sync_env(mode=AutoresetMode.DISABLED, **kwargs)
    assert_same(native.reset(seed=0), ref.reset(seed=0), "reset")
    seeds = [5, None, 11, 2]  # None: sub-env 1 keeps its generator
    assert_same(native.reset(seed=seeds), ref.reset(seed=seeds), "reset with a seed list")
    rng = np.random.default_rng(0)
    resets = 0
    for t in range(150):
        a = actions_for(native, rng)
        x, y = native.step(a), ref.step(a)
        assert_same(x, y, f"step {t}")
        done = x[2] | x[3]
        if done.any():
            resets += 1
            opts = {"reset_mask": done.copy()}
            assert_same(native.reset(options=dict(opts)), ref.reset(options=dict(opts)), "partial reset")
    assert resets >= 2
    start = native.unwrapped.worlds[0]
    pair = (int(start._start_prey[0]), int(np.flatnonzero(start._start_ok[start._start_prey[0]])[0]))
    assert_same(native.reset(options={"start": pair}), ref.reset(options={"start": pair}), "start")


def test_stepping_an_ended_sub_env_without_autoreset_raises() -> None:
    env = native_env(n=2, mode=AutoresetMode.DISABLED, **CASES["area-discrete"])
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    with pytest.raises(RuntimeError, match="autoreset is disabled"):
        for _ in range(100):
            env.step(actions_for(env, rng))


def test_numbers_do_not_depend_on_the_threads() -> None:
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("one numba thread only")
    kwargs = CASES["wheels-vector-disturbed"]
    out = []
    for threads in (1, 2):
        env = native_env(n=8, mode=AutoresetMode.SAME_STEP, threads=threads, **kwargs)
        trace = [env.reset(seed=1)]
        rng = np.random.default_rng(2)
        trace += [env.step(actions_for(env, rng)) for _ in range(60)]
        out.append(trace)
    assert_same(out[0], out[1], "1 and 2 threads")
    assert numba.get_num_threads() == numba.config.NUMBA_NUM_THREADS  # left as it was


def test_render_before_reset_and_use_after_close_are_refused() -> None:
    env = native_env(n=2, render_mode="rgb_array", **CASES["area-discrete"])
    with pytest.raises(gym.error.ResetNeeded, match="before reset"):
        env.render()
    env.reset(seed=0)
    env.close()
    with pytest.raises(RuntimeError, match="closed"):
        env.step(np.zeros(2, np.int64))


def test_gymnasium_vector_wrappers_work_on_it() -> None:
    env = gym.wrappers.vector.RecordEpisodeStatistics(native_env(**CASES["area-discrete"]))
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    seen = False
    for _ in range(60):
        *_, infos = env.step(actions_for(env, rng))
        seen = seen or "episode" in infos
    assert seen


def test_render_gives_one_frame_per_sub_env() -> None:
    env = native_env(n=2, render_mode="rgb_array", **CASES["wheels-vector"])
    env.reset(seed=0)
    env.step(np.zeros((2, 2), np.float32))
    frames = env.render()
    one = gym.make(robotsim.ENV_ID, backend="physics", render_mode="rgb_array", action="wheels",
                   observation="vector", hold_time=0.2)  # fmt: skip
    one.reset(seed=0)
    one.step(np.zeros(2, np.float32))
    assert len(frames) == 2 and np.array_equal(frames[0], one.render())


def test_pickles_and_continues_identically() -> None:
    # taken at the episodes' start (Chipmunk's warm-start impulses are not in pymunk's
    # pickle, so a copy taken mid-episode may drift, as a PhysicsWorld's does)
    env = native_env(mode=AutoresetMode.SAME_STEP, **CASES["wheels-vector-disturbed"]).unwrapped
    env.reset(seed=4)
    copy = pickle.loads(pickle.dumps(env))
    rng = np.random.default_rng(0)
    for t in range(60):
        a = actions_for(env, rng)
        assert_same(env.step(a), copy.step(a), f"step {t} after pickling")


# -- bad input -------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("action", "words"),
    [
        (np.zeros((N, 3), np.float32), r"shape \(4, 2\)"),
        (np.zeros(N, np.float32), r"shape \(4, 2\)"),
        (np.full((N, 2), "a"), r"real array of shape \(4, 2\)"),
        (np.array([[0.0, 0.0]] * 3 + [[np.nan, 0.0]], np.float32), "finite.*sub-env 3"),
        (np.array([[0.0, np.inf]] * N), "finite.*sub-env 0"),
    ],
)
def test_bad_wheel_actions_raise_and_change_nothing(action: np.ndarray, words: str) -> None:
    env = native_env(**CASES["wheels-vector"])
    env.reset(seed=0)
    before = pickle.dumps([w.prey.pose() for w in env.unwrapped.worlds])
    with pytest.raises(ValueError, match=words):
        env.step(action)
    assert pickle.dumps([w.prey.pose() for w in env.unwrapped.worlds]) == before


@pytest.mark.parametrize(
    ("action", "words"),
    [
        (np.zeros(N + 1, np.int64), r"shape \(4,\)"),
        (np.zeros(N, np.float64), r"integer array of shape \(4,\)"),
        (np.array([0, 1, 9, 2]), "in 0..8, got 9 for sub-env 2"),
        (np.array([0, -1, 0, 0]), "in 0..8, got -1 for sub-env 1"),
    ],
)
def test_bad_area_actions_raise(action: np.ndarray, words: str) -> None:
    env = native_env(**CASES["area-discrete"])
    env.reset(seed=0)
    with pytest.raises(ValueError, match=words):
        env.step(action)


def test_bad_seeds_and_step_before_reset_are_refused() -> None:
    env = native_env(**CASES["area-discrete"])
    with pytest.raises(gym.error.ResetNeeded, match="never reset"):
        env.step(np.zeros(N, np.int64))
    with pytest.raises(ValueError, match="length must match num_envs=4 but got length=3"):
        env.reset(seed=[1, 2, 3])
    with pytest.raises(ValueError, match="seed must be an integer, None or a list of 4"):
        env.reset(seed=2.5)
    with pytest.raises(TypeError, match="reset_mask"):
        env.reset(options={"reset_mask": [True] * N})


# -- the compiled step and sensor equal the Python code they replace ------------------------------------
def test_compiled_range_scan_equals_pymunk_queries() -> None:
    """The beams through Chipmunk from numba read what pymunk's segment queries read."""
    for name in ("paper", "forest", "large"):
        world = PhysicsWorld(WorldConfig(map=name), PhysicsConfig(), np.random.default_rng(0))
        world.reset()
        m, r = world.compiled_tables
        cfg = world.physics.sensor
        rng = np.random.default_rng(1)
        out = np.empty(cfg.beams)
        worst = 0.0
        for _ in range(300):
            x, y = rng.uniform(-0.5, world.side + 0.5, 2)
            h = rng.uniform(-10, 10)
            ref = range_readings(world.geometry.space, x, y, h, cfg)
            S.scan(S.FUNCTIONS[6], m.solids, m.boxes, x, y, h, m.beams, r.reach, out)
            worst = max(worst, float(np.abs(out - ref).max()))
        assert worst <= 1e-9, f"{name}: {worst}"


@pytest.mark.parametrize("physics", [None, DISTURBED], ids=["plain", "disturbed"])
def test_compiled_world_step_equals_the_python_step(physics: Any) -> None:
    """``PhysicsWorld.step``/``step_wheels`` in one compiled call == the Python step around
    the compiled control periods (``compiled_step = False``), draws and all."""
    ph = PhysicsConfig() if physics is None else from_mapping(PhysicsConfig, physics)

    def play(compiled: bool) -> list[str]:
        w = PhysicsWorld(WorldConfig(), ph, np.random.default_rng(5))
        w.compiled_step = compiled
        rng = np.random.default_rng(9)
        out = [repr(w.reset())]
        for k in range(250):
            if k % 3:
                p = w.step_wheels(*rng.uniform(-6, 6, 2), int(rng.integers(1, 70)))
            else:
                p = w.step(int(rng.integers(0, 9)))
            out.append(repr((p, w.prey.pose(), w.predator.pose(), w.target, w.state.acc,
                             w.noise_rng.random(), w.fault_rng.random())))  # fmt: skip
            if p.reason:
                out.append(repr(w.reset()))
        return out

    assert play(True) == play(False)


@pytest.mark.parametrize("observation", ["pose", "vector"])
def test_compiled_env_observation_equals_the_python_one(observation: str) -> None:
    def play(compiled: bool) -> list[str]:
        PhysicsWorld.compiled_step = compiled
        try:
            env = gym.make(robotsim.ENV_ID, backend="physics", action="wheels",
                           observation=observation, hold_time=0.2, max_episode_steps=50,
                           physics=DISTURBED)  # fmt: skip
            out = [repr(env.reset(seed=3))]
            rng = np.random.default_rng(1)
            for _ in range(150):
                step = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
                out.append(repr(step))
                if step[2] or step[3]:
                    out.append(repr(env.reset()))
            return out
        finally:
            PhysicsWorld.compiled_step = True

    assert play(True) == play(False)


def test_world_state_lives_in_the_kernel_arrays() -> None:
    """A world's counters and percept are read from its state arrays, so a batch row's
    world reads what the batch wrote."""
    env = native_env(n=2, **CASES["area-discrete"]).unwrapped
    env.reset(seed=0)
    env.step(np.array([3, 5]))
    for i, w in enumerate(env.worlds):
        assert w.steps == 1 and w.percept is not None
        assert w.percept.prey_tile == env._batch.arrays["meta"][i, 4]
        assert math.isfinite(w.percept.distance)


def test_sb3_adapter_gives_what_dummy_vec_env_gives() -> None:
    """SB3's view of the native env: the observations, rewards, dones, infos (Python
    numbers, ``TimeLimit.truncated``, ``terminal_observation``) and reset infos of
    ``DummyVecEnv`` over the single envs."""
    pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.vec_env import DummyVecEnv

    from robotsim.sb3 import SB3VecEnv

    kwargs = dict(CASES["wheels-vector-disturbed"])
    ours = SB3VecEnv(native_env(mode=AutoresetMode.SAME_STEP, **kwargs))
    ref = DummyVecEnv([lambda: gym.make(robotsim.ENV_ID, backend="physics", **kwargs)] * N)
    for v in (ours, ref):
        v.seed(7)
    assert_same(ours.reset(), ref.reset(), "reset")
    assert ours.get_attr("action_space", [0]) == ref.get_attr("action_space", [0])
    rng = np.random.default_rng(0)
    ends = 0
    for t in range(120):
        a = rng.uniform(-1, 1, (N, 2)).astype(np.float32)
        ours.step_async(a)
        ref.step_async(a)
        x, y = ours.step_wait(), ref.step_wait()
        assert_same(x[:3], y[:3], f"step {t}")
        for p, q in zip(x[3], y[3], strict=True):  # Python numbers, as a single env's
            assert data_equivalence(p, q, exact=True), f"step {t} infos differ:\n{p}\n{q}"
        assert data_equivalence(ours.reset_infos, ref.reset_infos, exact=True), f"step {t}"
        ends += int(x[2].sum())
    assert ends >= 4
    with pytest.raises(ValueError, match="all sub-envs"):
        ours.env_method("reset", indices=[0])
