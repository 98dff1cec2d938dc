"""The Gymnasium interface: ``gymnasium.make("robotsim/PredatorAvoidance-v0")``."""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from robotsim import areas as A
from robotsim.config import ConfigError, from_mapping
from robotsim.hexworld import WorldConfig, build_world, start_tiles
from robotsim.percept import Percept
from robotsim.physics import PhysicsConfig, PhysicsWorld
from robotsim.physics import step as S
from robotsim.physics.sensors import range_readings
from robotsim.physics.step import vector_bounds
from robotsim.render import frame_of, render, render_rgb
from robotsim.style import RenderStyle
from robotsim.viewer import NoDisplayError, Viewer

BACKENDS = ("hex", "physics")
ACTION_MODES = ("area", "wheels")
OBSERVATION_MODES = ("discrete", "pose", "vector")
#: Longest wheel hold (s): one env step should not simulate minutes.
MAX_HOLD_TIME = 60.0
#: Fields of the ``vector`` observation before the neighbourhood bits and range readings.
VECTOR_FIELDS = (
    "prey_speed",
    "prey_turn_rate",
    "predator_distance",
    "predator_bearing_cos",
    "predator_bearing_sin",
    "closing_speed",
)


_NO_VECTOR = np.zeros(0, dtype=np.float32)  # the compiled observation's unused outputs
_NO_POSE = np.zeros(0)

#: Whether this process has said that ``render_mode="human"`` draws off-screen (it says so
#: once, however many envs it makes).
_OFF_SCREEN_SAID: list[bool] = []


class PredatorAvoidanceEnv(gym.Env[Any, Any]):
    """A prey escaping a predator whose closeness is felt as fear (Sec. III-A of the paper).

    **Description**

    A prey and a predator live on a hex-tiled square arena with obstacles. The
    predator always walks straight at the prey; the prey moves twice per predator
    move. The prey feels fear growing as the predator gets closer and escapes by
    getting far away (distance > l/2) or by hiding behind an obstacle.

    **Action Space**

    ``Discrete(9)``: head for the centre of one of the 7x7 areas of the prey's Moore
    neighbourhood, index ``(dy + 1) * 3 + (dx + 1)``; 4 is the prey's own area.
    Anything outside 0..8 raises ``ValueError``.

    **Observation Space**

    ``Dict(state=Discrete(1176), neighbourhood=MultiBinary(27))``: the paper's state
    (area x direction sector of the predator x distance band, Sec. III-C) and the
    1-of-3 coded categories (obstacle / predator / empty) of the prey's 3x3 areas
    (Sec. III-B).

    **Rewards**

    The fear at the new distance ``d``: -5 (d < 0.1 l), -4 (< 0.25 l), -3 (< 0.3 l),
    -2 (< 0.4 l), -1 (< 0.5 l), else 0. ``world=WorldConfig(reward="reversed")``
    flips the sign (the paper's OCD test).

    **Starting State**

    Prey and predator on random free tiles, at most l/2 apart and in sight, drawn
    from the env's ``np_random`` (seed it with ``reset(seed=...)``), or the tiles
    given with ``reset(options={"start": (prey_tile, predator_tile)})``, which must be
    a start the world would draw (an error says which condition fails; add
    ``"check_start": False`` to the options to place the robots on any two free tiles).
    In the physics world a start tile needs room for the robot (about 12% of the hex
    world's starts on the paper map lie too close to a wall or obstacle and are
    refused) and the line between the two tile centres must be clear.

    **Episode End**

    Terminated when the prey escapes (distance > escape distance, or hidden behind
    an obstacle); truncated by the ``max_episode_steps`` time limit (200 by default).
    ``info["reason"]`` says which. In the physics world ``info`` also has the
    episode's ``contact_time`` (s of the prey touching walls or obstacles) and
    ``touch_time`` (s of prey and predator touching).

    With ``backend="physics"``:

    * ``action="wheels"`` replaces the action space by ``Box(2)`` in [-1, 1] (float32):
      the prey's left and right wheel speeds as fractions of its wheel-speed limit,
      held for ``hold_time`` seconds (default: one control period, 1/30 s; at most 60 s),
      while the predator keeps chasing on its decision clock (one chase tile per
      ``decision_dt``). The prey's brake and waypoints are the area actions'; with
      wheels nothing stops the prey from driving into the predator or a wall (both
      are counted in ``info``). An episode of ``max_episode_steps`` steps is then that
      many holds long, so pass a larger ``max_episode_steps`` (500 holds of 0.2 s = 100 s).
    * ``observation="pose"`` adds ``pose``, a ``Box(6)`` of the prey's and predator's
      x, y (m) and heading (rad).
    * ``observation="vector"`` replaces the observation by one flat float32 ``Box``
      for RL libraries, with, in order:

      ===========  =======================================================  ==========
      index        field                                                    unit
      ===========  =======================================================  ==========
      0            prey forward speed (negative when reversing)              m/s
      1            prey turn rate, counter-clockwise                         rad/s
      2            distance between the body centres                         m
      3, 4         cos and sin of the predator's bearing in the prey's       -
                   frame (0 rad = straight ahead, counter-clockwise)
      5            closing speed (rate at which the distance shrinks)        m/s
      6 .. 32      the 27 neighbourhood bits (3x3 areas x obstacle /         0 or 1
                   predator / empty, as in ``discrete``)
      33 ..        ``physics.sensor.beams`` range readings: distance from    m
                   the prey's centre to the first wall or obstacle along
                   beam k (k = 0 ahead, counter-clockwise, evenly spaced),
                   ``physics.sensor.max_range`` when nothing is in range,
                   with ``physics.noise.range_sensor`` Gaussian noise
      ===========  =======================================================  ==========

      Values are clipped to the Box's bounds (speeds to 1.5x the top speeds).

    **Arguments**

    * ``backend``: ``"hex"`` (the paper's discrete world) or ``"physics"`` (pymunk robots).
    * ``physics``: a :class:`~robotsim.physics.config.PhysicsConfig` (physics backend).
    * ``action``: ``"area"`` (Discrete(9), default) or ``"wheels"`` (physics only).
    * ``hold_time``: seconds a wheels action is held, a positive multiple of
      ``physics.ctrl_dt`` (wheels only; default one control period).
    * ``observation``: ``"discrete"`` (default), ``"pose"`` or ``"vector"`` (physics only).
    * ``map``: built-in map name or TOML path (shortcut for ``world.map``).
    * ``world``: a :class:`~robotsim.hexworld.WorldConfig`.
    * ``render_mode``: ``None``, ``"rgb_array"`` (``render()`` returns the frame) or
      ``"human"`` (every ``reset`` and ``step`` draws it, with the HUD, in a window:
      :class:`robotsim.viewer.Viewer`, which needs pygame; without a display, as on a
      server or a CI runner, the env warns once and draws off-screen).
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 8}  # noqa: RUF012

    def __init__(
        self,
        backend: str = "hex",
        map: str | None = None,
        world: WorldConfig | None = None,
        render_mode: str | None = None,
        physics: Any = None,
        action: str = "area",
        observation: str = "discrete",
        hold_time: float | None = None,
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
            given = [f"{k}={v!r}" for k, v, plain in (("action", action, "area"),
                     ("observation", observation, "discrete")) if v != plain]  # fmt: skip
            if physics is not None:
                given.append("physics=...")
            raise ValueError(
                f"{' and '.join(given)} need{'s' if len(given) == 1 else ''} the robots: add "
                "backend='physics' (the default backend, 'hex', is the paper's grid)"
            )
        if hold_time is not None and action != "wheels":
            raise ConfigError("hold_time applies to action='wheels' only")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"unknown render_mode {render_mode!r}; use None, 'rgb_array' or 'human'"
            )
        if world is not None:
            world = world_config_of(world)
        cfg = world or WorldConfig()
        # Time limits belong to the TimeLimit wrapper (max_episode_steps), not the world.
        cfg = dataclasses.replace(cfg, max_steps=0)
        if map is not None:
            if world is not None and cfg.map != WorldConfig().map and str(map) != cfg.map:
                raise ValueError(
                    f"map={map!r} and world.map={cfg.map!r} disagree; give the map once"
                )
            if not isinstance(map, str | Path):
                raise ValueError(f"map must be a built-in map name or a map file path, got {map!r}")
            cfg = dataclasses.replace(cfg, map=str(map))
        self.backend = backend
        self.world_config = cfg
        self.render_mode = render_mode
        self.action_mode = action
        self.observation_mode = observation
        self.hold_ticks = 1
        if backend == "physics":
            ph = physics_config_of(physics)
            self.physics_config = ph
            if hold_time is not None:
                self.hold_ticks = _hold_ticks(hold_time, ph.ctrl_dt)
        # the arena as the world has it (a robot preset scales the physics world's map)
        self._side = cfg.arena.side * (self.physics_config.arena_scale if backend == "physics" else 1.0)
        obs: dict[str, spaces.Space[Any]] = {
            "state": spaces.Discrete(A.N_STATES),
            "neighbourhood": spaces.MultiBinary(A.NEIGHBOURHOOD_SIZE),
        }
        if observation == "pose":
            side = self._side
            lo = np.array([0.0, 0.0, -np.pi] * 2, dtype=np.float64)
            hi = np.array([side, side, np.pi] * 2, dtype=np.float64)
            obs["pose"] = spaces.Box(lo, hi, dtype=np.float64)
        self.observation_space: spaces.Space[Any]
        if observation == "vector":
            lo, hi = vector_bounds(self.physics_config, self._side)
            self.observation_space = spaces.Box(lo, hi, dtype=np.float32)
            self._vector_lo, self._vector_hi = lo, hi
        else:
            self.observation_space = spaces.Dict(obs)
        if action == "wheels":
            # normalised: -1..1 of the prey's wheel-speed limit, as deep-RL libraries expect
            self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        else:
            self.action_space = spaces.Discrete(A.N_ACTIONS)
        self._world: Any = None
        self._renderer: Any = None

    # -- Gymnasium API ---------------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, Any], dict[str, Any]]:
        """Start an episode (Gymnasium's ``reset``): a random start drawn with the env's
        ``np_random``, or ``options={"start": (prey_tile, predator_tile)}``; returns (obs, info)."""
        super().reset(seed=seed)
        start, check = None, True
        if options:
            unknown = set(options) - {"start", "check_start"}
            if unknown:
                raise ValueError(
                    f"unknown reset option {sorted(unknown)[0]!r} (known: start, check_start)"
                )
            start = options.get("start")
            check = options.get("check_start", True)
            if not isinstance(check, bool):
                raise ValueError(f"reset option check_start must be True or False, got {check!r}")
        # One world for the env's life (everything derived from the map is built once);
        # each reset draws from the env's generator, which seeding replaces.
        if self._world is None:
            if self.backend == "physics":

                self._world = PhysicsWorld(self.world_config, self.physics_config, self.np_random)
            else:
                self._world = build_world(self.world_config, self.np_random)
        self._world.rng = self.np_random
        if start is not None:
            where = f"reset option start {tuple(start_tiles(start))}"
            if (why := self._world.start_problem(start, placement_only=True)) is not None:
                raise ValueError(f"{where}: {why}")  # no option places robots there
            if check and (why := self._world.start_problem(start)) is not None:
                raise ValueError(
                    f"{where}: not a start this world draws: {why} "
                    "(options={'check_start': False} places the robots there anyway)"
                )
        percept = self._world.reset(start)
        if self.render_mode == "human":
            self.render()
        return self._obs(percept), self._info(percept)

    def step(self, action: Any) -> tuple[dict[str, Any], float, bool, bool, dict[str, Any]]:
        """One decision (an area action 0..8) or, with ``action="wheels"``, one held wheel
        command; returns (obs, reward, terminated, truncated, info) as Gymnasium's ``step``."""
        if self._world is None:
            raise RuntimeError("call reset() before step()")
        if self.action_mode == "wheels":
            raw = np.asarray(action)
            if raw.dtype.kind not in "fiu":
                raise ValueError(f"a wheels action must hold real numbers, got {action!r}")
            if raw.shape != (2,):
                raise ValueError(f"a wheels action must have shape (2,), got {raw.shape}")
            left, right = float(raw[0]), float(raw[1])
            if not (math.isfinite(left) and math.isfinite(right)):
                raise ValueError(f"a wheels action must be finite, got {[left, right]}")
            # clipped to -1..1, then scaled to the wheel-speed limit (rad/s)
            top = self.physics_config.prey.max_wheel_speed
            buffers = self._buffers()
            percept = self._world.step_wheels(
                min(max(left, -1.0), 1.0) * top, min(max(right, -1.0), 1.0) * top,
                self.hold_ticks, observe=buffers,
            )  # fmt: skip
        else:
            buffers = self._buffers()
            percept = self._world.step(action, observe=buffers) if buffers else self._world.step(action)
        if self.render_mode == "human":
            self.render()
        return (
            self._from_buffers(buffers) if buffers else self._obs(percept),
            float(percept.reward),
            percept.terminated,
            False,
            self._info(percept),
        )

    def render(self) -> np.ndarray | None:
        """The current frame as an RGB ``uint8`` array with ``render_mode="rgb_array"``;
        with ``"human"`` it is drawn in the window instead (``None``; also before ``reset``)."""
        if self.render_mode is None or self._world is None:
            return None
        if self.render_mode == "human":
            if self._renderer is None:
                style = RenderStyle(width=640, height=640, trail=0)
                try:
                    viewer: Viewer | None = Viewer(
                        style.width, style.height, self.metadata["render_fps"],
                        title=f"robotsim: {self.backend} world, map {self.world_config.map}",
                    )  # fmt: skip
                except NoDisplayError:  # a server or CI runner: as Gymnasium's own
                    # pygame envs do there, keep drawing, off-screen, and say so once
                    if not _OFF_SCREEN_SAID:
                        _OFF_SCREEN_SAID.append(True)
                        warnings.warn(
                            "render_mode='human': there is no display to open a window on, so "
                            "the frames are drawn off-screen (set DISPLAY, or run under "
                            "xvfb-run, to see them)",
                            RuntimeWarning, stacklevel=3,
                        )  # fmt: skip
                    viewer = None
                self._renderer = (viewer, style)
            viewer, style = self._renderer
            label = f"{self.backend} world, map {self.world_config.map}"
            frame = render(frame_of(self._world, label=label), style)
            if viewer is not None and not viewer.show(frame):
                self.close()  # the window was closed: stop drawing, keep stepping
                self.render_mode = None
            return None

        return render_rgb(self._world)

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_renderer"] = None  # a window does not travel; a copy opens its own
        return state

    def close(self) -> None:
        """Close the window of ``render_mode="human"`` (if open)."""
        if self._renderer is not None:
            if self._renderer[0] is not None:
                self._renderer[0].close()
            self._renderer = None

    # -- helpers -----------------------------------------------------------------------------
    @property
    def world(self) -> Any:
        """The current world (after ``reset``)."""
        if self._world is None:
            raise RuntimeError("call reset() first")
        return self._world

    def _vector(self, p: Percept) -> np.ndarray:
        return vector_observation(self._world, p.neighbourhood, self._vector_lo, self._vector_hi)

    def _obs(self, p: Percept) -> Any:
        if self.observation_mode != "discrete" and self._world._fast:
            return self._compiled_obs()
        if self.observation_mode == "vector":
            return self._vector(p)
        out = {"state": np.int64(p.state), "neighbourhood": p.neighbourhood.astype(np.int8)}
        if self.observation_mode == "pose":
            w = self._world
            if self.backend == "physics" and w.pose_faults:  # the prey's last pose fix
                (x, y, h), (qx, qy, qh) = w.fix_of(w.prey), w.fix_of(w.predator)
            else:
                prey, pred = w.robot_states()
                x, y, h, qx, qy, qh = prey.x, prey.y, prey.heading, pred.x, pred.y, pred.heading
            xy = np.clip([x, y, qx, qy], 0.0, self._side)
            out["pose"] = np.array(
                [xy[0], xy[1], _wrap(h), xy[2], xy[3], _wrap(qh)], dtype=np.float64
            )
        return out

    def _buffers(self) -> tuple[Any, ...]:
        """Fresh arrays the compiled step writes the pose or vector observation to (the
        same numbers and draws as ``_vector`` and ``_obs``, which pymunk's Python
        loop still uses), or ``()`` where it does not (the discrete observation: the
        percept is it; the Python loop)."""
        if self.observation_mode == "discrete" or not self._world._fast:
            return ()
        m, _ = self._world.compiled_tables
        state = np.empty(1, dtype=np.int64)
        nbh = np.empty(A.NEIGHBOURHOOD_SIZE, dtype=np.int8)
        ranges = np.empty(len(m.beams))
        if self.observation_mode == "vector":
            return S.OBS_VECTOR, state, nbh, np.empty(len(m.lo), dtype=np.float32), _NO_POSE, ranges
        return S.OBS_POSE, state, nbh, _NO_VECTOR, np.empty(6), ranges

    def _from_buffers(self, buffers: tuple[Any, ...]) -> Any:
        kind, state, nbh, vec, pose, _ = buffers
        if kind == S.OBS_VECTOR:
            return vec
        return {"state": state[0], "neighbourhood": nbh, "pose": pose}

    def _compiled_obs(self) -> Any:
        """The pose or vector observation after a reset, in one compiled call."""
        w = self._world
        m, r = w.compiled_tables
        st = w.state
        buffers = self._buffers()
        S.observation_one(
            w.kernel_handles, S.FUNCTIONS, w.pose_faults, st.fix, st.meta, st.faults, st.clock,
            w.kernel_generators, m, r, *buffers,
        )  # fmt: skip
        return self._from_buffers(buffers)

    def _info(self, p: Percept) -> dict[str, Any]:
        return percept_info(p, self._world if self.backend == "physics" else None)


def world_config_of(world: Any) -> WorldConfig:
    """``world`` as a :class:`~robotsim.hexworld.WorldConfig`: one, or a mapping of its
    fields (as under ``[world]`` in a TOML file)."""
    if isinstance(world, WorldConfig):
        return world
    if not isinstance(world, Mapping):
        raise ValueError(f"world must be a WorldConfig or a mapping of its fields, got {type(world).__name__}")
    return from_mapping(WorldConfig, world, where="world")


def physics_config_of(physics: Any) -> PhysicsConfig:
    """``physics`` as a :class:`~robotsim.physics.config.PhysicsConfig`: one, a mapping of
    its fields (as under ``[physics]`` in a TOML file), or None for the defaults."""
    if physics is None:
        return PhysicsConfig()
    if isinstance(physics, PhysicsConfig):
        return physics
    if not isinstance(physics, Mapping):
        raise ValueError(
            "physics must be a PhysicsConfig or a mapping of its fields (as under "
            f"[physics] in a TOML file), got {type(physics).__name__}"
        )
    return from_mapping(PhysicsConfig, physics, where="physics")


def vector_observation(
    w: Any, neighbourhood: np.ndarray, lo: np.ndarray, hi: np.ndarray, observer: str = "prey"
) -> np.ndarray:
    """The ``vector`` observation of a :class:`~robotsim.physics.world.PhysicsWorld` (the
    table in :class:`PredatorAvoidanceEnv`) through pymunk's Python API, clipped to
    ``lo``..``hi``; ``observer="predator"``: the same fields from the predator's side (its
    speed, turn rate and range readings, the prey's bearing and the closing speed as it
    senses them; ``neighbourhood`` then its mirrored one, :mod:`robotsim.multi`)."""
    if observer == "prey":
        me, other = w.prey, w.predator
        noisy = w.physics.noise.pose_on != "predator"  # the prey's own sensing
        x, y, h = w.sensed_pose(me, noisy)
        qx, qy, _ = w.sensed_pose(other, noisy)
    else:
        me, other = w.predator, w.prey
        noisy = w.physics.noise.pose_on != "prey"  # the predator's sensing
        x, y, h = w.sensed_pose(me, noisy, prey_sensing=False)
        qx, qy, _ = w.sensed_pose(other, noisy, prey_sensing=False)
    body, obody = me.body, other.body
    c, s = math.cos(h), math.sin(h)
    vx, vy = body.velocity
    ux, uy = obody.velocity
    dx, dy = qx - x, qy - y
    d = math.hypot(dx, dy)
    bc, bs = ((dx * c + dy * s) / d, (dy * c - dx * s) / d) if d > 0 else (1.0, 0.0)
    closing = -((ux - vx) * dx + (uy - vy) * dy) / d if d > 0 else 0.0
    ph = w.physics
    # the range sensor sits on the body: it reads from the true pose (the sensed one
    # until issue 26, which put pose noise into the ranges too)
    tx, ty, th = me.pose()
    ranges = range_readings(w.geometry.space, tx, ty, th, ph.sensor, ph.noise.range_sensor,
                            w.noise_rng, w.range_dropout(), w.fault_rng)  # fmt: skip
    head = [vx * c + vy * s, body.angular_velocity, d, bc, bs, closing]
    out = np.concatenate([head, neighbourhood, ranges]).astype(np.float32)
    return np.clip(out, lo, hi)


def percept_info(p: Percept, physics_world: Any = None) -> dict[str, Any]:
    """The env's ``info`` of a percept; with the physics world, its episode tallies too."""
    info = {
        "distance": p.distance,
        "fear": p.reward,
        "reason": p.reason.label,
        "prey_tile": p.prey_tile,
        "predator_tile": p.predator_tile,
    }
    if physics_world is not None:
        w = physics_world
        # this episode so far: seconds of prey contact with walls/obstacles and of
        # prey and predator touching
        info["contact_time"] = w.contact_time
        info["touch_time"] = w.touch_time
        if w.episode_draws:  # what this episode drew (plant, calibration, fault onsets)
            info["episode_draws"] = dict(w.episode_draws)
        if w.physics.faults:  # the faults acting now, with the time (s) each struck
            info["active_faults"] = w.active_faults()
    return info


def _hold_ticks(hold_time: float, ctrl_dt: float) -> int:
    """Control periods in a wheel hold; a ConfigError names ``hold_time`` when it is not a
    positive, finite multiple of the control period."""
    ok = isinstance(hold_time, int | float) and not isinstance(hold_time, bool)
    if not ok or not math.isfinite(hold_time) or hold_time <= 0:
        raise ConfigError(f"hold_time must be a positive number of seconds, got {hold_time!r}")
    ratio = hold_time / ctrl_dt
    if ratio < 1 - 1e-9 or abs(ratio - round(ratio)) > 1e-6:
        raise ConfigError(
            f"hold_time ({hold_time}) must be a whole multiple of physics.ctrl_dt ({ctrl_dt})"
        )
    if hold_time > MAX_HOLD_TIME:
        raise ConfigError(f"hold_time ({hold_time} s) must be at most {MAX_HOLD_TIME:g} s")
    return round(ratio)


def _wrap(a: float) -> float:
    return float((a + np.pi) % (2 * np.pi) - np.pi)
