"""A step of the physics world in one compiled call, and a step of many worlds in one.

:meth:`PhysicsWorld.step <robotsim.physics.world.PhysicsWorld.step>` and
``step_wheels`` used to go through Python for everything around the control periods:
the prey's waypoints, the predator's chase tile, the escape tests, the sensed poses
and their tiles. :func:`advance` does all of it, the control periods included
(:func:`robotsim.physics.kernel.run_ticks`), for one world, with the same numbers
and the same random draws in the same order as the Python code it replaces (which
stays, for pymunk's Python loop and the per-tick video hook; tests compare the two
bit for bit). :func:`observation` computes the Gymnasium env's ``vector`` and ``pose``
observations, the range sensor included (:func:`scan`: Chipmunk's segment queries
on the map's shapes, the readings of :func:`robotsim.physics.sensors.range_readings`).

:func:`advance_all` steps the rows of a :class:`robotsim.physics.batch.PhysicsBatch`,
each its own Chipmunk space, in parallel over the CPU's cores (numba ``prange``;
the worlds share nothing, so the numbers do not depend on the threads).

What a world keeps between calls lives in its :class:`~robotsim.physics.kernel.KernelState`
(``meta``, ``seen`` beside the kernel's arrays), so a batch holds its worlds' state as
rows of stacked arrays and the worlds stay readable objects.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numba
import numpy as np

from robotsim import areas as A
from robotsim import hexkernel as HK
from robotsim.batch import py_hypot
from robotsim.hexgrid import round_axial, tile_at
from robotsim.physics import chipmunk as C
from robotsim.physics import faults as F
from robotsim.physics import kernel as K
from robotsim.physics.kernel import (
    M_DEST,
    M_PRED_TILE,
    M_PREY_TILE,
    M_REASON,
    M_STEPS,
    M_TICK,
    S_DISTANCE,
    S_H,
    S_REWARD,
    S_TARGET_X,
    S_TARGET_Y,
    S_X,
    S_Y,
)  # fmt: skip
from robotsim.physics.space import CAT_OBSTACLE, CAT_WALL

FEAR_EDGES = np.array(A.FEAR_EDGES)
TWO_PI = 2.0 * math.pi

#: Observation kinds of :func:`observation` (the env's ``observation`` argument).
OBS_DISCRETE, OBS_POSE, OBS_VECTOR = 0, 1, 2
N_HEAD = 6
"""Fields of the ``vector`` observation before the neighbourhood bits and the ranges."""


class MapTables(NamedTuple):
    """What the compiled step reads from a world's map and never changes (per world
    config; worlds of one config share it)."""

    grid: tuple[float, float, float, float]  # x0, y0, tile width, row height
    index_of: np.ndarray
    centres: np.ndarray
    tiles: np.ndarray
    pairs: np.ndarray
    target: np.ndarray  # padded target cell of (area, action)
    target_xy: np.ndarray  # (49 * 9, 2): the point action a heads for from area k
    aim0: np.ndarray  # the prey's aim point of every tile
    aim1: np.ndarray  # the predator's
    levels: np.ndarray
    nbh: np.ndarray  # (prey area * 49 + predator area) -> the 27 neighbourhood bits
    obstacles: np.ndarray  # C addresses of the obstacle shapes (line of sight)
    solids: np.ndarray  # C addresses of the wall and obstacle shapes (range beams)
    boxes: np.ndarray  # their bounding boxes (left, bottom, right, top)
    edges: np.ndarray
    beams: np.ndarray  # beam directions (rad, from the heading)
    lo: np.ndarray  # float32 bounds of the vector observation
    hi: np.ndarray


class Rules(NamedTuple):
    """The world's scalar settings the compiled step reads."""

    side: float
    escape: float
    max_steps: int
    prey_moves: int
    alternating: bool
    pos_sd: float
    head_sd: float
    pose_prey: bool  # pose noise on the prey's sensing
    pose_predator: bool  # pose noise on the predator's
    chase_destination: bool
    range_sd: float
    reach: float


@numba.njit(cache=True, inline="always")
def pose_to_tile(x, y, grid, index_of, centres):
    """:meth:`~robotsim.hexgrid.HexGrid.pose_to_tile` (the same arithmetic)."""
    x0, y0, width, row_height = grid
    rf = (y - y0) / row_height
    qf = (x - x0) / width - rf / 2.0
    q, r = round_axial(qf, rf)
    tile = tile_at(q, r, index_of)
    if tile >= 0:
        return tile
    best, arg = math.inf, 0
    for i in range(centres.shape[0]):
        d2 = (centres[i, 0] - x) ** 2 + (centres[i, 1] - y) ** 2
        if d2 < best:
            best, arg = d2, i
    return arg


@numba.njit(cache=True, inline="always")
def sensed(x, y, h, pos_sd, head_sd, rng):
    """The sensed pose, drawing as ``PhysicsWorld.sensed_pose`` does."""
    if pos_sd:
        x += rng.normal(0.0, pos_sd)
        y += rng.normal(0.0, pos_sd)
    if head_sd:
        h += rng.normal(0.0, head_sd)
    return x, y, h


@numba.njit(cache=True, inline="always")
def _wrap(a):
    """``drive.wrap_angle``: an angle in [-pi, pi) (Python's float modulo)."""
    return (a + math.pi) % TWO_PI - math.pi


@numba.njit(cache=True)
def scan(seg_fn, solids, boxes, x, y, heading, beams, reach, out):
    """The range readings (m) of beams from ``(x, y)`` at ``heading + beams[k]`` into
    ``out``: the first wall or obstacle within ``reach``, else ``reach``; what
    ``range_readings`` reads through pymunk, without noise or dropout. ``boxes``: the
    shapes' bounding boxes (left, bottom, right, top): a beam whose own box misses a
    shape's cannot touch it, so Chipmunk is asked only about the others."""
    for k in range(beams.shape[0]):
        a = heading + beams[k]
        bx, by = x + reach * math.cos(a), y + reach * math.sin(a)
        lo_x, hi_x, lo_y, hi_y = min(x, bx), max(x, bx), min(y, by), max(y, by)
        best = 2.0
        for j in range(solids.shape[0]):
            if boxes[j, 0] > hi_x or boxes[j, 2] < lo_x or boxes[j, 1] > hi_y or boxes[j, 3] < lo_y:
                continue
            alpha = C.call_segment_alpha(seg_fn, solids[j], x, y, bx, by, 0.0)
            if alpha < best:
                best = alpha
        out[k] = reach if best > 1.0 else best * reach


@numba.njit(cache=True)
def _plan_predator(h, fns, waypoints, n_waypoints, index, meta, rng, m, r):
    """The predator's waypoint for this decision (``PhysicsWorld._plan_predator``)."""
    qx, qy = C.call_get_vec(fns[1], h[3])
    index[1] = 0
    n_waypoints[1] = 1
    if r.alternating and not meta[M_STEPS] & 1:
        waypoints[1, 0, 0], waypoints[1, 0, 1] = qx, qy
        return
    px, py = C.call_get_vec(fns[1], h[1])
    sqx, sqy = qx, qy
    if r.pose_predator:
        px, py, _ = sensed(px, py, C.call_get_double(fns[2], h[1]), r.pos_sd, r.head_sd, rng)
        sqx, sqy, _ = sensed(qx, qy, C.call_get_double(fns[2], h[3]), r.pos_sd, r.head_sd, rng)
    q = pose_to_tile(sqx, sqy, m.grid, m.index_of, m.centres)
    if r.chase_destination and meta[M_DEST] >= 0:
        pp = meta[M_DEST]
    else:
        pp = pose_to_tile(px, py, m.grid, m.index_of, m.centres)
    chase = m.pairs[q, pp] >> HK.CHASE_SHIFT
    if chase == q:
        waypoints[1, 0, 0], waypoints[1, 0, 1] = qx, qy
    else:
        waypoints[1, 0, 0], waypoints[1, 0, 1] = m.aim1[chase, 0], m.aim1[chase, 1]


@numba.njit(cache=True)
def observe(h, fns, pose_faults, fix, meta, seen, rng, m, r, check_end):
    """The percept after a step (``PhysicsWorld._observe``): the escape tests on the true
    poses, then the sensed poses and their tiles, into ``meta`` and ``seen``."""
    x, y = C.call_get_vec(fns[1], h[1])
    qx, qy = C.call_get_vec(fns[1], h[3])
    distance = py_hypot(x - qx, y - qy)
    if check_end:
        code = HK.RUNNING
        if distance > r.escape:
            code = HK.ESCAPED_DISTANCE
        else:
            for j in range(m.obstacles.shape[0]):
                if C.call_segment_query(fns[6], m.obstacles[j], x, y, qx, qy, 0.0):
                    code = HK.ESCAPED_HIDDEN
                    break
            if code == HK.RUNNING and meta[M_STEPS] == r.max_steps:
                code = HK.TIMEOUT
        meta[M_REASON] = code
    # the prey's sensing: from its last pose fix when a pose fault can hold one back
    if pose_faults:
        ox, oy, oh, oqx, oqy, oqh = fix[0], fix[1], fix[2], fix[3], fix[4], fix[5]
    else:
        ox, oy, oh = x, y, C.call_get_double(fns[2], h[1])
        oqx, oqy, oqh = qx, qy, C.call_get_double(fns[2], h[3])
    if r.pose_prey:
        sx, sy, sh = sensed(ox, oy, oh, r.pos_sd, r.head_sd, rng)
        sqx, sqy, _ = sensed(oqx, oqy, oqh, r.pos_sd, r.head_sd, rng)
    else:
        sx, sy, sh, sqx, sqy = ox, oy, oh, oqx, oqy
    seen[S_X], seen[S_Y], seen[S_H] = sx, sy, sh
    meta[M_PREY_TILE] = pose_to_tile(sx, sy, m.grid, m.index_of, m.centres)
    meta[M_PRED_TILE] = pose_to_tile(sqx, sqy, m.grid, m.index_of, m.centres)
    band = 0
    for edge in FEAR_EDGES:
        if distance >= edge * r.side:
            band += 1
    seen[S_DISTANCE] = distance
    seen[S_REWARD] = m.levels[band]


#: The kernel's Chipmunk functions (``robotsim.physics.kernel.FUNCTIONS``) and two more:
#: 6 the shape segment query, 7 a body's angular velocity. Passed as an argument, never
#: read as a global: numba would freeze a global's addresses into its disk cache.
FUNCTIONS = np.concatenate(
    [K.FUNCTIONS, np.array([C.SHAPE_SEGMENT_QUERY, C.BODY_GET_ANGULAR_VELOCITY], dtype=np.uintp)]
)


@numba.njit(cache=True, inline="always")
def prey_waypoints(tiles, target, aim, prey_tile, pred_tile, action, moves, waypoints):
    """The prey's waypoints of one area action (the aim points of the tiles
    :meth:`~robotsim.hexworld.WorldTables.prey_path` visits, a tile repeated once) into
    ``waypoints[0]``; returns (the tile the move ends on, how many waypoints)."""
    goal = target[tiles[prey_tile, HK.COL_AREA] * 9 + action]
    cur, k = prey_tile, 0
    for _ in range(moves):
        nxt = tiles[cur, HK.COL_STEP + goal]
        if nxt == pred_tile:  # the move_around rule
            nxt = cur
            for j in range(6):
                slot = tiles[cur, HK.COL_ORDER + goal * 6 + j]
                if slot < 0:
                    break
                tile = tiles[cur, HK.COL_NEIGHBOURS + slot]
                if tile >= 0 and tile != pred_tile and tiles[tile, HK.COL_OBSTACLE] == 0:
                    nxt = tile
                    break
        if k == 0 or nxt != cur:
            waypoints[0, k, 0] = aim[nxt, 0]
            waypoints[0, k, 1] = aim[nxt, 1]
            k += 1
        cur = nxt
    return cur, k


@numba.njit(cache=True)
def advance(
    h, fns, p, wheels, waypoints, n_waypoints, index, queue, queue_pos, acc, command, estimate,
    faults, clock, fix, meta, seen, rng, fault_rng, m, r, action, wl, wr, n_ticks,
):  # fmt: skip
    """One step of a world: the area action ``action`` (0..8: one decision), or with
    ``action`` < 0 the wheel command (``wl``, ``wr``) rad/s for ``n_ticks`` control
    periods; then the percept (:func:`observe`). ``PhysicsWorld.step`` / ``step_wheels``
    followed by ``_run``, compiled."""
    tiles = m.tiles
    if action >= 0:
        prey_tile, pred_tile = meta[M_PREY_TILE], meta[M_PRED_TILE]
        area = tiles[prey_tile, HK.COL_AREA]
        seen[S_TARGET_X] = m.target_xy[area * 9 + action, 0]
        seen[S_TARGET_Y] = m.target_xy[area * 9 + action, 1]
        # the tiles the hex world's prey would visit (WorldTables.prey_path)
        cur, k = prey_waypoints(tiles, m.target, m.aim0, prey_tile, pred_tile, action,
                                r.prey_moves, waypoints)  # fmt: skip
        n_waypoints[0] = k
        index[0] = 0
        estimate[0], estimate[1], estimate[2] = seen[S_X], seen[S_Y], seen[S_H]
        meta[M_DEST] = cur
        meta[M_TICK] = 0
        n = p.ticks
        use_command = False
    else:
        command[0], command[1] = wl, wr
        meta[M_DEST] = -1
        n = n_ticks
        use_command = True
    while n > 0:
        if meta[M_TICK] == 0:
            _plan_predator(h, fns, waypoints, n_waypoints, index, meta, rng, m, r)
        chunk = min(n, p.ticks - meta[M_TICK])
        K.run_ticks(
            h, fns, meta[M_TICK], chunk, p, wheels, waypoints, n_waypoints, index, queue,
            queue_pos, acc, command, use_command, m.edges, rng, estimate, faults, clock, fix,
            fault_rng,
        )  # fmt: skip
        meta[M_TICK] = (meta[M_TICK] + chunk) % p.ticks
        n -= chunk
    meta[M_STEPS] += 1
    observe(h, fns, p.pose_faults, fix, meta, seen, rng, m, r, True)


@numba.njit(cache=True)
def advance_one(
    h, fns, p, wheels, waypoints, n_waypoints, index, queue, queue_pos, acc, command, estimate,
    faults, clock, fix, meta, seen, rngs, m, r, action, wl, wr, n_ticks, kind, out_state,
    out_nbh, out_vec, out_pose, ranges,
):  # fmt: skip
    """:func:`advance`, then with ``kind`` >= 0 :func:`observation`, with the world's noise
    and fault generators as ``rngs[0]``, ``rngs[1]`` (a typed list: numba unboxes it
    faster than two generators)."""
    rng, fault_rng = rngs[0], rngs[1]
    advance(
        h, fns, p, wheels, waypoints, n_waypoints, index, queue, queue_pos, acc, command,
        estimate, faults, clock, fix, meta, seen, rng, fault_rng, m, r, action, wl, wr, n_ticks,
    )  # fmt: skip
    if kind >= 0:
        observation(h, fns, p.pose_faults, fix, meta, faults, clock, rng, fault_rng, m, r, kind,
                    out_state, out_nbh, out_vec, out_pose, ranges)  # fmt: skip


@numba.njit(cache=True)
def _range_dropout(faults, period):
    """The probability a beam drops out now (``PhysicsWorld.range_dropout``)."""
    q = 0.0
    for k in range(faults.shape[0]):
        if faults[k, F.F_KIND] == F.RANGE_DROPOUT and faults[k, F.F_START] <= period < faults[k, F.F_END]:
            q = max(q, faults[k, F.F_MAG])
    return q


@numba.njit(cache=True)
def observation_one(h, fns, pose_faults, fix, meta, faults, clock, rngs, m, r, kind, out_state,
                    out_nbh, out_vec, out_pose, ranges):  # fmt: skip
    """:func:`observation` with the generators as ``rngs[0]``, ``rngs[1]`` (see :func:`advance_one`)."""
    observation(h, fns, pose_faults, fix, meta, faults, clock, rngs[0], rngs[1], m, r, kind,
                out_state, out_nbh, out_vec, out_pose, ranges)  # fmt: skip


@numba.njit(cache=True)
def observation(h, fns, pose_faults, fix, meta, faults, clock, rng, fault_rng, m, r, kind,
                out_state, out_nbh, out_vec, out_pose, ranges):  # fmt: skip
    """The env's observation of a world after a step or reset: the state index and the
    neighbourhood bits (``out_state[0]``, ``out_nbh``) and, by ``kind``, the ``pose``
    (``out_pose``, float64) or the ``vector`` (``out_vec``, float32, with the range
    readings in ``ranges``), with the draws ``PredatorAvoidanceEnv._vector`` makes."""
    p_tile, q_tile = meta[M_PREY_TILE], meta[M_PRED_TILE]
    out_state[0] = HK.state_of(m.tiles, p_tile, m.pairs[p_tile, q_tile])
    row = m.tiles[p_tile, HK.COL_AREA] * 49 + m.tiles[q_tile, HK.COL_AREA]
    for j in range(out_nbh.shape[0]):
        out_nbh[j] = m.nbh[row, j]
    if kind == OBS_POSE:
        if pose_faults:
            x, y, hh, qx, qy, qh = fix[0], fix[1], fix[2], fix[3], fix[4], fix[5]
        else:
            x, y = C.call_get_vec(fns[1], h[1])
            hh = _wrap(C.call_get_double(fns[2], h[1]))
            qx, qy = C.call_get_vec(fns[1], h[3])
            qh = _wrap(C.call_get_double(fns[2], h[3]))
        out_pose[0] = min(max(x, 0.0), r.side)
        out_pose[1] = min(max(y, 0.0), r.side)
        out_pose[2] = _wrap(hh)
        out_pose[3] = min(max(qx, 0.0), r.side)
        out_pose[4] = min(max(qy, 0.0), r.side)
        out_pose[5] = _wrap(qh)
    elif kind == OBS_VECTOR:
        # the prey's own sensing of both poses (its last fix under a pose fault)
        if pose_faults:
            x, y, hh, qx, qy, qh = fix[0], fix[1], fix[2], fix[3], fix[4], fix[5]
        else:
            x, y = C.call_get_vec(fns[1], h[1])
            hh = C.call_get_double(fns[2], h[1])
            qx, qy = C.call_get_vec(fns[1], h[3])
            qh = C.call_get_double(fns[2], h[3])
        if r.pose_prey:
            x, y, hh = sensed(x, y, hh, r.pos_sd, r.head_sd, rng)
            qx, qy, _ = sensed(qx, qy, qh, r.pos_sd, r.head_sd, rng)
        c, s = math.cos(hh), math.sin(hh)
        vx, vy = C.call_get_vec(fns[5], h[1])
        ux, uy = C.call_get_vec(fns[5], h[3])
        dx, dy = qx - x, qy - y
        d = py_hypot(dx, dy)
        if d > 0:
            bc, bs = (dx * c + dy * s) / d, (dy * c - dx * s) / d
            closing = -((ux - vx) * dx + (uy - vy) * dy) / d
        else:
            bc, bs, closing = 1.0, 0.0, 0.0
        out_vec[0] = vx * c + vy * s
        out_vec[1] = C.call_get_double(fns[7], h[1])
        out_vec[2], out_vec[3], out_vec[4], out_vec[5] = d, bc, bs, closing
        nb = out_nbh.shape[0]
        for j in range(nb):
            out_vec[N_HEAD + j] = out_nbh[j]
        # the range sensor sits on the body: it reads from the true pose
        tx, ty = C.call_get_vec(fns[1], h[1])
        th = C.call_get_double(fns[2], h[1])
        scan(fns[6], m.solids, m.boxes, tx, ty, th, m.beams, r.reach, ranges)
        nr = ranges.shape[0]
        if r.range_sd > 0.0:
            noise = rng.normal(0.0, r.range_sd, nr)
            for k in range(nr):
                ranges[k] = min(max(ranges[k] + noise[k], 0.0), r.reach)
        q = _range_dropout(faults, clock[0])
        if q > 0.0:
            drop = fault_rng.random(nr)
            for k in range(nr):
                if drop[k] < q:
                    ranges[k] = r.reach
        for k in range(nr):
            out_vec[N_HEAD + nb + k] = ranges[k]
        for j in range(out_vec.shape[0]):
            out_vec[j] = min(max(out_vec[j], m.lo[j]), m.hi[j])


def vector_bounds(physics: Any, side: float) -> tuple[np.ndarray, np.ndarray]:
    """The float32 bounds of the env's ``vector`` observation for a
    :class:`~robotsim.physics.config.PhysicsConfig` on a map of side ``side`` (m): speeds
    with a 50% margin over the fastest plant an episode can draw, the distance up to
    the diagonal, 0/1 bits, ranges 0..``max_range``."""
    ph = physics
    rnd = ph.randomise  # the fastest plant an episode can draw
    fast = rnd.top_speed[1] * rnd.wheel_radius[1]
    v, turn = 1.5 * ph.prey.top_speed * fast, 1.5 * ph.prey.top_turn_rate * fast / rnd.wheel_base[0]
    chase = ph.predator.top_speed * fast * (1 + ph.noise.predator_speed) * rnd.predator_speed[1]
    closing = 1.5 * (ph.prey.top_speed * fast + chase)
    beams, reach = ph.sensor.beams, ph.sensor.max_range
    lo = [-v, -turn, 0.0, -1.0, -1.0, -closing] + [0.0] * A.NEIGHBOURHOOD_SIZE
    hi = [v, turn, side * math.sqrt(2.0), 1.0, 1.0, closing] + [1.0] * A.NEIGHBOURHOOD_SIZE
    return (
        np.array(lo + [0.0] * beams, dtype=np.float32),
        np.array(hi + [reach] * beams, dtype=np.float32),
    )


def map_tables(world: Any) -> MapTables:
    """The :class:`MapTables` of a :class:`~robotsim.physics.world.PhysicsWorld`."""
    kern = HK.make_kernel(world.config, world.tables)
    g, t, side = world.grid, world.tables, world.side
    target_xy = np.array(
        [A.action_target(area, a, side) for area in range(A.N_AREAS) for a in range(A.N_ACTIONS)],
        dtype=np.float64,
    )
    shapes = [s for s in world.geometry.space.shapes
              if s.filter.categories & (CAT_OBSTACLE | CAT_WALL) and not s.sensor]  # fmt: skip
    solids = [C.shape_handle(s) for s in shapes]
    boxes = np.array([(s.bb.left, s.bb.bottom, s.bb.right, s.bb.top) for s in shapes],
                     dtype=np.float64).reshape(-1, 4)  # fmt: skip
    nbh = np.ascontiguousarray(t.neighbourhood.reshape(-1, t.neighbourhood.shape[-1]), dtype=np.int8)
    ph = world.physics
    lo, hi = vector_bounds(ph, side)
    return MapTables(
        (float(g.x0), float(g.y0), float(g.width), float(g.row_height)),
        g.index_of, np.ascontiguousarray(g.centres, dtype=np.float64), kern.tiles, kern.pairs,
        kern.target, target_xy, np.ascontiguousarray(world.geometry.aim, dtype=np.float64),
        np.ascontiguousarray(world.predator_geometry.aim, dtype=np.float64), kern.levels, nbh,
        world.obstacle_shape_handles(), np.array(solids, dtype=np.uintp), boxes, world.geometry.edges,
        np.asarray(ph.sensor.directions, dtype=np.float64), lo, hi,
    )  # fmt: skip


def generators(*rngs: np.random.Generator) -> Any:
    """The generators as a numba typed list (what :func:`advance_one` takes)."""
    out = numba.typed.List()
    for g in rngs:
        out.append(g)
    return out


def rules(world: Any) -> Rules:
    """The :class:`Rules` of a :class:`~robotsim.physics.world.PhysicsWorld`."""
    cfg, ph = world.config, world.physics
    noise = ph.noise
    return Rules(
        float(world.side), float(world.escape_radius), int(cfg.max_steps), int(world.prey_moves),
        cfg.schedule == "alternating", float(noise.pose_position), float(noise.pose_heading),
        noise.pose_on != "predator", noise.pose_on != "prey", ph.predator_chases == "destination",
        float(noise.range_sensor), float(ph.sensor.max_range),
    )  # fmt: skip


#: :func:`advance_one`'s observation arguments when none is wanted.
NO_OBSERVATION = (
    -1, np.zeros(1, dtype=np.int64), np.zeros(A.NEIGHBOURHOOD_SIZE, dtype=np.int8),
    np.zeros(0, dtype=np.float32), np.zeros(0), np.zeros(0),
)  # fmt: skip


@numba.njit(cache=True)
def _row(
    i, handles, fns, params, wheels, waypoints, n_waypoints, index, queue, queue_pos, acc,
    command, estimate, faults, clock, fix, meta, seen, rngs, m, r, actions, commands, n_ticks,
    stepping, kind, out_state, out_nbh, out_vec, out_pose, ranges,
):  # fmt: skip
    """Batch row ``i``: :func:`advance` (unless not ``stepping``), then :func:`observation`."""
    rng, fault_rng = rngs[2 * i], rngs[2 * i + 1]
    p = params[i]
    if stepping:
        advance(
            handles[i], fns, p, wheels[i], waypoints[i], n_waypoints[i], index[i], queue[i],
            queue_pos[i], acc[i], command[i], estimate[i], faults[i], clock[i], fix[i], meta[i],
            seen[i], rng, fault_rng, m, r, actions[i], commands[i, 0], commands[i, 1], n_ticks,
        )  # fmt: skip
    if kind >= 0:
        observation(
            handles[i], fns, p.pose_faults, fix[i], meta[i], faults[i], clock[i], rng, fault_rng,
            m, r, kind, out_state[i : i + 1], out_nbh[i], out_vec[i], out_pose[i], ranges[i],
        )  # fmt: skip


@numba.njit(cache=True)
def advance_rows(
    handles, fns, params, wheels, waypoints, n_waypoints, index, queue, queue_pos, acc, command,
    estimate, faults, clock, fix, meta, seen, rngs, m, r, actions, commands, n_ticks, rows,
    stepping, kind, out_state, out_nbh, out_vec, out_pose, ranges,
):  # fmt: skip
    """Batch rows ``rows`` one after the other (stacked state arrays, row ``i``'s generators
    ``rngs[2 i]`` and ``rngs[2 i + 1]``): :func:`advance` and :func:`observation` per row,
    with ``stepping`` False only the observations (after a reset)."""
    for j in range(rows.shape[0]):
        _row(
            rows[j], handles, fns, params, wheels, waypoints, n_waypoints, index, queue, queue_pos,
            acc, command, estimate, faults, clock, fix, meta, seen, rngs, m, r, actions, commands,
            n_ticks, stepping, kind, out_state, out_nbh, out_vec, out_pose, ranges,
        )  # fmt: skip


@numba.njit(cache=True, parallel=True)
def advance_all(
    handles, fns, params, wheels, waypoints, n_waypoints, index, queue, queue_pos, acc, command,
    estimate, faults, clock, fix, meta, seen, rngs, m, r, actions, commands, n_ticks, rows,
    stepping, kind, out_state, out_nbh, out_vec, out_pose, ranges,
):  # fmt: skip
    """:func:`advance_rows`, the rows spread over numba's threads (they share nothing)."""
    # numba's parallel loops take arrays and scalars, not tuples: the tables go in as
    # their parts and are put together again inside
    x0, y0, width, row_height = m.grid
    index_of, centres, tiles, pairs, target, target_xy = (
        m.index_of, m.centres, m.tiles, m.pairs, m.target, m.target_xy,
    )  # fmt: skip
    aim0, aim1, levels, nbh, obstacles, solids = m.aim0, m.aim1, m.levels, m.nbh, m.obstacles, m.solids
    boxes, edges, beams, lo, hi = m.boxes, m.edges, m.beams, m.lo, m.hi
    side, escape, max_steps, prey_moves, alternating, pos_sd = (
        r.side, r.escape, r.max_steps, r.prey_moves, r.alternating, r.pos_sd,
    )  # fmt: skip
    head_sd, pose_prey, pose_predator, chase_destination, range_sd, reach = (
        r.head_sd, r.pose_prey, r.pose_predator, r.chase_destination, r.range_sd, r.reach,
    )  # fmt: skip
    for j in numba.prange(rows.shape[0]):
        mj = MapTables(
            (x0, y0, width, row_height), index_of, centres, tiles, pairs, target, target_xy,
            aim0, aim1, levels, nbh, obstacles, solids, boxes, edges, beams, lo, hi,
        )  # fmt: skip
        rj = Rules(side, escape, max_steps, prey_moves, alternating, pos_sd, head_sd, pose_prey,
                   pose_predator, chase_destination, range_sd, reach)  # fmt: skip
        _row(
            rows[j], handles, fns, params, wheels, waypoints, n_waypoints, index, queue, queue_pos,
            acc, command, estimate, faults, clock, fix, meta, seen, rngs, mj, rj, actions,
            commands, n_ticks, stepping, kind, out_state, out_nbh, out_vec, out_pose, ranges,
        )  # fmt: skip
