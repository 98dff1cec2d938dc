"""One agent's view of the multi-agent env (:mod:`robotsim.multi`), the other seats
filled by policies.

* :class:`PreyView`: the prey's world, with ``reset()`` and ``step(action)`` returning the
  prey's :class:`~robotsim.percept.Percept`, as :class:`~robotsim.hexworld.HexWorld` does,
  the predators played by policies (or by the env's chase): the project's episode loop
  (``scenarios.engines.objects.play_objects``) plays a brain in it unchanged.
* :class:`PredatorView`: a Gymnasium env of one predator (``predator_0`` by default) for a
  single-agent learner such as Stable-Baselines3's PPO, the prey played by a controller
  on its percepts (the frozen brain, with ``act``/``observe``) and any other predators by
  policies.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import gymnasium as gym
import numpy as np

from controllers.agent import Agent, BrainConfig, agent_rngs
from controllers.base import Controller, Transition
from controllers.predator import BrainPredator
from robotsim.config import ConfigError, check_nested, check_range
from robotsim.files import check_input_file
from robotsim.hexworld import WorldConfig
from robotsim.multi.env import PREY, PredatorPreyEnv
from robotsim.multi.hex import MAX_PREDATORS, MultiHexWorld
from robotsim.multi.policies import Policy, RandomPolicy, SB3Policy
from robotsim.multi.robots import MultiPhysicsWorld, MultiRobotWorld
from robotsim.percept import Percept
from robotsim.physics import PhysicsConfig
from scenarios.engines.play import split_seed


@dataclass(frozen=True)
class PredatorConfig:
    """Who the prey plays against (``[predator]`` of a config; ``--predator``, ``--predators``)."""

    policy: str = "chase"
    """``chase`` (the paper's scripted chase), ``brain`` (the three-system brain hunting on
    closeness, :class:`controllers.predator.BrainPredator`), ``random`` or the path of a
    Stable-Baselines3 PPO model zip trained on this world's predator (``PredatorView``)."""
    count: int = 1
    """Predators (1..4; on the robots more than one needs a world without noise or faults)."""
    action: str = ""
    """A played predator's actions: ``hex`` or ``area`` on the grid, ``area`` or ``wheels``
    on the robots; empty: the brain's ``area``, else the world's default (``hex``, ``area``)."""
    reward: Literal["closeness", "capture"] = "closeness"
    """What a played predator is paid (a PPO model's training reward; the brain's is the
    closeness whatever this says)."""
    capture: bool = True
    """A predator on the prey's tile (robots: touching it) ends the episode as a capture."""
    brain: BrainConfig = field(default_factory=BrainConfig)
    """The brain of a ``brain`` predator."""

    def __post_init__(self) -> None:
        check_nested(self)
        if not isinstance(self.policy, str) or not self.policy.strip():
            raise ConfigError(f"PredatorConfig.policy must be chase, brain, random or a .zip path, got {self.policy!r}")
        if self.policy not in ("chase", "brain", "random"):
            if not self.policy.endswith(".zip"):
                raise ConfigError(
                    f"PredatorConfig.policy must be chase, brain, random or a PPO model .zip, got {self.policy!r}"
                )
            check_input_file(self.policy, "PredatorConfig.policy: predator model", ConfigError)
        check_range(self, "count", 1, MAX_PREDATORS)
        if self.policy == "brain" and self.action not in ("", "area"):
            raise ConfigError(f"PredatorConfig.action: a brain predator takes area actions, got {self.action!r}")
        if self.reward not in ("closeness", "capture"):
            raise ConfigError(f"PredatorConfig.reward must be closeness or capture, got {self.reward!r}")

    @property
    def scripted(self) -> bool:
        """The paper's case: one scripted predator (the worlds' own chase, their fused engines)."""
        return self.policy == "chase" and self.count == 1

    def prey_view(self, backend: str, world: WorldConfig, physics: PhysicsConfig | None,
                  rng: np.random.Generator, seed: np.random.SeedSequence) -> PreyView:  # fmt: skip
        """The prey's world against these predators: the env drawing from ``rng``, each
        played predator's policy from its own stream of ``seed``."""
        action = (self.action or ("area" if self.policy == "brain" else None)) if self.policy != "chase" else None
        env = PredatorPreyEnv(
            backend=backend, predators=self.count, predator="chase" if self.policy == "chase" else "agent",
            world=world, physics=physics, predator_action=action, predator_reward=self.reward,
            capture=self.capture, max_steps=world.max_steps,
        )  # fmt: skip
        env.np_random = rng
        policies: dict[str, Policy] = {}
        streams = seed.spawn(self.count)
        for i, name in enumerate(a for a in env.possible_agents if a != PREY):
            if self.policy == "brain":
                policies[name] = BrainPredator(Agent(self.brain, agent_rngs(streams[i]), record=False))
            elif self.policy == "random":
                policies[name] = RandomPolicy(env.action_space(name), int(streams[i].generate_state(1)[0]))
            else:
                policies[name] = SB3Policy.load(self.policy, env.observation_space(name), env.action_space(name),
                                                where="PredatorConfig.policy: predator model")  # fmt: skip
        return PreyView(env, policies)


def _seats(env: PredatorPreyEnv, policies: Mapping[str, Policy], skip: str = "") -> dict[str, Policy]:
    wanted = [a for a in env.possible_agents if a not in (PREY, skip)]
    given = dict(policies)
    missing = [a for a in wanted if a not in given]
    extra = sorted(set(given) - set(wanted))
    if missing or extra:
        raise ValueError(
            f"policies for {sorted(given)}; this env's seats to fill are {wanted}"
            + (" (predator='chase' plays them inside the env)" if env.predator_control == "chase" else "")
        )
    for name, p in given.items():
        if not isinstance(p, Policy):
            raise TypeError(f"the policy for {name} has no reset/act/observe: {type(p).__name__}")
    return given


class PreyView:
    """The prey's side of ``env``: predators played by ``policies`` (one per predator agent,
    none with ``predator="chase"``); ``seed`` seeds the env at the first reset."""

    def __init__(self, env: PredatorPreyEnv, policies: Mapping[str, Policy] | None = None,
                 seed: int | None = None) -> None:  # fmt: skip
        self.env = env
        self.policies = _seats(env, policies or {})
        self._seed = seed
        self._obs: dict[str, Any] = {}
        self._infos: dict[str, Any] = {}
        self._on_tick: Any = None

    # -- what a recording reads (scenarios.video) -----------------------------------------
    @property
    def on_tick(self) -> Any:
        """Called after every control period of the robots with the world that moved (the
        physics world, or the k-robot world), e.g. to record frames; ``None``: not."""
        return self._on_tick

    @on_tick.setter
    def on_tick(self, hook: Any) -> None:
        if hook is not None and self.env.backend != "physics":
            raise ValueError("on_tick: the hex grid has no control periods")
        self._on_tick = hook
        if self.env.has_world:
            self._hook()

    def _hook(self) -> None:
        w = self.env.world
        if isinstance(w, MultiPhysicsWorld):
            w.world.on_tick = self._on_tick
        elif isinstance(w, MultiRobotWorld):
            w.on_tick = self._on_tick

    def drawable(self) -> tuple[Any, dict[str, Any]]:
        """The world a frame is drawn from (a single-predator world of the prey and the
        nearest predator) and the frame's other predators (``Frame.others``)."""
        w = self.env.world
        if isinstance(w, MultiHexWorld):
            return w.view(), w.frame_fields()
        if isinstance(w, MultiPhysicsWorld):
            return w.world, {}
        return w, w.frame_fields()

    def hidden_share(self, lines: int = 5, spread: float = 1.0, from_body: bool = False) -> float:
        """How much of the prey obstacles hide from the nearest predator (the worlds'
        ``hidden_share``)."""
        return float(self.drawable()[0].hidden_share(lines, spread, from_body))

    def sight_depth(self, lines: int = 5) -> float:
        """How plainly obstacles stand between the prey and the nearest predator."""
        return float(self.drawable()[0].sight_depth(lines))

    @property
    def hex_world(self) -> MultiHexWorld | None:
        """The multi-predator hex world (``None`` on the robots)."""
        w = self.env.world
        return w if isinstance(w, MultiHexWorld) else None

    def reset(self, start: Sequence[int] | None = None) -> Percept:
        """The next episode (the tiles ``start`` when given, prey first)."""
        seed, self._seed = self._seed, None
        self._obs, self._infos = self.env.reset(
            seed=seed, options=None if start is None else {"start": tuple(start)}
        )
        if self._on_tick is not None:
            self._hook()
        for p in self.policies.values():
            p.reset()
        percept = self.env.world.percept
        assert percept is not None
        return percept

    def step(self, action: int) -> Percept:
        """The prey's decision, the predators' policies' moves, the prey's new percept."""
        acts: dict[str, Any] = {PREY: action}
        for name, p in self.policies.items():
            acts[name] = p.act(self._obs[name], self._infos[name])
        obs, rew, term, trunc, infos = self.env.step(acts)
        for name, p in self.policies.items():
            p.observe(obs[name], rew[name], term[name], trunc[name], infos[name])
        self._obs, self._infos = obs, infos
        percept = self.env.world.percept
        assert percept is not None
        return percept

    @property
    def contacts(self) -> int:
        """Prey-obstacle contacts of this episode on the robots (0 on the grid)."""
        w = self.env.world
        return int(getattr(getattr(w, "world", None), "contacts", 0))


class PredatorView(gym.Env[Any, Any]):
    """``learner``'s side of ``env`` as a Gymnasium env: the prey is ``prey`` (a controller
    on the prey's percepts, e.g. a frozen :class:`~controllers.agent.Agent`), any other
    predator agent is played by its policy in ``others``.

    A seeded ``reset(seed=s)`` also restores the prey to its state when the view was made
    and reseeds its generators from ``s`` (the project's split: the env the world's
    stream, the prey the brain's), so the same seed and actions give the same episodes
    whatever was played before, as Gymnasium's checker asks."""

    def __init__(self, env: PredatorPreyEnv, prey: Agent | Controller, learner: str = "predator_0",
                 others: Mapping[str, Policy] | None = None) -> None:  # fmt: skip
        if learner not in env.possible_agents or learner == PREY:
            raise ValueError(f"learner must be one of the env's predator agents, got {learner!r}"
                             f" (agents: {', '.join(env.possible_agents)})")  # fmt: skip
        if not isinstance(prey, Controller):
            raise TypeError(f"prey must have act(percept) and observe(transition), got {type(prey).__name__}")
        self.env = env
        self.prey = prey
        self._pristine = copy.deepcopy(prey)
        self.learner = learner
        self.others = _seats(env, others or {}, skip=learner)
        self.observation_space = env.observation_space(learner)
        self.action_space = env.action_space(learner)
        self._obs: dict[str, Any] = {}
        self._infos: dict[str, Any] = {}

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[Any, dict[str, Any]]:  # fmt: skip
        """A new episode: the learner's observation and info (see the class on seeding)."""
        super().reset(seed=seed)
        if seed is not None:
            self.prey = copy.deepcopy(self._pristine)
            reseed = getattr(self.prey, "reseed", None)
            if reseed is not None:
                reseed(agent_rngs(split_seed(seed)[1]))
        self._obs, self._infos = self.env.reset(seed=seed, options=options)
        episode_start = getattr(self.prey, "episode_start", None)
        if episode_start is not None:
            episode_start()
        for p in self.others.values():
            p.reset()
        return self._obs[self.learner], self._infos[self.learner]

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        """The learner's action, the prey's and the others' with it: the learner's step."""
        p = self.env.world.percept
        assert p is not None
        a = self.prey.act(p)
        acts: dict[str, Any] = {PREY: a, self.learner: action}
        for name, pol in self.others.items():
            acts[name] = pol.act(self._obs[name], self._infos[name])
        obs, rew, term, trunc, infos = self.env.step(acts)
        nxt = self.env.world.percept
        assert nxt is not None
        # a frozen brain (Agent.learning False) still follows its surprise, as in play
        self.prey.observe(Transition(p, a, nxt))
        for name, pol in self.others.items():
            pol.observe(obs[name], rew[name], term[name], trunc[name], infos[name])
        self._obs, self._infos = obs, infos
        me = self.learner
        return obs[me], float(rew[me]), bool(term[me]), bool(trunc[me]), infos[me]

