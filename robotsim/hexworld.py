"""HexWorld: the paper's discrete predator-prey world (Sec. III-A), pure, seeded and fast.

One decision (the ``paper`` schedule): the prey makes two moves of one tile toward
the action's target (each to the neighbour that best approximates the direction;
blocked -> the best free neighbour, else stay), then the predator makes one move of
one tile along the hex line toward the prey (it never enters the prey's tile). The
prey is thus twice as fast. Under the ``alternating`` schedule the prey makes one
move per decision and the predator moves every second decision.

After the moves: the reward is the fear at the new distance; the episode ends when
the distance exceeds the escape distance, when the prey is hidden (no line of
sight), or when the step limit is reached.

Everything a step needs is precomputed per (map, resolution) into flat tables that
plain Python indexes quickly (see :class:`WorldTables`); the batch world and the
numba kernels use the same tables as arrays.
"""

from __future__ import annotations

import functools
import math
from array import array
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np

from robotsim import areas as A
from robotsim.config import MAX_STEPS, ConfigError, check_range
from robotsim.hexgrid import HexGrid, check_table_memory, hex_grid
from robotsim.maps import Map, MapError, load_map
from robotsim.percept import Percept, Termination
from robotsim.tiling import DEFAULT_TILES_ACROSS

Schedule = Literal["paper", "alternating"]
RewardMode = Literal["fear", "reversed", "neutral"]

#: Padded target cells: area columns/rows -1..7, so that targets outside the arena exist.
_PAD = A.AREAS_PER_SIDE + 2

# For the hot path of HexWorld.step: module constants and the NamedTuple's own
# constructor (tuple.__new__ skips the generated __new__'s Python frame).
_RUNNING = Termination.NONE
_ESCAPED_DISTANCE = Termination.ESCAPED_DISTANCE
_ESCAPED_HIDDEN = Termination.ESCAPED_HIDDEN
_TIMEOUT = Termination.TIMEOUT
_new_percept = tuple.__new__


class MapConfigError(MapError, ConfigError):
    """A config names a map that cannot be loaded: a :class:`~robotsim.maps.MapError` and a
    :class:`~robotsim.config.ConfigError`, so a config file's error names the file and key."""


@dataclass(frozen=True)
class WorldConfig:
    """Parameters of the predator-avoidance task (shared by the hex and physics worlds)."""

    map: str = "paper"
    """Built-in map name or path to a map TOML file."""
    tiles_across: int = DEFAULT_TILES_ACROSS
    """Hex tiles per row; 42 makes each 7x7 area about 6 tiles across."""
    max_steps: int = 200
    """Decisions before an episode times out (the paper gives no limit; 0 = no limit)."""
    escape_distance: float = 0.5
    """Escape when the distance exceeds this fraction of the map side (Sec. III-A: 1/2)."""
    start_max_distance: float = 0.5
    """Starts have prey-predator distance <= this fraction of l (Sec. III-A: 1/2)."""
    schedule: Schedule = "paper"
    """``paper``: 2 prey moves + 1 predator move per decision; ``alternating``: 1 prey
    move per decision, the predator moving every second decision."""
    predator_wins_area: bool = False
    """When an area is both >= 20% obstacle and holds the predator: ``False`` (the
    paper's order) calls it ``obstacle``, ``True`` calls it ``predator``."""
    start_sampling: Literal["prey_first", "pairs"] = "prey_first"
    """How a random start is drawn (Sec. III-A says only "a random (free) position"):
    ``prey_first``, a uniform prey tile with a valid start, then a uniform predator
    tile for it; ``pairs``, a uniform valid (prey, predator) pair."""
    reward: RewardMode = "fear"
    """``fear``: Sec. III-A; ``reversed``: sign flipped (the OCD test, Sec. IV);
    ``neutral``: always 0 (devaluation)."""

    def __post_init__(self) -> None:
        check_range(self, "tiles_across", 7, 200)
        try:
            check_table_memory(self.tiles_across)
        except ValueError as exc:
            raise ConfigError(f"WorldConfig.{exc}") from None
        check_range(self, "max_steps", 0, MAX_STEPS)
        # beyond the diagonal (sqrt 2 of the side) no distance is an escape
        check_range(self, "escape_distance", 0.0, 1.4, low_open=True)
        check_range(self, "start_max_distance", 0.0, 1.4, low_open=True)
        if self.start_max_distance > self.escape_distance:
            raise ConfigError(
                f"WorldConfig.start_max_distance ({self.start_max_distance}) must not exceed "
                f"escape_distance ({self.escape_distance}): such starts would be escapes already"
            )
        if isinstance(self.map, Path):
            object.__setattr__(self, "map", str(self.map))
        if not isinstance(self.map, str) or not self.map.strip():
            raise ConfigError(
                f"WorldConfig.map must be a built-in map name or a map file path, got {self.map!r}"
            )
        if self.schedule not in ("paper", "alternating"):
            raise ConfigError(
                f"WorldConfig.schedule must be 'paper' or 'alternating', got {self.schedule!r}"
            )
        if self.start_sampling not in ("prey_first", "pairs"):
            raise ConfigError(
                "WorldConfig.start_sampling must be 'prey_first' or 'pairs', got "
                f"{self.start_sampling!r}"
            )
        if self.reward not in ("fear", "reversed", "neutral"):
            raise ConfigError(
                f"WorldConfig.reward must be 'fear', 'reversed' or 'neutral', got {self.reward!r}"
            )
        try:  # a bad map is reported when the config is made (naming the key), not mid-run
            load_map(self.map)
        except MapError as exc:
            raise MapConfigError(f"map: {exc}") from None

    @property
    def arena(self) -> Map:
        """The map this config names, loaded and validated."""
        return load_map(self.map)

    @property
    def grid(self) -> HexGrid:
        """The hex tiling of the map at ``tiles_across`` tiles per row."""
        return hex_grid(self.arena, self.tiles_across)

    @property
    def reward_levels(self) -> tuple[float, ...]:
        """Reward of each fear band under this config's reward mode."""
        if self.reward == "fear":
            return A.FEAR_LEVELS
        if self.reward == "reversed":
            return tuple(-v + 0.0 for v in A.FEAR_LEVELS)
        return (0.0,) * len(A.FEAR_LEVELS)


class WorldTables:
    """Precomputed tables of one (grid, start distance, area rule), shared by all worlds.

    Arrays (numpy, read-only) for the batch world and numba kernels, and flat
    Python ``bytes``/``array`` copies for the scalar :class:`HexWorld`.
    """

    def __init__(self, grid: HexGrid, start_max_distance: float, predator_wins_area: bool) -> None:
        self.grid = grid
        self._recipe = (grid, start_max_distance, predator_wins_area)
        side = grid.side
        n = grid.n_tiles
        self.n_tiles = n
        c = grid.centres
        self.tile_area = grid.tile_area
        self.area_is_obstacle = A.obstacle_areas(self.tile_area, grid.obstacle)
        self.neighbourhood = A.neighbourhood_table(self.area_is_obstacle, predator_wins_area)

        dx = c[None, :, 0] - c[:, None, 0]  # [prey, predator]: predator - prey
        dy = c[None, :, 1] - c[:, None, 1]
        dist = np.hypot(dx, dy)
        self.fear_band = A.fear_band(dist, side)
        self.pair_code = (
            A.direction_sector(dx, dy) * A.N_DISTANCE_BANDS + A.distance_band(dist, side)
        ).astype(np.uint8)
        free = ~grid.obstacle
        ok = (
            (grid.los.astype(bool))
            & (dist <= start_max_distance * side)
            & free[:, None]
            & free[None, :]
        )
        np.fill_diagonal(ok, False)
        self.start_ok = ok
        self.start_prey = np.flatnonzero(ok.any(axis=1))
        if len(self.start_prey) == 0:
            raise MapError(
                f"map {grid.map.name!r}: no valid episode start (no two free tiles in sight "
                f"within {start_max_distance} l)"
            )
        self.prey_order, self.prey_step = self._prey_move_tables(grid)

        # Flat copies for fast scalar indexing in pure Python.
        self.py_tile_area = self.tile_area.tolist()
        self.py_cx = c[:, 0].tolist()
        self.py_cy = c[:, 1].tolist()
        self.py_los = grid.los.tobytes()
        self.py_fear_band = self.fear_band.tobytes()
        self.py_pair_code = self.pair_code.tobytes()
        self.py_chase = array("i", grid.chase.astype(np.int32).tobytes())
        self.py_prey_step = array("i", self.prey_step.astype(np.int32).tobytes())
        self.py_target = [
            (a // A.AREAS_PER_SIDE + dy + 1) * _PAD + (a % A.AREAS_PER_SIDE + dx + 1)
            for a in range(A.N_AREAS)
            for dx, dy in A.MOORE_OFFSETS
        ]
        nb = self.neighbourhood.reshape(A.N_AREAS * A.N_AREAS, A.NEIGHBOURHOOD_SIZE)
        self.py_neighbourhood = [nb[k] for k in range(len(nb))]

    def start_prey_for(self, sampling: str) -> np.ndarray:
        """The prey tiles a start draws uniformly from: each once (``prey_first``) or
        once per valid predator tile (``pairs``: then a uniform predator tile for the
        drawn prey makes the pair uniform)."""
        if sampling == "prey_first":
            return self.start_prey
        if getattr(self, "_by_pair", None) is None:
            counts = self.start_ok[self.start_prey].sum(axis=1)
            self._by_pair = np.repeat(self.start_prey, counts)
        return self._by_pair

    def __reduce__(self) -> tuple[Any, tuple[HexGrid, float, bool]]:
        # Pickled as its recipe (a world pickles in kilobytes, not tens of MB).
        return world_tables, self._recipe

    def percept(
        self,
        prey: int,
        predator: int,
        reward: float,
        distance: float,
        reason: Termination,
        step: int,
    ) -> Percept:
        """The :class:`~robotsim.percept.Percept` of two tiles (the discretisation layer's last step)."""
        k = prey * self.n_tiles + predator
        pa, qa = self.py_tile_area[prey], self.py_tile_area[predator]
        return Percept(
            pa * 24 + self.py_pair_code[k],
            self.py_neighbourhood[pa * 49 + qa],
            reward,
            distance,
            prey,
            predator,
            pa,
            qa,
            reason,
            step,
        )

    def move_around(self, prey: int, target: int, predator: int) -> int:
        """The prey's move toward padded target cell ``target`` when its first choice
        is the predator's tile (rare): the next best free neighbour, else stay."""
        order = self.prey_order[prey, target]
        nbr = self.grid.neighbours[prey]
        for slot in order:
            if slot < 0:
                break
            tile = int(nbr[slot])
            if tile >= 0 and tile != predator and not self.grid.obstacle[tile]:
                return tile
        return prey

    def prey_path(self, prey: int, predator: int, action: int, moves: int) -> list[int]:
        """The tiles the prey visits in one decision: ``moves`` single-tile moves toward
        the centre of Moore cell ``action`` of its area, exactly as :meth:`HexWorld.step`
        makes them (the physics world drives through them as waypoints)."""
        target = self.py_target[self.py_tile_area[prey] * 9 + action]
        path = []
        for _ in range(moves):
            nxt = self.py_prey_step[prey * 81 + target]
            if nxt == predator:
                nxt = self.move_around(prey, target, predator)
            prey = nxt
            path.append(prey)
        return path

    @staticmethod
    def _prey_move_tables(grid: HexGrid) -> tuple[np.ndarray, np.ndarray]:
        """Neighbour preference order and obstacle-aware single move toward each target.

        ``order[t, g]``: the 6 neighbour slots of tile ``t`` by increasing distance to
        target cell ``g`` (the best approximation of the direction first), or all -1
        when the prey is already at the tile nearest the target.
        ``step[t, g]``: the move ignoring the predator (first free slot, else stay).
        """
        side, cell = grid.side, grid.side / A.AREAS_PER_SIDE
        ax = np.arange(-1, A.AREAS_PER_SIDE + 1)
        tx, ty = np.meshgrid((ax + 0.5) * cell, (ax + 0.5) * cell)  # [row=ay, col=ax]
        targets = np.stack([tx.ravel(), ty.ravel()], axis=1)  # (81, 2), index (ay+1)*9 + ax+1
        del side
        nbr = grid.neighbours
        exists = nbr >= 0
        nb_c = np.where(exists[..., None], grid.centres[np.maximum(nbr, 0)], np.nan)
        d_nb = np.linalg.norm(nb_c[:, None, :, :] - targets[None, :, None, :], axis=3)
        d_nb = np.where(np.isnan(d_nb), np.inf, d_nb)
        d_here = np.linalg.norm(grid.centres[:, None, :] - targets[None, :, :], axis=2)
        order = np.argsort(d_nb, axis=2, kind="stable")
        best = np.take_along_axis(d_nb, order[..., :1], axis=2)[..., 0]
        arrived = ~(best < d_here - 1e-9)
        order = np.where(arrived[..., None], -1, order)
        slot_tile = np.take_along_axis(
            np.broadcast_to(nbr[:, None, :], order.shape), np.maximum(order, 0), axis=2
        )
        usable = (order >= 0) & (slot_tile >= 0)
        usable &= ~grid.obstacle[np.maximum(slot_tile, 0)]
        first = np.argmax(usable, axis=2)
        any_usable = usable.any(axis=2)
        here = np.broadcast_to(np.arange(grid.n_tiles)[:, None], first.shape)
        step = np.where(
            any_usable, np.take_along_axis(slot_tile, first[..., None], axis=2)[..., 0], here
        )
        order = order.astype(np.int8)
        order.setflags(write=False)
        step = step.astype(np.int32)
        step.setflags(write=False)
        return order, step


def start_problem(
    grid: HexGrid, tables: WorldTables, max_distance: float, start: tuple[int, int],
    placement_only: bool = False,
) -> str | None:  # fmt: skip
    """Why ``start`` is not among ``tables.start_ok`` (``None``: it is), in words;
    ``placement_only``: only what no start may break (free, distinct tiles)."""
    prey, predator = start_tiles(start)
    for name, tile in (("prey", prey), ("predator", predator)):
        if not 0 <= tile < tables.n_tiles or grid.obstacle[tile]:
            return f"the {name} tile {tile} is not a free tile of the map"
    if prey == predator:
        return "prey and predator cannot share a tile"
    if placement_only or tables.start_ok[prey, predator]:
        return None
    gap = float(np.hypot(*(grid.centres[predator] - grid.centres[prey]))) / grid.side
    if gap > max_distance:
        return (f"tiles {prey} and {predator} are {gap:.3g} l apart, more than the "
                f"start_max_distance of {max_distance:g} l")  # fmt: skip
    return f"tiles {prey} and {predator} are not in sight of each other"


@functools.lru_cache(maxsize=8)
def world_tables(grid: HexGrid, start_max_distance: float, predator_wins_area: bool) -> WorldTables:
    """The cached :class:`WorldTables` for a grid and task settings."""
    return WorldTables(grid, start_max_distance, predator_wins_area)


class HexWorld:
    """The paper's discrete world: a prey and a predator on hex tiles (Sec. III-A).

    ``reset()`` draws a start from the world's generator (free tiles, distance <=
    ``start_max_distance * l``, in sight); ``step(action)`` takes one decision and
    returns the new :class:`~robotsim.percept.Percept`. Stepping a finished episode is an error.
    """

    def __init__(self, config: WorldConfig, rng: np.random.Generator) -> None:
        if not isinstance(config, WorldConfig):
            raise TypeError(
                f"HexWorld needs a WorldConfig (from a mapping: robotsim.config.from_mapping), "
                f"got {type(config).__name__}"
            )
        if not isinstance(rng, np.random.Generator):
            raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        self.config = config
        self.rng = rng
        self._derive()
        self.prey = -1
        self.predator = -1
        self.steps = 0
        self.reason = Termination.NONE
        self.last_action = -1
        self.percept: Percept | None = None

    def _derive(self) -> None:
        """Everything that follows from the config: tables and hot-path constants."""
        config = self.config
        self.grid = config.grid
        self.side = self.grid.side
        self.tables = world_tables(self.grid, config.start_max_distance, config.predator_wins_area)
        self._start_pool = self.tables.start_prey_for(config.start_sampling)
        self._levels = config.reward_levels
        self._escape = config.escape_distance * self.side
        self._max_steps = config.max_steps
        self._prey_moves = 2 if config.schedule == "paper" else 1
        self._alternating = config.schedule == "alternating"
        t = self.tables
        # What step() reads, unpacked from one tuple: cheaper than ~15 attribute loads.
        self._lookup = (
            t.py_target,
            t.py_tile_area,
            t.py_prey_step,
            t.py_chase,
            t.n_tiles,
            t.py_cx,
            t.py_cy,
            t.py_los,
            t.py_pair_code,
            t.py_neighbourhood,
            t.py_fear_band,
            self._levels,
            self._escape,
            self._max_steps,
            self._prey_moves,
            self._alternating,
        )

    # Pickled without what _derive() rebuilds: a world pickles in kilobytes.
    _DERIVED = frozenset(
        {
            "grid",
            "side",
            "tables",
            "_start_pool",
            "_levels",
            "_escape",
            "_max_steps",
            "_prey_moves",
            "_alternating",
            "_lookup",
        }
    )

    def __getstate__(self) -> dict[str, Any]:
        return {k: v for k, v in self.__dict__.items() if k not in self._DERIVED}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._derive()

    # -- episode control -------------------------------------------------------------
    def reset(self, start: tuple[int, int] | None = None) -> Percept:
        """Start a new episode at a random valid start, or at ``start = (prey, predator)``."""
        t = self.tables
        if start is None:
            pool = self._start_pool
            prey = int(pool[self.rng.integers(len(pool))])
            candidates = np.flatnonzero(t.start_ok[prey])
            predator = int(candidates[self.rng.integers(len(candidates))])
        else:
            prey, predator = start_tiles(start)
            for name, tile in (("prey", prey), ("predator", predator)):
                if not 0 <= tile < t.n_tiles or self.grid.obstacle[tile]:
                    raise ValueError(f"start {name} tile {tile} is not a free tile of the map")
            if prey == predator:
                raise ValueError("start: prey and predator cannot share a tile")
        self.prey, self.predator = prey, predator
        self.steps = 0
        self.last_action = -1
        self.reason = Termination.NONE
        self.percept = self._start_percept()
        return self.percept

    def start_problem(self, start: tuple[int, int], placement_only: bool = False) -> str | None:
        """Why ``start = (prey, predator)`` is not a start this world draws (``None``: it
        is one): the tiles must be free, distinct, in sight of each other and at most
        ``start_max_distance`` l apart (``WorldTables.start_ok``). ``placement_only``:
        only what :meth:`reset` itself refuses (free, distinct tiles)."""
        return start_problem(
            self.grid, self.tables, self.config.start_max_distance, start, placement_only
        )

    def draw_starts(self, n: int) -> np.ndarray:
        """``n`` random valid starts as an ``(n, 2)`` array of (prey, predator) tiles."""
        out = np.empty((n, 2), dtype=np.int64)
        t = self.tables
        pool = self._start_pool
        for i in range(n):
            prey = int(pool[self.rng.integers(len(pool))])
            cand = np.flatnonzero(t.start_ok[prey])
            out[i] = prey, cand[self.rng.integers(len(cand))]
        return out

    @property
    def prey_moves(self) -> int:
        """Single-tile moves of the prey per decision (2 on the paper's schedule)."""
        return self._prey_moves

    def hidden_share(self, lines: int = 5, spread: float = 1.0, from_body: bool = False) -> float:
        """How much of the prey's tile obstacle tiles hide from the predator's: the share of
        ``lines`` sight lines from the predator's tile centre to points spread across the
        prey's tile (perpendicular to the line between the centres, half a tile each side)
        that are blocked. The centre line is the world's own test (the tiles'
        line-of-sight table); the others cross an obstacle tile (sampled every third of a
        tile). 1: the whole tile is hidden. ``spread`` widens the span the lines reach
        (2: a whole tile each side). ``from_body``: the lines start from ``lines`` points
        across the predator's tile too (``lines`` squared lines)."""
        pairs = self._sight_lines(lines, spread, from_body)
        if not pairs:
            return 0.0
        c = self.grid.centres
        centres = ((float(c[self.predator, 0]), float(c[self.predator, 1])),
                   (float(c[self.prey, 0]), float(c[self.prey, 1])))  # fmt: skip
        cut = 0
        for a, b in pairs:
            if (a, b) == centres:  # the world's own test
                cut += not self.grid.los[self.prey, self.predator]
            else:
                cut += self._inside(a, b) > 0
        return cut / len(pairs)

    def sight_depth(self, lines: int = 5) -> float:
        """How plainly obstacle tiles stand between the agents (in tile sizes): over the
        ``lines`` squared sight lines between points across the two tiles, the least length
        of line on obstacle tiles (sampled every third of a tile); 0 when any line is clear."""
        depth = min((self._inside(a, b) for a, b in self._sight_lines(lines, 1.0, True)), default=0.0)
        return depth / self.grid.size

    def _inside(self, a: tuple[float, float], b: tuple[float, float]) -> float:
        """The length of the line a -> b on obstacle tiles, sampled every third of a tile."""
        on, step = self.grid.obstacle_samples(a, b)
        return len(on) * step

    def _sight_lines(
        self, lines: int, spread: float, from_body: bool
    ) -> list[tuple[tuple[float, float], tuple[float, float]]]:
        """Sight lines from points across the predator's tile (its centre alone without
        ``from_body``) to points across ``spread`` x the prey's, perpendicular to the line
        between the centres; none when the centres coincide."""
        g = self.grid
        (x, y), (qx, qy) = g.centres[self.prey], g.centres[self.predator]
        x, y, qx, qy = float(x), float(y), float(qx), float(qy)
        d = math.hypot(x - qx, y - qy)
        if d == 0.0:
            return []
        nx, ny = -(y - qy) / d, (x - qx) / d
        span = [2 * i / (lines - 1) - 1 for i in range(lines)] if lines > 1 else [0.0]
        r = spread * 0.5 * g.size
        eyes = [u * 0.5 * g.size for u in span] if from_body else [0.0]
        return [((qx + nx * e, qy + ny * e), (x + nx * u * r, y + ny * u * r))
                for e in eyes for u in span]  # fmt: skip

    def step(self, action: int) -> Percept:
        """Take one decision: the prey heads for Moore cell ``action`` (0..8)."""
        if action.__class__ is not int:
            action = as_action(action)
        if not 0 <= action < 9:
            raise ValueError(f"action must be an integer in 0..8 (a Moore cell), got {action!r}")
        if self.reason:
            raise RuntimeError("the episode has ended; call reset() before step()")
        prey, predator, steps = self.prey, self.predator, self.steps
        if prey < 0:
            raise RuntimeError("call reset() before step()")
        (
            target_of,
            area_of,
            step_of,
            chase_of,
            n,
            cx,
            cy,
            los,
            pair_code,
            neighbourhood,
            fear_band,
            levels,
            escape,
            max_steps,
            prey_moves,
            alternating,
        ) = self._lookup
        target = target_of[area_of[prey] * 9 + action]
        for _ in range(prey_moves):
            nxt = step_of[prey * 81 + target]
            if nxt == predator:
                nxt = self._prey_move_around(prey, target, predator)
            prey = nxt
        if not alternating or steps & 1:
            predator = chase_of[predator * n + prey]
        steps += 1
        self.prey, self.predator, self.steps = prey, predator, steps
        self.last_action = action
        # The new percept, built inline: this is the hot path of every Python-side run.
        k = prey * n + predator
        distance = math.hypot(cx[prey] - cx[predator], cy[prey] - cy[predator])
        if distance > escape:
            reason = _ESCAPED_DISTANCE
        elif not los[k]:
            reason = _ESCAPED_HIDDEN
        elif steps == max_steps:
            reason = _TIMEOUT
        else:
            reason = _RUNNING
        self.reason = reason
        prey_area = area_of[prey]
        predator_area = area_of[predator]
        percept = self.percept = _new_percept(
            Percept,
            (
                prey_area * 24 + pair_code[k],
                neighbourhood[prey_area * 49 + predator_area],
                levels[fear_band[k]],
                distance,
                prey,
                predator,
                prey_area,
                predator_area,
                reason,
                steps,
            ),
        )
        return percept

    # -- internals -----------------------------------------------------------------------
    def _prey_move_around(self, prey: int, target: int, predator: int) -> int:
        return self.tables.move_around(prey, target, predator)

    def _start_percept(self) -> Percept:
        """The percept at a fresh start: the fear felt there, no step taken yet."""
        t = self.tables
        prey, predator = self.prey, self.predator
        k = prey * t.n_tiles + predator
        distance = math.hypot(t.py_cx[prey] - t.py_cx[predator], t.py_cy[prey] - t.py_cy[predator])
        reward = self._levels[t.py_fear_band[k]]
        return t.percept(prey, predator, reward, distance, Termination.NONE, 0)


def start_tiles(start: object) -> tuple[int, int]:
    """A ``(prey, predator)`` start as two integers; anything else is a clear error."""
    try:
        pair = list(start)  # type: ignore[call-overload]
    except TypeError:
        pair = []
    ok = len(pair) == 2 and all(
        not isinstance(v, bool | np.bool_) and isinstance(v, int | np.integer) for v in pair
    )
    if not ok:
        raise ValueError(f"start must be a pair of tile indices (prey, predator), got {start!r}")
    return int(pair[0]), int(pair[1])


def as_action(action: object) -> int:
    """Accept Python and numpy integers; anything else is a clear error."""
    if isinstance(action, bool) or not isinstance(action, int | np.integer):
        if (
            isinstance(action, np.ndarray)
            and action.shape == ()
            and np.issubdtype(action.dtype, np.integer)
        ):
            return int(action)
        raise ValueError(f"action must be an integer in 0..8 (a Moore cell), got {action!r}")
    return int(action)


def build_world(config: WorldConfig, rng: np.random.Generator) -> HexWorld:
    """A fresh :class:`HexWorld` for ``config`` drawing from ``rng``."""
    return HexWorld(config, rng)
