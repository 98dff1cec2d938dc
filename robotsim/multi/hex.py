"""The hex world with a prey and ``k`` predators, each predator scripted or an agent.

The rules of :class:`~robotsim.hexworld.HexWorld` (Sec. III-A of the paper), with more
than one predator and predators that may be played by a policy:

* the prey's move is the hex world's (two single-tile moves toward the action's area
  on the paper's schedule), stepping around every predator's tile, not only one's;
* then each predator moves one tile: a scripted one along the hex line toward the
  prey (the paper's chase, which never enters the prey's tile), an agent by its
  action, one of the six neighbours (:data:`HEX_MOVES`, the slots of
  ``HexGrid.neighbours``: E, NE, NW, W, SW, SE) or 6 to stay, a move onto an obstacle
  or off the map staying; or with ``predator_action="area"`` an area action as the
  prey's (0..8: one tile toward that area of its Moore neighbourhood, the tile the
  prey's obstacle-aware move would take, the prey's own tile included). Predators may
  share a tile (they are points on the grid);
* a predator on the prey's tile after its move has caught it (``Termination.CAPTURED``);
  else the prey has escaped when every predator is beyond the escape distance or out
  of sight (``ESCAPED_HIDDEN`` when one within the distance is hidden from it,
  ``ESCAPED_DISTANCE`` when all are beyond it); else the step limit ends it;
* the prey's fear and percept are those of the *nearest* predator (the lowest index
  among equals), as the paper's percept holds one predator; a predator's percept is
  the same table read from its side (:meth:`MultiHexWorld.percept_of`).

With one scripted predator this is :class:`~robotsim.hexworld.HexWorld` bit for bit (the
same generator draws, moves and percepts; ``tests/test_multi.py`` compares them).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from robotsim.hexgrid import HexGrid
from robotsim.hexworld import HexWorld, WorldConfig, WorldTables, as_action
from robotsim.percept import Percept, Termination
from robotsim.render import Robot

#: A predator's actions on the grid: the six neighbour slots of ``HexGrid.neighbours``
#: (counter-clockwise from east), then stay.
HEX_MOVES = ("east", "north-east", "north-west", "west", "south-west", "south-east", "stay")
STAY = 6
#: A predator's action kinds on the grid: the hex moves, or the prey's area actions.
PREDATOR_ACTIONS = ("hex", "area")
#: Most predators a world holds.
MAX_PREDATORS = 4


class MultiHexWorld:
    """A prey and ``n_predators`` predators on the paper's hex grid.

    ``scripted[i]``: predator ``i`` chases by the paper's rule; else it moves by the
    action :meth:`step` is given for it. ``reset()`` draws a start (the first predator
    as :class:`~robotsim.hexworld.HexWorld` draws its one, the others among the prey's
    other valid partners, distinct tiles); ``step(prey_action, predator_actions)``
    takes one decision and returns the prey's :class:`~robotsim.percept.Percept`.
    """

    def __init__(
        self, config: WorldConfig, rng: np.random.Generator, n_predators: int = 1,
        scripted: Sequence[bool] | None = None, predator_action: str = "hex",
    ) -> None:  # fmt: skip
        if isinstance(n_predators, bool) or not isinstance(n_predators, int) or not (
            1 <= n_predators <= MAX_PREDATORS
        ):
            raise ValueError(f"predators must be an integer in 1..{MAX_PREDATORS}, got {n_predators!r}")
        if predator_action not in PREDATOR_ACTIONS:
            raise ValueError(
                f"unknown predator_action {predator_action!r} on the grid; choose one of "
                f"{', '.join(PREDATOR_ACTIONS)}"
            )
        self.predator_action = predator_action
        self.base = HexWorld(config, rng)  # the tables, the start pool, the single-prey rules
        self.config = config
        self.k = n_predators
        self.scripted = tuple(bool(s) for s in (scripted or (True,) * n_predators))
        if len(self.scripted) != n_predators:
            raise ValueError(f"scripted: {len(self.scripted)} flags for {n_predators} predators")
        t = self.base.tables
        self._start_pool = t.start_prey_for(config.start_sampling)
        self._levels = config.reward_levels
        self._escape = config.escape_distance * self.base.side
        self._alternating = config.schedule == "alternating"
        self.prey = -1
        self.predators: list[int] = []
        self.steps = 0
        self.reason = Termination.NONE
        self.nearest = 0
        self.percept: Percept | None = None

    @property
    def rng(self) -> np.random.Generator:
        """The generator of the starts (the single-predator world's)."""
        return self.base.rng

    @rng.setter
    def rng(self, rng: np.random.Generator) -> None:
        self.base.rng = rng

    @property
    def tables(self) -> WorldTables:
        """The map's precomputed tables (moves, sight, percepts)."""
        return self.base.tables

    @property
    def grid(self) -> HexGrid:
        """The hex tiling of the map."""
        return self.base.grid

    # -- episodes ----------------------------------------------------------------------
    def reset(self, start: Sequence[int] | None = None) -> Percept:
        """A random start, or ``start = (prey, predator_0, ..., predator_k-1)`` tiles."""
        t, rng = self.tables, self.rng
        if start is None:
            pool = self._start_pool
            prey = int(pool[rng.integers(len(pool))])
            candidates = np.flatnonzero(t.start_ok[prey])
            first = int(candidates[rng.integers(len(candidates))])
            predators = [first]
            rest = candidates[candidates != first]
            if self.k > 1:
                if len(rest) < self.k - 1:
                    raise ValueError(
                        f"tile {prey} has {len(candidates)} valid predator starts, fewer than "
                        f"the {self.k} predators"
                    )
                predators += [int(v) for v in rng.choice(rest, self.k - 1, replace=False)]
        else:
            tiles = list(start)
            if len(tiles) != self.k + 1 or not all(
                isinstance(v, int | np.integer) and not isinstance(v, bool) for v in tiles
            ):
                raise ValueError(
                    f"start must be {self.k + 1} tile indices (prey, then {self.k} predator"
                    f"{'s' if self.k > 1 else ''}), got {start!r}"
                )
            prey, predators = int(tiles[0]), [int(v) for v in tiles[1:]]
            for i, tile in enumerate([prey, *predators]):
                name = "prey" if i == 0 else f"predator_{i - 1}"
                if not 0 <= tile < t.n_tiles or self.grid.obstacle[tile]:
                    raise ValueError(f"start {name} tile {tile} is not a free tile of the map")
            if prey in predators:
                raise ValueError("start: a predator cannot start on the prey's tile")
        self.prey, self.predators = prey, predators
        self.steps = 0
        self.reason = Termination.NONE
        self.percept = self._percept(Termination.NONE)
        return self.percept

    def step(self, prey_action: int, predator_actions: Sequence[int] = ()) -> Percept:
        """One decision: the prey heads for Moore cell ``prey_action`` (0..8), then each
        predator moves (``predator_actions``: one 0..6 per agent predator, in index order;
        scripted ones take none)."""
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
        top, what = (STAY, "a neighbour, 6 = stay") if self.predator_action == "hex" else (8, "a Moore cell")
        for i, m in zip(agents, moves, strict=True):
            if isinstance(m, bool) or not isinstance(m, int | np.integer) or not 0 <= m <= top:
                if not (isinstance(m, np.ndarray) and m.shape == () and m.dtype.kind in "iu"
                        and 0 <= int(m) <= top):  # fmt: skip
                    raise ValueError(
                        f"predator_{i}'s action must be an integer in 0..{top} ({what}), got {m!r}"
                    )
        if self.reason:
            raise RuntimeError("the episode has ended; call reset() before step()")
        if self.prey < 0:
            raise RuntimeError("call reset() before step()")
        t, grid = self.tables, self.grid
        predators = self.predators
        prey = prey_path(t, self.prey, set(predators), action, self.base.prey_moves)[-1]
        steps = self.steps + 1
        if not self._alternating or self.steps & 1:
            given = dict(zip(agents, moves, strict=True))
            for i, q in enumerate(predators):
                if self.scripted[i]:
                    predators[i] = t.py_chase[q * t.n_tiles + prey]
                elif self.predator_action == "area":
                    goal = t.py_target[t.py_tile_area[q] * 9 + int(given[i])]
                    predators[i] = t.py_prey_step[q * 81 + goal]
                else:
                    m = int(given[i])
                    nb = int(grid.neighbours[q, m]) if m < STAY else q
                    predators[i] = nb if nb >= 0 and not grid.obstacle[nb] else q
        self.prey, self.steps = prey, steps
        self.reason = self._judge()
        self.percept = self._percept(self.reason)
        return self.percept

    def percept_of(self, i: int) -> Percept:
        """Predator ``i``'s percept: the prey's table read from the predator's tile (its
        area, the direction sector and distance band of the prey, its own 3x3 areas with
        the prey's area in the place of the predator's); the reward is the prey's fear."""
        t, q, prey = self.tables, self.predators[i], self.prey
        k = prey * t.n_tiles + q
        distance = math.hypot(t.py_cx[prey] - t.py_cx[q], t.py_cy[prey] - t.py_cy[q])
        fear = self._levels[t.py_fear_band[k]]
        return t.percept(q, prey, fear, distance, self.reason, self.steps)

    def distance_to(self, i: int) -> float:
        """Distance (m) between the prey's and predator ``i``'s tile centres."""
        t, q, p = self.tables, self.predators[i], self.prey
        return math.hypot(t.py_cx[p] - t.py_cx[q], t.py_cy[p] - t.py_cy[q])

    def frame_fields(self) -> dict[str, Any]:
        """The other predators for a frame (``others``, ``other_tiles``; the nearest is the
        view's predator)."""
        c = self.grid.centres
        tiles = [q for i, q in enumerate(self.predators) if i != self.nearest]
        return {"others": tuple(Robot(float(c[q, 0]), float(c[q, 1])) for q in tiles),
                "other_tiles": tuple(tiles)}  # fmt: skip

    def view(self) -> HexWorld:
        """The single-predator world of the prey and the nearest predator (for drawing)."""
        b = self.base
        b.prey, b.predator, b.steps, b.reason = self.prey, self.predators[self.nearest], self.steps, self.reason
        b.percept = self.percept
        return b

    # -- internals ------------------------------------------------------------------------
    def _judge(self) -> Termination:
        t, prey = self.tables, self.prey
        if prey in self.predators:
            return Termination.CAPTURED
        escape = self._escape
        near = [i for i in range(self.k) if self.distance_to(i) <= escape]
        if not near:
            return Termination.ESCAPED_DISTANCE
        if not any(t.py_los[prey * t.n_tiles + self.predators[i]] for i in near):
            return Termination.ESCAPED_HIDDEN
        if self.steps == self.config.max_steps:
            return Termination.TIMEOUT
        return Termination.NONE

    def _percept(self, reason: Termination) -> Percept:
        d = [self.distance_to(i) for i in range(self.k)]
        self.nearest = min(range(self.k), key=d.__getitem__)
        t, prey, q = self.tables, self.prey, self.predators[self.nearest]
        reward = self._levels[t.py_fear_band[prey * t.n_tiles + q]]
        return t.percept(prey, q, reward, d[self.nearest], reason, self.steps)


def prey_path(tables: WorldTables, prey: int, taken: set[int], action: int, moves: int) -> list[int]:
    """The tiles the prey visits in one decision toward Moore cell ``action`` of its area,
    stepping around every tile of ``taken`` (the predators'): with one predator,
    :meth:`WorldTables.prey_path <robotsim.hexworld.WorldTables.prey_path>`."""
    t, grid = tables, tables.grid
    target = t.py_target[t.py_tile_area[prey] * 9 + action]
    path = []
    for _ in range(moves):
        nxt = t.py_prey_step[prey * 81 + target]
        if nxt in taken:  # the next best free neighbour off every predator's tile, else stay
            nxt = prey
            nbr = grid.neighbours[prey]
            for slot in t.prey_order[prey, target]:
                if slot < 0:
                    break
                tile = int(nbr[slot])
                if tile >= 0 and tile not in taken and not grid.obstacle[tile]:
                    nxt = tile
                    break
        prey = nxt
        path.append(prey)
    return path
