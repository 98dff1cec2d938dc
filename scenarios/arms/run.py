"""Running an arms race: one job per (world, seed), resumable round by round.

A job (:func:`race`) keeps everything in its folder ``runs/<world>/seed<s>/``:
``prey0.npz`` (the prey's tables after its training against the chase), then per round
``predator<r>.zip`` (PPO's predator), ``prey<r>.npz`` and ``round<r>.json`` (the
round's measurements, written last). Each piece is made from the files before it with
generators seeded by (seed, world, round, purpose), never carried in memory, so a job
killed at any point and run again continues to the numbers an uninterrupted one gives.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium.utils import seeding

from controllers.agent import Agent, agent_rngs, load_tables, save_tables
from robotsim.config import to_mapping
from robotsim.files import atomic_path, write_text_atomic
from robotsim.hexworld import HexWorld
from robotsim.multi import PredatorPreyEnv
from robotsim.multi.policies import SB3Policy
from robotsim.percept import Termination
from robotsim.physics import PhysicsWorld
from scenarios.arms.config import WORLDS, ArmsRaceConfig
from scenarios.engines.multi import PredatorView, PreyView
from scenarios.engines.objects import play_objects
from scenarios.engines.play import play
from scenarios.engines.tables import EpisodeTable

#: Purposes of the seeded streams of a job.
PREY_RNGS, PPO_SEED, TRAIN_ENV, EVAL_ENV, EVAL_PREY = range(5)
#: Columns of a measurement row, in order.
ROW_FIELDS = (
    "world", "seed", "round", "phase", "opponent", "episodes", "escape_rate", "capture_rate",
    "timeout_rate", "mean_fear", "share_pavlovian", "share_model_free", "share_model_based",
)  # fmt: skip


def stream(seed: int, world: str, round_: int, purpose: int) -> np.random.SeedSequence:
    """The seed sequence of one piece of a job."""
    return np.random.SeedSequence([seed, WORLDS.index(world), round_, purpose])


def int_seed(ss: np.random.SeedSequence) -> int:
    """A 31-bit integer seed from a sequence (for SB3 and Gymnasium's ``reset``)."""
    return int(ss.generate_state(1, dtype=np.uint32)[0] >> 1)


def multi_env(config: ArmsRaceConfig, world: str, predator: str = "agent") -> PredatorPreyEnv:
    """The ParallelEnv of one world as the race plays it (one predator)."""
    return PredatorPreyEnv(
        backend=world, predator=predator, world=config.world,
        physics=config.physics if world == "physics" else None,
        predator_action=config.predator_action(world), predator_reward=config.predator_reward,
        capture_reward=config.capture_reward, max_steps=config.world.max_steps,
    )  # fmt: skip


def prey_from(config: ArmsRaceConfig, tables: Path | None, ss: np.random.SeedSequence) -> Agent:
    """A prey brain drawing from ``ss``, with the tables of ``tables`` (None: new)."""
    agent = Agent(config.brain, agent_rngs(ss), record=False)
    if tables is not None:
        load_tables(agent, tables)
    return agent


def measure(table: EpisodeTable, base: dict[str, Any]) -> dict[str, Any]:
    """A measurement row from an episode table."""
    r = table.reason
    shares = table.system_steps.sum(axis=0) / max(1, int(table.system_steps.sum()))
    escaped = (r == Termination.ESCAPED_DISTANCE) | (r == Termination.ESCAPED_HIDDEN)
    return {
        **base,
        "episodes": len(r),
        "escape_rate": float(escaped.mean()),
        "capture_rate": float((r == Termination.CAPTURED).mean()),
        "timeout_rate": float((r == Termination.TIMEOUT).mean()),
        "mean_fear": float(table.mean_fear.mean()),
        "share_pavlovian": float(shares[0]),
        "share_model_free": float(shares[1]),
        "share_model_based": float(shares[2]),
    }


def evaluate(config: ArmsRaceConfig, world: str, seed: int, prey_tables: Path,
             opponent: str, model: Path | None, base: dict[str, Any]) -> dict[str, Any]:  # fmt: skip
    """The frozen prey of ``prey_tables`` against the chase (``model`` None) or a PPO
    predator, ``eval_episodes`` episodes on the job's measurement starts (the same for
    every opponent: the starts draw from the env's generator alone)."""
    agent = prey_from(config, prey_tables, stream(seed, world, 0, EVAL_PREY))
    agent.learning = False
    env_seed = int_seed(stream(seed, world, 0, EVAL_ENV))
    n = config.eval_episodes
    if model is None:
        rng, _ = seeding.np_random(env_seed)  # the generator a seeded Gymnasium reset makes
        w: HexWorld | PhysicsWorld = (HexWorld(config.world, rng) if world == "hex"
                                      else PhysicsWorld(config.world, config.physics, rng))  # fmt: skip
        table, _ = play(agent, w, n)
    else:
        env = multi_env(config, world)
        policy = SB3Policy.load(model, env.observation_space("predator_0"), env.action_space("predator_0"))
        table, _ = play_objects(agent, PreyView(env, {"predator_0": policy}, seed=env_seed), n)
    return measure(table, {**base, "opponent": opponent})


def train_predator(config: ArmsRaceConfig, world: str, seed: int, round_: int,
                   prey_tables: Path, out: Path) -> None:  # fmt: skip
    """PPO's predator of round ``round_`` against the frozen prey, saved to ``out``."""
    import torch  # heavy: only a job that trains a predator needs it
    from stable_baselines3 import PPO  # optional extra (rl, dev)

    torch.set_num_threads(1)
    prey = prey_from(config, prey_tables, stream(seed, world, round_, PREY_RNGS))
    prey.learning = False
    view = PredatorView(multi_env(config, world), prey)
    p = config.ppo
    model = PPO(
        "MultiInputPolicy", view, n_steps=p.n_steps, batch_size=p.batch_size, n_epochs=p.n_epochs,
        learning_rate=p.learning_rate, gamma=p.gamma, gae_lambda=p.gae_lambda, ent_coef=p.ent_coef,
        seed=int_seed(stream(seed, world, round_, PPO_SEED)), device="cpu", verbose=0,
    )  # fmt: skip
    model.learn(config.predator_steps)
    with atomic_path(out) as tmp:  # the temporary name keeps the .zip SB3 writes to
        model.save(tmp)


def train_prey(config: ArmsRaceConfig, world: str, seed: int, round_: int,
               prey_tables: Path | None, model: Path | None, out: Path) -> None:  # fmt: skip
    """The prey of round ``round_``: the tables of ``prey_tables`` (None: new) learning
    ``prey_episodes`` episodes against the chase (``model`` None) or predator ``model``."""
    agent = prey_from(config, prey_tables, stream(seed, world, round_, PREY_RNGS))
    env_seed = int_seed(stream(seed, world, round_, TRAIN_ENV))
    if model is None:
        rng = np.random.default_rng(stream(seed, world, round_, TRAIN_ENV))
        w: HexWorld | PhysicsWorld = (HexWorld(config.world, rng) if world == "hex"
                                      else PhysicsWorld(config.world, config.physics, rng))  # fmt: skip
        play(agent, w, config.prey_episodes)
    else:
        env = multi_env(config, world)
        policy = SB3Policy.load(model, env.observation_space("predator_0"), env.action_space("predator_0"))
        play_objects(agent, PreyView(env, {"predator_0": policy}, seed=env_seed), config.prey_episodes)
    save_tables(agent, out)


def race(config: ArmsRaceConfig, world: str, seed: int, folder: Path,
         say: Callable[[str], None] | None = None) -> list[dict[str, Any]]:  # fmt: skip
    """One world's race for one seed, resumed from ``folder``; its measurement rows. A
    folder made with other settings (any but the seeds, worlds and rounds, which add or
    drop whole races and rounds) is refused by name: its rounds would not be this race's."""
    folder.mkdir(parents=True, exist_ok=True)
    check_settings(config, folder)
    say = say or (lambda _: None)
    rows: list[dict[str, Any]] = []
    prey0 = folder / "prey0.npz"
    timing: dict[str, float] = {}
    base = {"world": world, "seed": seed}
    if not (folder / "round0.json").exists():
        t0 = time.perf_counter()
        if not prey0.exists():
            train_prey(config, world, seed, 0, None, None, prey0)
        row = evaluate(config, world, seed, prey0, "chase", None, {**base, "round": 0, "phase": "after"})
        timing["round0"] = time.perf_counter() - t0
        write_text_atomic(folder / "round0.json", json.dumps({"rows": [row], "seconds": timing["round0"]}))
    rows += json.loads((folder / "round0.json").read_text())["rows"]
    for r in range(1, config.rounds + 1):
        done = folder / f"round{r}.json"
        if done.exists():
            rows += json.loads(done.read_text())["rows"]
            continue
        t0 = time.perf_counter()
        before, after = folder / f"prey{r - 1}.npz", folder / f"prey{r}.npz"
        model = folder / f"predator{r}.zip"
        if not model.exists():
            say(f"{world} seed {seed}: round {r}: training predator {r}")
            train_predator(config, world, seed, r, before, model)
        opponents = [("chase", None)] + [(f"predator{j}", folder / f"predator{j}.zip") for j in range(1, r + 1)]
        got = []
        for phase, tables in (("before", before), ("after", after)):
            if phase == "after" and not after.exists():
                say(f"{world} seed {seed}: round {r}: training the prey against predator {r}")
                train_prey(config, world, seed, r, before, model, after)
            for name, path in opponents:
                got.append(evaluate(config, world, seed, tables, name, path,
                                    {**base, "round": r, "phase": phase}))  # fmt: skip
        seconds = time.perf_counter() - t0
        write_text_atomic(done, json.dumps({"rows": got, "seconds": seconds}))
        rows += got
    return [{k: row[k] for k in ROW_FIELDS} for row in rows]


def settings(config: ArmsRaceConfig) -> dict[str, Any]:
    """What a race's numbers depend on: the config but its seeds, worlds and rounds, flat."""
    flat: dict[str, Any] = {}

    def walk(value: Any, prefix: str) -> None:
        if isinstance(value, dict):
            for k, v in value.items():
                walk(v, f"{prefix}{k}.")
        else:
            flat[prefix.rstrip(".")] = value

    mapping = to_mapping(config)
    for key in ("seeds", "worlds", "rounds"):
        mapping.pop(key)
    walk(mapping, "")
    return json.loads(json.dumps(flat))  # as JSON reads it back (tuples as lists)


def check_settings(config: ArmsRaceConfig, folder: Path) -> None:
    """Write ``folder/settings.json`` on a race's first run; refuse a later run whose
    settings differ, naming them."""
    path = folder / "settings.json"
    mine = settings(config)
    if not path.exists():
        write_text_atomic(path, json.dumps(mine, indent=1, sort_keys=True))
        return
    theirs = json.loads(path.read_text())
    changed = sorted(k for k in set(mine) | set(theirs) if mine.get(k) != theirs.get(k))
    if changed:
        shown = ", ".join(f"{k} {theirs.get(k)!r} -> {mine.get(k)!r}" for k in changed[:4])
        raise ValueError(
            f"{folder} holds a race run with other settings ({shown}"
            f"{', ...' if len(changed) > 4 else ''}): give another --out, or remove {folder.parent.parent}"
        )


def race_seconds(folder: Path) -> float:
    """Wall seconds the finished rounds of a job took (as they were computed)."""
    return sum(json.loads(p.read_text()).get("seconds", 0.0) for p in folder.glob("round*.json"))

