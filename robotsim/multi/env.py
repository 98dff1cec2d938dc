"""A PettingZoo ``ParallelEnv``: the prey against predators that may learn.

``robotsim.multi.parallel_env(backend="hex", predators=1)`` has the agents ``prey`` and
``predator_0`` .. ``predator_{k-1}`` acting at once, one decision per step; with
``predator="chase"`` the predators are the paper's scripted chase inside the env and
``prey`` is the only agent (then the prey's stream is the Gymnasium env's, bit for bit).

==================  ==========================================================================
agent               action space
==================  ==========================================================================
prey                ``Discrete(9)``: head for an area of its Moore neighbourhood (the
                    Gymnasium env's area actions), on both worlds
predator_i, hex     ``Discrete(7)``: the six neighbour tiles (:data:`~robotsim.multi.hex.HEX_MOVES`,
                    counter-clockwise from east), 6 = stay; a blocked move stays
                    (``predator_action="hex"``, the default there), or ``Discrete(9)``
                    area actions as the prey's, one tile toward that area (``"area"``)
predator_i, robots  ``Discrete(9)`` area actions (one tile per decision toward that area,
                    ``predator_action="area"``) or ``Box(2)`` in [-1, 1], its wheel speeds as
                    fractions of their limit held for the decision (``"wheels"``)
==================  ==========================================================================

**Observations**, from each agent's point of view: ``observation="discrete"`` (both
worlds) gives the Gymnasium env's ``Dict(state, neighbourhood)``, for a predator read from
its side (its area, the prey's direction sector and distance band, its 3x3 areas with
the prey in the place of the predator); ``"vector"`` (robots) the Gymnasium env's flat
float32 vector, for a predator its own speed, turn rate and ranges with the prey's
bearing. The prey perceives the nearest predator.

**Rewards**: the prey's is the paper's fear of the nearest predator; every predator gets
``predator_reward="closeness"``, the negative of the prey's fear (0..5), or
``"capture"``, ``capture_reward`` on the step a predator catches the prey and 0 else.

**Episode end**, for all agents at once: terminated by an escape (every predator beyond
the escape distance or out of sight) or a capture (a predator on the prey's tile on the
grid, touching it on the robots; ``capture=False`` turns captures off), truncated after
``max_steps`` decisions (``info["reason"]`` says which). Then ``agents`` is empty;
``reset`` starts the next episode.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from pettingzoo import ParallelEnv

from robotsim import areas as A
from robotsim.env import percept_info, physics_config_of, vector_observation, world_config_of
from robotsim.hexworld import WorldConfig
from robotsim.multi.hex import HEX_MOVES, MAX_PREDATORS, MultiHexWorld
from robotsim.multi.hex import PREDATOR_ACTIONS as HEX_ACTIONS
from robotsim.multi.robots import PREDATOR_ACTIONS, MultiPhysicsWorld, MultiRobotWorld
from robotsim.percept import Percept, Termination
from robotsim.physics import PhysicsConfig
from robotsim.physics.step import vector_bounds
from robotsim.render import render_rgb

PREY = "prey"
PREDATOR_CONTROLS = ("agent", "chase")
PREDATOR_REWARDS = ("closeness", "capture")
#: The Gymnasium env's time limit (its registered ``max_episode_steps``).
DEFAULT_MAX_STEPS = 200


def predator_name(i: int) -> str:
    """The agent name of predator ``i``."""
    return f"predator_{i}"


class PredatorPreyEnv(ParallelEnv[str, Any, Any]):
    """The prey and ``predators`` predators on the hex grid or on the robots (see the module)."""

    metadata = {"name": "robotsim_predator_prey_v0", "render_modes": ["rgb_array"]}  # noqa: RUF012

    def __init__(
        self,
        backend: str = "hex",
        predators: int = 1,
        predator: str = "agent",
        map: str | None = None,
        world: WorldConfig | Mapping[str, Any] | None = None,
        physics: PhysicsConfig | Mapping[str, Any] | None = None,
        observation: str = "discrete",
        predator_action: str | None = None,
        predator_reward: str = "closeness",
        capture_reward: float = 10.0,
        capture: bool = True,
        max_steps: int | None = None,
        render_mode: str | None = None,
    ) -> None:
        if backend not in ("hex", "physics"):
            raise ValueError(f"unknown backend {backend!r}; choose one of hex, physics")
        if isinstance(predators, bool) or not isinstance(predators, int) or not 1 <= predators <= MAX_PREDATORS:
            raise ValueError(f"predators must be an integer in 1..{MAX_PREDATORS}, got {predators!r}")
        if predator not in PREDATOR_CONTROLS:
            raise ValueError(
                f"unknown predator {predator!r}; choose one of {', '.join(PREDATOR_CONTROLS)} "
                "(a policy plays an 'agent' predator: robotsim.multi.policies)"
            )
        if observation not in ("discrete", "vector"):
            raise ValueError(f"unknown observation {observation!r}; choose discrete or vector")
        if observation == "vector" and backend != "physics":
            raise ValueError("observation='vector' needs the robots: add backend='physics'")
        if predator == "chase" and predator_action is not None:
            raise ValueError(
                f"predator_action={predator_action!r} with predator='chase': the scripted chase "
                "takes no actions (use predator='agent')"
            )
        if predator_action is None:
            predator_action = "hex" if backend == "hex" else "area"
        kinds = HEX_ACTIONS if backend == "hex" else PREDATOR_ACTIONS
        if predator_action not in kinds:
            if predator_action == "wheels":
                raise ValueError(
                    "predator_action='wheels' needs the robots (on the grid a predator moves "
                    "tile by tile): add backend='physics'"
                )
            where = "on the grid" if backend == "hex" else "on the robots"
            raise ValueError(
                f"unknown predator_action {predator_action!r} {where}; choose one of {', '.join(kinds)}"
            )
        if predator_reward not in PREDATOR_REWARDS:
            raise ValueError(
                f"unknown predator_reward {predator_reward!r}; choose one of {', '.join(PREDATOR_REWARDS)}"
            )
        if not isinstance(capture, bool):
            raise ValueError(f"capture must be True or False, got {capture!r}")
        if predator_reward == "capture" and not capture:
            raise ValueError(
                "predator_reward='capture' with capture=False: the predators could never earn it"
            )
        if predator_reward == "capture" and predator == "chase":
            raise ValueError(
                "predator_reward='capture' with predator='chase': the scripted chase stops short of "
                "the prey and is no agent to pay (use predator='agent')"
            )
        if (
            isinstance(capture_reward, bool)
            or not isinstance(capture_reward, int | float)
            or not math.isfinite(capture_reward)
        ):
            raise ValueError(f"capture_reward must be a finite number, got {capture_reward!r}")
        if max_steps is not None and (
            isinstance(max_steps, bool) or not isinstance(max_steps, int) or not 1 <= max_steps <= 10**6
        ):
            raise ValueError(f"max_steps must be an integer in 1..1000000, got {max_steps!r}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"unknown render_mode {render_mode!r}; use None or 'rgb_array'")
        if world is not None:
            world = world_config_of(world)
        cfg = world or WorldConfig()
        if map is not None:
            cfg = dataclasses.replace(cfg, map=str(map))
        if max_steps is None:  # the world's limit when it gives one, else the Gymnasium env's
            max_steps = cfg.max_steps if world is not None and cfg.max_steps > 0 else DEFAULT_MAX_STEPS
        elif world is not None and cfg.max_steps not in (WorldConfig().max_steps, max_steps):
            raise ValueError(
                f"max_steps={max_steps} and world.max_steps={cfg.max_steps} disagree; give the limit once"
            )
        cfg = dataclasses.replace(cfg, max_steps=max_steps)
        if backend == "hex" and physics is not None:
            raise ValueError("physics=... needs the robots: add backend='physics'")
        if backend == "physics":
            self.physics_config: PhysicsConfig | None = physics_config_of(physics)
        else:
            self.physics_config = None
        if backend == "physics" and predators > 1:
            assert self.physics_config is not None
            MultiRobotWorld.check_physics(self.physics_config, predators)  # refused now, by name
        self.backend = backend
        self.world_config = cfg
        self.k = predators
        self.predator_control = predator
        self.observation_mode = observation
        self.predator_action = predator_action
        self.predator_reward = predator_reward
        self.capture_reward = float(capture_reward)
        self.capture = capture
        self.max_steps = max_steps
        self.render_mode = render_mode
        scripted = predator == "chase"
        self.possible_agents = [PREY] + ([] if scripted else [predator_name(i) for i in range(predators)])
        self.agents: list[str] = []
        self._scripted = (scripted,) * predators
        self._world: MultiHexWorld | MultiPhysicsWorld | MultiRobotWorld | None = None
        self._np_random: np.random.Generator | None = None
        self.np_random_seed: int | None = None
        side = cfg.arena.side * (self.physics_config.arena_scale if self.physics_config else 1.0)
        self._side = side
        if observation == "vector":
            assert self.physics_config is not None
            self._lo, self._hi = vector_bounds(self.physics_config, side)
        self._make_spaces()

    # -- spaces ----------------------------------------------------------------------------
    def observation_space(self, agent: str) -> spaces.Space[Any]:
        """The agent's observation space (the same object at every call, as PettingZoo asks)."""
        self._check_agent(agent)
        return self._observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Space[Any]:
        """The agent's action space (the same object at every call: seeding it holds)."""
        self._check_agent(agent)
        return self._action_spaces[agent]

    def _make_spaces(self) -> None:
        self._observation_spaces: dict[str, spaces.Space[Any]] = {}
        self._action_spaces: dict[str, spaces.Space[Any]] = {}
        for agent in self.possible_agents:
            if self.observation_mode == "vector":
                obs: spaces.Space[Any] = spaces.Box(self._lo, self._hi, dtype=np.float32)
            else:
                obs = spaces.Dict({"state": spaces.Discrete(A.N_STATES),
                                   "neighbourhood": spaces.MultiBinary(A.NEIGHBOURHOOD_SIZE)})  # fmt: skip
            self._observation_spaces[agent] = obs
            act: spaces.Space[Any]
            if agent == PREY or self.predator_action == "area":
                act = spaces.Discrete(A.N_ACTIONS)
            elif self.predator_action == "hex":
                act = spaces.Discrete(len(HEX_MOVES))
            else:
                act = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
            self._action_spaces[agent] = act

    # -- the API -----------------------------------------------------------------------------
    @property
    def np_random(self) -> np.random.Generator:
        """The env's generator (the starts, and on the robots the noise), as Gymnasium's;
        set it to draw from a generator of your own (``reset(seed=...)`` replaces it)."""
        if self._np_random is None:
            self._np_random, self.np_random_seed = seeding.np_random()
        return self._np_random

    @np_random.setter
    def np_random(self, rng: np.random.Generator) -> None:
        if not isinstance(rng, np.random.Generator):
            raise TypeError(f"np_random must be a numpy.random.Generator, got {type(rng).__name__}")
        self._np_random, self.np_random_seed = rng, None

    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, Any], dict[str, dict[str, Any]]]:
        """Start an episode: a random start drawn from the env's generator (``seed`` reseeds
        it, as Gymnasium's ``reset``), or ``options={"start": (prey, predator_0, ...)}``."""
        if seed is not None:
            self._np_random, self.np_random_seed = seeding.np_random(seed)
        start = None
        if options:
            unknown = set(options) - {"start"}
            if unknown - {"options"}:  # PettingZoo's API test passes {"options": 1}
                raise ValueError(f"unknown reset option {sorted(unknown)[0]!r} (known: start)")
            start = options.get("start")
        if self._world is None:
            if self.backend == "hex":
                self._world = MultiHexWorld(self.world_config, self.np_random, self.k,
                                            self._scripted, self.predator_action)  # fmt: skip
            else:
                assert self.physics_config is not None
                kind = MultiPhysicsWorld if self.k == 1 else MultiRobotWorld
                self._world = kind(
                    self.world_config, self.physics_config, self.np_random, self.k,
                    self._scripted, self.predator_action, self.capture,
                )  # fmt: skip
        self._world.rng = self.np_random
        percept = self._world.reset(start)
        self.agents = list(self.possible_agents)
        seen = self._percepts(self.agents, percept)
        obs = {a: self._observe(a, seen[a]) for a in self.agents}
        return obs, {a: self._info(a, seen[a], percept) for a in self.agents}

    def step(
        self, actions: Mapping[str, Any]
    ) -> tuple[dict[str, Any], dict[str, float], dict[str, bool], dict[str, bool], dict[str, dict[str, Any]]]:
        """One decision of every live agent (``actions`` maps each to its action)."""
        if self._world is None:
            raise RuntimeError("call reset() before step()")
        if not self.agents:
            raise RuntimeError("the episode has ended; call reset() before step()")
        if not isinstance(actions, Mapping):
            raise ValueError(f"actions must be a dict of agent name to action, got {type(actions).__name__}")
        extra = sorted(set(actions) - set(self.agents))
        if extra:
            known = set(self.possible_agents)
            why = "is done" if extra[0] in known else f"is not an agent (agents: {', '.join(self.agents)})"
            raise ValueError(f"an action for {extra[0]!r}, which {why}")
        missing = [a for a in self.agents if a not in actions]
        if missing:
            raise ValueError(f"no action for {missing[0]!r} (every live agent acts each step)")
        moves = [actions[predator_name(i)] for i in range(self.k) if not self._scripted[i]]
        percept = self._world.step(actions[PREY], moves)
        agents = self.agents
        seen = self._percepts(agents, percept)
        obs = {a: self._observe(a, seen[a]) for a in agents}
        fear = float(percept.reward)
        captured = percept.reason == Termination.CAPTURED
        rewards: dict[str, float] = {}
        for a in agents:
            if a == PREY:
                rewards[a] = fear
            elif self.predator_reward == "closeness":
                rewards[a] = -fear + 0.0
            else:
                rewards[a] = self.capture_reward if captured else 0.0
        terminated = percept.terminated
        truncated = percept.reason == Termination.TIMEOUT
        terms = dict.fromkeys(agents, terminated)
        truncs = dict.fromkeys(agents, truncated)
        infos = {a: self._info(a, seen[a], percept) for a in agents}
        if terminated or truncated:
            self.agents = []
        return obs, rewards, terms, truncs, infos

    def render(self) -> np.ndarray | None:
        """The frame (``render_mode="rgb_array"``) as the single env draws it."""
        if self.render_mode is None or self._world is None:
            return None
        w = self._world
        if isinstance(w, MultiPhysicsWorld):
            return render_rgb(w.world)
        if isinstance(w, MultiRobotWorld):
            return render_rgb(w, **w.frame_fields())
        return render_rgb(w.view(), **w.frame_fields())

    def close(self) -> None:
        """Nothing to release (no window)."""

    def state(self) -> np.ndarray:
        """The global state: the prey's and the predators' tiles (int64)."""
        if self._world is None:
            raise RuntimeError("call reset() first")
        return np.array([self._world.prey, *self._world.predators], dtype=np.int64)

    # -- helpers -----------------------------------------------------------------------------
    @property
    def has_world(self) -> bool:
        """Whether the first ``reset`` has made the world (it is kept across episodes)."""
        return self._world is not None

    @property
    def world(self) -> MultiHexWorld | MultiPhysicsWorld | MultiRobotWorld:
        """The current world (after ``reset``)."""
        if self._world is None:
            raise RuntimeError("call reset() first")
        return self._world

    def _check_agent(self, agent: str) -> None:
        if agent not in self.possible_agents:
            raise ValueError(f"unknown agent {agent!r} (agents: {', '.join(self.possible_agents)})")

    def _percepts(self, agents: list[str], percept: Percept) -> dict[str, Percept]:
        """Each agent's percept, read once per step (a predator's sensing may draw noise:
        its observation and its info must be of one reading)."""
        w = self._world
        assert w is not None
        return {a: percept if a == PREY else w.percept_of(int(a.rsplit("_", 1)[1])) for a in agents}

    def _observe(self, agent: str, p: Percept) -> Any:
        w = self._world
        assert w is not None
        if self.observation_mode == "vector":
            if isinstance(w, MultiRobotWorld):
                who = -1 if agent == PREY else int(agent.rsplit("_", 1)[1])
                return w.vector(who, p.neighbourhood, self._lo, self._hi)
            assert isinstance(w, MultiPhysicsWorld)
            return vector_observation(w.world, p.neighbourhood, self._lo, self._hi,
                                      "prey" if agent == PREY else "predator")  # fmt: skip
        return {"state": np.int64(p.state), "neighbourhood": p.neighbourhood.astype(np.int8)}

    def _info(self, agent: str, mine: Percept, percept: Percept) -> dict[str, Any]:
        w = self._world
        assert w is not None
        physics = w.world if isinstance(w, MultiPhysicsWorld) else w if isinstance(w, MultiRobotWorld) else None
        if agent == PREY:
            info = percept_info(percept, physics)
            if self.k > 1:
                info["nearest_predator"] = w.nearest
                info["predator_tiles"] = list(w.predators)
            return info
        # the predator's own view: its distance to the prey, the prey's fear (its
        # closeness is the negative), the tiles as it senses them
        return {"distance": mine.distance, "fear": mine.reward, "reason": percept.reason.label,
                "prey_tile": mine.predator_tile, "predator_tile": mine.prey_tile}  # fmt: skip


def parallel_env(**kwargs: Any) -> PredatorPreyEnv:
    """A :class:`PredatorPreyEnv` (PettingZoo's constructor convention)."""
    return PredatorPreyEnv(**kwargs)
