"""The physics world with a predator that may be played by a policy.

:class:`MultiPhysicsWorld` holds a :class:`~robotsim.physics.world.PhysicsWorld` and
gives it the predator's command before each decision:

* ``scripted``: the paper's chase (the world's own, at half the prey's top speed, keeping
  the standoff), so the world runs exactly as in the Gymnasium env;
* ``area`` actions (0..8, as the prey's): the predator drives one tile per decision
  (its chase's pace) toward the centre of that area of its Moore neighbourhood, the
  tile the hex world's obstacle-aware move would take, the prey's tile included;
* ``wheels`` actions: its left and right wheel speeds as fractions of its limit, held
  for the decision period.

A predator played by a policy keeps no standoff: it may drive into the prey, and a touch
(the bodies within ``robotsim.physics.kernel.CONTACT_GAP``) during the decision is a
capture when ``capture`` is on. :class:`MultiPhysicsWorld` holds one predator, in a
:class:`~robotsim.physics.world.PhysicsWorld` (noise, faults and all);
:class:`MultiRobotWorld` holds one to four, with a kernel of its own
(:mod:`robotsim.multi.kernel`), in a world without noise or faults.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from robotsim import areas as A
from robotsim.hexworld import WorldConfig, as_action
from robotsim.maps import MapError
from robotsim.multi.hex import MAX_PREDATORS, prey_path
from robotsim.multi.kernel import run_decision as K_run
from robotsim.percept import Percept, Termination
from robotsim.physics import PhysicsConfig, PhysicsWorld
from robotsim.physics import chipmunk as C
from robotsim.physics import kernel as K
from robotsim.physics.config import NoiseConfig
from robotsim.physics.drive import wrap_angle
from robotsim.physics.sensors import range_readings
from robotsim.physics.space import CT_PREDATOR, CT_PREY, OBSTACLE_FILTER, Robot, build_space
from robotsim.physics.world import RobotState
from robotsim.render import Robot as FrameRobot

PREDATOR_ACTIONS = ("area", "wheels")


class MultiPhysicsWorld:
    """A prey and one predator robot; the predator scripted or driven by actions."""

    def __init__(
        self, config: WorldConfig, physics: PhysicsConfig, rng: np.random.Generator,
        n_predators: int = 1, scripted: Sequence[bool] | None = None,
        predator_action: str = "area", capture: bool = True,
    ) -> None:  # fmt: skip
        if isinstance(n_predators, bool) or not isinstance(n_predators, int) or n_predators < 1:
            raise ValueError(f"predators must be a positive integer, got {n_predators!r}")
        if n_predators > 1:
            raise ValueError(
                f"predators={n_predators}: MultiPhysicsWorld holds one predator (MultiRobotWorld "
                "holds more)"
            )
        if predator_action not in PREDATOR_ACTIONS:
            raise ValueError(
                f"unknown predator_action {predator_action!r}; choose one of {', '.join(PREDATOR_ACTIONS)}"
            )
        self.k = 1
        self.scripted = tuple(bool(s) for s in (scripted or (True,)))
        self.predator_action = predator_action
        self.capture = capture
        self.world = PhysicsWorld(config, physics, rng)
        self.config = config
        if not self.scripted[0]:
            self.world.predator_control = "tile" if predator_action == "area" else "wheels"
        self.nearest = 0
        self._touch = 0.0

    @property
    def rng(self) -> np.random.Generator:
        """The generator of the starts (the physics world's; its noise draws from a child)."""
        return self.world.rng

    @rng.setter
    def rng(self, rng: np.random.Generator) -> None:
        self.world.rng = rng

    @property
    def tables(self) -> Any:
        """The map's hex tables at the robots' scale."""
        return self.world.tables

    @property
    def grid(self) -> Any:
        """The hex tiling the robots' poses are read on."""
        return self.world.grid

    @property
    def percept(self) -> Percept | None:
        """The prey's last percept (``None`` before the first reset)."""
        return self.world.percept

    @property
    def steps(self) -> int:
        """Decisions taken in this episode."""
        return self.world.steps

    @property
    def reason(self) -> Termination:
        """Why the episode ended (``Termination.NONE`` while it runs)."""
        return self.world.reason

    @property
    def prey(self) -> int:
        """The prey's tile as it senses it (-1 before the first reset)."""
        p = self.world.percept
        return -1 if p is None else p.prey_tile

    @property
    def predators(self) -> list[int]:
        """The predators' tiles by their own positions."""
        q = self.world.predator
        return [] if q is None else [self.grid.pose_to_tile(*q.pose()[:2])]

    def reset(self, start: Sequence[int] | None = None) -> Percept:
        """A random start, or ``start = (prey, predator)`` tiles (any two free tiles with
        room for the robots)."""
        if start is not None:
            tiles = list(start)
            if len(tiles) != 2:
                raise ValueError(f"start must be 2 tile indices (prey, then 1 predator), got {start!r}")
        self._touch = 0.0
        return self.world.reset(None if start is None else (tiles[0], tiles[1]))

    def step(self, prey_action: int, predator_actions: Sequence[Any] = ()) -> Percept:
        """One decision: the prey's area action and, for a predator played by a policy, its
        action (an area 0..8, or a wheels pair in [-1, 1])."""
        try:
            action = as_action(prey_action)
        except ValueError:
            action = -1
        if not 0 <= action < 9:
            raise ValueError(f"prey action must be an integer in 0..8 (a Moore cell), got {prey_action!r}")
        moves = list(predator_actions)
        want = 0 if self.scripted[0] else 1
        if len(moves) != want:
            raise ValueError(f"{len(moves)} predator actions for {want} agent predators")
        w = self.world
        if want:
            self._command(moves[0])
        percept = w.step(action)
        if self.capture and w.touch_time > self._touch:  # a touch ends it, whatever else
            w.reason = Termination.CAPTURED
            caught = w.percept
            assert caught is not None
            percept = caught
        self._touch = w.touch_time
        return percept

    def percept_of(self, i: int) -> Percept:
        """The predator's percept: the tables read from its tile (as it senses its pose and
        the prey's), the prey's area in the place of the predator's; the prey's fear."""
        w = self.world
        assert w.prey is not None and w.predator is not None and i == 0
        noisy = w.physics.noise.pose_on != "prey"
        qx, qy, _ = w.sensed_pose(w.predator, noisy, prey_sensing=False)
        px, py, _ = w.sensed_pose(w.prey, noisy, prey_sensing=False)
        q, p = self.grid.pose_to_tile(qx, qy), self.grid.pose_to_tile(px, py)
        x, y, _ = w.prey.pose()
        ux, uy, _ = w.predator.pose()
        distance = math.hypot(x - ux, y - uy)
        return self.tables.percept(q, p, w.reward_of_distance(distance), distance, w.reason, w.steps)

    def distance_to(self, i: int) -> float:
        """Distance (m) between the body centres of the prey and predator ``i``."""
        p = self.world.percept
        return float("nan") if p is None else p.distance

    # -- internals -----------------------------------------------------------------------
    def _command(self, move: Any) -> None:
        w = self.world
        if self.predator_action == "area":
            a = as_action(move)
            if not 0 <= a < 9:
                raise ValueError(f"predator_0's action must be an integer in 0..8 (a Moore cell), got {move!r}")
            assert w.predator is not None
            t = self.tables
            here = self.grid.pose_to_tile(*w.predator.pose()[:2])
            target = t.py_target[t.py_tile_area[here] * 9 + a]
            w.predator_goal = int(t.py_prey_step[here * 81 + target])
            return
        raw = np.asarray(move)
        if raw.dtype.kind not in "fiu" or raw.shape != (2,):
            raise ValueError(
                f"predator_0's wheels action must be 2 real numbers in [-1, 1], got {move!r}"
            )
        left, right = float(raw[0]), float(raw[1])
        if not (math.isfinite(left) and math.isfinite(right)):
            raise ValueError(f"predator_0's wheels action must be finite, got {[left, right]}")
        top = w.physics.predator.max_wheel_speed
        w.state.command[2] = min(max(left, -1.0), 1.0) * top
        w.state.command[3] = min(max(right, -1.0), 1.0) * top


class MultiRobotWorld:
    """The prey and ``k`` predator robots in one pymunk space (any k, 1..4), stepped by
    :func:`robotsim.multi.kernel.run_decision`: the physics world's rules and controllers
    for a world without noise, latency, faults or per-episode draws (refused by name).

    A decision: the prey drives through the tiles of its area action's move (stepping
    around every predator's tile), each predator through its chase tile (toward the tile
    the prey's move ends on, as ``predator_chases = "destination"``), its goal tile
    (``area`` actions) or its wheel command; then the percept of the nearest predator, the
    escape rule of :class:`~robotsim.multi.hex.MultiHexWorld` on the true poses (a
    predator out of sight when an obstacle cuts the line between the centres) and, with
    ``capture``, a touch with any predator. With ``k = 1`` it is
    :class:`~robotsim.physics.world.PhysicsWorld`'s episode, bit for bit (``tests/test_multi.py``).
    """

    def __init__(
        self, config: WorldConfig, physics: PhysicsConfig, rng: np.random.Generator,
        n_predators: int = 1, scripted: Sequence[bool] | None = None,
        predator_action: str = "area", capture: bool = True,
    ) -> None:  # fmt: skip
        if isinstance(n_predators, bool) or not isinstance(n_predators, int) or not 1 <= n_predators <= MAX_PREDATORS:
            raise ValueError(f"predators must be an integer in 1..{MAX_PREDATORS}, got {n_predators!r}")
        self.check_physics(physics, n_predators)
        if predator_action not in PREDATOR_ACTIONS:
            raise ValueError(f"unknown predator_action {predator_action!r}; choose one of {', '.join(PREDATOR_ACTIONS)}")
        self.config, self.physics, self.k = config, physics, n_predators
        self.scripted = tuple(bool(s) for s in (scripted or (True,) * n_predators))
        self.predator_action = predator_action
        self.capture = capture
        # the map's parts and the kernel's parameters, from a physics world of the same configs
        self.base = PhysicsWorld(config, physics, np.random.default_rng(0))
        if not self.scripted[0]:
            self.base.predator_control = "tile" if predator_action == "area" else "wheels"
        self.base.reset()
        self.params: K.Params = self.base.kernel_params
        self._rng = rng
        ok = self.tables.start_ok & self.base.clear[:, None] & self.base.clear[None, :]
        self._start_ok = ok
        self._start_prey = np.flatnonzero(ok.any(axis=1))
        if config.start_sampling == "pairs":
            self._start_prey = np.repeat(self._start_prey, ok[self._start_prey].sum(axis=1))
        n = 1 + n_predators
        self.wheels = np.zeros((n, 2))
        self.waypoints = np.zeros((n, 3, 2))
        self.n_waypoints = np.ones(n, dtype=np.int64)
        self.index = np.zeros(n, dtype=np.int64)
        self.command = np.zeros(2 * n)
        self.acc = np.zeros(5)
        self.estimate = np.zeros(3)
        self._pose = np.zeros((n_predators, 3))
        self.space: Any = None
        self.prey_robot: Robot | None = None
        self.predator_robots: list[Robot] = []
        self.steps = 0
        self.reason = Termination.NONE
        self.nearest = 0
        self.percept: Percept | None = None
        self._destination = -1
        self._touch = 0.0
        self._target = (0.0, 0.0)
        self.on_tick: Any = None
        """Called after every control period (e.g. to record video frames); must not
        change the world."""

    @staticmethod
    def check_physics(physics: PhysicsConfig, n_predators: int) -> None:
        """Refuse, by name, what this world does not model (noise, faults, per-episode
        draws, a predicted latency), which a single predator's physics world does."""
        unsupported = [name for name, on in (
            ("physics.noise", physics.noise != NoiseConfig()),
            ("physics.faults, calibration or randomise", physics.disturbed),
            ("a latency the controller predicts (control.assumed_latency_s)", physics.assumed_latency_periods > 0),
        ) if on]  # fmt: skip
        if unsupported and n_predators > 1:
            raise ValueError(
                f"predators={n_predators} on the robots: {', '.join(unsupported)} is not supported with "
                "more than one predator (one predator takes them all)"
            )

    @property
    def rng(self) -> np.random.Generator:
        """The generator of the starts (tiles, the prey's heading)."""
        return self._rng

    @rng.setter
    def rng(self, rng: np.random.Generator) -> None:
        self._rng = rng

    @property
    def tables(self) -> Any:
        """The map's hex tables at the robots' scale."""
        return self.base.tables

    @property
    def grid(self) -> Any:
        """The hex tiling the robots' poses are read on."""
        return self.base.grid

    @property
    def prey(self) -> int:
        """The prey's tile (-1 before the first reset)."""
        return -1 if self.prey_robot is None else self.grid.pose_to_tile(*self.prey_robot.pose()[:2])

    @property
    def predators(self) -> list[int]:
        """The predators' tiles."""
        return [self.grid.pose_to_tile(*r.pose()[:2]) for r in self.predator_robots]

    @property
    def touch_time(self) -> float:
        """Seconds of this episode with the prey touching a predator."""
        return float(self.acc[K.ACC_TOUCH])

    @property
    def contact_time(self) -> float:
        """Seconds of this episode with the prey touching a wall or an obstacle."""
        return float(self.acc[K.ACC_CONTACT])

    @property
    def contacts(self) -> int:
        """Times this episode the prey came into contact with an obstacle."""
        return int(self.acc[K.ACC_OBSTACLE_CONTACTS])

    def reset(self, start: Sequence[int] | None = None) -> Percept:
        """A fresh space with the robots at the centres of their start tiles (random, or
        ``start = (prey, predator_0, ...)``)."""
        grid, rng = self.grid, self._rng
        if start is None:
            for _ in range(1000):
                prey = int(self._start_prey[rng.integers(len(self._start_prey))])
                cand = np.flatnonzero(self._start_ok[prey])
                first = int(cand[rng.integers(len(cand))])
                if self._in_sight(prey, first):
                    break
            else:  # pragma: no cover - only on maps with almost no valid start
                raise MapError(f"map {grid.map.name!r}: could not draw a start in sight")
            heading = float(rng.uniform(-math.pi, math.pi))
            tiles = [prey, first]
            if self.k > 1:  # the others among the prey's other partners in sight (one query each)
                rest = [int(t) for t in cand if t != first and self._in_sight(prey, int(t))]
                if len(rest) < self.k - 1:
                    raise ValueError(f"tile {prey} has too few valid starts in sight for {self.k} predators")
                tiles += [int(t) for t in rng.choice(rest, self.k - 1, replace=False)]
        else:
            tiles = [int(t) for t in start]
            if len(tiles) != self.k + 1:
                raise ValueError(f"start must be {self.k + 1} tile indices (prey, then {self.k} predators), got {start!r}")
            for i, tile in enumerate(tiles):
                if not 0 <= tile < grid.n_tiles or not self.base.clear[tile]:
                    name = "prey" if i == 0 else f"predator_{i - 1}"
                    raise ValueError(f"start {name} tile {tile} is not a free tile with room for the robot")
            if tiles[0] in tiles[1:]:
                raise ValueError("start: a predator cannot start on the prey's tile")
            heading = float(rng.uniform(-math.pi, math.pi))
        ph = self.physics
        space = build_space(grid.map, ph.iterations, ph.collision_slop)
        px, py = (float(v) for v in grid.centres[tiles[0]])
        self.prey_robot = Robot(space, ph.prey, px, py, heading, CT_PREY)
        self.predator_robots = []
        for t in tiles[1:]:
            qx, qy = (float(v) for v in grid.centres[t])
            self.predator_robots.append(Robot(space, ph.predator, qx, qy, math.atan2(py - qy, px - qx), CT_PREDATOR))
        self.space = space
        self._handles = np.array(
            [C.handle(space), C.handle(self.prey_robot.body), C.handle(self.prey_robot.control)]
            + [C.handle(o) for r in self.predator_robots for o in (r.body, r.control)], dtype=np.uintp,
        )  # fmt: skip
        self.wheels[:] = 0.0
        self.waypoints[0, 0] = px, py
        for i, r in enumerate(self.predator_robots):
            self.waypoints[1 + i, 0] = r.pose()[:2]
        self.n_waypoints[:] = 1
        self.index[:] = 0
        self.acc[:] = 0.0
        self.acc[K.ACC_MIN_GAP] = math.inf
        self.estimate[:] = 0.0
        self.steps, self.reason, self._destination, self._touch = 0, Termination.NONE, -1, 0.0
        self._target = (px, py)
        self.percept = self._observe(check_end=False)
        return self.percept

    def step(self, prey_action: int, predator_actions: Sequence[Any] = ()) -> Percept:
        """One decision: the prey's area action, each played predator's action (an area
        0..8 or a wheels pair in [-1, 1]; none for scripted ones)."""
        try:
            action = as_action(prey_action)
        except ValueError:
            action = -1
        if not 0 <= action < 9:
            raise ValueError(f"prey action must be an integer in 0..8 (a Moore cell), got {prey_action!r}")
        agents = [i for i in range(self.k) if not self.scripted[i]]
        moves = list(predator_actions)
        if len(moves) != len(agents):
            raise ValueError(f"{len(moves)} predator actions for {len(agents)} agent predators")
        if self.space is None:
            raise RuntimeError("call reset() before step()")
        if self.reason:
            raise RuntimeError("the episode has ended; call reset() before step()")
        p = self.percept
        assert p is not None and self.prey_robot is not None
        self._target = A.action_target(p.prey_area, action, self.grid.side)
        path = prey_path(self.tables, p.prey_tile, set(self.predators), action, self.base.prey_moves)
        aim, n = self.base.geometry.aim, 0
        for tile in path:
            if n == 0 or tile != path[n - 1]:
                self.waypoints[0, n] = aim[tile]
                n += 1
        self.n_waypoints[0], self.index[0] = n, 0
        self.estimate[:] = self.prey_robot.pose()
        self._destination = int(path[-1])
        given = dict(zip(agents, moves, strict=True))
        move_now = self.config.schedule != "alternating" or self.steps & 1
        for i, r in enumerate(self.predator_robots):
            self._plan(i, r, given.get(i), bool(move_now))
        commanded = self.predator_action == "wheels" and not self.scripted[0]
        ticks, hook = self.params.ticks, self.on_tick
        for first, n in ((0, ticks),) if hook is None else ((t, 1) for t in range(ticks)):
            K_run(self._handles, K.FUNCTIONS, first, n, self.params, self.k, self.wheels, self.waypoints,
                  self.n_waypoints, self.index, self.command, commanded, self.acc,
                  self.base.geometry.edges, self.estimate, self._pose)  # fmt: skip
            if hook is not None:
                hook(self)
        self.steps += 1
        self.percept = self._observe(check_end=True)
        return self.percept

    def percept_of(self, i: int) -> Percept:
        """Predator ``i``'s percept: the tables read from its tile, the prey's area in the
        place of the predator's; the prey's fear at its distance."""
        r = self.predator_robots[i]
        assert self.prey_robot is not None
        (x, y, _), (qx, qy, _) = self.prey_robot.pose(), r.pose()
        d = math.hypot(x - qx, y - qy)
        q, pt = self.grid.pose_to_tile(qx, qy), self.grid.pose_to_tile(x, y)
        return self.tables.percept(q, pt, self.base.reward_of_distance(d), d, self.reason, self.steps)

    def distance_to(self, i: int) -> float:
        """Distance (m) between the body centres of the prey and predator ``i``."""
        assert self.prey_robot is not None
        (x, y, _), (qx, qy, _) = self.prey_robot.pose(), self.predator_robots[i].pose()
        return math.hypot(x - qx, y - qy)

    # -- internals ------------------------------------------------------------------------
    def _in_sight(self, a: int, b: int) -> bool:
        c = self.grid.centres
        hit = self.base.geometry.space.segment_query_first(
            (float(c[a, 0]), float(c[a, 1])), (float(c[b, 0]), float(c[b, 1])), 0.0, OBSTACLE_FILTER
        )
        return hit is None

    def _clear_line(self, a: tuple[float, float], b: tuple[float, float]) -> bool:
        return self.base.geometry.space.segment_query_first(a, b, 0.0, OBSTACLE_FILTER) is None

    def _plan(self, i: int, robot: Robot, move: Any, move_now: bool) -> None:
        """Predator ``i``'s waypoint (or wheel command) for this decision."""
        r = 1 + i
        qx, qy, _ = robot.pose()
        self.index[r], self.n_waypoints[r] = 0, 1
        self.waypoints[r, 0] = qx, qy
        if not move_now:
            return
        t, grid = self.tables, self.grid
        q = grid.pose_to_tile(qx, qy)
        if self.scripted[i]:
            if self.physics.predator_chases == "destination" and self._destination >= 0:
                goal = self._destination
            else:
                assert self.prey_robot is not None
                goal = grid.pose_to_tile(*self.prey_robot.pose()[:2])
            nxt = int(t.py_chase[q * grid.n_tiles + goal])
        elif self.predator_action == "area":
            a = as_action(move)
            if not 0 <= a < 9:
                raise ValueError(f"predator_{i}'s action must be an integer in 0..8 (a Moore cell), got {move!r}")
            nxt = int(t.py_prey_step[q * 81 + t.py_target[t.py_tile_area[q] * 9 + a]])
        else:
            raw = np.asarray(move)
            if raw.dtype.kind not in "fiu" or raw.shape != (2,) or not np.isfinite(raw).all():
                raise ValueError(f"predator_{i}'s wheels action must be 2 finite numbers in [-1, 1], got {move!r}")
            top = self.physics.predator.max_wheel_speed
            self.command[2 * r] = min(max(float(raw[0]), -1.0), 1.0) * top
            self.command[2 * r + 1] = min(max(float(raw[1]), -1.0), 1.0) * top
            return
        if nxt != q:
            self.waypoints[r, 0] = self.base.predator_geometry.aim[nxt]

    def _observe(self, check_end: bool) -> Percept:
        assert self.prey_robot is not None
        x, y, _ = self.prey_robot.pose()
        d = [self.distance_to(i) for i in range(self.k)]
        self.nearest = near = min(range(self.k), key=d.__getitem__)
        if check_end:
            escape = self.base.escape_radius
            within = [i for i in range(self.k) if d[i] <= escape]
            if self.capture and self.touch_time > self._touch:
                reason = Termination.CAPTURED
            elif not within:
                reason = Termination.ESCAPED_DISTANCE
            elif not any(self._clear_line((x, y), self.predator_robots[i].pose()[:2]) for i in within):
                reason = Termination.ESCAPED_HIDDEN
            elif self.steps == self.config.max_steps:
                reason = Termination.TIMEOUT
            else:
                reason = Termination.NONE
            self.reason = reason
            self._touch = self.touch_time
        qx, qy, _ = self.predator_robots[near].pose()
        pt, qt = self.grid.pose_to_tile(x, y), self.grid.pose_to_tile(qx, qy)
        return self.tables.percept(pt, qt, self.base.reward_of_distance(d[near]), d[near], self.reason, self.steps)

    episode_draws: dict[str, Any] = {}  # noqa: RUF012 - nothing is drawn per episode here
    """What an episode drew (nothing: per-episode draws are refused)."""

    def vector(self, observer: int, neighbourhood: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """The ``vector`` observation of the prey (``observer`` -1; of the nearest predator)
        or of predator ``observer`` (of the prey), as the Gymnasium env lays it out."""
        assert self.prey_robot is not None
        me = self.prey_robot if observer < 0 else self.predator_robots[observer]
        other = self.predator_robots[self.nearest] if observer < 0 else self.prey_robot
        x, y, h = me.pose()
        qx, qy, _ = other.pose()
        c, s = math.cos(h), math.sin(h)
        vx, vy = me.body.velocity
        ux, uy = other.body.velocity
        dx, dy = qx - x, qy - y
        d = math.hypot(dx, dy)
        bc, bs = ((dx * c + dy * s) / d, (dy * c - dx * s) / d) if d > 0 else (1.0, 0.0)
        closing = -((ux - vx) * dx + (uy - vy) * dy) / d if d > 0 else 0.0
        ranges = range_readings(self.base.geometry.space, x, y, h, self.physics.sensor)
        head = [vx * c + vy * s, me.body.angular_velocity, d, bc, bs, closing]
        return np.clip(np.concatenate([head, neighbourhood, ranges]).astype(np.float32), lo, hi)

    # -- what a frame reads (robotsim.render.frame_of) ------------------------------------
    pose_faults = False
    """No pose fault holds the prey's fix back in this world."""

    @property
    def target(self) -> tuple[float, float]:
        """The point the prey's last area action headed for (its start before one)."""
        return self._target

    def robot_states(self) -> tuple[RobotState, RobotState]:
        """Pose and wheel speeds of the prey and of the nearest predator."""
        assert self.prey_robot is not None
        (x, y, h), (qx, qy, qh) = self.prey_robot.pose(), self.predator_robots[self.nearest].pose()
        w, r = self.wheels, 1 + self.nearest
        return (RobotState(x, y, wrap_angle(h), float(w[0, 0]), float(w[0, 1])),
                RobotState(qx, qy, wrap_angle(qh), float(w[r, 0]), float(w[r, 1])))  # fmt: skip

    def sight_blocked_at(self) -> tuple[float, float] | None:
        """Where an obstacle first cuts the line from the nearest predator's centre to the
        prey's, or ``None`` when it sees the prey."""
        assert self.prey_robot is not None
        (x, y, _), (qx, qy, _) = self.prey_robot.pose(), self.predator_robots[self.nearest].pose()
        hit = self.base.geometry.space.segment_query_first((qx, qy), (x, y), 0.0, OBSTACLE_FILTER)
        return None if hit is None else (float(hit.point.x), float(hit.point.y))

    def frame_fields(self) -> dict[str, Any]:
        """The other predators for a frame (:class:`robotsim.render.Frame` ``others``)."""
        ph, others = self.physics, []
        for i, r in enumerate(self.predator_robots):
            if i != self.nearest:
                x, y, h = r.pose()
                w = self.wheels[1 + i]
                others.append(FrameRobot(x, y, wrap_angle(h), (float(w[0]), float(w[1])),
                                         ph.predator.radius, ph.prey.max_wheel_speed))  # fmt: skip
        return {"others": tuple(others)}

    # -- how plainly the prey is hidden (the video's choice of episodes reads these) -------
    def _judge(self) -> PhysicsWorld:
        """The base world with this world's prey and nearest predator in its robots' places
        (its sight tests read only their poses and the map)."""
        self.base.prey, self.base.predator = self.prey_robot, self.predator_robots[self.nearest]
        return self.base

    def hidden_share(self, lines: int = 5, spread: float = 1.0, from_body: bool = False) -> float:
        """:meth:`PhysicsWorld.hidden_share <robotsim.physics.world.PhysicsWorld.hidden_share>`
        from the nearest predator."""
        return self._judge().hidden_share(lines, spread, from_body)

    def sight_depth(self, lines: int = 5) -> float:
        """:meth:`PhysicsWorld.sight_depth <robotsim.physics.world.PhysicsWorld.sight_depth>`
        from the nearest predator."""
        return self._judge().sight_depth(lines)
