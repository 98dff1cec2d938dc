"""Arbitration: which system controls the prey at each step (paper Sec. III-E, Eq. 4-5).

Surprise is the TD error delta of the critic, low-pass filtered separately for
positive and negative values (Eq. 4, rho = 0.1)::

    d_pos <- (1 - rho) d_pos + rho max(delta, 0)
    d_neg <- (1 - rho) d_neg + rho min(delta, 0)

and fear is the last reward. The rule (Eq. 5, kappa = -7, -3, -3, 1)::

    if d_neg < kappa_pav_dneg and last_reward < kappa_pav_r:     Pavlovian
    elif d_neg < kappa_modb_neg or d_pos > kappa_modb_pos:       model-based
    else:                                                        model-free

The paper prints the second test as ``kappa_modb_neg < d_neg``. Read literally, the
planner would take control whenever negative surprise is *small*, i.e. almost
always once learning converges, which contradicts its own Fig. 7 (control passes
to the model-free system over time) and the text ("when the environment yields
frequent unexpected changes ... the model-based subsystem should be prioritized").
The default is therefore ``d_neg < kappa_modb_neg``; ``second_test = "literal"``
gives the printed version. With a subset of systems only the branches of the
systems present are kept; the last system left takes the ``else``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum
from typing import Literal

import numba

from robotsim.config import ConfigError, check_range


class System(IntEnum):
    """The three systems of the brain."""

    PAVLOVIAN = 0
    MODEL_FREE = 1
    MODEL_BASED = 2

    @property
    def short(self) -> str:
        """The short name used in configs: ``pav``, ``mf`` or ``mb``."""
        return ("pav", "mf", "mb")[self]

    @classmethod
    def parse(cls, name: str) -> System:
        try:
            return {"pav": cls.PAVLOVIAN, "mf": cls.MODEL_FREE, "mb": cls.MODEL_BASED}[name]
        except KeyError:
            raise ConfigError(f"unknown system {name!r}; use pav, mf or mb") from None


@dataclass(frozen=True)
class ArbitratorConfig:
    """Parameters of the paper's arbitrator (Sec. III-E)."""

    rho: float = 0.1
    """Low-pass filter constant of the surprise signals (Eq. 4)."""
    kappa_pav_dneg: float = -7.0
    """Pavlovian takes over when d_neg is below this ..."""
    kappa_pav_r: float = -3.0
    """... and the last reward is below this (strong, sudden fear)."""
    kappa_modb_neg: float = -3.0
    """Model-based takes over when d_neg is below this (see ``second_test``) ..."""
    kappa_modb_pos: float = 1.0
    """... or when d_pos exceeds this (raised for the "OCD" prey, Sec. IV)."""
    second_test: Literal["below", "literal"] = "below"
    """``below``: model-based when d_neg < kappa_modb_neg (default, consistent with
    Fig. 7); ``literal``: kappa_modb_neg < d_neg as printed in Eq. 5."""
    reset_filters: bool = False
    """Reset both filters to 0 at the start of each episode (default: carry over)."""
    pavlovian_gate: Literal["paper", "fear_only"] = "paper"
    """``paper``: Eq. 5's test, d_neg < kappa_pav_dneg and last reward < kappa_pav_r;
    ``fear_only`` (not the paper's): the reward test alone. With V initialised to 0,
    delta = r >= -5 early on, so the filtered d_neg cannot reach kappa_pav_dneg = -7
    until the critic has learned; this reading shows what the evolved net does when
    fear alone lets it act."""

    @property
    def pav_dneg_threshold(self) -> float:
        """The d_neg threshold the Pavlovian test uses (+inf: no d_neg test)."""
        return math.inf if self.pavlovian_gate == "fear_only" else self.kappa_pav_dneg

    def __post_init__(self) -> None:
        check_range(self, "rho", 0.0, 1.0)
        for name in ("kappa_pav_dneg", "kappa_pav_r", "kappa_modb_neg", "kappa_modb_pos"):
            check_range(self, name)  # finite (thresholds on filtered TD errors and fear)
        if self.second_test not in ("below", "literal"):
            raise ConfigError(
                f"ArbitratorConfig.second_test must be 'below' or 'literal', got {self.second_test!r}"
            )
        if self.pavlovian_gate not in ("paper", "fear_only"):
            raise ConfigError(
                "ArbitratorConfig.pavlovian_gate must be 'paper' or 'fear_only', got "
                f"{self.pavlovian_gate!r}"
            )
        if not self.kappa_pav_dneg < self.kappa_modb_neg:
            raise ConfigError(
                "ArbitratorConfig: the paper requires kappa_pav_dneg < kappa_modb_neg, got "
                f"{self.kappa_pav_dneg} and {self.kappa_modb_neg}"
            )


@numba.njit(cache=True)
def filter_surprise(d_pos: float, d_neg: float, delta: float, rho: float) -> tuple[float, float]:
    """Eq. 4."""
    return (1.0 - rho) * d_pos + rho * max(delta, 0.0), (1.0 - rho) * d_neg + rho * min(delta, 0.0)


@numba.njit(cache=True)
def choose(
    has_pav: bool,
    has_mf: bool,
    has_mb: bool,
    d_pos: float,
    d_neg: float,
    last_reward: float,
    kappa_pav_dneg: float,
    kappa_pav_r: float,
    kappa_modb_neg: float,
    kappa_modb_pos: float,
    literal: bool,
) -> int:
    """Eq. 5 restricted to the systems present; returns a :class:`System` value."""
    if has_pav and d_neg < kappa_pav_dneg and last_reward < kappa_pav_r:
        return 0
    if has_mb:
        neg = kappa_modb_neg < d_neg if literal else d_neg < kappa_modb_neg
        if neg or d_pos > kappa_modb_pos:
            return 2
    if has_mf:
        return 1
    if has_mb:
        return 2
    return 0


class PaperArbitrator:
    """The arbitrator of Sec. III-E: filtered surprise (Eq. 4) and fear pick a system (Eq. 5)."""

    def __init__(self, config: ArbitratorConfig, systems: frozenset[System]) -> None:
        if not systems:
            raise ConfigError("an arbitrator needs at least one system")
        self.config = config
        self.systems = systems
        self.d_pos = 0.0
        self.d_neg = 0.0
        self._flags = (
            System.PAVLOVIAN in systems,
            System.MODEL_FREE in systems,
            System.MODEL_BASED in systems,
        )
        self._literal = config.second_test == "literal"

    def choose(self, last_reward: float) -> System:
        """The system in control for the next decision (Eq. 5), given the last reward."""
        c = self.config
        return System(
            choose(
                *self._flags, self.d_pos, self.d_neg, last_reward, c.pav_dneg_threshold, c.kappa_pav_r,
                c.kappa_modb_neg, c.kappa_modb_pos, self._literal,
            )
        )  # fmt: skip

    def update(self, delta: float) -> None:
        """Low-pass filter the TD error ``delta`` into d_pos and d_neg (Eq. 4)."""
        self.d_pos, self.d_neg = filter_surprise(self.d_pos, self.d_neg, delta, self.config.rho)

    def episode_start(self) -> None:
        """At an episode's start: reset the filters to 0 if ``reset_filters`` (else keep them)."""
        if self.config.reset_filters:
            self.d_pos = self.d_neg = 0.0


class FixedArbitrator(PaperArbitrator):
    """Always the same system (single systems and ablations); the filters are still tracked."""

    def __init__(self, config: ArbitratorConfig, system: System) -> None:
        super().__init__(config, frozenset({system}))
        self.system = system

    def choose(self, last_reward: float) -> System:
        """Always the one system this arbitrator was made with."""
        return self.system
