"""PhysicsWorld: the predator-avoidance task with two pymunk differential-drive robots.

The arena's walls and the map's obstacles are static pymunk polygons (concave
obstacles are split into convex pieces); prey and predator are dynamic circles.
Each robot is driven like pymunk's top-down "tank" example: a kinematic control
body is tied to the robot by a pivot joint and a gear joint whose ``max_force``
plays ground friction, and the controller sets the control body's velocity from
the wheel speeds. The constraint solver then moves the robot together with the
contact constraints, so a wall stops it (overwriting ``body.velocity`` each step
instead lets a fast robot pass through a wall; a test shows both).

Time: ``sim_dt`` is the physics step, ``ctrl_dt`` the wheel-control period (a
multiple of it) and ``decision_dt`` the brain's decision period (a multiple of
``ctrl_dt``). Per decision the prey heads for the action's target area centre;
the predator steers straight at the prey at half the prey's top speed.

The discretisation layer maps the (sensed) poses onto hex tiles and 7x7 areas, so
the brain gets the same :class:`~robotsim.percept.Percept` as in the hex world:
the state and neighbourhood come from the two tiles, the fear and the escape
distance from the distance between the body centres, and "hidden" from a pymunk
segment query between the centres against the obstacle shapes.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
import pymunk
import pymunk.autogeometry

from robotsim import areas as A
from robotsim.config import ConfigError, check_range
from robotsim.drive import HeadingControl, RobotConfig, head_for, limit_wheels, wheels_to_twist
from robotsim.hexgrid import HexGrid
from robotsim.hexworld import WorldConfig, WorldTables, world_tables
from robotsim.maps import Map, MapError
from robotsim.percept import Percept, Termination

# Collision categories.
CAT_ROBOT, CAT_OBSTACLE, CAT_WALL = 0b001, 0b010, 0b100
CT_PREY, CT_PREDATOR, CT_OBSTACLE, CT_WALL = 1, 2, 3, 4
OBSTACLE_FILTER = pymunk.ShapeFilter(mask=CAT_OBSTACLE)
SOLID_FILTER = pymunk.ShapeFilter(mask=CAT_OBSTACLE | CAT_WALL)


@dataclass(frozen=True)
class NoiseConfig:
    """Seeded disturbances, all zero by default."""

    wheel_speed: float = 0.0
    """Std of multiplicative wheel-speed noise, per wheel per control period."""
    slip_longitudinal: float = 0.0
    """Forward speed lost to slip: a fraction U[0, this] per control period."""
    slip_lateral: float = 0.0
    """Sideways slip velocity: N(0, this x forward speed) per control period."""
    pose_position: float = 0.0
    """Std (m) of the sensed x and y, applied before discretisation."""
    pose_heading: float = 0.0
    """Std (rad) of the sensed heading."""
    latency: int = 0
    """Actuation latency: wheel commands take effect this many control periods later."""
    predator_speed: float = 0.0
    """Predator top speed x (1 + U[-this, this]), drawn per episode."""

    def __post_init__(self) -> None:
        for name in ("wheel_speed", "slip_lateral", "pose_position", "pose_heading"):
            check_range(self, name, 0.0)
        check_range(self, "slip_longitudinal", 0.0, 1.0)
        check_range(self, "predator_speed", 0.0, 0.99)
        check_range(self, "latency", 0, 1000)

    @property
    def any(self) -> bool:
        return any(getattr(self, f) for f in self.__dataclass_fields__)


@dataclass(frozen=True)
class PhysicsConfig:
    """The physics world: time steps, the two robots, control and noise."""

    sim_dt: float = 1.0 / 120.0
    """Physics time step (s)."""
    ctrl_dt: float = 1.0 / 30.0
    """Wheel-control period (s): a multiple of ``sim_dt``."""
    decision_dt: float = 0.5
    """Brain decision period (s): a multiple of ``ctrl_dt``. At 1 m/s the prey
    covers ~2 hex tiles per decision, as in the hex world."""
    prey: RobotConfig = field(default_factory=RobotConfig)
    predator: RobotConfig = field(default_factory=lambda: RobotConfig(max_wheel_speed=16.5))
    """Half the prey's top speed by default (the paper's prey moves twice as often)."""
    control: HeadingControl = field(default_factory=HeadingControl)
    noise: NoiseConfig = field(default_factory=NoiseConfig)
    iterations: int = 10
    """Constraint-solver iterations per step."""
    penetration_tolerance: float = 0.03
    """Deepest allowed overlap of a robot with an obstacle or wall (m), checked in tests."""

    def __post_init__(self) -> None:
        check_range(self, "sim_dt", 0.0, 1.0, low_open=True)
        check_range(self, "ctrl_dt", 0.0, low_open=True)
        check_range(self, "decision_dt", 0.0, low_open=True)
        check_range(self, "iterations", 1, 1000)
        for outer, inner, a, b in (
            ("ctrl_dt", "sim_dt", self.ctrl_dt, self.sim_dt),
            ("decision_dt", "ctrl_dt", self.decision_dt, self.ctrl_dt),
        ):
            ratio = a / b
            if ratio < 1 - 1e-9 or abs(ratio - round(ratio)) > 1e-6:
                raise ConfigError(
                    f"PhysicsConfig.{outer} ({a}) must be a whole multiple of {inner} ({b}); ratio {ratio:.6g}"
                )

    @property
    def substeps(self) -> int:
        """Physics steps per control period."""
        return round(self.ctrl_dt / self.sim_dt)

    @property
    def ticks(self) -> int:
        """Control periods per decision."""
        return round(self.decision_dt / self.ctrl_dt)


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


def convex_pieces(poly: tuple[tuple[float, float], ...]) -> list[list[tuple[float, float]]]:
    """A simple polygon as convex pieces (pymunk polygons must be convex)."""
    pts = list(poly)
    area2 = sum(
        pts[i][0] * pts[(i + 1) % len(pts)][1] - pts[(i + 1) % len(pts)][0] * pts[i][1]
        for i in range(len(pts))
    )
    if area2 < 0:
        pts = pts[::-1]  # counter-clockwise
    hull = pymunk.autogeometry.to_convex_hull(pts, 1e-9)
    if len(hull) - 1 == len(pts):
        return [pts]
    pieces = pymunk.autogeometry.convex_decomposition([*pts, pts[0]], 0.0)
    return [[(float(v.x), float(v.y)) for v in piece[:-1]] for piece in pieces]


class _Robot:
    """A dynamic circle driven through a kinematic control body (pivot + gear joints)."""

    def __init__(
        self, space: pymunk.Space, cfg: RobotConfig, x: float, y: float, heading: float, ctype: int
    ) -> None:
        self.cfg = cfg
        self.body = pymunk.Body(cfg.mass, pymunk.moment_for_circle(cfg.mass, 0.0, cfg.radius))
        self.body.position = (x, y)
        self.body.angle = heading
        shape = pymunk.Circle(self.body, cfg.radius)
        shape.friction = 0.3
        shape.elasticity = 0.0
        shape.collision_type = ctype
        shape.filter = pymunk.ShapeFilter(
            categories=CAT_ROBOT, mask=CAT_OBSTACLE | CAT_WALL | CAT_ROBOT
        )
        self.control = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        self.control.position = (x, y)
        pivot = pymunk.PivotJoint(self.control, self.body, (0.0, 0.0), (0.0, 0.0))
        pivot.max_bias = 0.0  # no positional correction: the joint only matches velocities
        pivot.max_force = cfg.friction_force
        gear = pymunk.GearJoint(self.control, self.body, 0.0, 1.0)
        gear.error_bias = 0.0
        gear.max_bias = 0.0
        gear.max_force = cfg.friction_torque
        space.add(self.body, shape, self.control, pivot, gear)
        self.shape = shape
        self.wheels = (0.0, 0.0)

    def pose(self) -> tuple[float, float, float]:
        p = self.body.position
        return float(p.x), float(p.y), float(self.body.angle)

    def drive(self, w_left: float, w_right: float, slip_long: float, slip_lat: float) -> None:
        """Set the control body's velocity from wheel speeds (rad/s) and slip."""
        v, omega = wheels_to_twist(w_left, w_right, self.cfg.wheel_radius, self.cfg.wheel_base)
        v_fwd = v * (1.0 - slip_long)
        a = self.body.angle
        c, s = math.cos(a), math.sin(a)
        lat = slip_lat * v
        self.control.velocity = (v_fwd * c - lat * s, v_fwd * s + lat * c)
        self.control.angular_velocity = omega


def _build_space(arena: Map, iterations: int) -> pymunk.Space:
    space = pymunk.Space(threaded=False)
    space.iterations = iterations
    side, t = arena.side, max(1.0, arena.side * 0.1)
    walls = [
        [(-t, -t), (side + t, -t), (side + t, 0.0), (-t, 0.0)],
        [(-t, side), (side + t, side), (side + t, side + t), (-t, side + t)],
        [(-t, 0.0), (0.0, 0.0), (0.0, side), (-t, side)],
        [(side, 0.0), (side + t, 0.0), (side + t, side), (side, side)],
    ]
    for w in walls:
        shape = pymunk.Poly(space.static_body, w)
        shape.collision_type = CT_WALL
        shape.filter = pymunk.ShapeFilter(categories=CAT_WALL)
        shape.friction = 0.3
        space.add(shape)
    for poly in arena.obstacles:
        for piece in convex_pieces(poly):
            shape = pymunk.Poly(space.static_body, piece)
            shape.collision_type = CT_OBSTACLE
            shape.filter = pymunk.ShapeFilter(categories=CAT_OBSTACLE)
            shape.friction = 0.3
            space.add(shape)
    return space


def clearance_mask(grid: HexGrid, radius: float) -> np.ndarray:
    """Tiles whose centre is at least ``radius`` from every obstacle and wall."""
    space = _build_space(grid.map, 10)
    ok = np.zeros(grid.n_tiles, dtype=np.bool_)
    for i, (x, y) in enumerate(grid.centres):
        hit = space.point_query_nearest((float(x), float(y)), radius, SOLID_FILTER)
        ok[i] = hit is None
    return ok


class PhysicsWorld:
    """Prey and predator robots in a pymunk space built from a :class:`~robotsim.maps.Map`.

    Same episode rules and the same :class:`Percept` as :class:`~robotsim.hexworld.HexWorld`;
    ``step(action)`` runs one decision period.
    """

    def __init__(
        self, config: WorldConfig, physics: PhysicsConfig, rng: np.random.Generator
    ) -> None:
        if not isinstance(rng, np.random.Generator):
            raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        self.config = config
        self.physics = physics
        self.rng = rng
        self._derive()
        self.space: pymunk.Space | None = None
        self.prey: _Robot | None = None
        self.predator: _Robot | None = None
        self.steps = 0
        self.reason = Termination.NONE
        self.target = (0.0, 0.0)
        self.contacts = 0
        self.percept: Percept | None = None
        self._queue: deque[tuple[float, float]] = deque()
        self._predator_scale = 1.0
        self.on_tick: Callable[[PhysicsWorld], None] | None = None
        """Called after every control period (e.g. to record video frames); must not
        change the world."""

    def _derive(self) -> None:
        """Everything that follows from the configs: tables, clearance, start pairs."""
        self.grid = self.config.grid
        self.side = self.grid.side
        self.tables: WorldTables = world_tables(
            self.grid, self.config.start_max_distance, self.config.predator_wins_area
        )
        radius = max(self.physics.prey.radius, self.physics.predator.radius)
        self.clear = clearance_mask(self.grid, radius * 1.05)
        ok = self.tables.start_ok & self.clear[:, None] & self.clear[None, :]
        self._start_prey = np.flatnonzero(ok.any(axis=1))
        if len(self._start_prey) == 0:
            raise MapError(
                f"map {self.grid.map.name!r}: no start for robots of radius {radius} m: every free tile is "
                "closer than that to an obstacle or wall (or no two such tiles see each other)"
            )
        self._start_ok = ok
        self._levels = self.config.reward_levels
        self._escape = self.config.escape_distance * self.side

    # Pickled without what _derive() rebuilds, and without the on_tick hook (often a
    # closure). The pymunk space is pickled with it; a copy taken at an episode start
    # continues bit for bit, one taken mid-episode may drift: Chipmunk's warm-start
    # impulses (drive joints, contacts) are not part of pymunk's pickled state.
    _DERIVED = frozenset(
        {"grid", "side", "tables", "clear", "_start_prey", "_start_ok", "_levels", "_escape"}
    )

    def __getstate__(self) -> dict[str, Any]:
        state = {k: v for k, v in self.__dict__.items() if k not in self._DERIVED}
        state["on_tick"] = None
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._derive()

    # -- episodes ---------------------------------------------------------------------------
    def reset(self, start: tuple[int, int] | None = None) -> Percept:
        """A fresh space with the robots at the centres of two start tiles (random or given)."""
        if start is None:
            for _ in range(1000):
                prey = int(self._start_prey[self.rng.integers(len(self._start_prey))])
                cand = np.flatnonzero(self._start_ok[prey])
                predator = int(cand[self.rng.integers(len(cand))])
                if self._physical_sight(prey, predator):
                    break
            else:  # pragma: no cover - only on maps with almost no valid start
                raise MapError(f"map {self.grid.map.name!r}: could not draw a start in sight")
        else:
            prey, predator = (int(v) for v in start)
            for name, tile in (("prey", prey), ("predator", predator)):
                if not 0 <= tile < self.grid.n_tiles or not self.clear[tile]:
                    raise ValueError(
                        f"start {name} tile {tile} is not a free tile with room for the robot"
                    )
            if prey == predator:
                raise ValueError("start: prey and predator cannot share a tile")
        px, py = self.grid.centres[prey]
        qx, qy = self.grid.centres[predator]
        space = _build_space(self.grid.map, self.physics.iterations)
        prey_heading = float(self.rng.uniform(-math.pi, math.pi))
        self.prey = _Robot(space, self.physics.prey, float(px), float(py), prey_heading, CT_PREY)
        self.predator = _Robot(
            space,
            self.physics.predator,
            float(qx),
            float(qy),
            math.atan2(py - qy, px - qx),
            CT_PREDATOR,
        )
        self.contacts = 0
        # A bound method, not a closure: the world (space included) stays picklable.
        space.on_collision(CT_PREY, CT_OBSTACLE, begin=self._count_contact)
        self.space = space
        noise = self.physics.noise
        self._predator_scale = 1.0 + (
            float(self.rng.uniform(-noise.predator_speed, noise.predator_speed))
            if noise.predator_speed
            else 0.0
        )
        self._queue = deque([(0.0, 0.0)] * noise.latency)
        self.steps = 0
        self.reason = Termination.NONE
        self.target = (float(px), float(py))
        self.percept = self._observe(check_end=False)
        return self.percept

    def step(self, action: int) -> Percept:
        """One decision: the prey heads for the centre of Moore cell ``action`` (0..8)."""
        from robotsim.hexworld import _as_action

        if action.__class__ is not int:
            action = _as_action(action)
        if not 0 <= action < A.N_ACTIONS:
            raise ValueError(f"action must be an integer in 0..8 (a Moore cell), got {action!r}")
        self._check_running()
        assert self.percept is not None
        self.target = A.action_target(self.percept.prey_area, action, self.side)
        return self._run_decision(None)

    def step_wheels(self, w_left: float, w_right: float) -> Percept:
        """One decision period with the prey's wheel speeds (rad/s) given directly."""
        for name, w in (("w_left", w_left), ("w_right", w_right)):
            if not isinstance(w, int | float | np.floating) or not math.isfinite(w):
                raise ValueError(f"wheel speed {name} must be a finite number, got {w!r}")
        self._check_running()
        return self._run_decision((float(w_left), float(w_right)))

    # -- internals -------------------------------------------------------------------------------
    def _check_running(self) -> None:
        if self.space is None:
            raise RuntimeError("call reset() before step()")
        if self.reason:
            raise RuntimeError("the episode has ended; call reset() before step()")

    def _run_decision(self, wheels: tuple[float, float] | None) -> Percept:
        assert self.space is not None and self.prey is not None and self.predator is not None
        ph, noise, rng = self.physics, self.physics.noise, self.rng
        prey, pred, space = self.prey, self.predator, self.space
        pc, qc = ph.prey, ph.predator
        tx, ty = self.target
        dt, n_sub = ph.sim_dt, ph.substeps
        noisy = noise.wheel_speed > 0 or noise.slip_longitudinal > 0 or noise.slip_lateral > 0
        for _ in range(ph.ticks):
            x, y, h = prey.pose()
            qx, qy, qh = pred.pose()
            want = (
                wheels
                if wheels is not None
                else head_for(x, y, h, tx, ty, pc, ph.control, arrive=0.05)
            )
            if noise.latency:
                self._queue.append(want)
                want = self._queue.popleft()
            want_pred = head_for(qx, qy, qh, x, y, qc, ph.control, speed_scale=self._predator_scale)
            slips = [(0.0, 0.0), (0.0, 0.0)]
            if noisy:
                cmds = []
                for i, w in enumerate((want, want_pred)):
                    f = rng.normal(1.0, noise.wheel_speed, 2) if noise.wheel_speed else (1.0, 1.0)
                    cmds.append((w[0] * float(f[0]), w[1] * float(f[1])))
                    s_long = (
                        float(rng.uniform(0.0, noise.slip_longitudinal))
                        if noise.slip_longitudinal
                        else 0.0
                    )
                    s_lat = (
                        float(rng.normal(0.0, noise.slip_lateral)) if noise.slip_lateral else 0.0
                    )
                    slips[i] = (s_long, s_lat)
                want, want_pred = cmds[0], cmds[1]
            prey.wheels = limit_wheels(
                want, prey.wheels, pc.max_wheel_speed, pc.max_wheel_accel, ph.ctrl_dt
            )
            pred.wheels = limit_wheels(
                want_pred,
                pred.wheels,
                qc.max_wheel_speed * self._predator_scale,
                qc.max_wheel_accel,
                ph.ctrl_dt,
            )
            prey.drive(*prey.wheels, *slips[0])
            pred.drive(*pred.wheels, *slips[1])
            for _ in range(n_sub):
                space.step(dt)
            if self.on_tick is not None:
                self.on_tick(self)
        self.steps += 1
        self.percept = self._observe(check_end=True)
        return self.percept

    def _physical_sight(self, a: int, b: int) -> bool:
        """Sight between two tile centres by a segment query in a throwaway space (starts only)."""
        space = self.space or _build_space(self.grid.map, 1)
        pa, pb = self.grid.centres[a], self.grid.centres[b]
        hit = space.segment_query_first(
            (float(pa[0]), float(pa[1])), (float(pb[0]), float(pb[1])), 0.0, OBSTACLE_FILTER
        )
        return hit is None

    def sensed_pose(self, robot: _Robot) -> tuple[float, float, float]:
        """The pose the brain perceives (pose-sensing noise added)."""
        x, y, h = robot.pose()
        n = self.physics.noise
        if n.pose_position:
            dx, dy = self.rng.normal(0.0, n.pose_position, 2)
            x, y = x + float(dx), y + float(dy)
        if n.pose_heading:
            h += float(self.rng.normal(0.0, n.pose_heading))
        return x, y, h

    def _count_contact(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: object) -> None:
        self.contacts += 1

    def _observe(self, check_end: bool) -> Percept:
        assert self.space is not None and self.prey is not None and self.predator is not None
        x, y, _ = self.prey.pose()
        qx, qy, _ = self.predator.pose()
        distance = math.hypot(x - qx, y - qy)
        reason = Termination.NONE
        if check_end:
            if distance > self._escape:
                reason = Termination.ESCAPED_DISTANCE
            elif self.space.segment_query_first((x, y), (qx, qy), 0.0, OBSTACLE_FILTER) is not None:
                reason = Termination.ESCAPED_HIDDEN
            elif self.steps == self.config.max_steps:
                reason = Termination.TIMEOUT
            self.reason = reason
        sx, sy, _ = self.sensed_pose(self.prey)
        sqx, sqy, _ = self.sensed_pose(self.predator)
        prey_tile = self.grid.pose_to_tile(sx, sy)
        pred_tile = self.grid.pose_to_tile(sqx, sqy)
        return self.tables.percept(
            prey_tile, pred_tile, self._levels[int(A.fear_band(np.array([distance]), self.side)[0])],
            distance, reason, self.steps,
        )  # fmt: skip

    # -- views -----------------------------------------------------------------------------------
    def robot_states(self) -> tuple[RobotState, RobotState]:
        assert self.prey is not None and self.predator is not None
        return (
            RobotState(*self.prey.pose(), *self.prey.wheels),
            RobotState(*self.predator.pose(), *self.predator.wheels),
        )

    def snapshot(self) -> PhysicsSnapshot:
        prey, pred = self.robot_states()
        return PhysicsSnapshot(
            self.grid,
            prey,
            pred,
            self.target,
            self.physics.prey.radius,
            self.physics.predator.radius,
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
