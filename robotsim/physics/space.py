"""The pymunk space of a map, the robots in it, and what follows from the map alone.

Walls and obstacles are static polygons (concave obstacles split into convex
pieces); a robot is a dynamic circle driven like pymunk's top-down "tank" example:
a kinematic control body is tied to it by a pivot joint and a gear joint whose
``max_force`` plays ground friction, and the controller sets the control body's
velocity. The constraint solver then moves the robot together with the contact
constraints, so a wall stops it (overwriting ``body.velocity`` instead lets a fast
robot pass through a wall; a test shows both).

:class:`MapGeometry` holds what the physics world derives from a map and a robot
size (the tiles with room for the robot, the waypoint of every tile, the obstacle
edges for contact tests); it is computed once per (grid, radius, margin) and shared
by every world and every reset.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pymunk
import pymunk.autogeometry

from robotsim.hexgrid import HexGrid
from robotsim.maps import Map
from robotsim.physics.drive import RobotConfig

# Collision categories and types.
CAT_ROBOT, CAT_OBSTACLE, CAT_WALL = 0b001, 0b010, 0b100
CT_PREY, CT_PREDATOR, CT_OBSTACLE, CT_WALL = 1, 2, 3, 4
OBSTACLE_FILTER = pymunk.ShapeFilter(mask=CAT_OBSTACLE)
SOLID_FILTER = pymunk.ShapeFilter(mask=CAT_OBSTACLE | CAT_WALL)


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


@functools.lru_cache(maxsize=16)
def _pieces(arena: Map) -> tuple[tuple[tuple[float, float], ...], ...]:
    """The convex pieces of every obstacle of a map (cached: decomposition is the slow part)."""
    return tuple(tuple(p) for poly in arena.obstacles for p in convex_pieces(poly))


def build_space(arena: Map, iterations: int = 10, collision_slop: float = 0.002) -> pymunk.Space:
    """A fresh space with the arena's walls and obstacles as static polygons."""
    space = pymunk.Space(threaded=False)
    space.iterations = iterations
    space.collision_slop = collision_slop
    side, t = arena.side, max(1.0, arena.side * 0.1)
    walls = [
        [(-t, -t), (side + t, -t), (side + t, 0.0), (-t, 0.0)],
        [(-t, side), (side + t, side), (side + t, side + t), (-t, side + t)],
        [(-t, 0.0), (0.0, 0.0), (0.0, side), (-t, side)],
        [(side, 0.0), (side + t, 0.0), (side + t, side), (side, side)],
    ]
    shapes = []
    for w in walls:
        shape = pymunk.Poly(space.static_body, w)
        shape.collision_type = CT_WALL
        shape.filter = pymunk.ShapeFilter(categories=CAT_WALL)
        shapes.append(shape)
    for piece in _pieces(arena):
        shape = pymunk.Poly(space.static_body, piece)
        shape.collision_type = CT_OBSTACLE
        shape.filter = pymunk.ShapeFilter(categories=CAT_OBSTACLE)
        shapes.append(shape)
    for shape in shapes:
        shape.friction = 0.3
    space.add(*shapes)
    return space


class Robot:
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

    def pose(self) -> tuple[float, float, float]:
        """The body's (x, y, heading): metres and radians, heading unwrapped."""
        p = self.body.position
        return float(p.x), float(p.y), float(self.body.angle)

    def drive(self, v: float, omega: float, slip_long: float = 0.0, slip_lat: float = 0.0) -> None:
        """Set the control body's velocity from a twist (forward speed, turn rate) and slip."""
        a = self.body.angle
        c, s = math.cos(a), math.sin(a)
        v_fwd, lat = v * (1.0 - slip_long), slip_lat * v
        self.control.velocity = (v_fwd * c - lat * s, v_fwd * s + lat * c)
        self.control.angular_velocity = omega


class MapGeometry:
    """What the physics world derives from a grid and a robot size, once.

    ``clear[t]``: tile ``t``'s centre is at least ``radius`` from every wall and
    obstacle (a robot fits there: valid starts). ``aim[t]``: the point a robot
    drives to when the hex world's move names tile ``t``: its centre, pushed away
    from walls and obstacles until the robot keeps ``radius + margin`` of room (so
    no waypoint is a point the robot cannot reach). ``edges``: the obstacle
    polygons' edges as ``(x0, y0, x1, y1)`` rows, for contact tests. ``space``: the
    static shapes alone, for queries.
    """

    def __init__(self, grid: HexGrid, radius: float, margin: float) -> None:
        self.grid = grid
        self.radius = radius
        space = build_space(grid.map)
        need = radius + margin
        n = grid.n_tiles
        clear = np.zeros(n, dtype=np.bool_)
        aim = grid.centres.astype(np.float64).copy()
        for i in range(n):
            x, y = float(aim[i, 0]), float(aim[i, 1])
            hit = space.point_query_nearest((x, y), need, SOLID_FILTER)
            clear[i] = hit is None or hit.distance >= radius * 1.05
            if grid.obstacle[i]:
                continue
            # Push away from the nearest solid until there is room (a few rounds for corners).
            for _ in range(8):
                hit = space.point_query_nearest((x, y), need, SOLID_FILTER)
                if hit is None:
                    break
                gx, gy = float(hit.gradient.x), float(hit.gradient.y)
                push = need - float(hit.distance) + 1e-4
                x, y = x + gx * push, y + gy * push
            aim[i] = x, y
        clear &= ~grid.obstacle
        side = grid.side
        aim = np.clip(aim, need, side - need)
        self.clear = clear
        self.aim = aim
        edges = [
            (p[k][0], p[k][1], p[(k + 1) % len(p)][0], p[(k + 1) % len(p)][1])
            for p in grid.map.obstacles
            for k in range(len(p))
        ]
        self.edges = np.array(edges, dtype=np.float64).reshape(-1, 4)
        self.space = space
        """A space with only the static shapes, for queries (sight, range sensor)."""
        for arr in (self.clear, self.aim, self.edges):
            arr.setflags(write=False)


@functools.lru_cache(maxsize=16)
def map_geometry(grid: HexGrid, radius: float, margin: float) -> MapGeometry:
    """The cached :class:`MapGeometry` of a grid for robots of ``radius`` (m)."""
    return MapGeometry(grid, radius, margin)
