"""PPO with wheel actions on the physics world, against a random prey.

Trains Stable-Baselines3's PPO on ``robotsim/PredatorAvoidance-v0`` with
``backend="physics"``, ``action="wheels"`` (the prey's two wheel speeds as fractions
of their limit, held for ``--hold-time`` seconds) and ``observation="vector"`` (speed,
turn rate, the predator's distance, bearing and closing speed, the 27 neighbourhood
bits, 16 range readings), then evaluates on held-out starts:

* a random prey: uniform random wheel actions, same hold time and time limit;
* the trained policy, ``deterministic=True``.

Both play the same ``--eval-episodes`` episodes, seeded ``EVAL_SEED + i`` (fixed, and
apart from the training seeds). The metric is the project's: the mean fear per step
of each episode (fear is the reward, -5..0 per step), averaged over episodes, so an
episode that ends early by escaping counts as much as one that runs to the time
limit. The escape rate and the mean episode length in simulated seconds are printed
beside it, with the wall time of training.

Run (Stable-Baselines3 is an optional extra: ``pip install -e '.[rl]'``)::

    python examples/ppo_physics.py --steps 200000 --seed 0 --out results/ppo

It writes ``ppo_model.zip`` (the policy), ``vecnormalize.pkl`` (the observation and
reward normalisation statistics the policy needs) and ``results.json`` (settings,
the table, per-episode metrics, wall times) to ``--out``. Everything is seeded and
torch runs on one CPU thread (``--threads``), so a rerun prints the same numbers.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import robotsim
from robotsim.files import atomic_path, write_text_atomic

#: Held-out evaluation starts are seeded EVAL_SEED + i; training seeds must stay below.
EVAL_SEED = 1_000_000
INSTALL_HINT = "this example needs Stable-Baselines3: pip install -e '.[rl]'"

Policy = Callable[[np.ndarray], np.ndarray]


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(
        description="Train PPO (Stable-Baselines3) with wheel actions on the physics world "
        "and compare it with a random prey on held-out episodes.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    p.add_argument("--steps", type=int, default=200_000, help="PPO training steps (env steps)")
    p.add_argument("--seed", type=int, default=0, help="seed of PPO, its envs and the random prey")
    p.add_argument("--out", type=Path, default=Path("results/ppo"), help="output folder")
    p.add_argument("--eval-episodes", type=int, default=100, help="held-out episodes per prey")
    p.add_argument(
        "--hold-time",
        type=float,
        default=0.2,
        help="seconds each wheel action is held (a multiple of physics.ctrl_dt = 1/30 s)",
    )
    p.add_argument(
        "--episode-seconds",
        type=float,
        default=100.0,
        help="time limit of an episode in simulated seconds (max_episode_steps = this / hold time)",
    )
    p.add_argument("--n-envs", type=int, default=8, help="sub-envs stepped together")
    p.add_argument(
        "--vec-env",
        choices=("native", "dummy"),
        default="native",
        help="native: robotsim's physics vector env (all sub-envs in one compiled call) "
        "through robotsim.sb3.SB3VecEnv; dummy: SB3's DummyVecEnv over single envs (the same "
        "numbers, slower)",
    )
    p.add_argument("--n-steps", type=int, default=256, help="PPO rollout length per env")
    p.add_argument("--batch-size", type=int, default=256, help="PPO minibatch size")
    p.add_argument("--n-epochs", type=int, default=10, help="PPO epochs per rollout")
    p.add_argument("--learning-rate", type=float, default=3e-4, help="Adam learning rate")
    p.add_argument("--gamma", type=float, default=0.99, help="discount per env step")
    p.add_argument("--gae-lambda", type=float, default=0.95, help="GAE lambda")
    p.add_argument("--ent-coef", type=float, default=0.0, help="entropy bonus coefficient")
    p.add_argument(
        "--no-normalize",
        action="store_true",
        help="train without VecNormalize (observations and rewards as the env gives them)",
    )
    p.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    args = p.parse_args(argv)
    if args.steps < 1 or args.eval_episodes < 1 or args.n_envs < 1:
        p.error("--steps, --eval-episodes and --n-envs must be positive")
    if not 0 <= args.seed < EVAL_SEED - args.n_envs:
        p.error(
            f"--seed must be in 0..{EVAL_SEED - args.n_envs - 1} (evaluation seeds start at {EVAL_SEED})"
        )
    if args.episode_seconds < args.hold_time:
        p.error("--episode-seconds must be at least --hold-time")
    return args


def max_episode_steps(hold_time: float, episode_seconds: float) -> int:
    """Env steps in an episode of ``episode_seconds`` simulated seconds."""
    return max(1, round(episode_seconds / hold_time))


def make_vector_env(hold_time: float, episode_seconds: float, n_envs: int) -> Any:
    """The native physics vector env of :func:`make_env`'s envs, in SB3's autoreset mode."""
    return gym.make_vec(
        robotsim.ENV_ID,
        num_envs=n_envs,
        vectorization_mode="vector_entry_point",
        backend="physics",
        action="wheels",
        observation="vector",
        hold_time=hold_time,
        max_episode_steps=max_episode_steps(hold_time, episode_seconds),
        autoreset_mode="SameStep",
    )


def make_env(hold_time: float, episode_seconds: float) -> gym.Env[Any, Any]:
    """The wheel-action, vector-observation physics env with the given time limit."""
    return gym.make(
        robotsim.ENV_ID,
        backend="physics",
        action="wheels",
        observation="vector",
        hold_time=hold_time,
        max_episode_steps=max_episode_steps(hold_time, episode_seconds),
    )


@dataclass(frozen=True)
class Episode:
    seed: int
    steps: int
    seconds: float
    mean_fear: float
    escaped: bool
    reason: str


def run_episodes(
    policy: Policy, hold_time: float, episode_seconds: float, n_episodes: int
) -> list[Episode]:
    """Play ``n_episodes`` held-out episodes (seeds EVAL_SEED + i) with ``policy``."""
    env = make_env(hold_time, episode_seconds)
    out = []
    for i in range(n_episodes):
        seed = EVAL_SEED + i
        obs, _ = env.reset(seed=seed)
        total, steps = 0.0, 0
        while True:
            obs, reward, terminated, truncated, info = env.step(policy(obs))
            total += float(reward)
            steps += 1
            if terminated or truncated:
                break
        # the time limit is the TimeLimit wrapper's, which leaves the world's "running"
        reason = info["reason"] if terminated or info["reason"] != "running" else "timeout"
        out.append(
            Episode(seed, steps, round(steps * hold_time, 9), total / steps, bool(terminated), reason)
        )
    env.close()
    return out


def random_policy(seed: int) -> Policy:
    """Uniform random wheel speeds in [-1, 1], from a generator seeded with ``seed``."""
    rng = np.random.default_rng(seed)
    return lambda obs: rng.uniform(-1.0, 1.0, size=2).astype(np.float32)


def summarise(episodes: Sequence[Episode]) -> dict[str, float]:
    """The table's row: mean over episodes of mean fear per step, escape rate, length."""
    fear = np.array([e.mean_fear for e in episodes])
    return {
        "episodes": len(episodes),
        "mean_fear_per_step": float(fear.mean()),
        # standard error over episodes, to judge a difference between two rows
        "mean_fear_per_step_sem": float(fear.std(ddof=1) / math.sqrt(len(fear)))
        if len(fear) > 1
        else float("nan"),
        "escape_rate": float(np.mean([e.escaped for e in episodes])),
        "mean_episode_seconds": float(np.mean([e.seconds for e in episodes])),
    }


def format_table(rows: dict[str, dict[str, float]]) -> str:
    lines = [
        f"{'prey':<8} {'episodes':>8} {'mean fear/step':>16} {'escaped':>8} {'episode (s)':>12}",
    ]
    for name, r in rows.items():
        fear = f"{r['mean_fear_per_step']:.3f} ± {r['mean_fear_per_step_sem']:.3f}"
        lines.append(
            f"{name:<8} {r['episodes']:>8} {fear:>16} {r['escape_rate']:>8.1%} "
            f"{r['mean_episode_seconds']:>12.1f}"
        )
    return "\n".join(lines)


def _import_sb3() -> Any:
    try:
        import stable_baselines3
    except ImportError as exc:
        raise SystemExit(INSTALL_HINT) from exc
    return stable_baselines3


def train(args: argparse.Namespace) -> tuple[Any, Any, float, float]:
    """Train PPO; returns the model, its VecNormalize (or None), the training wall time and
    the part of it spent in the environment (its steps and resets)."""
    sb3 = _import_sb3()
    import torch
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.logger import Logger
    from stable_baselines3.common.vec_env import (
        DummyVecEnv,
        VecEnvWrapper,
        VecMonitor,
        VecNormalize,
    )

    from robotsim.sb3 import SB3VecEnv

    torch.set_num_threads(args.threads)

    class Progress(BaseCallback):
        """One line per rollout: steps, speed and the last training episodes."""

        def __init__(self, total: int) -> None:
            super().__init__()
            self.total, self.t0 = total, time.perf_counter()

        def _on_step(self) -> bool:
            return True

        def _on_rollout_end(self) -> None:
            eps = list(self.model.ep_info_buffer or ())
            line = f"  {self.num_timesteps:>7}/{self.total} steps, {self.num_timesteps / (time.perf_counter() - self.t0):5.0f} steps/s"
            if eps:
                fear = np.mean([e["r"] / e["l"] for e in eps])
                esc = np.mean([e["reason"].startswith("escaped") for e in eps])
                line += f"; last {len(eps)} training episodes: mean fear/step {fear:.3f}, escaped {esc:.0%}"
            print(line, flush=True)

    class Timed(VecEnvWrapper):
        """Wall time spent in the wrapped env's steps and resets (the env's share)."""

        seconds = 0.0

        def reset(self) -> Any:
            t0 = time.perf_counter()
            obs = self.venv.reset()
            self.seconds += time.perf_counter() - t0
            return obs

        def step_wait(self) -> Any:
            t0 = time.perf_counter()
            out = self.venv.step_wait()
            self.seconds += time.perf_counter() - t0
            return out

    if args.vec_env == "native":
        timed = Timed(SB3VecEnv(make_vector_env(args.hold_time, args.episode_seconds, args.n_envs)))
        timed.seed(args.seed)  # sub-env i: seed + i, as make_vec_env seeds DummyVecEnv's
        venv: Any = VecMonitor(timed, info_keywords=("reason",))
    else:
        venv = make_vec_env(
            lambda: make_env(args.hold_time, args.episode_seconds),
            n_envs=args.n_envs,
            seed=args.seed,
            vec_env_cls=DummyVecEnv,
            monitor_kwargs={"info_keywords": ("reason",)},
        )
        timed = venv = Timed(venv)
    norm = None
    if not args.no_normalize:
        norm = venv = VecNormalize(venv, gamma=args.gamma)
    model = sb3.PPO(
        "MlpPolicy",
        venv,
        n_steps=args.n_steps,
        batch_size=args.batch_size,
        n_epochs=args.n_epochs,
        learning_rate=args.learning_rate,
        gamma=args.gamma,
        gae_lambda=args.gae_lambda,
        ent_coef=args.ent_coef,
        seed=args.seed,
        device="cpu",
        verbose=0,
    )
    # SB3's default logger makes an empty folder in the system's temp dir on every learn();
    # the example writes its own results, so it logs nowhere
    model.set_logger(Logger(folder=None, output_formats=[]))
    t0 = time.perf_counter()
    model.learn(total_timesteps=args.steps, callback=Progress(args.steps))
    wall = time.perf_counter() - t0
    if norm is not None:
        norm.training = False  # freeze the statistics for evaluation
    return model, norm, wall, timed.seconds


def ppo_policy(model: Any, norm: Any) -> Policy:
    """The trained policy's deterministic action, on normalised observations."""

    def act(obs: np.ndarray) -> np.ndarray:
        x = norm.normalize_obs(obs) if norm is not None else obs
        action, _ = model.predict(x, deterministic=True)
        return np.asarray(action, dtype=np.float32)

    return act


def main(argv: Sequence[str] | None = None) -> dict[str, Any]:
    args = parse_args(argv)
    sb3 = _import_sb3()  # fail before any work when it is missing
    import torch

    args.out.mkdir(parents=True, exist_ok=True)
    n_max = max_episode_steps(args.hold_time, args.episode_seconds)
    print(
        f"PPO on {robotsim.ENV_ID} (physics, wheel actions held {args.hold_time} s, vector "
        f"observations, {args.episode_seconds:g} s = {n_max} steps per episode at most); "
        f"{args.steps} training steps, seed {args.seed}",
        flush=True,
    )
    t_start = time.perf_counter()
    model, norm, train_wall, env_wall = train(args)
    print(
        f"training took {train_wall:.1f} s ({model.num_timesteps} steps, {args.vec_env} vector "
        f"env); {env_wall:.1f} s of it in the env ({env_wall / train_wall:.0%}), the rest in "
        "SB3 (policy, PPO updates)",
        flush=True,
    )
    with atomic_path(args.out / "ppo_model.zip") as tmp:
        model.save(tmp)  # tmp ends in .zip, so SB3 writes exactly there
    if norm is not None:
        with atomic_path(args.out / "vecnormalize.pkl") as tmp:
            norm.save(str(tmp))

    print(f"evaluating on {args.eval_episodes} held-out episodes (seeds {EVAL_SEED}+i) ...")
    t0 = time.perf_counter()
    episodes = {
        "random": run_episodes(
            random_policy(args.seed), args.hold_time, args.episode_seconds, args.eval_episodes
        ),
        "ppo": run_episodes(
            ppo_policy(model, norm), args.hold_time, args.episode_seconds, args.eval_episodes
        ),
    }
    eval_wall = time.perf_counter() - t0
    rows = {name: summarise(eps) for name, eps in episodes.items()}
    print(format_table(rows))
    gain = rows["ppo"]["mean_fear_per_step"] - rows["random"]["mean_fear_per_step"]
    verdict = "beats" if gain > 0 else "does not beat"
    print(f"PPO {verdict} the random prey: {gain:+.3f} mean fear per step")
    total_wall = time.perf_counter() - t_start
    print(
        f"wall time: training {train_wall:.1f} s, evaluation {eval_wall:.1f} s, total {total_wall:.1f} s"
    )

    result: dict[str, Any] = {
        "settings": {k: str(v) if isinstance(v, Path) else v for k, v in vars(args).items()},
        "max_episode_steps": n_max,
        # SB3 trains whole rollouts (n_envs x n_steps), so it may run a little past --steps
        "trained_steps": int(model.num_timesteps),
        "eval_seeds": {"first": EVAL_SEED, "last": EVAL_SEED + args.eval_episodes - 1},
        "table": rows,
        "ppo_minus_random_mean_fear_per_step": gain,
        "ppo_beats_random": gain > 0,
        "wall_seconds": {
            "training": train_wall,
            "training_in_env": env_wall,
            "evaluation": eval_wall,
            "total": total_wall,
        },
        "machine": {
            "platform": platform.platform(),
            "python": platform.python_version(),
            "torch": torch.__version__,
            "stable_baselines3": sb3.__version__,
        },
        "episodes": {name: [asdict(e) for e in eps] for name, eps in episodes.items()},
    }
    write_text_atomic(args.out / "results.json", json.dumps(result, indent=2) + "\n")
    print(f"wrote {args.out}/ppo_model.zip, results.json" + (", vecnormalize.pkl" if norm else ""))
    return result


if __name__ == "__main__":
    main(sys.argv[1:])
