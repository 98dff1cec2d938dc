"""BatchHexWorld: the HexWorld over many episodes at once (numba), same trajectories.

Each row is one episode with its own start; ``step(actions)`` advances every
running episode by one decision with exactly the rules (and the kernel) of
:class:`~robotsim.hexworld.HexWorld`, so for the same starts and actions the two
agree step by step (a test proves it). Finished episodes stay finished until
:meth:`BatchHexWorld.restart` starts them again; :meth:`BatchHexWorld.observe`
gives everything the Gymnasium env reports (state, neighbourhood, distance, fear)
for every row in one kernel call. The native vector env
(:class:`robotsim.vector_env.HexVectorEnv`) is built on these.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numba
import numpy as np

from robotsim import hexkernel as K
from robotsim.hexworld import WorldConfig, world_tables


@numba.njit(cache=True)
def _step_all(k, prey, pred, steps, reason, reward, actions, active):
    # Check every action before moving anyone: a bad batch changes nothing.
    for i in range(len(actions)):
        if actions[i] < 0 or actions[i] > 8:
            return i
    tiles, pairs, centres, target, levels = k.tiles, k.pairs, k.centres, k.target, k.levels
    for i in range(len(prey)):
        if reason[i] != 0 or not active[i]:
            reward[i] = 0.0
            continue
        p, q, code, word = K.step(
            tiles, pairs, centres, target, k.escape, k.max_steps, k.prey_moves, k.alternating,
            prey[i], pred[i], steps[i], actions[i],
        )  # fmt: skip
        prey[i], pred[i] = p, q
        steps[i] += 1
        reason[i] = code
        reward[i] = K.reward_of(levels, word)
    return -1


@numba.njit(cache=True)
def _observe_all(tiles, pairs, prey, pred, state):
    for i in range(len(prey)):
        state[i] = K.state_of(tiles, prey[i], pairs[prey[i], pred[i]])


@numba.njit(cache=True, inline="always")
def _dl_mul(x: float, y: float) -> tuple[float, float]:
    """``x * y`` as an exact sum ``hi + lo`` (Dekker's product, Veltkamp's split)."""
    t = x * 134217729.0  # 2**27 + 1
    xh = t - (t - x)
    xl = x - xh
    t = y * 134217729.0
    yh = t - (t - y)
    yl = y - yh
    p = xh * yh
    q = xh * yl + xl * yh
    z = p + q
    return z, p - z + q + xl * yl


@numba.njit(cache=True)
def py_hypot(x: float, y: float) -> float:
    """``math.hypot(x, y)`` bit for bit, for finite ``x`` and ``y``.

    The single env reports ``math.hypot`` distances; CPython computes them with its
    own compensated algorithm (``vector_norm`` in ``Modules/mathmodule.c``), which
    differs from the C library's ``hypot`` (what numba and numpy call) in the last
    bit for about 0.5% of tile pairs. This transcription keeps the batch world's
    distances identical; a test checks it against ``math.hypot`` on every tile pair.
    """
    x, y = abs(x), abs(y)
    big = max(x, y)
    if big == 0.0:
        return 0.0
    e = math.frexp(big)[1]
    scale = math.ldexp(1.0, -e)  # lossless scaling of big into [0.5, 1)
    csum, frac1, frac2 = 1.0, 0.0, 0.0
    for v in (x * scale, y * scale):
        hi, lo = _dl_mul(v, v)
        s = csum + hi
        frac2 += (csum - s) + hi
        csum = s
        frac1 += lo
    h = math.sqrt(csum - 1.0 + (frac1 + frac2))
    hi, lo = _dl_mul(-h, h)
    s = csum + hi
    frac2 += (csum - s) + hi
    csum = s
    frac1 += lo
    h += (csum - 1.0 + (frac1 + frac2)) / (2.0 * h)  # differential correction
    return h / scale


@numba.njit(cache=True, inline="always")
def _observe_row(tiles, pairs, centres, levels, nbh_table, p, q, i, state, nbh, distance, fear):
    """Row ``i``'s percept (prey on ``p``, predator on ``q``) into the output arrays."""
    word = pairs[p, q]
    state[i] = K.state_of(tiles, p, word)
    row = tiles[p, K.COL_AREA] * 49 + tiles[q, K.COL_AREA]
    for j in range(nbh.shape[1]):  # an explicit loop: half the cost of a slice copy here
        nbh[i, j] = nbh_table[row, j]
    distance[i] = py_hypot(centres[p, 0] - centres[q, 0], centres[p, 1] - centres[q, 1])
    fear[i] = K.reward_of(levels, word)


@numba.njit(cache=True)
def _percepts_all(tiles, pairs, centres, levels, nbh_table, prey, pred, state, nbh, distance, fear):
    for i in range(len(prey)):
        _observe_row(
            tiles, pairs, centres, levels, nbh_table, prey[i], pred[i], i,
            state, nbh, distance, fear,
        )  # fmt: skip


@numba.njit(cache=True)
def _advance_all(
    k, nbh_table, prey, pred, steps, reason, reward, actions, rows, starts,
    state, nbh, distance, fear,
):  # fmt: skip
    # Restart, step and observe in one call: each numba call from Python pays a few
    # microseconds of argument unboxing (~2.5 us for these), a tenth of a 64-row step.
    for i in range(len(actions)):
        if actions[i] < 0 or actions[i] > 8:
            return i
    tiles, pairs, centres, target, levels = k.tiles, k.pairs, k.centres, k.target, k.levels
    restarted = np.zeros(len(prey), dtype=np.bool_)
    for j in range(len(rows)):
        r = rows[j]
        prey[r], pred[r] = starts[j, 0], starts[j, 1]
        steps[r] = 0
        reason[r] = 0
        restarted[r] = True
    for i in range(len(prey)):
        if restarted[i] or reason[i] != 0:
            reward[i] = 0.0
        else:
            p, q, code, word = K.step(
                tiles, pairs, centres, target, k.escape, k.max_steps, k.prey_moves,
                k.alternating, prey[i], pred[i], steps[i], actions[i],
            )  # fmt: skip
            prey[i], pred[i] = p, q
            steps[i] += 1
            reason[i] = code
            reward[i] = K.reward_of(levels, word)
        _observe_row(
            tiles, pairs, centres, levels, nbh_table, prey[i], pred[i], i,
            state, nbh, distance, fear,
        )  # fmt: skip
    return -1


class BatchObservation(NamedTuple):
    """What the prey perceives in every row (fresh arrays, one entry per row)."""

    state: np.ndarray
    """int64 ``(n,)``: the 1176-state index (Sec. III-C)."""
    neighbourhood: np.ndarray
    """int8 ``(n, 27)``: the 1-of-3 coded Moore neighbourhood (Sec. III-B)."""
    distance: np.ndarray
    """float64 ``(n,)``: prey-predator distance in metres, equal to the HexWorld's."""
    fear: np.ndarray
    """float64 ``(n,)``: the fear at the current positions (the last step's reward,
    or after a restart the fear at the start, as ``Percept.reward``)."""


class BatchHexWorld:
    """``n`` HexWorld episodes stepped together; arrays of tiles, rewards and reasons."""

    def __init__(self, config: WorldConfig, starts: np.ndarray) -> None:
        starts = np.asarray(starts, dtype=np.int64)
        if starts.ndim != 2 or starts.shape[1] != 2:
            raise ValueError(f"starts must have shape (n, 2), got {starts.shape}")
        self.config = config
        self._derive()
        self._check_starts(starts)
        self.prey = starts[:, 0].copy()
        self.predator = starts[:, 1].copy()
        n = len(starts)
        self.steps = np.zeros(n, dtype=np.int64)
        self.reason = np.zeros(n, dtype=np.int64)
        """Termination code per episode (0 while it runs)."""
        self.reward = np.zeros(n, dtype=np.float64)
        """Reward of the last step (0 for episodes that had already ended)."""

    def _derive(self) -> None:
        """What follows from the config alone (rebuilt, not pickled)."""
        config = self.config
        self.kernel = K.make_kernel(config)
        t = world_tables(config.grid, config.start_max_distance, config.predator_wins_area)
        self._obstacle = config.grid.obstacle
        # (prey area * 49 + predator area) -> the 27 neighbourhood bits, as the env's int8.
        self._nbh_table = np.ascontiguousarray(
            t.neighbourhood.reshape(-1, t.neighbourhood.shape[-1]), dtype=np.int8
        )
        # Python copies of the start tables: draw_start runs in Python, once per episode.
        self._start_prey = self.kernel.start_prey.tolist()
        self._start_ptr = self.kernel.start_ptr.tolist()
        self._start_idx = self.kernel.start_idx

    # The kernel and tables are tens of MB and follow from the config: pickle without them.
    _DERIVED = frozenset(
        {"kernel", "_obstacle", "_nbh_table", "_start_prey", "_start_ptr", "_start_idx"}
    )

    def __getstate__(self) -> dict[str, Any]:
        return {k: v for k, v in self.__dict__.items() if k not in self._DERIVED}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._derive()

    def __len__(self) -> int:
        return len(self.prey)

    @property
    def done(self) -> np.ndarray:
        """Per world: whether its episode has ended (any termination reason)."""
        return self.reason != 0

    def _check_starts(self, starts: np.ndarray) -> None:
        n_tiles = len(self._obstacle)
        bad = (starts < 0) | (starts >= n_tiles)
        if bad.any() or self._obstacle[starts].any() or (starts[:, 0] == starts[:, 1]).any():
            raise ValueError("every start must put prey and predator on two different free tiles")

    def draw_start(self, rng: np.random.Generator) -> tuple[int, int]:
        """A random valid start ``(prey, predator)``, drawn from ``rng`` exactly as
        :meth:`HexWorld.reset <robotsim.hexworld.HexWorld.reset>` draws it (same calls,
        same bounds, so the same generator gives the same start)."""
        start_prey = self._start_prey
        prey = start_prey[rng.integers(len(start_prey))]
        lo = self._start_ptr[prey]
        # The CSR row of start_ok[prey]: the same tiles in the same order as np.flatnonzero.
        predator = self._start_idx[lo + rng.integers(self._start_ptr[prey + 1] - lo)]
        return prey, int(predator)

    def restart(self, rows: np.ndarray, starts: np.ndarray, *, validate: bool = True) -> None:
        """Start episodes ``rows`` afresh at ``starts`` (``(len(rows), 2)`` prey and
        predator tiles): no step taken, running, reward 0. ``validate=False`` skips
        the check that the tiles are free and distinct (for starts from :meth:`draw_start`)."""
        rows = np.asarray(rows, dtype=np.int64)
        starts = np.asarray(starts, dtype=np.int64).reshape(len(rows), 2)
        if validate:
            if ((rows < 0) | (rows >= len(self))).any():
                raise ValueError(f"rows must lie in 0..{len(self) - 1}")
            self._check_starts(starts)
        self.prey[rows] = starts[:, 0]
        self.predator[rows] = starts[:, 1]
        self.steps[rows] = 0
        self.reason[rows] = 0
        self.reward[rows] = 0.0

    def states(self) -> np.ndarray:
        """The 1176-state index of every episode."""
        out = np.empty(len(self), dtype=np.int64)
        _observe_all(self.kernel.tiles, self.kernel.pairs, self.prey, self.predator, out)
        return out

    def _empty_observation(self) -> BatchObservation:
        n = len(self)
        return BatchObservation(
            np.empty(n, dtype=np.int64),
            np.empty((n, self._nbh_table.shape[1]), dtype=np.int8),
            np.empty(n, dtype=np.float64),
            np.empty(n, dtype=np.float64),
        )

    def observe(self) -> BatchObservation:
        """State, neighbourhood, distance and fear of every row (one kernel call)."""
        k = self.kernel
        out = self._empty_observation()
        _percepts_all(
            k.tiles, k.pairs, k.centres, k.levels, self._nbh_table, self.prey, self.predator, *out
        )
        return out

    def _check_actions(self, actions: np.ndarray) -> np.ndarray:
        a = np.asarray(actions)
        n = len(self)
        if a.shape != (n,) or a.dtype.kind not in "iu":
            raise ValueError(
                f"actions must be an integer array of shape ({n},), got {a.dtype} {a.shape}"
            )
        return a.astype(np.int64, copy=False)

    def advance(
        self,
        actions: np.ndarray,
        rows: np.ndarray | None = None,
        starts: np.ndarray | None = None,
        *,
        validate: bool = True,
    ) -> tuple[np.ndarray, BatchObservation]:
        """Restart ``rows`` at ``starts``, step every other running row, observe all.

        What :meth:`restart`, :meth:`step` with ``active`` false on ``rows``, and
        :meth:`observe` do in turn, in one kernel call (the vector env's autoreset
        step). Returns the rewards (0 on restarted and finished rows; the
        :attr:`reward` array itself) and the observation after the step. A bad
        action (any row) raises before anything changes.
        """
        a = self._check_actions(actions)
        if rows is None:
            r = np.empty(0, dtype=np.int64)
            st = np.empty((0, 2), dtype=np.int64)
        else:
            r = np.asarray(rows, dtype=np.int64)
            st = np.asarray(starts, dtype=np.int64).reshape(len(r), 2)
            if validate:
                if ((r < 0) | (r >= len(self))).any():
                    raise ValueError(f"rows must lie in 0..{len(self) - 1}")
                self._check_starts(st)
        out = self._empty_observation()
        bad = _advance_all(
            self.kernel, self._nbh_table, self.prey, self.predator, self.steps, self.reason,
            self.reward, a, r, st, *out,
        )  # fmt: skip
        if bad >= 0:
            raise ValueError(f"actions must lie in 0..8, got {int(a[bad])} at index {bad}")
        return self.reward, out

    def step(self, actions: np.ndarray, active: np.ndarray | None = None) -> np.ndarray:
        """Advance every running episode; returns the rewards (0 where already done).

        With ``active`` (bool ``(n,)``), only the running rows where it is true move;
        the others keep their tiles and get reward 0. Every action is checked, active
        or not, and a bad one raises before anything moves.
        """
        a = self._check_actions(actions)
        n = len(self)
        if active is None:
            active = np.ones(n, dtype=np.bool_)
        elif active.shape != (n,) or active.dtype != np.bool_:
            raise ValueError(f"active must be a bool array of shape ({n},)")
        bad = _step_all(
            self.kernel,
            self.prey,
            self.predator,
            self.steps,
            self.reason,
            self.reward,
            a,
            active,
        )
        if bad >= 0:
            raise ValueError(f"actions must lie in 0..8, got {int(a[bad])} at index {bad}")
        return self.reward
