"""The model-based (goal-directed) system: Monte-Carlo planning over a short memory (Sec. III-D).

For every (state, action) the planner keeps the last L outcomes (next state,
reward) it experienced: its model of transitions and rewards. To decide in state
s it scores each first action a by K Monte-Carlo rollouts of M steps through that
model: step i adds gamma_M^i times the reward of an outcome drawn uniformly from
the memory of the pair; after the first step, actions are epsilon_M-greedy on the
expected immediate reward (the mean of the pair's memory). A pair never explored
is worth 0 (the highest value: rewards are <= 0) and ends the rollout, which
favours exploration; an outcome that ended the episode ends it too. The best
first action is taken with probability 1 - epsilon_G, a random one otherwise.
Paper values: L = 4, K = 10, M = 5, epsilon_M = epsilon_G = 0.1, gamma_M = 0.99.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from controllers.base import Transition, check_percept, check_transition
from controllers.fastrng import below, seeded_state, uniform
from robotsim.areas import N_ACTIONS, N_STATES
from robotsim.config import check_range
from robotsim.percept import Percept

#: Next-state code of an outcome that ended the episode by escape (terminal).
TERMINAL = -1


@dataclass(frozen=True)
class PlannerConfig:
    """Parameters of the Monte-Carlo planner (Sec. III-D)."""

    memory: int = 4
    """L: outcomes kept per (state, action)."""
    rollouts: int = 10
    """K: Monte-Carlo simulations per first action."""
    horizon: int = 5
    """M: steps per simulation."""
    epsilon_m: float = 0.1
    """Random-action probability inside a simulation."""
    epsilon_g: float = 0.1
    """Random-action probability of the final choice."""
    gamma_m: float = 0.99
    """Discount inside a simulation."""

    def __post_init__(self) -> None:
        check_range(self, "memory", 1, 1000)
        check_range(self, "rollouts", 1, 10000)
        check_range(self, "horizon", 1, 1000)
        check_range(self, "epsilon_m", 0.0, 1.0)
        check_range(self, "epsilon_g", 0.0, 1.0)
        check_range(self, "gamma_m", 0.0, 1.0)


@numba.njit(cache=True)
def refresh_greedy(mem_mean: np.ndarray, greedy: np.ndarray, s: int) -> None:
    """Row ``s`` of the greedy table from the expected immediate rewards ``mem_mean[s]``.

    ``greedy[s, 0]`` is the number of actions tied at the best mean and
    ``greedy[s, 1:1 + count]`` those actions in ascending order (-1 after them): a
    simulated greedy step then costs one draw among them instead of a scan of the nine
    means (the scan ran at every step of every rollout and took about 60% of the
    planner's time; the row changes only when :func:`record` stores an outcome of ``s``).
    The draw and its outcome are those of the scan, so runs keep their numbers."""
    best = mem_mean[s, 0]
    for b in range(1, N_ACTIONS):
        if mem_mean[s, b] > best:
            best = mem_mean[s, b]
    count = 0
    for b in range(N_ACTIONS):
        if mem_mean[s, b] == best:
            count += 1
            greedy[s, count] = b
    greedy[s, 0] = count
    greedy[s, count + 1 :] = -1  # unused slots: the table is a function of the means


def greedy_table(mem_mean: np.ndarray) -> np.ndarray:
    """The greedy table of a memory's expected immediate rewards (:func:`refresh_greedy`)."""
    greedy = np.zeros((mem_mean.shape[0], N_ACTIONS + 1), dtype=np.int32)
    for s in range(mem_mean.shape[0]):
        refresh_greedy(mem_mean, greedy, s)
    return greedy


@numba.njit(cache=True)
def record(
    mem_next: np.ndarray,
    mem_r: np.ndarray,
    mem_n: np.ndarray,
    mem_head: np.ndarray,
    mem_mean: np.ndarray,
    greedy: np.ndarray,
    s: int,
    a: int,
    s2: int,
    r: float,
) -> None:
    """Store outcome (s2, r) of (s, a), dropping the oldest beyond L; the pair's mean and
    the state's greedy row follow."""
    L = mem_next.shape[2]
    h = mem_head[s, a]
    mem_next[s, a, h] = s2
    mem_r[s, a, h] = r
    mem_head[s, a] = (h + 1) % L
    n = min(mem_n[s, a] + 1, L)
    mem_n[s, a] = n
    total = 0.0
    for j in range(n):
        total += mem_r[s, a, j]
    mem_mean[s, a] = total / n
    refresh_greedy(mem_mean, greedy, s)


@numba.njit(cache=True)
def rollout_value(
    mem_next: np.ndarray,
    mem_r: np.ndarray,
    mem_n: np.ndarray,
    greedy: np.ndarray,
    s: int,
    a: int,
    rollouts: int,
    horizon: int,
    epsilon_m: float,
    gamma_m: float,
    rs: np.ndarray,
) -> float:
    """Mean discounted reward of ``rollouts`` simulations starting with (s, a)."""
    if mem_n[s, a] == 0:
        return 0.0  # never explored: worth 0 and no simulation to run
    total = 0.0
    for _ in range(rollouts):
        state, action, disc, ret = s, a, 1.0, 0.0
        for i in range(horizon):
            if i > 0:
                if uniform(rs) < epsilon_m:
                    action = below(rs, N_ACTIONS)
                else:
                    # greedy on the expected immediate reward, ties at random (the
                    # pick-th of the tied actions in ascending order: refresh_greedy)
                    count = greedy[state, 0]
                    pick = below(rs, count) if count > 1 else 0
                    action = greedy[state, 1 + pick]
            n = mem_n[state, action]
            if n == 0:
                break  # unexplored pair: worth 0, ends the rollout
            j = below(rs, n) if n > 1 else 0
            ret += disc * mem_r[state, action, j]
            nxt = mem_next[state, action, j]
            if nxt < 0:
                break  # the episode ended there
            state = nxt
            disc *= gamma_m
        total += ret
    return total / rollouts


@numba.njit(cache=True)
def plan(
    mem_next: np.ndarray,
    mem_r: np.ndarray,
    mem_n: np.ndarray,
    greedy: np.ndarray,
    s: int,
    rollouts: int,
    horizon: int,
    epsilon_m: float,
    epsilon_g: float,
    gamma_m: float,
    rs: np.ndarray,
    values: np.ndarray,
) -> int:
    """The planner's action in state ``s``; ``values`` receives each first action's score.

    The epsilon_G draw comes first so that a random choice skips the simulations
    (the same distribution of actions as drawing after them). ``rs`` is the planner's
    generator state (:mod:`controllers.fastrng`), advanced in place.
    """
    if uniform(rs) < epsilon_g:
        values[:] = np.nan
        return below(rs, N_ACTIONS)
    for a in range(N_ACTIONS):
        values[a] = rollout_value(
            mem_next, mem_r, mem_n, greedy, s, a, rollouts, horizon, epsilon_m, gamma_m, rs
        )
    best, count = values[0], 1
    for a in range(1, N_ACTIONS):
        if values[a] > best:
            best, count = values[a], 1
        elif values[a] == best:
            count += 1
    pick = below(rs, count) if count > 1 else 0
    for a in range(N_ACTIONS):
        if values[a] == best:
            if pick == 0:
                return a
            pick -= 1
    return 0  # unreachable


#: A slot of :func:`imagine`'s paths past the rollout's end.
NO_STATE = -2


@numba.njit(cache=True)
def imagine(
    mem_next: np.ndarray,
    mem_r: np.ndarray,
    mem_n: np.ndarray,
    greedy: np.ndarray,
    s: int,
    rollouts: int,
    horizon: int,
    epsilon_m: float,
    epsilon_g: float,
    gamma_m: float,
    rs: np.ndarray,
    values: np.ndarray,
    paths: np.ndarray,
) -> int:
    """:func:`plan` with the same draws, recording the simulations: ``paths[a, k]`` is the
    states rollout ``k`` of first action ``a`` imagined, step by step (``TERMINAL`` where
    it imagined the episode's end, :data:`NO_STATE` after its last step; all
    :data:`NO_STATE` when the epsilon_G draw chose at random, or the pair was never
    explored). Given a copy of the generator state ``plan`` started from, it returns the
    action ``plan`` returned and the same ``values``: the rollouts the planner imagined
    for that decision (what a video draws)."""
    paths[:] = NO_STATE
    if uniform(rs) < epsilon_g:
        values[:] = np.nan
        return below(rs, N_ACTIONS)
    for a in range(N_ACTIONS):
        if mem_n[s, a] == 0:
            values[a] = 0.0
            continue
        total = 0.0
        for k in range(rollouts):
            state, action, disc, ret = s, a, 1.0, 0.0
            for i in range(horizon):
                if i > 0:
                    if uniform(rs) < epsilon_m:
                        action = below(rs, N_ACTIONS)
                    else:
                        count = greedy[state, 0]
                        pick = below(rs, count) if count > 1 else 0
                        action = greedy[state, 1 + pick]
                n = mem_n[state, action]
                if n == 0:
                    break
                j = below(rs, n) if n > 1 else 0
                ret += disc * mem_r[state, action, j]
                nxt = mem_next[state, action, j]
                if k < paths.shape[1] and i < paths.shape[2]:
                    paths[a, k, i] = nxt
                if nxt < 0:
                    break
                state = nxt
                disc *= gamma_m
            total += ret
        values[a] = total / rollouts
    best, count = values[0], 1
    for a in range(1, N_ACTIONS):
        if values[a] > best:
            best, count = values[a], 1
        elif values[a] == best:
            count += 1
    pick = below(rs, count) if count > 1 else 0
    for a in range(N_ACTIONS):
        if values[a] == best:
            if pick == 0:
                return a
            pick -= 1
    return 0  # unreachable


class MonteCarloPlanner:
    """Model-based control by Monte-Carlo rollouts over the last L outcomes (Sec. III-D)."""

    def __init__(self, config: PlannerConfig, rng: np.random.Generator) -> None:
        self.config = config
        self.rng_state = seeded_state(rng)
        """State of the planner's own generator, seeded once from ``rng`` (every draw
        of the simulations and the final choice; :mod:`controllers.fastrng`)."""
        L = config.memory
        self.mem_next = np.full((N_STATES, N_ACTIONS, L), TERMINAL, dtype=np.int32)
        """Next state of each stored outcome (``TERMINAL`` when the episode ended)."""
        self.mem_r = np.zeros((N_STATES, N_ACTIONS, L), dtype=np.float64)
        """Reward of each stored outcome."""
        self.mem_n = np.zeros((N_STATES, N_ACTIONS), dtype=np.int32)
        """Outcomes stored per pair (at most L)."""
        self.mem_head = np.zeros((N_STATES, N_ACTIONS), dtype=np.int32)
        """Ring-buffer slot the next outcome of a pair goes to."""
        self.mem_mean = np.zeros((N_STATES, N_ACTIONS), dtype=np.float64)
        """Expected immediate reward per pair (0 when never explored)."""
        self.greedy = greedy_table(self.mem_mean)
        """Per state, the count and the list of the actions of best ``mem_mean``
        (:func:`refresh_greedy`); derived from ``mem_mean``, never stored."""
        self.values = np.zeros(N_ACTIONS, dtype=np.float64)
        """Scores of the first actions at the last decision (NaN after a random one)."""
        self.watched: np.ndarray | None = None
        """``None``: off. Set it to an array (e.g. ``np.empty(0)``) and :meth:`act` keeps in
        it a copy of the generator state each decision starts from, so that
        :meth:`imagined` can replay that decision's rollouts (a video's planner layer)."""

    def act(self, percept: Percept) -> int:
        """Plan from the percept's state (:func:`plan`); the first actions' scores stay in
        ``values``."""
        check_percept(percept, "MonteCarloPlanner.act")
        c = self.config
        if self.watched is not None:
            self.watched = self.rng_state.copy()
        return int(
            plan(
                self.mem_next, self.mem_r, self.mem_n, self.greedy, percept.state,
                c.rollouts, c.horizon, c.epsilon_m, c.epsilon_g, c.gamma_m, self.rng_state,
                self.values,
            )
        )  # fmt: skip

    def imagined(self, state: int, rng_state: np.ndarray) -> tuple[int, np.ndarray]:
        """The rollouts :meth:`act` imagined in ``state`` when its generator was at
        ``rng_state`` (a copy taken before it acted; not advanced): the action it chose
        and the imagined states ``(9, K, M)`` (:func:`imagine`). The planner itself is
        not touched."""
        c = self.config
        paths = np.empty((N_ACTIONS, c.rollouts, c.horizon), dtype=np.int32)
        values = np.empty(N_ACTIONS, dtype=np.float64)
        action = imagine(self.mem_next, self.mem_r, self.mem_n, self.greedy, state, c.rollouts,
                         c.horizon, c.epsilon_m, c.epsilon_g, c.gamma_m, rng_state.copy(), values,
                         paths)  # fmt: skip
        return int(action), paths

    def observe(self, transition: Transition) -> None:
        """Store the transition's outcome (next state or ``TERMINAL``, reward) in the memory
        of its (state, action)."""
        check_transition(transition, "MonteCarloPlanner.observe")
        p, nxt = transition.percept, transition.next_percept
        s2 = TERMINAL if nxt.terminated else nxt.state
        record(
            self.mem_next, self.mem_r, self.mem_n, self.mem_head, self.mem_mean, self.greedy,
            p.state, transition.action, s2, nxt.reward,
        )  # fmt: skip

    def outcomes(self, state: int, action: int) -> list[tuple[int, float]]:
        """The stored (next state, reward) outcomes of a pair, oldest first."""
        n, L, h = (
            int(self.mem_n[state, action]),
            self.config.memory,
            int(self.mem_head[state, action]),
        )
        slots = range(n) if n < L else [(h + j) % L for j in range(L)]
        return [
            (int(self.mem_next[state, action, j]), float(self.mem_r[state, action, j]))
            for j in slots
        ]
