"""Physics-world throughput in simulated seconds per wall-clock second, in one run.

The worlds step time differently (ours: 1/120 s physics steps, 1/30 s control
periods, 1.5 s decisions by default; MPE: 0.1 s steps), so every figure is given as a
real-time factor: simulated seconds per wall-clock second.

* raw pymunk: the same space (map, walls, both robots with their pivot and gear
  control constraints), the control bodies' velocities set through pymunk's API
  once per control period, ``space.step`` for the substeps, nothing else;
* the bare PhysicsWorld: random area actions with resets (waypoints, both robots'
  control, discretisation, percepts, termination), with its compiled kernel and,
  as a baseline, the same world through pymunk's Python API;
* a three-system prey learning on the robots, through the world and agent objects
  and through the fused physics engine (the same episodes);
* the Gymnasium env with ``backend="physics"`` (area actions, discrete observation);
* the RL env (issue 25): wheel actions and the vector observation, one env (today's
  compiled step and, as a baseline, the step in Python as before), ``SyncVectorEnv``
  over 16 of them, and the native physics vector env at N = 1, 4, 16, 64 on all
  numba threads and on one (``--rl-only`` runs this part alone);
* PettingZoo MPE2's ``simple_tag`` with one prey, one predator and two obstacles
  (the ``bench`` extra; without it the figure is the one quoted here).

Run: ``python -m benchmarks.physics``.
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np

import robotsim
from benchmarks import mpe
from robotsim import WorldConfig
from robotsim.physics import CT_PREDATOR, CT_PREY, PhysicsConfig, PhysicsWorld, Robot, build_space

MPE_QUOTED_STEPS = 5000.0  # steps/s of simple_tag 1v1 measured here on 2026-12-13
MPE_DT = 0.1  # simulated seconds per MPE step
RECORDED_DECISIONS = 3214.0  # PhysicsWorld decisions/s at 5a06333 (benchmarks/RESULTS.md) ...
RECORDED_DECISION_DT = 0.5  # ... of 0.5 s each: 1,607 simulated s per wall s
RECORDED_SIM = RECORDED_DECISIONS * RECORDED_DECISION_DT  # decisions are 1.5 s now: compare time


def best(fn: Callable[[], float], repeats: int) -> float:
    return max(fn() for _ in range(repeats))


def raw_rate(decisions: int) -> float:
    """Raw pymunk: simulated seconds per wall second."""
    cfg, ph = WorldConfig(), PhysicsConfig()
    space = build_space(cfg.arena, ph.iterations, ph.collision_slop)
    a = Robot(space, ph.prey, 3.0, 5.0, 0.0, CT_PREY)
    b = Robot(space, ph.predator, 6.0, 5.0, 3.14, CT_PREDATOR)
    n_sub, dt = ph.substeps, ph.sim_dt
    ticks = decisions * ph.ticks
    t0 = time.perf_counter()
    for k in range(ticks):
        a.drive(0.8, 1.0 if k % 60 < 30 else -1.0)
        b.drive(0.4, 0.5)
        for _ in range(n_sub):
            space.step(dt)
    return ticks * ph.ctrl_dt / (time.perf_counter() - t0)


def stepping_floor(decisions: int, moving: bool = True) -> float:
    """Chipmunk stepping alone, called from numba as the world's kernel calls it (the
    velocities set once per control period, no control); ``moving``: both robots driving
    and turning back and forth, else both at rest (the cheapest a step of this space
    gets: a floor of any world on it)."""
    import numba

    from robotsim.physics import chipmunk as C

    cfg, ph = WorldConfig(), PhysicsConfig()
    space = build_space(cfg.arena, ph.iterations, ph.collision_slop)
    a = Robot(space, ph.prey, 3.0, 5.0, 0.0, CT_PREY)
    b = Robot(space, ph.predator, 6.0, 5.0, 3.14, CT_PREDATOR)
    speed = 1.0 if moving else 0.0
    a.drive(0.8 * speed, 1.0 * speed)
    b.drive(0.4 * speed, 0.5 * speed)
    h = np.array([C.handle(o) for o in (space, a.control, b.control)], dtype=np.uintp)

    @numba.njit
    def run(h: np.ndarray, ticks: int, n_sub: int, dt: float, f_step: int, f_omega: int,
            speed: float) -> None:  # fmt: skip
        for k in range(ticks):
            C.call_set_double(f_omega, h[1], speed if k % 60 < 30 else -speed)
            C.call_set_double(f_omega, h[2], 0.5 * speed)
            for _ in range(n_sub):
                C.call_set_double(f_step, h[0], dt)

    run(h, 1, ph.substeps, ph.sim_dt, C.SPACE_STEP, C.BODY_SET_ANGULAR_VELOCITY, speed)
    ticks = decisions * ph.ticks
    t0 = time.perf_counter()
    run(h, ticks, ph.substeps, ph.sim_dt, C.SPACE_STEP, C.BODY_SET_ANGULAR_VELOCITY, speed)
    return ticks * ph.ctrl_dt / (time.perf_counter() - t0)


def ph_dt() -> float:
    """The physics step (s) at the defaults."""
    return PhysicsConfig().sim_dt


def world_rate(decisions: int, python_loop: bool = False) -> tuple[float, float]:
    """The bare PhysicsWorld: (simulated s per wall s, decisions per s)."""
    ph = PhysicsConfig()
    world = PhysicsWorld(WorldConfig(), ph, np.random.default_rng(0))
    world.python_loop = python_loop
    actions = np.random.default_rng(1).integers(0, 9, size=decisions).tolist()
    world.reset()
    t0 = time.perf_counter()
    for a in actions:
        if world.step(a).reason:
            world.reset()
    dt = time.perf_counter() - t0
    return decisions * ph.decision_dt / dt, decisions / dt


def learning_rate(episodes: int, fused: bool) -> tuple[float, float]:
    """A three-system prey learning on the robots: (simulated s per wall s, decisions per s),
    through the objects (``world.step`` + ``agent.act``/``observe``) or the fused engine."""
    from controllers.agent import Agent, BrainConfig, agent_rngs
    from scenarios.engines.objects import play_objects
    from scenarios.engines.physics import run_physics

    ph = PhysicsConfig()
    world_ss, agent_ss = np.random.SeedSequence(7).spawn(2)
    agent = Agent(BrainConfig(), agent_rngs(agent_ss), record=False)
    world = PhysicsWorld(WorldConfig(), ph, np.random.default_rng(world_ss))
    t0 = time.perf_counter()
    ep, _ = (run_physics(agent, world, episodes, True) if fused
             else play_objects(agent, world, episodes, log_steps=True))  # fmt: skip
    dt = time.perf_counter() - t0
    n = int(ep.steps.sum())
    return n * ph.decision_dt / dt, n / dt


def env_rate(steps: int) -> float:
    """The Gymnasium env, physics backend: simulated seconds per wall second."""
    env = gym.make(robotsim.ENV_ID, backend="physics")
    env.reset(seed=0)
    actions = np.random.default_rng(1).integers(0, 9, size=steps).tolist()
    t0 = time.perf_counter()
    for a in actions:
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
    return steps * PhysicsConfig().decision_dt / (time.perf_counter() - t0)


RL_HOLD = 0.2  # s per wheel action, as examples/ppo_physics.py
RL_LIMIT = 500  # steps per episode (100 s), as the example


def rl_env_kwargs(observation: str) -> dict[str, Any]:
    return dict(backend="physics", action="wheels", observation=observation, hold_time=RL_HOLD,
                max_episode_steps=RL_LIMIT)  # fmt: skip


def rl_single_rate(observation: str, steps: int, compiled: bool = True) -> float:
    """One Gymnasium env, wheel actions, random: env steps per wall second. ``compiled``
    False: the step in Python around the compiled control periods, as before issue 25."""
    PhysicsWorld.compiled_step = compiled
    try:
        env = gym.make(robotsim.ENV_ID, **rl_env_kwargs(observation))
        env.reset(seed=0)
        actions = np.random.default_rng(1).uniform(-1, 1, (steps, 2)).astype(np.float32)
        t0 = time.perf_counter()
        for a in actions:
            _, _, term, trunc, _ = env.step(a)
            if term or trunc:
                env.reset()
        return steps / (time.perf_counter() - t0)
    finally:
        PhysicsWorld.compiled_step = True


def rl_vector_rate(mode: str, n: int, steps: int, compiled: bool = True) -> float:
    """``gymnasium.make_vec`` (``mode``: ``"sync"`` or ``"vector_entry_point"``, the native
    env) with ``n`` sub-envs, wheel actions, vector observation: sub-env steps per wall second."""
    PhysicsWorld.compiled_step = compiled
    try:
        extra = {"threads": None} if mode == "vector_entry_point" else {}  # numba's count
        env = gym.make_vec(robotsim.ENV_ID, num_envs=n, vectorization_mode=mode,
                           **rl_env_kwargs("vector"), **extra)  # fmt: skip
        env.reset(seed=0)
        actions = np.random.default_rng(1).uniform(-1, 1, (steps, n, 2)).astype(np.float32)
        env.step(actions[0])
        t0 = time.perf_counter()
        for a in actions:
            env.step(a)
        return steps * n / (time.perf_counter() - t0)
    finally:
        PhysicsWorld.compiled_step = True


def rl_observation_us(calls: int) -> float:
    """Microseconds of one compiled vector observation (pose sensing, velocities, 16 beams)."""
    from robotsim.physics import step as S

    env = gym.make(robotsim.ENV_ID, **rl_env_kwargs("vector"))
    env.reset(seed=0)
    single: Any = env.unwrapped
    w = single.world
    m, r = w.compiled_tables
    buf = single._buffers()
    st = w.state
    args = (w.kernel_handles, S.FUNCTIONS, w.pose_faults, st.fix, st.meta, st.faults, st.clock,
            w.kernel_generators, m, r, *buf)  # fmt: skip
    S.observation_one(*args)
    t0 = time.perf_counter()
    for _ in range(calls):
        S.observation_one(*args)
    return (time.perf_counter() - t0) / calls * 1e6


def rl_chipmunk_share(steps: int) -> float:
    """The share of a native N = 16 step (one thread) that Chipmunk's stepping alone takes:
    the same spaces stepped as often, from numba, with nothing else (the bound of the
    native env's speed)."""
    import numba

    from robotsim.physics import chipmunk as C

    @numba.njit
    def stepping(spaces: np.ndarray, n: int, dt: float, f: int) -> None:
        for i in range(spaces.shape[0]):
            for _ in range(n):
                C.call_set_double(f, spaces[i], dt)

    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        env = gym.make_vec(robotsim.ENV_ID, num_envs=16, vectorization_mode="vector_entry_point",
                           **rl_env_kwargs("vector"))  # fmt: skip
        env.reset(seed=0)
        actions = np.random.default_rng(1).uniform(-1, 1, (steps, 16, 2)).astype(np.float32)
        for a in actions[:20]:
            env.step(a)
        t0 = time.perf_counter()
        for a in actions[20:]:
            env.step(a)
        t_env = time.perf_counter() - t0
        single: Any = env.unwrapped
        ph = single.physics_config
        spaces = single._batch.handles[:, 0].copy()
        n = single.hold_ticks * ph.substeps
        stepping(spaces, 1, ph.sim_dt, C.SPACE_STEP)
        t0 = time.perf_counter()
        for _ in range(steps - 20):
            stepping(spaces, n, ph.sim_dt, C.SPACE_STEP)
        return (time.perf_counter() - t0) / t_env
    finally:
        numba.set_num_threads(threads)


def rl_rates(steps: int, repeats: int) -> dict[str, float]:
    """The RL env's speeds (issue 25), each the best of ``repeats``, side by side."""
    import numba

    res: dict[str, float] = {}
    rl_vector_rate("vector_entry_point", 16, 20)  # compile / load the caches
    for obs in ("discrete", "vector"):
        res[f"single_{obs}"] = max(rl_single_rate(obs, steps) for _ in range(repeats))
        res[f"single_{obs}_before"] = max(rl_single_rate(obs, steps // 2, False) for _ in range(repeats))
    res["sync16"] = max(rl_vector_rate("sync", 16, steps // 16) for _ in range(repeats))
    res["sync16_before"] = max(rl_vector_rate("sync", 16, steps // 32, False) for _ in range(repeats))
    threads = numba.get_num_threads()
    for t in sorted({threads, 1}, reverse=True):
        numba.set_num_threads(t)
        try:
            for n in (1, 4, 16, 64):
                res[f"native{n}_threads{t}"] = max(
                    rl_vector_rate("vector_entry_point", n, max(40, 2 * steps // n))
                    for _ in range(repeats)
                )
        finally:
            numba.set_num_threads(threads)
    res["threads"] = threads
    res["chipmunk_share"] = float(np.median([rl_chipmunk_share(max(100, steps // 16)) for _ in range(repeats)]))
    res["observation_us"] = min(rl_observation_us(2000) for _ in range(repeats))
    res["vector_step_us"] = 1e6 / res["single_vector"]
    # the compiled observation's own time against a whole env step (resets included); the
    # difference of the discrete and vector rates is within this machine's noise
    res["observation_share"] = res["observation_us"] / res["vector_step_us"]
    res["hold_time"] = RL_HOLD
    return res


def print_rl(res: dict[str, float]) -> None:
    t, hold = int(res["threads"]), res["hold_time"]

    def line(what: str, rate: float, extra: str = "") -> None:
        print(f"  {what:44s} {rate:9,.0f} steps/s {rate * hold:8,.0f} sim s/s  {extra}")

    print(f"RL env: wheel actions held {hold:g} s, random, {RL_LIMIT} steps an episode at most")
    line("single env, discrete observation", res["single_discrete"])
    line("single env, vector observation", res["single_vector"],
         f"{res['single_vector'] / res['single_vector_before']:.2f}x before ({res['single_vector_before']:,.0f}; target >= 3x)")  # fmt: skip
    print(f"  vector observation: {res['observation_us']:.1f} us compiled, "
          f"{res['observation_share']:.0%} of a wheels step's time (target <= 20%)")  # fmt: skip
    line("SyncVectorEnv, 16 single envs", res["sync16"], f"(before: {res['sync16_before']:,.0f})")
    for n in (1, 4, 16, 64):
        line(f"native vector env, N = {n}, {t} threads", res[f"native{n}_threads{t}"])
    if t > 1:
        for n in (1, 4, 16, 64):
            line(f"native vector env, N = {n}, 1 thread", res[f"native{n}_threads1"])
    print(f"  Chipmunk's stepping alone: {res['chipmunk_share']:.0%} of a native N = 16 step on one "
          "thread (the native env's bound)")  # fmt: skip
    nat = res[f"native16_threads{t}"]
    print(f"  native N = 16 / SyncVectorEnv 16: {nat / res['sync16']:.1f}x today's single envs, "
          f"{nat / res['sync16_before']:.1f}x those before issue 25 (target >= 10x)")  # fmt: skip


def mpe_rate(steps: int) -> tuple[float, str]:
    """MPE2 simple_tag, 1 prey vs 1 predator, 2 obstacles: simulated seconds per wall second
    (in MPE2's own interpreter, :mod:`benchmarks.mpe`; the quoted figure without one)."""
    rate = mpe.steps_per_s(1, steps)
    if rate is None:
        return MPE_QUOTED_STEPS * MPE_DT, "quoted; no ROBOTSIM_MPE2_PYTHON (make bench makes one)"
    return rate * MPE_DT, "measured"


def main(argv: list[str] | None = None) -> dict[str, float | str]:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--decisions", type=int, default=3000)
    parser.add_argument("--repeats", type=int, default=3, help="best of this many runs each")
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--rl-only", action="store_true", help="only the RL env's speeds")
    args = parser.parse_args(argv)
    n, k = args.decisions, args.repeats
    rl = rl_rates(max(n, 1600), k)
    if args.rl_only:
        if args.json:
            print(json.dumps(rl))
        else:
            print_rl(rl)
        return {f"rl_{key}": v for key, v in rl.items()}
    world_rate(50)  # compile / load the kernel's cache outside the timings
    raw = best(lambda: raw_rate(n), k)
    floor = best(lambda: stepping_floor(n), k)
    rest = best(lambda: stepping_floor(n, moving=False), k)
    world_sim, world_dec = max(world_rate(n) for _ in range(k))
    py_sim, py_dec = max(world_rate(n // 4, python_loop=True) for _ in range(k))
    learning_rate(3, True)  # compile / load the fused engine's cache
    fused_sim, fused_dec = max(learning_rate(40, True) for _ in range(k))
    obj_sim, obj_dec = max(learning_rate(40, False) for _ in range(k))
    env = best(lambda: env_rate(n), k)
    theirs, how = max(mpe_rate(20000) for _ in range(k))
    res: dict[str, float | str] = {
        "raw_sim_s_per_s": raw,
        "stepping_floor_sim_s_per_s": floor,
        "stepping_at_rest_sim_s_per_s": rest,
        "world_sim_s_per_s": world_sim,
        "world_decisions_per_s": world_dec,
        "world_python_loop_sim_s_per_s": py_sim,
        "world_python_loop_decisions_per_s": py_dec,
        "env_sim_s_per_s": env,
        "mpe_sim_s_per_s": theirs,
        "mpe_source": how,
        "raw_over_world": raw / world_sim,
        "floor_over_world": floor / world_sim,
        "env_over_mpe": env / theirs,
        "sim_over_recorded": world_sim / RECORDED_SIM,
        "kernel_over_python_loop": world_sim / py_sim,
        "learning_fused_sim_s_per_s": fused_sim,
        "learning_fused_decisions_per_s": fused_dec,
        "learning_objects_sim_s_per_s": obj_sim,
        "learning_objects_decisions_per_s": obj_dec,
        "fused_over_objects": fused_sim / obj_sim,
        **{f"rl_{key}": v for key, v in rl.items()},
    }
    if args.json:
        print(json.dumps(res))
        return res
    unit = "simulated s per wall s"
    print(f"{'raw pymunk, same bodies (API calls)':40s} {raw:10,.0f} {unit}")
    print(f"{'Chipmunk stepping alone, from numba':40s} {floor:10,.0f} {unit}")
    print(f"{'the same, both robots at rest':40s} {rest:10,.0f} {unit}  ({rest / ph_dt():,.0f} steps/s)")
    print(
        f"{'PhysicsWorld (compiled kernel)':40s} {world_sim:10,.0f} {unit}  ({world_dec:,.0f} decisions/s)"
    )
    print(
        f"{'PhysicsWorld (pymunk Python API loop)':40s} {py_sim:10,.0f} {unit}  ({py_dec:,.0f} decisions/s)"
    )
    print(f"{'Gymnasium env, backend=physics':40s} {env:10,.0f} {unit}")
    print(f"{'MPE2 simple_tag 1v1, 2 obstacles (' + how + ')':40s} {theirs:10,.0f} {unit}")
    print(f"{'raw pymunk / PhysicsWorld':40s} {raw / world_sim:10.2f} x   (target <= 1.5)")
    print(
        f"{'stepping alone / PhysicsWorld':40s} {floor / world_sim:10.2f} x   (what is not Chipmunk)"
    )
    print(f"{'env / MPE2':40s} {env / theirs:10.2f} x   (target >= 3)")
    print(
        f"{'simulated s / recorded 1,607 (5a06333)':40s} {world_sim / RECORDED_SIM:10.2f} x   (target >= 2)"
    )
    print(f"{'kernel / Python API loop':40s} {world_sim / py_sim:10.2f} x")
    print(
        f"{'learning, fused engine (three systems)':40s} {fused_sim:10,.0f} {unit}  ({fused_dec:,.0f} decisions/s)"
    )
    print(
        f"{'learning, world + agent objects':40s} {obj_sim:10,.0f} {unit}  ({obj_dec:,.0f} decisions/s)"
    )
    print(f"{'fused / objects':40s} {fused_sim / obj_sim:10.2f} x")
    print_rl(rl)
    return res


if __name__ == "__main__":
    main()
