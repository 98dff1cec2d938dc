"""The Gymnasium interface: ``gymnasium.make("robotsim/PredatorAvoidance-v0")``."""

from __future__ import annotations

import dataclasses
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from robotsim import areas as A
from robotsim.hexworld import WorldConfig, build_world
from robotsim.percept import Percept

BACKENDS = ("hex", "physics")
ACTION_MODES = ("area", "wheels")
OBSERVATION_MODES = ("discrete", "pose")


class PredatorAvoidanceEnv(gym.Env[dict[str, Any], Any]):
    """A prey escaping a predator whose closeness is felt as fear (Sec. III-A of the paper).

    ## Description
    A prey and a predator live on a hex-tiled square arena with obstacles. The
    predator always walks straight at the prey; the prey moves twice per predator
    move. The prey feels fear growing as the predator gets closer and escapes by
    getting far away (distance > l/2) or by hiding behind an obstacle.

    ## Action Space
    ``Discrete(9)``: head for the centre of one of the 7x7 areas of the prey's Moore
    neighbourhood, index ``(dy + 1) * 3 + (dx + 1)``; 4 is the prey's own area.
    Anything outside 0..8 raises ``ValueError``.

    ## Observation Space
    ``Dict(state=Discrete(1176), neighbourhood=MultiBinary(27))``: the paper's state
    (area x direction sector of the predator x distance band, Sec. III-C) and the
    1-of-3 coded categories (obstacle / predator / empty) of the prey's 3x3 areas
    (Sec. III-B).

    ## Rewards
    The fear at the new distance ``d``: -5 (d < 0.1 l), -4 (< 0.25 l), -3 (< 0.3 l),
    -2 (< 0.4 l), -1 (< 0.5 l), else 0. ``world=WorldConfig(reward="reversed")``
    flips the sign (the paper's OCD test).

    ## Starting State
    Prey and predator on random free tiles, at most l/2 apart and in sight, drawn
    from the env's ``np_random`` (seed it with ``reset(seed=...)``).

    ## Episode End
    Terminated when the prey escapes (distance > escape distance, or hidden behind
    an obstacle); truncated by the ``max_episode_steps`` time limit (200 by default).
    ``info["reason"]`` says which.

    With ``backend="physics"``, ``action="wheels"`` replaces the action space by
    ``Box(2)`` in [-1, 1]: the prey's left and right wheel speeds as fractions of
    its wheel-speed limit, held for one decision period; ``observation="pose"`` adds ``pose``, a
    ``Box(6)`` of the prey's and predator's x, y (m) and heading (rad).

    ## Arguments
    * ``backend``: ``"hex"`` (the paper's discrete world) or ``"physics"`` (pymunk robots).
    * ``physics``: a :class:`~robotsim.physics.PhysicsConfig` (physics backend).
    * ``action``: ``"area"`` (Discrete(9), default) or ``"wheels"`` (physics only).
    * ``observation``: ``"discrete"`` (default) or ``"pose"`` (physics only).
    * ``map``: built-in map name or TOML path (shortcut for ``world.map``).
    * ``world``: a :class:`~robotsim.hexworld.WorldConfig`.
    * ``render_mode``: ``None`` or ``"rgb_array"``.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 8}  # noqa: RUF012

    def __init__(
        self,
        backend: str = "hex",
        map: str | None = None,
        world: WorldConfig | None = None,
        render_mode: str | None = None,
        physics: Any = None,
        action: str = "area",
        observation: str = "discrete",
    ) -> None:
        if backend not in BACKENDS:
            raise ValueError(f"unknown backend {backend!r}; choose one of {', '.join(BACKENDS)}")
        if action not in ACTION_MODES:
            raise ValueError(
                f"unknown action mode {action!r}; choose one of {', '.join(ACTION_MODES)}"
            )
        if observation not in OBSERVATION_MODES:
            raise ValueError(
                f"unknown observation mode {observation!r}; choose one of {', '.join(OBSERVATION_MODES)}"
            )
        if backend == "hex" and (
            action != "area" or observation != "discrete" or physics is not None
        ):
            raise ValueError(
                "action='wheels', observation='pose' and physics=... need backend='physics'"
            )
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"unknown render_mode {render_mode!r}; use None or 'rgb_array'")
        cfg = world or WorldConfig()
        # Time limits belong to the TimeLimit wrapper (max_episode_steps), not the world.
        cfg = dataclasses.replace(cfg, max_steps=0)
        if map is not None:
            cfg = dataclasses.replace(cfg, map=map)
        self.backend = backend
        self.world_config = cfg
        self.render_mode = render_mode
        self.action_mode = action
        self.observation_mode = observation
        if backend == "physics":
            from robotsim.physics import PhysicsConfig

            self.physics_config = physics or PhysicsConfig()
        obs: dict[str, spaces.Space[Any]] = {
            "state": spaces.Discrete(A.N_STATES),
            "neighbourhood": spaces.MultiBinary(A.NEIGHBOURHOOD_SIZE),
        }
        if observation == "pose":
            side = cfg.arena.side
            lo = np.array([0.0, 0.0, -np.pi] * 2, dtype=np.float64)
            hi = np.array([side, side, np.pi] * 2, dtype=np.float64)
            obs["pose"] = spaces.Box(lo, hi, dtype=np.float64)
        self.observation_space = spaces.Dict(obs)
        if action == "wheels":
            # normalised: -1..1 of the prey's wheel-speed limit, as deep-RL libraries expect
            self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float64)
        else:
            self.action_space = spaces.Discrete(A.N_ACTIONS)
        self._world: Any = None
        self._renderer: Any = None

    # -- Gymnasium API ---------------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, Any], dict[str, Any]]:
        super().reset(seed=seed)
        start = None
        if options:
            unknown = set(options) - {"start"}
            if unknown:
                raise ValueError(f"unknown reset option {sorted(unknown)[0]!r} (known: start)")
            start = options.get("start")
        if self.backend == "physics":
            from robotsim.physics import PhysicsWorld

            self._world = PhysicsWorld(self.world_config, self.physics_config, self.np_random)
        else:
            self._world = build_world(self.world_config, self.np_random)
        percept = self._world.reset(start)
        return self._obs(percept), self._info(percept)

    def step(self, action: Any) -> tuple[dict[str, Any], float, bool, bool, dict[str, Any]]:
        if self._world is None:
            raise RuntimeError("call reset() before step()")
        if self.action_mode == "wheels":
            a = np.asarray(action, dtype=np.float64)
            if a.shape != (2,):
                raise ValueError(f"a wheels action must have shape (2,), got {a.shape}")
            if not np.isfinite(a).all():
                raise ValueError(f"a wheels action must be finite, got {a.tolist()}")
            a = np.clip(a, -1.0, 1.0) * self.physics_config.prey.max_wheel_speed
            percept = self._world.step_wheels(float(a[0]), float(a[1]))
        else:
            percept = self._world.step(action)
        return (
            self._obs(percept),
            float(percept.reward),
            percept.terminated,
            False,
            self._info(percept),
        )

    def render(self) -> np.ndarray | None:
        if self.render_mode is None or self._world is None:
            return None
        from robotsim.render import render_rgb

        return render_rgb(self._world)

    # -- helpers -----------------------------------------------------------------------------
    @property
    def world(self) -> Any:
        """The current world (after ``reset``)."""
        if self._world is None:
            raise RuntimeError("call reset() first")
        return self._world

    def _obs(self, p: Percept) -> dict[str, Any]:
        out = {"state": np.int64(p.state), "neighbourhood": p.neighbourhood.astype(np.int8)}
        if self.observation_mode == "pose":
            prey, pred = self._world.robot_states()
            side = self.world_config.arena.side
            xy = np.clip([prey.x, prey.y, pred.x, pred.y], 0.0, side)
            out["pose"] = np.array(
                [xy[0], xy[1], _wrap(prey.heading), xy[2], xy[3], _wrap(pred.heading)],
                dtype=np.float64,
            )
        return out

    @staticmethod
    def _info(p: Percept) -> dict[str, Any]:
        return {
            "distance": p.distance,
            "fear": p.reward,
            "reason": p.reason.label,
            "prey_tile": p.prey_tile,
            "predator_tile": p.predator_tile,
        }


def _wrap(a: float) -> float:
    return float((a + np.pi) % (2 * np.pi) - np.pi)
