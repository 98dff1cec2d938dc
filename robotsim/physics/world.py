"""PhysicsWorld: the predator-avoidance task with two pymunk differential-drive robots.

One action means what it means on the hex grid. At each decision the tiles the
hex world's prey would visit (:meth:`~robotsim.hexworld.WorldTables.prey_path`:
two single-tile moves toward the action's area centre, blocked -> the best free
neighbour, the rim and the predator's tile respected) become the prey's
waypoints, and the tile of the hex world's chase rule (one step along the hex line
toward the prey, the free neighbour closest to it when blocked) the predator's.
Each waypoint is the tile's centre pushed clear of walls and obstacles
(:class:`~robotsim.physics.space.MapGeometry`), so a robot never aims at a point it
cannot reach. Both robots are paced to arrive as the decision ends; the predator
stops at a standoff distance from the prey (the grid's "never onto the prey") and
the prey does not drive into the predator. Noise acts on top of this.

Time: ``sim_dt`` is the physics step, ``ctrl_dt`` the wheel-control period and
``decision_dt`` the brain's decision period. A decision runs in one numba call
(:mod:`robotsim.physics.kernel`).

The discretisation layer maps the (sensed) poses onto hex tiles and 7x7 areas, so
the brain gets the same :class:`~robotsim.percept.Percept` as in the hex world: the
state and neighbourhood come from the two tiles, the fear and the escape distance
from the distance between the body centres, and "hidden" from a pymunk segment
query between the centres against the obstacle shapes.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any, NamedTuple

import numpy as np
import pymunk

from robotsim import areas as A
from robotsim.config import ConfigError
from robotsim.hexgrid import HexGrid, hex_grid
from robotsim.hexworld import (
    WorldConfig,
    WorldTables,
    as_action,
    start_problem,
    start_tiles,
    world_tables,
)
from robotsim.interrupts import critical
from robotsim.maps import Map, MapError
from robotsim.percept import Percept, Termination
from robotsim.physics import chipmunk as C
from robotsim.physics import faults as F
from robotsim.physics import kernel as K
from robotsim.physics import step as S
from robotsim.physics.config import PhysicsConfig
from robotsim.physics.drive import RobotConfig, wrap_angle
from robotsim.physics.space import (
    CAT_OBSTACLE,
    CT_PREDATOR,
    CT_PREY,
    OBSTACLE_FILTER,
    SOLID_FILTER,
    Robot,
    build_space,
    map_geometry,
)

_TERMINATIONS = tuple(Termination)  # by code (an enum call costs more than the lookup)

#: A robot may be at most this many hex tiles across (the paper's moves are one tile).
MAX_ROBOT_TILES = 3


def scaled_grid(grid: HexGrid, scale: float) -> HexGrid:
    """``grid``'s map with every length times ``scale``, tiled alike (the same tiles,
    obstacles and lines of sight; ``scale`` 1: ``grid`` itself)."""
    if scale == 1.0:
        return grid
    m = grid.map
    arena = Map(
        name=m.name, side=m.side * scale, description=m.description,
        obstacles=tuple(tuple((x * scale, y * scale) for x, y in poly) for poly in m.obstacles),
    )  # fmt: skip
    return hex_grid(arena, grid.tiles_across)


class RobotState(NamedTuple):
    """Pose and wheel speeds of one robot."""

    x: float
    y: float
    heading: float
    w_left: float
    w_right: float


@dataclass(frozen=True)
class PhysicsSnapshot:
    """A read-only picture of the physics world, for rendering."""

    grid: HexGrid
    prey: RobotState
    predator: RobotState
    target: tuple[float, float]
    prey_radius: float
    predator_radius: float
    waypoints: tuple[tuple[float, float], ...] = ()


class PhysicsWorld:
    """Prey and predator robots in a pymunk space built from a :class:`~robotsim.maps.Map`.

    Same episode rules and the same :class:`~robotsim.percept.Percept` as :class:`~robotsim.hexworld.HexWorld`;
    ``step(action)`` runs one decision period, ``step_wheels`` drives the prey's wheels
    directly for a number of control periods.
    """

    compiled_step = True
    """Run a step (the waypoints, the chase, the control periods, the percept) as one
    compiled call (:func:`robotsim.physics.step.advance`); False: in Python around the
    compiled control periods, as before (the same numbers; a baseline for benchmarks)."""

    python_loop = not C.AVAILABLE
    """Run the control periods through pymunk's Python API instead of the compiled kernel
    (same numbers; set on an instance to compare, or where direct calls are unavailable)."""

    def __init__(
        self, config: WorldConfig, physics: PhysicsConfig, rng: np.random.Generator
    ) -> None:
        if not isinstance(config, WorldConfig) or not isinstance(physics, PhysicsConfig):
            raise TypeError(
                "PhysicsWorld needs a WorldConfig and a PhysicsConfig (from mappings: "
                f"robotsim.config.from_mapping), got {type(config).__name__} and "
                f"{type(physics).__name__}"
            )
        self.config = config
        self.physics = physics
        self.rng = rng
        self._derive()
        self.space: pymunk.Space | None = None
        self.prey: Robot | None = None
        self.predator: Robot | None = None
        self.state = K.KernelState(
            physics.latency_periods, physics.assumed_latency_periods, physics.latency_capacity,
            len(physics.faults),
        )
        """Everything the compiled step changes (the episode's counters and percept too:
        ``steps``, ``reason``, ``percept`` read it), so a batch can hold it as a row."""
        self.fault_rng: np.random.Generator = self.noise_rng
        """The generator of this episode's fault draws (pose dropouts, range dropouts):
        the episode's own (:func:`robotsim.physics.faults.episode_rng`) when the config
        is disturbed, else the noise generator (then never drawn from)."""
        self.episode_draws: dict[str, Any] = {}
        """What this episode drew (the plant's randomised values, calibration errors,
        fault onsets and wheels), flat keys to numbers or strings; empty when nothing is."""
        self.plant = (physics.prey, physics.predator)
        """This episode's robots as built (randomised when ``physics.randomise`` is on)."""
        self._params: K.Params | None = None
        self.on_tick: Callable[[PhysicsWorld], None] | None = None
        """Called after every control period (e.g. to record video frames); must not
        change the world."""
        self.predator_control: str = "chase"
        """How the predator moves: ``chase`` (the paper's scripted chase, keeping the
        standoff), ``tile`` (toward ``predator_goal``, a tile set before each decision) or
        ``wheels`` (its wheels at ``state.command[2:]``, rad/s): the last two are a
        predator played by a policy (:mod:`robotsim.multi`), with no standoff; set before
        ``reset``."""
        self.predator_goal: int = -1
        """The tile a ``tile``-controlled predator heads for this decision (-1: stay)."""

    def _derive(self) -> None:
        """Everything that follows from the configs (the map's parts cached across worlds)."""
        ph = self.physics
        self.grid = scaled_grid(self.config.grid, ph.arena_scale)
        self.side = self.grid.side
        widest = 2 * max(ph.prey.radius, ph.predator.radius)
        if widest > MAX_ROBOT_TILES * self.grid.width:
            raise ConfigError(
                f"robots {widest:g} m across are wider than {MAX_ROBOT_TILES} hex tiles of map "
                f"{self.grid.map.name!r} ({self.grid.width:.3g} m each), so a one-tile move has no "
                "meaning for them: use a larger map, fewer WorldConfig.tiles_across or smaller radii"
            )
        self.tables: WorldTables = world_tables(
            self.grid, self.config.start_max_distance, self.config.predator_wins_area
        )
        self.geometry = map_geometry(self.grid, ph.prey.radius, ph.clearance_margin)
        self.predator_geometry = map_geometry(self.grid, ph.predator.radius, ph.clearance_margin)
        self.clear = self.geometry.clear & self.predator_geometry.clear
        """Tiles where both robots fit (valid starts)."""
        ok = self.tables.start_ok & self.clear[:, None] & self.clear[None, :]
        self._start_prey = np.flatnonzero(ok.any(axis=1))
        if len(self._start_prey) and self.config.start_sampling == "pairs":
            self._start_prey = np.repeat(self._start_prey, ok[self._start_prey].sum(axis=1))
        if len(self._start_prey) == 0:
            radius = max(ph.prey.radius, ph.predator.radius)
            raise MapError(
                f"map {self.grid.map.name!r}: no start for robots of radius {radius} m: every free tile is "
                "closer than that to an obstacle or wall (or no two such tiles see each other)"
            )
        self._start_ok = ok
        self._levels = self.config.reward_levels
        self._escape = self.config.escape_distance * self.side
        self._prey_moves = 2 if self.config.schedule == "paper" else 1
        self._standoff = ph.standoff_for(self.grid.width)
        self._queries = self.geometry.space
        self._compiled: tuple[Any, Any] | None = None  # the compiled step's tables, on first use
        self._generators: tuple[Any, Any] | None = None  # (the generators, their typed list)

    # Pickled without what _derive() rebuilds and without the on_tick hook (often a
    # closure). The pymunk space is pickled with it; a copy taken at an episode start
    # continues bit for bit, one taken mid-episode may drift: Chipmunk's warm-start
    # impulses (drive joints, contacts) are not part of pymunk's pickled state.
    _DERIVED = frozenset(
        {"grid", "side", "tables", "geometry", "predator_geometry", "clear", "_start_prey",
         "_start_ok", "_levels", "_escape", "_prey_moves", "_standoff", "_queries", "_handles",
         "_compiled", "_generators"}
    )  # fmt: skip

    @property
    def rng(self) -> np.random.Generator:
        """The generator of the episodes' starts (tiles, the prey's heading).

        The disturbances (:class:`robotsim.physics.config.NoiseConfig`) draw from
        ``noise_rng``, a child of it (``rng.spawn``) made when the generator is set:
        the starts are the same whatever the noise, so conditions that differ only in
        their noise meet the same episodes (common random numbers), and at each level
        of one source the same normal draws are scaled."""
        return self._rng

    @rng.setter
    def rng(self, rng: np.random.Generator) -> None:
        if not isinstance(rng, np.random.Generator):
            raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        if getattr(self, "_rng", None) is not rng:
            self._rng = rng
            self.noise_rng: np.random.Generator = rng.spawn(1)[0]  # the disturbances' draws
            # the root of the episodes' own generators (faults, calibration, randomisation):
            # spawning from the noise generator leaves its draws as they are
            self._episode_root = self.noise_rng.spawn(1)[0]

    def __getstate__(self) -> dict[str, Any]:
        state = {k: v for k, v in self.__dict__.items() if k not in self._DERIVED}
        state["on_tick"] = None
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        old = {k: state.pop(k) for k in ("steps", "reason", "target", "percept", "_tick",
                                          "_destination", "_sensed_prey") if k in state}  # fmt: skip
        state.setdefault("predator_control", "chase")  # pickled before robotsim.multi
        state.setdefault("predator_goal", -1)
        self.__dict__.update(state)
        if not hasattr(self.state, "meta"):  # pickled before the counters moved into the state
            self.state.meta = np.array([old.get("_tick", 0), old.get("steps", 0),
                                        old.get("_destination", -1), 0, -1, -1], dtype=np.int64)  # fmt: skip
            self.state.seen = np.zeros(K.N_SEEN)
            if old.get("percept") is not None:
                self.percept = old["percept"]
            self._sensed_prey = old.get("_sensed_prey", (0.0, 0.0, 0.0))
            self.target = old.get("target", (0.0, 0.0))
        self._derive()
        if self.space is not None:
            self._bind()

    # -- episodes ---------------------------------------------------------------------------
    def reset(self, start: tuple[int, int] | None = None) -> Percept:
        """A fresh space with the robots at the centres of two start tiles (random or given)."""
        if start is None:
            for _ in range(1000):
                prey = int(self._start_prey[self.rng.integers(len(self._start_prey))])
                cand = np.flatnonzero(self._start_ok[prey])
                predator = int(cand[self.rng.integers(len(cand))])
                if self._in_sight(self.grid.centres[prey], self.grid.centres[predator]):
                    break
            else:  # pragma: no cover - only on maps with almost no valid start
                raise MapError(f"map {self.grid.map.name!r}: could not draw a start in sight")
        else:
            prey, predator = start_tiles(start)
            for name, tile in (("prey", prey), ("predator", predator)):
                if not 0 <= tile < self.grid.n_tiles or not self.clear[tile]:
                    raise ValueError(
                        f"start {name} tile {tile} is not a free tile with room for the robot"
                    )
            if prey == predator:
                raise ValueError("start: prey and predator cannot share a tile")
        ph = self.physics
        px, py = (float(v) for v in self.grid.centres[prey])
        qx, qy = (float(v) for v in self.grid.centres[predator])
        space = build_space(self.grid.map, ph.iterations, ph.collision_slop)
        prey_heading = float(self.rng.uniform(-math.pi, math.pi))
        draw = self._draw_episode()
        plant, model, pace = draw
        self.plant = plant
        self.prey = Robot(space, plant[0], px, py, prey_heading, CT_PREY)
        self.predator = Robot(space, plant[1], qx, qy, math.atan2(py - qy, px - qx), CT_PREDATOR)
        self.space = space
        noise = ph.noise
        scale = (
            1.0 + float(self.noise_rng.uniform(-noise.predator_speed, noise.predator_speed))
            if noise.predator_speed
            else 1.0
        )
        self._params = self._make_params(scale * pace, plant, model)
        self.state.reset(px, py, qx, qy)
        self.state.fix[:] = px, py, prey_heading, qx, qy, self.predator.body.angle
        self._bind()
        self.state.meta[:] = 0, 0, -1, 0, -1, -1
        self.target = (px, py)
        return self._observe(check_end=False)

    def step(self, action: int, *, observe: tuple[Any, ...] = ()) -> Percept:
        """One decision: the prey drives the hex world's move toward Moore cell ``action``
        (0..8). ``observe``: buffers the Gymnasium env's observation is written to in the
        same compiled call (the env's pose or vector observation; ignored on pymunk's
        Python loop)."""
        if action.__class__ is not int:
            action = as_action(action)
        if not 0 <= action < A.N_ACTIONS:
            raise ValueError(f"action must be an integer in 0..8 (a Moore cell), got {action!r}")
        self._check_running()
        if self._fast:
            return self._advance(action, 0.0, 0.0, 0, observe)
        p = self.percept
        assert p is not None
        self.target = A.action_target(p.prey_area, action, self.side)
        path = self.tables.prey_path(p.prey_tile, p.predator_tile, action, self._prey_moves)
        aim = self.geometry.aim
        s = self.state
        n = 0
        for tile in path:
            if n == 0 or tile != path[n - 1]:
                s.waypoints[0, n] = aim[tile]
                n += 1
        s.n_waypoints[0] = n
        s.index[0] = 0
        s.estimate[:] = self._sensed_prey
        self._destination = int(path[-1])
        self._tick = 0
        return self._run(self.physics.ticks, use_command=False)

    def step_wheels(
        self, w_left: float, w_right: float, ticks: int | None = None, *,
        observe: tuple[Any, ...] = (),
    ) -> Percept:  # fmt: skip
        """Drive the prey's wheels at (``w_left``, ``w_right``) rad/s for ``ticks`` control
        periods (default: one decision period); the predator keeps chasing. ``observe``:
        as for :meth:`step`."""
        for name, w in (("w_left", w_left), ("w_right", w_right)):
            if (
                isinstance(w, bool)
                or not isinstance(w, int | float | np.floating)
                or not math.isfinite(w)
            ):
                raise ValueError(f"wheel speed {name} must be a finite number, got {w!r}")
        n = self.physics.ticks if ticks is None else ticks
        limit = max(1, 10**6 // self.physics.substeps)
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or not 1 <= n <= limit:
            raise ValueError(
                f"ticks must be an integer in 1..{limit} (at most 10^6 physics steps), got {ticks!r}"
            )
        self._check_running()
        if self._fast:
            return self._advance(-1, float(w_left), float(w_right), int(n), observe)
        self.state.command[:2] = float(w_left), float(w_right)
        self._destination = -1
        return self._run(int(n), use_command=True)

    # -- the episode's counters and percept (kept in the state's arrays) ---------------------
    @property
    def steps(self) -> int:
        """Steps (decisions or wheel commands) taken in this episode."""
        return int(self.state.meta[K.M_STEPS])

    @steps.setter
    def steps(self, n: int) -> None:
        self.state.meta[K.M_STEPS] = n

    @property
    def reason(self) -> Termination:
        """Why the episode ended (``Termination.NONE`` while it runs)."""
        return _TERMINATIONS[self.state.meta[K.M_REASON]]

    @reason.setter
    def reason(self, reason: Termination) -> None:
        self.state.meta[K.M_REASON] = int(reason)

    @property
    def target(self) -> tuple[float, float]:
        """The point the last area action headed for (the start before one; for drawing)."""
        seen = self.state.seen
        return float(seen[K.S_TARGET_X]), float(seen[K.S_TARGET_Y])

    @target.setter
    def target(self, xy: tuple[float, float]) -> None:
        self.state.seen[K.S_TARGET_X], self.state.seen[K.S_TARGET_Y] = xy

    @property
    def percept(self) -> Percept | None:
        """The prey's last percept (``None`` before the first reset)."""
        meta, seen = self.state.meta, self.state.seen
        if meta[K.M_PREY_TILE] < 0:
            return None
        return self.tables.percept(
            int(meta[K.M_PREY_TILE]), int(meta[K.M_PRED_TILE]), float(seen[K.S_REWARD]),
            float(seen[K.S_DISTANCE]), self.reason, self.steps,
        )  # fmt: skip

    @percept.setter
    def percept(self, p: Percept) -> None:
        meta, seen = self.state.meta, self.state.seen
        meta[K.M_PREY_TILE], meta[K.M_PRED_TILE] = p.prey_tile, p.predator_tile
        meta[K.M_REASON], meta[K.M_STEPS] = int(p.reason), p.step
        seen[K.S_DISTANCE], seen[K.S_REWARD] = p.distance, p.reward

    @property
    def _tick(self) -> int:
        """The control period within the current decision period."""
        return int(self.state.meta[K.M_TICK])

    @_tick.setter
    def _tick(self, t: int) -> None:
        self.state.meta[K.M_TICK] = t

    @property
    def _destination(self) -> int:
        """The tile the prey's current move ends on (-1: a direct wheel command)."""
        return int(self.state.meta[K.M_DEST])

    @_destination.setter
    def _destination(self, tile: int) -> None:
        self.state.meta[K.M_DEST] = tile

    @property
    def _sensed_prey(self) -> tuple[float, float, float]:
        """The prey's pose as it sensed it at the last percept (its odometry's fix)."""
        seen = self.state.seen
        return float(seen[K.S_X]), float(seen[K.S_Y]), float(seen[K.S_H])

    @_sensed_prey.setter
    def _sensed_prey(self, pose: tuple[float, float, float]) -> None:
        self.state.seen[K.S_X], self.state.seen[K.S_Y], self.state.seen[K.S_H] = pose

    # -- internals -------------------------------------------------------------------------------
    @property
    def _fast(self) -> bool:
        """Whether a step runs as one compiled call (:func:`robotsim.physics.step.advance`):
        with Chipmunk's direct calls and no per-tick hook."""
        return (
            self.compiled_step and not self.python_loop and self.on_tick is None
            and self.predator_control == "chase"
        )  # fmt: skip

    @property
    def compiled_tables(self) -> tuple[Any, Any]:
        """The map's tables and the world's rules for the compiled step (built on first use,
        then kept; :func:`robotsim.physics.step.map_tables`, :func:`~robotsim.physics.step.rules`)."""
        if self._compiled is None:
            self._compiled = (S.map_tables(self), S.rules(self))
        return self._compiled

    @property
    def kernel_generators(self) -> Any:
        """This episode's noise and fault generators as the numba typed list the compiled
        step takes (made again when either generator changes)."""
        key = self._generators
        if key is None or key[0][0] is not self.noise_rng or key[0][1] is not self.fault_rng:
            key = self._generators = ((self.noise_rng, self.fault_rng),
                                      S.generators(self.noise_rng, self.fault_rng))  # fmt: skip
        return key[1]

    def _advance(
        self, action: int, w_left: float, w_right: float, ticks: int, obs: tuple[Any, ...] = ()
    ) -> Percept:
        """The compiled step (arguments already checked): area ``action``, or with
        ``action`` -1 the wheel command for ``ticks`` periods; ``obs``: (kind, state,
        neighbourhood, vector, pose, ranges) buffers the env's observation is written to
        in the same call (:func:`robotsim.physics.step.observation`)."""
        m, r = self.compiled_tables
        s, p = self.state, self._params
        with critical:  # an interrupt waits until the kernel (and its loading) is done
            S.advance_one(
                self._handles, S.FUNCTIONS, p, s.wheels, s.waypoints, s.n_waypoints, s.index,
                s.queue, s.queue_pos, s.acc, s.command, s.estimate, s.faults, s.clock, s.fix,
                s.meta, s.seen, self.kernel_generators, m, r, action, w_left, w_right, ticks,
                *(obs or S.NO_OBSERVATION),
            )  # fmt: skip
        percept = self.percept
        assert percept is not None
        return percept

    def _check_running(self) -> None:
        if self.space is None:
            raise RuntimeError("call reset() before step()")
        if self.reason:
            raise RuntimeError("the episode has ended; call reset() before step()")

    def _draw_episode(
        self,
    ) -> tuple[tuple[RobotConfig, RobotConfig], tuple[RobotConfig, RobotConfig], float]:
        """This episode's plant (the robots as built), the controllers' model of them and
        the predator's speed factor, drawn from the episode's own generator when the
        config is disturbed (and recorded in ``episode_draws``); the configured robots
        otherwise, with no draw."""
        ph = self.physics
        self.episode_draws = {}
        self.state.set_faults(F.fault_table((), ph.ctrl_dt, None)[0])
        if not ph.disturbed:
            self.fault_rng = self.noise_rng
            return (ph.prey, ph.predator), (ph.prey, ph.predator), 1.0
        ep = F.episode_rng(self._episode_root)
        self.fault_rng = ep
        draws = self.episode_draws
        rnd, cal = ph.randomise, ph.calibration
        plant = []
        for who, cfg in (("prey", ph.prey), ("predator", ph.predator)):
            if rnd.any and rnd.robots in (who, "both"):
                f = {k: float(ep.uniform(*getattr(rnd, k))) for k in rnd.KEYS[:5]}
                cfg = replace(
                    cfg, mass=cfg.mass * f["mass"], friction_force=cfg.friction_force * f["friction"],
                    friction_torque=cfg.friction_torque * f["friction"],
                    wheel_radius=cfg.wheel_radius * f["wheel_radius"],
                    wheel_base=cfg.wheel_base * f["wheel_base"],
                    max_wheel_speed=cfg.max_wheel_speed * f["top_speed"],
                )  # fmt: skip
                draws.update({f"{who}_{k}": v for k, v in f.items() if getattr(rnd, k) != (1.0, 1.0)})
            plant.append(cfg)
        pace = float(ep.uniform(*rnd.predator_speed)) if rnd.predator_speed != (1.0, 1.0) else 1.0
        if pace != 1.0:
            draws["predator_speed"] = pace
        model = []
        for who, nominal, cfg in (("prey", ph.prey, plant[0]), ("predator", ph.predator, plant[1])):
            er, eb = cal.wheel_radius, cal.wheel_base
            if cal.any and cal.robots in (who, "both"):
                if cal.draw == "episode":
                    er = float(ep.uniform(-abs(er), abs(er)))
                    eb = float(ep.uniform(-abs(eb), abs(eb)))
                draws[f"{who}_model_wheel_radius_error"] = er
                draws[f"{who}_model_wheel_base_error"] = eb
            else:
                er = eb = 0.0
            # the controller knows its robot as configured (not as this episode drew it)
            model.append(replace(cfg, wheel_radius=nominal.wheel_radius * (1.0 + er),
                                 wheel_base=nominal.wheel_base * (1.0 + eb)))  # fmt: skip
        if ph.faults:
            table, drawn = F.fault_table(ph.faults, ph.ctrl_dt, ep, A.FEAR_EDGES[0] * self.side)
            self.state.set_faults(table)
            for i, row in enumerate(drawn):
                draws.update({f"fault{i}_{k}": v for k, v in row.items()})
        return (plant[0], plant[1]), (model[0], model[1]), pace

    def _make_params(
        self,
        predator_scale: float,
        plant: tuple[RobotConfig, RobotConfig] | None = None,
        model: tuple[RobotConfig, RobotConfig] | None = None,
    ) -> K.Params:
        ph, c, noise = self.physics, self.physics.control, self.physics.noise
        a, b = plant or (ph.prey, ph.predator)
        ma, mb = model or (a, b)
        kinds = set(self.state.faults[:, F.F_KIND].astype(int).tolist())
        return K.Params(
            ph.sim_dt, ph.substeps, ph.ticks, ph.ctrl_dt, self.side,
            a.radius, a.wheel_radius, a.wheel_base, a.max_wheel_speed, a.max_wheel_accel,
            ma.top_speed, ma.top_turn_rate, ma.braking,
            b.radius, b.wheel_radius, b.wheel_base, b.max_wheel_speed * predator_scale,
            b.max_wheel_accel, mb.top_speed * predator_scale, mb.top_turn_rate * predator_scale,
            mb.braking,
            c.gain, c.turn_in_place, c.reach, c.arrive, c.reverse, c.predict_latency,
            c.brake_gap,
            self._standoff if self.predator_control == "chase" else 0.0,
            noise.wheel_speed, noise.slip_longitudinal, noise.slip_lateral, ph.latency_periods,
            noise.wheel_speed_on != "predator", noise.wheel_speed_on != "prey",
            noise.slip_on != "predator", noise.slip_on != "prey",
            ph.assumed_latency_periods, c.pose == "odometry",
            ma.turn_accel if c.turn_braking else 0.0, mb.turn_accel if c.turn_braking else 0.0,
            predator_scale if noise.predator_speed_paces else 1.0,
            ma.wheel_radius, ma.wheel_base, mb.wheel_radius, mb.wheel_base,
            bool(kinds & {F.WHEEL_AUTHORITY, F.WHEEL_STUCK}), F.LATENCY_SPIKE in kinds,
            bool(kinds & {F.POSE_FREEZE, F.POSE_DROPOUT}),
            bool((self.state.faults[:, F.F_TRIGGER] > 0).any()),
            self.predator_control == "wheels",
        )  # fmt: skip

    def _bind(self) -> None:
        """The C addresses of the space and the bodies, for the compiled kernel."""
        assert self.space is not None and self.prey is not None and self.predator is not None
        self._handles = np.array(
            [C.handle(o) for o in (self.space, self.prey.body, self.prey.control,
                                   self.predator.body, self.predator.control)],
            dtype=np.uintp,
        )  # fmt: skip

    def _plan_predator(self) -> None:
        """The predator's waypoint for this decision: the hex world's chase tile."""
        assert self.prey is not None and self.predator is not None
        s = self.state
        qx, qy, _ = self.predator.pose()
        s.index[1] = 0
        s.n_waypoints[1] = 1
        if self.config.schedule == "alternating" and not self.steps & 1:
            s.waypoints[1, 0] = qx, qy  # the predator moves every second decision
            return
        if self.predator_control != "chase":  # a policy's goal tile (or its wheels)
            goal = self.predator_goal
            here = self.grid.pose_to_tile(qx, qy)
            use = self.predator_control == "tile" and goal >= 0 and goal != here
            s.waypoints[1, 0] = self.predator_geometry.aim[goal] if use else (qx, qy)
            return
        if self.physics.noise.pose_on == "prey":
            px, py, _ = self.prey.pose()
            sqx, sqy = qx, qy
        else:  # the predator plans from the poses it senses
            px, py, _ = self.sensed_pose(self.prey, prey_sensing=False)
            sqx, sqy, _ = self.sensed_pose(self.predator, prey_sensing=False)
        q = self.grid.pose_to_tile(sqx, sqy)
        if self.physics.predator_chases == "destination" and self._destination >= 0:
            p = self._destination
        else:
            p = self.grid.pose_to_tile(px, py)
        nxt = int(self.tables.py_chase[q * self.grid.n_tiles + p])
        s.waypoints[1, 0] = (qx, qy) if nxt == q else self.predator_geometry.aim[nxt]

    def _run(self, n: int, use_command: bool) -> Percept:
        assert self.space is not None and self._params is not None
        s, p = self.state, self._params
        while n > 0:
            if self._tick == 0:
                self._plan_predator()
            chunk = min(n, p.ticks - self._tick)
            if self.on_tick is not None:
                chunk = 1
            if self.python_loop:
                K.run_ticks_python(
                    self.space, self.prey, self.predator, self._tick, chunk, p, s, use_command,
                    self.geometry.edges, self.noise_rng, self.fault_rng,
                )  # fmt: skip
            else:
                with critical:  # an interrupt waits until the kernel (and its loading) is done
                    K.run_ticks(
                        self._handles, K.FUNCTIONS, self._tick, chunk, p, s.wheels, s.waypoints,
                        s.n_waypoints, s.index, s.queue, s.queue_pos, s.acc, s.command,
                        use_command, self.geometry.edges, self.noise_rng, s.estimate,
                        s.faults, s.clock, s.fix, self.fault_rng,
                    )  # fmt: skip
            self._tick = (self._tick + chunk) % p.ticks
            n -= chunk
            if self.on_tick is not None:
                self.on_tick(self)
        self.steps += 1
        return self._observe(check_end=True)

    def sight_blocked_at(self) -> tuple[float, float] | None:
        """Where an obstacle first cuts the line from the predator's centre to the prey's
        (the point the "hidden" test hits), or ``None`` when the predator sees the prey."""
        assert self.prey is not None and self.predator is not None
        x, y, _ = self.prey.pose()
        qx, qy, _ = self.predator.pose()
        hit = self._queries.segment_query_first((qx, qy), (x, y), 0.0, OBSTACLE_FILTER)
        return None if hit is None else (float(hit.point.x), float(hit.point.y))

    def hidden_share(self, lines: int = 5, spread: float = 1.0, from_body: bool = False) -> float:
        """How much of the prey an obstacle hides from the predator: the share of ``lines``
        sight lines from the predator's centre to points spread across the prey's disc
        (perpendicular to the line between the centres, edge to edge) that an obstacle
        cuts. 1: the whole prey is hidden; a share below 1 with the centre hidden is a
        prey at an obstacle's corner (the "hidden" test uses the centre line alone).
        ``spread`` widens the disc the lines reach (2: twice the prey's radius, a prey
        hidden with room to spare). ``from_body``: the lines start from ``lines`` points
        across the predator's disc too (``lines`` squared lines; 1: no part of the
        predator sees any part of the prey)."""
        pairs = self._sight_lines(lines, spread, from_body)
        return sum(not self._in_sight(a, b) for a, b in pairs) / len(pairs) if pairs else 0.0

    def sight_depth(self, lines: int = 5) -> float:
        """How plainly an obstacle stands between the robots (m): over the ``lines``
        squared sight lines between points across the predator's and the prey's discs, the
        least length of line inside obstacles (from where it enters the first to where it
        leaves the last); 0 when any line is clear. A prey hidden just past an obstacle's
        corner has a small depth, one behind an obstacle's side a large one."""
        depth = math.inf
        for a, b in self._sight_lines(lines, 1.0, True):
            enter = self._queries.segment_query_first(a, b, 0.0, OBSTACLE_FILTER)
            leave = self._queries.segment_query_first(b, a, 0.0, OBSTACLE_FILTER)
            if enter is None or leave is None:
                return 0.0
            depth = min(depth, float((enter.point - leave.point).length))
        return 0.0 if depth == math.inf else depth

    def _sight_lines(
        self, lines: int, spread: float, from_body: bool
    ) -> list[tuple[tuple[float, float], tuple[float, float]]]:
        """Sight lines from points across the predator (its centre alone without
        ``from_body``) to points across ``spread`` x the prey's disc, perpendicular to the
        line between the centres; none when the centres coincide."""
        assert self.prey is not None and self.predator is not None
        x, y, _ = self.prey.pose()
        qx, qy, _ = self.predator.pose()
        d = math.hypot(x - qx, y - qy)
        if d == 0.0:
            return []
        nx, ny = -(y - qy) / d, (x - qx) / d
        span = [2 * i / (lines - 1) - 1 for i in range(lines)] if lines > 1 else [0.0]
        r = spread * self.physics.prey.radius
        eyes = [u * self.physics.predator.radius for u in span] if from_body else [0.0]
        return [((qx + nx * e, qy + ny * e), (x + nx * u * r, y + ny * u * r))
                for e in eyes for u in span]  # fmt: skip

    def start_problem(self, start: tuple[int, int], placement_only: bool = False) -> str | None:
        """Why ``start = (prey, predator)`` is not a start this world draws (``None``: it
        is one): the hex world's conditions (free, distinct, in sight, at most
        ``start_max_distance`` l apart), room for each robot on its tile, and a clear
        line between the two tile centres. ``placement_only``: only what :meth:`reset`
        itself refuses (free, distinct tiles with room for the robots)."""
        prey, predator = start_tiles(start)
        for name, tile in (("prey", prey), ("predator", predator)):
            if 0 <= tile < self.grid.n_tiles and not self.grid.obstacle[tile] and not self.clear[tile]:
                return (f"the {name} tile {tile} has no room for the robots (it lies closer than "
                        "a robot's radius to a wall or an obstacle)")  # fmt: skip
        why = start_problem(self.grid, self.tables, self.config.start_max_distance,
                            (prey, predator), placement_only)  # fmt: skip
        if why is None and not placement_only and not self._in_sight(self.grid.centres[prey], self.grid.centres[predator]):
            why = f"an obstacle cuts the line between the centres of tiles {prey} and {predator}"
        return why

    def _in_sight(self, a: Any, b: Any) -> bool:
        hit = self._queries.segment_query_first(
            (float(a[0]), float(a[1])), (float(b[0]), float(b[1])), 0.0, OBSTACLE_FILTER
        )
        return hit is None

    def sensed_pose(
        self, robot: Robot, noisy: bool = True, prey_sensing: bool = True
    ) -> tuple[float, float, float]:
        """The pose as sensed (pose-sensing noise added unless not ``noisy``): by the
        prey's sensing (``prey_sensing``), from its last pose fix when a pose fault can
        hold one back (:meth:`fix_of`); by the predator's, from the true pose."""
        x, y, h = self.fix_of(robot) if prey_sensing else robot.pose()
        n = self.physics.noise
        if not noisy:
            return x, y, h
        if n.pose_position:
            dx, dy = self.noise_rng.normal(0.0, n.pose_position, 2)
            x, y = x + float(dx), y + float(dy)
        if n.pose_heading:
            h += float(self.noise_rng.normal(0.0, n.pose_heading))
        return x, y, h

    @property
    def pose_faults(self) -> bool:
        """Whether this episode has a fault that holds back the prey's pose fixes."""
        return self._params is not None and self._params.pose_faults

    def fix_of(self, robot: Robot) -> tuple[float, float, float]:
        """The pose of ``robot`` in the prey's last pose fix: its true pose unless a pose
        fault (freeze, dropout) held the fix back."""
        if not self.pose_faults:
            return robot.pose()
        f = self.state.fix
        i = 0 if robot is self.prey else 3
        return float(f[i]), float(f[i + 1]), float(f[i + 2])

    def struck_times(self) -> dict[str, float]:
        """When (s) each configured fault struck this episode so far (NaN: not yet, or never)."""
        return F.struck_times(self.state.faults, len(self.physics.faults), self.physics.ctrl_dt)

    def range_dropout(self) -> float:
        """The probability that a range beam drops out now (an active ``range_dropout``)."""
        rows = F.active(self.state.faults, F.RANGE_DROPOUT, int(self.state.clock[0]))
        return float(rows[:, F.F_MAG].max()) if len(rows) else 0.0

    def active_faults(self) -> list[tuple[str, float]]:
        """The faults acting now, each with the simulated time (s) it struck."""
        t = int(self.state.clock[0])
        names = {v: k for k, v in F.KIND_CODE.items()}
        return [(names[int(r[F.F_KIND])], float(r[F.F_START]) * self.physics.ctrl_dt)
                for r in self.state.faults
                if r[F.F_KIND] and r[F.F_START] <= t < r[F.F_END]]  # fmt: skip

    def _observe(self, check_end: bool) -> Percept:
        assert self.prey is not None and self.predator is not None
        x, y, _ = self.prey.pose()
        qx, qy, _ = self.predator.pose()
        distance = math.hypot(x - qx, y - qy)
        reason = Termination.NONE
        if check_end:
            if distance > self._escape:
                reason = Termination.ESCAPED_DISTANCE
            elif not self._in_sight((x, y), (qx, qy)):
                reason = Termination.ESCAPED_HIDDEN
            elif self.steps == self.config.max_steps:
                reason = Termination.TIMEOUT
            self.reason = reason
        noisy = self.physics.noise.pose_on != "predator"
        sensed = self.sensed_pose(self.prey, noisy)  # the prey's sensing
        self._sensed_prey = sensed
        sqx, sqy, _ = self.sensed_pose(self.predator, noisy)
        meta, seen = self.state.meta, self.state.seen
        meta[K.M_PREY_TILE] = self.grid.pose_to_tile(sensed[0], sensed[1])
        meta[K.M_PRED_TILE] = self.grid.pose_to_tile(sqx, sqy)
        seen[K.S_DISTANCE] = distance
        seen[K.S_REWARD] = self._levels[A.fear_band_of(distance, self.side)]
        percept = self.percept
        assert percept is not None
        return percept

    # -- what the fused engine (scenarios.engines.physics) reads -----------------------------------
    @property
    def prey_moves(self) -> int:
        """Single-tile moves of the prey per decision (2 on the paper's schedule)."""
        return self._prey_moves

    @property
    def sensed_prey(self) -> tuple[float, float, float]:
        """The prey's pose (x, y, heading) as it sensed it at the last percept."""
        return self._sensed_prey

    @property
    def escape_radius(self) -> float:
        """The escape distance (m) between the body centres."""
        return float(self._escape)

    @property
    def kernel_params(self) -> K.Params:
        """This episode's kernel parameters (after :meth:`reset`)."""
        if self._params is None:
            raise RuntimeError("call reset() first")
        return self._params

    @property
    def kernel_handles(self) -> np.ndarray:
        """The C addresses of the space and the four bodies (after :meth:`reset`); valid
        while this episode's space lives."""
        return self._handles

    def obstacle_shape_handles(self) -> np.ndarray:
        """The C addresses of the obstacle shapes the line-of-sight test queries (the map's
        static query space, which lives as long as this world's geometry)."""
        return np.array(
            [C.shape_handle(sh) for sh in self._queries.shapes if sh.filter.categories & CAT_OBSTACLE],
            dtype=np.uintp,
        )

    def reward_of_distance(self, distance: float) -> float:
        """The fear (reward) at a distance (m) between the body centres."""
        return float(self._levels[A.fear_band_of(distance, self.side)])

    # -- views -----------------------------------------------------------------------------------
    @property
    def contacts(self) -> int:
        """Times the prey came into contact with an obstacle this episode (walls not counted)."""
        return int(self.state.acc[K.ACC_OBSTACLE_CONTACTS])

    @property
    def contact_time(self) -> float:
        """Seconds of this episode with the prey touching a wall or obstacle."""
        return float(self.state.acc[K.ACC_CONTACT])

    @property
    def touch_time(self) -> float:
        """Seconds of this episode with the prey and the predator touching."""
        return float(self.state.acc[K.ACC_TOUCH])

    @property
    def min_gap(self) -> float:
        """The smallest gap (m) between the two bodies this episode (inf before a step)."""
        return float(self.state.acc[K.ACC_MIN_GAP])

    def robot_states(self) -> tuple[RobotState, RobotState]:
        """Pose (heading wrapped to (-pi, pi]) and wheel speeds of the prey and the predator."""
        assert self.prey is not None and self.predator is not None
        w = self.state.wheels
        (x, y, h), (qx, qy, qh) = self.prey.pose(), self.predator.pose()
        return (
            RobotState(x, y, wrap_angle(h), float(w[0, 0]), float(w[0, 1])),
            RobotState(qx, qy, wrap_angle(qh), float(w[1, 0]), float(w[1, 1])),
        )

    def snapshot(self) -> PhysicsSnapshot:
        """Everything a frame shows (the robots, the target, the areas), for the renderer."""
        prey, pred = self.robot_states()
        s = self.state
        return PhysicsSnapshot(
            self.grid,
            prey,
            pred,
            self.target,
            self.physics.prey.radius,
            self.physics.predator.radius,
            tuple((float(x), float(y)) for x, y in s.waypoints[0, : s.n_waypoints[0]]),
        )

    def penetration(self) -> float:
        """Deepest overlap (m) of either robot with an obstacle or wall (0 when none)."""
        assert self.space is not None and self.prey is not None and self.predator is not None
        deepest = 0.0
        for robot in (self.prey, self.predator):
            x, y, _ = robot.pose()
            hit = self.space.point_query_nearest((x, y), robot.cfg.radius, SOLID_FILTER)
            if hit is not None:
                deepest = max(deepest, robot.cfg.radius - hit.distance)
        return deepest
