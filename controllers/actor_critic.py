"""The model-free (habit) system: a tabular actor-critic (paper Sec. III-C, Eq. 1-3).

    delta_t = r_{t+1} + gamma V(s_{t+1}) - V(s_t)        (Eq. 1)
    V(s_t) <- V(s_t) + alpha delta_t                     (Eq. 2)
    pi(s_t, a_t) <- pi(s_t, a_t) + beta delta_t          (Eq. 3)

with V(terminal) = 0, and an epsilon-greedy actor over the preferences pi (ties
broken at random). The math lives in small numba kernels shared by this class and
the fused training engine, so both give the same numbers.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numba
import numpy as np

from controllers.base import Transition, check_percept, check_transition
from robotsim.areas import N_ACTIONS, N_STATES
from robotsim.config import ConfigError, check_range
from robotsim.percept import Percept


@dataclass(frozen=True)
class ActorCriticConfig:
    """Parameters of the actor-critic (Sec. III-C)."""

    alpha: float = 0.02
    """Critic learning rate (Eq. 2)."""
    beta: float = 0.02
    """Actor learning rate (Eq. 3)."""
    gamma: float = 0.99
    """Discount factor (Eq. 1)."""
    epsilon: float = 0.1
    """Probability of a random action (epsilon-greedy actor)."""
    terminal_value: Literal["zero", "bootstrap"] = "zero"
    """The critic's value of the state after an escape: ``zero`` (an escape ends the
    episode, V(terminal) = 0, the usual episodic TD) or ``bootstrap`` (the paper only
    says "a new episode was started": the state seen at the escape is bootstrapped as
    if the task went on)."""

    def __post_init__(self) -> None:
        check_range(self, "alpha", 0.0, 1.0)
        check_range(self, "beta", 0.0, 1.0)
        check_range(self, "gamma", 0.0, 1.0)
        check_range(self, "epsilon", 0.0, 1.0)
        if self.terminal_value not in ("zero", "bootstrap"):
            raise ConfigError(
                "ActorCriticConfig.terminal_value must be 'zero' or 'bootstrap', got "
                f"{self.terminal_value!r}"
            )


@numba.njit(cache=True)
def greedy(row: np.ndarray, rng: np.random.Generator) -> int:
    """Index of the largest value of ``row``, ties broken uniformly at random."""
    best = row[0]
    count = 1
    for a in range(1, len(row)):
        v = row[a]
        if v > best:
            best, count = v, 1
        elif v == best:
            count += 1
    if count == 1:
        for a in range(len(row)):
            if row[a] == best:
                return a
    pick = rng.integers(0, count)
    for a in range(len(row)):
        if row[a] == best:
            if pick == 0:
                return a
            pick -= 1
    return 0  # unreachable


@numba.njit(cache=True)
def epsilon_greedy(row: np.ndarray, epsilon: float, rng: np.random.Generator) -> int:
    """With probability ``epsilon`` a uniform action, else :func:`greedy`."""
    if rng.random() < epsilon:
        return int(rng.integers(0, len(row)))
    return greedy(row, rng)


@numba.njit(cache=True)
def td_error(v: np.ndarray, s: int, r: float, s2: int, terminal: bool, gamma: float) -> float:
    """Eq. 1, with V(terminal) = 0."""
    nxt = 0.0 if terminal else v[s2]
    return r + gamma * nxt - v[s]


@numba.njit(cache=True)
def ac_update(
    v: np.ndarray,
    pref: np.ndarray,
    s: int,
    a: int,
    delta: float,
    alpha: float,
    beta: float,
    update_actor: bool,
) -> None:
    """Eq. 2 and 3 in place."""
    v[s] += alpha * delta
    if update_actor:
        pref[s, a] += beta * delta


class ActorCritic:
    """Tabular actor-critic over the 1176 states and 9 actions (Sec. III-C, Eq. 1-3).

    ``act`` is epsilon-greedy over the actor's preferences; ``observe`` applies
    Eq. 1-3 to a transition and returns the TD error, which the agent also feeds
    to the arbitrator's surprise filters.
    """

    def __init__(self, config: ActorCriticConfig, rng: np.random.Generator) -> None:
        self.config = config
        self.rng = rng
        self.v = np.zeros(N_STATES, dtype=np.float64)
        """The critic: state values V(s)."""
        self.pref = np.zeros((N_STATES, N_ACTIONS), dtype=np.float64)
        """The actor: action preferences pi(s, a)."""

    def act(self, percept: Percept) -> int:
        """Epsilon-greedy on the actor's preferences of the percept's state."""
        check_percept(percept, "ActorCritic.act")
        return int(epsilon_greedy(self.pref[percept.state], self.config.epsilon, self.rng))

    def probabilities(self, state: int) -> np.ndarray:
        """The probability :meth:`act` takes each action in ``state``: epsilon spread over
        the nine, the rest shared by the actions tied at the highest preference."""
        row = self.pref[state]
        eps = self.config.epsilon
        best = row == row.max()
        return eps / len(row) + (1.0 - eps) * best / best.sum()

    def td_error(self, transition: Transition) -> float:
        """Eq. 1 for ``transition`` (no update)."""
        p, nxt = transition.percept, transition.next_percept
        return float(
            td_error(
                self.v,
                p.state,
                nxt.reward,
                nxt.state,
                nxt.terminated and self.config.terminal_value == "zero",
                self.config.gamma,
            )
        )

    def observe(self, transition: Transition) -> float:
        """Learn from a transition (Eq. 1-3); returns the TD error."""
        check_transition(transition, "ActorCritic.observe")
        delta = self.td_error(transition)
        c = self.config
        ac_update(
            self.v,
            self.pref,
            transition.percept.state,
            transition.action,
            delta,
            c.alpha,
            c.beta,
            True,
        )
        return delta
