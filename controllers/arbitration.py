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

``kind = "reliability"`` replaces the model-based / model-free test by the arbitration
of Lee, Shimojo and O'Doherty (2014), the comparison the paper names as future work
(:class:`ReliabilityConfig`, :class:`ReliabilityArbitrator`): each system's
reliability is estimated from its own prediction errors, and the probability P_MB
that the model-based system controls follows their transition rates. The Pavlovian
test of Eq. 5 stays as an override.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import IntEnum
from typing import Literal

import numba
import numpy as np

from controllers.fastrng import uniform_draw
from robotsim.config import ConfigError, check_nested, check_range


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


#: The largest fear (the reward's magnitude in the closest band, :data:`robotsim.areas.FEAR_LEVELS`).
LARGEST_FEAR = 5.0


def td_error_bound(gamma: float, largest_reward: float = LARGEST_FEAR) -> float:
    """The bound on abs(delta) of the critic in this task: ``largest_reward / (1 - gamma)``.

    The rewards lie in [-F, 0] (fear; [0, F] reversed), F = ``largest_reward``. The
    critic starts at V = 0, and each TD(0) step with a rate in (0, 1] moves V(s) towards
    r + gamma V(s'), so V stays in [-F / (1 - gamma), 0]; then delta = r + gamma V(s') -
    V(s) lies in [-F - gamma F / (1 - gamma), F / (1 - gamma)] = [-F / (1 - gamma),
    F / (1 - gamma)]. This is the role of Lee et al.'s 40 (their largest reward: with
    gamma = 1 and two-step episodes also the bound on abs(RPE)). At F = 5, gamma = 0.99
    it is 500; the TD errors measured here reach about 50. After a reward reversal the
    values learned before can take abs(delta) up to twice the bound (chi_MF is clipped).
    """
    if not 0.0 <= gamma < 1.0:
        raise ConfigError(
            f"the TD-error bound largest fear / (1 - gamma) needs gamma < 1, got {gamma}; "
            "set arbitrator.reliability.delta_max"
        )
    return largest_reward / (1.0 - gamma)


@dataclass(frozen=True)
class ReliabilityConfig:
    """The reliability-based arbitration after Lee, Shimojo and O'Doherty (2014), as in
    their lab's code (``Bayesian_Arb.m``, ``Bayesian_Arb_Init.m``, ``simul_Arb.m`` of
    github.com/aktivhoon/arbitration-OCD).

    Model-based reliability from the state prediction error SPE = 1 - T(s, a, s'), T
    the share of the planner's stored next states of (s, a) equal to s' before the new
    outcome is stored (0 for a pair never tried, so SPE = 1). Each SPE falls in one of
    K = 3 bins (negative, zero, positive; ``zero_bin``); over the last ``window`` events
    with counts n_k (N = sum n_k), mean_k = (1 + n_k)/(K + N), var_k = (1 + n_k)(K + N -
    1 - n_k)/((K + N)^2 (K + N + 1)), chi_k = mean_k / var_k and chi_MB = chi_zero /
    sum_k chi_k. Model-free reliability from the critic's TD error: Omega <- Omega + eta
    (abs(delta) - Omega), chi_MF = (delta_max - Omega) / delta_max, clipped to [0, 1].
    Transition rates alpha = A_alpha / (1 + exp(B_alpha chi_MF)) (model-free ->
    model-based) and beta = A_beta / (1 + exp(B_beta chi_MB)) (model-based -> model-free);
    P_MB follows dP/dt = alpha (1 - P) - beta P, integrated exactly over ``dt`` per
    step. The rates' defaults are the lab code's initial values (``Bayesian_Arb_Init.m``;
    its fits start from them), not fitted ones.
    """

    spe_zero: float = 0.5
    """The SPE threshold of the zero bin (the lab code's ``PE_tolerance_m1``: 0.5)."""
    zero_bin: Literal["lee", "open"] = "lee"
    """``lee``: -spe_zero < SPE <= spe_zero is a zero error, SPE > spe_zero positive,
    SPE <= -spe_zero negative (``Bayesian_Arb.m`` counts the thresholds strictly below
    SPE); ``open``: abs(SPE) < spe_zero is zero (this project's versions before 2026-12-21:
    an SPE of exactly 0.5, common with 4 stored outcomes, was positive)."""
    window: int = 10
    """T: the last this-many SPE events make the counts n_k (the lab code: 10)."""
    eta: float = 0.1
    """Learning rate of Omega, the mean absolute TD error (the lab code: 0.1)."""
    delta_max: float | None = None
    """The normaliser of chi_MF: the TD-error magnitude at which the model-free system
    counts as unreliable (chi_MF = 0). ``None`` (default): the bound on abs(delta) in this
    task, largest fear / (1 - gamma) = 500 (:func:`td_error_bound`), as Lee et al. divide
    by the bound of theirs (40). This one number decides the split between the systems
    (docs/results-reliability.md sweeps it)."""
    dt: float = 0.1
    """The time step over which P_MB is integrated per transition (the lab code's
    ``Time_Step``, 0.1 in ``simul_Arb.m``; 1 was this project's before 2026-12-21)."""
    a_alpha: float = 1.2
    """A_alpha: the largest model-free -> model-based rate (the lab code's A_21)."""
    b_alpha: float = 10.0
    """B_alpha: how fast that rate falls as chi_MF rises (B_21)."""
    a_beta: float = 1.0
    """A_beta: the largest model-based -> model-free rate (A_12)."""
    b_beta: float = 2.0
    """B_beta: how fast that rate falls as chi_MB rises (B_12)."""
    p0: float = 0.7
    """P_MB at the start of learning (the lab code starts model-based at 0.7)."""
    choice: Literal["threshold", "sample"] = "sample"
    """``sample`` (default): the model-based system acts with probability P_MB (drawn
    from the planner's generator): a mixture of the two policies with weight P_MB, the
    analogue of Lee et al.'s P_MB-weighted sum of the two systems' values, which here are
    on different scales; ``threshold``: the model-based system acts when P_MB > 0.5 (the
    lab code's bookkeeping of the active model, which does not choose the action)."""
    reset_each_episode: bool = False
    """Reset Omega, the SPE counts and P_MB at each episode start (default: carry over,
    as the paper's filters do)."""

    def __post_init__(self) -> None:
        check_range(self, "spe_zero", 0.0, 1.0)
        check_range(self, "window", 1, 10_000)
        check_range(self, "eta", 0.0, 1.0, low_open=True)
        if self.delta_max is not None:
            check_range(self, "delta_max", 0.0, 1e6, low_open=True)
        check_range(self, "dt", 0.0, 100.0, low_open=True)
        check_range(self, "a_alpha", 0.0, 100.0)
        check_range(self, "b_alpha", -1000.0, 1000.0)
        check_range(self, "a_beta", 0.0, 100.0)
        check_range(self, "b_beta", -1000.0, 1000.0)
        check_range(self, "p0", 0.0, 1.0)
        if self.choice not in ("threshold", "sample"):
            raise ConfigError(
                f"ReliabilityConfig.choice must be 'threshold' or 'sample', got {self.choice!r}"
            )
        if self.zero_bin not in ("lee", "open"):
            raise ConfigError(
                f"ReliabilityConfig.zero_bin must be 'lee' or 'open', got {self.zero_bin!r}"
            )

    def normaliser(self, gamma: float) -> float:
        """chi_MF's normaliser for a critic with discount ``gamma``: ``delta_max``, or the
        bound on abs(delta) (:func:`td_error_bound`) when it is ``None``."""
        return self.delta_max if self.delta_max is not None else td_error_bound(gamma)


@dataclass(frozen=True)
class ArbitratorConfig:
    """Parameters of the arbitrator: the paper's (Sec. III-E) or the reliability-based one."""

    kind: Literal["paper", "reliability"] = "paper"
    """``paper``: Eq. 5; ``reliability``: Lee et al. (2014) between the model-based and
    model-free systems (``reliability``), Eq. 5's Pavlovian test kept as an override."""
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
    reliability: ReliabilityConfig = field(default_factory=ReliabilityConfig)
    """Parameters of ``kind = "reliability"`` (ignored by the paper's arbitrator)."""

    @property
    def pav_dneg_threshold(self) -> float:
        """The d_neg threshold the Pavlovian test uses (+inf: no d_neg test)."""
        return math.inf if self.pavlovian_gate == "fear_only" else self.kappa_pav_dneg

    def __post_init__(self) -> None:
        check_nested(self)
        if self.kind not in ("paper", "reliability"):
            raise ConfigError(
                f"ArbitratorConfig.kind must be 'paper' or 'reliability', got {self.kind!r}"
            )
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


# -- the reliability-based arbitrator (Lee, Shimojo and O'Doherty 2014) ----------------------

#: Layout of a reliability state vector (float64): Omega, P_MB, chi_MB, chi_MF, the
#: rates alpha and beta of the last step, the SPE-bin counts (negative, zero, positive),
#: the ring's next slot and its fill, then the ring of the last ``window`` bins.
R_OMEGA, R_P, R_CHI_MB, R_CHI_MF, R_ALPHA, R_BETA = 0, 1, 2, 3, 4, 5
R_COUNTS, R_HEAD, R_FILL, R_RING = 6, 9, 10, 11


def reliability_state(config: ReliabilityConfig, delta_max: float) -> np.ndarray:
    """A fresh reliability state: Omega 0, P_MB = p0, no SPE events yet (``delta_max``:
    chi_MF's normaliser, :meth:`ReliabilityConfig.normaliser`)."""
    state = np.zeros(R_RING + config.window)
    reset_reliability(state, config.p0, delta_max)
    return state


def reliability_state_problem(state: np.ndarray) -> str:
    """What is wrong with a stored reliability state (``""``: nothing): Omega >= 0,
    P_MB and both chi in [0, 1], rates >= 0, bins 0..2 whose counts match the ring's fill."""
    window = len(state) - R_RING
    omega, p, c_mb, c_mf = state[R_OMEGA], state[R_P], state[R_CHI_MB], state[R_CHI_MF]
    counts, head, fill = state[R_COUNTS : R_COUNTS + 3], state[R_HEAD], state[R_FILL]
    ring = state[R_RING:]
    if not np.isfinite(state).all():
        return "holds NaN or infinite values"
    if omega < 0 or not (0 <= p <= 1 and 0 <= c_mb <= 1 and 0 <= c_mf <= 1):
        return f"has Omega {omega}, P_MB {p}, chi_MB {c_mb}, chi_MF {c_mf} out of range"
    if state[R_ALPHA] < 0 or state[R_BETA] < 0:
        return f"has negative transition rates alpha {state[R_ALPHA]}, beta {state[R_BETA]}"
    if not (fill == int(fill) and 0 <= fill <= window and head == int(head) and 0 <= head < window):
        return f"has a window fill {fill} / head {head} that do not fit a window of {window}"
    if not np.isin(ring, (0.0, 1.0, 2.0)).all() or (counts < 0).any() or counts.sum() != fill:
        return "has SPE bins or counts that do not match"
    return ""


@numba.njit(cache=True)
def reset_reliability(state: np.ndarray, p0: float, delta_max: float) -> None:
    """Omega 0, no SPE events, P_MB = p0 (chi values of that empty history, rates 0: no
    step taken yet)."""
    state[:] = 0.0
    state[R_P] = p0
    state[R_CHI_MB] = chi_mb(0.0, 0.0, 0.0)
    state[R_CHI_MF] = chi_mf(0.0, delta_max)


@numba.njit(cache=True)
def spe_of(mem_next: np.ndarray, mem_n: np.ndarray, s: int, a: int, s2: int) -> float:
    """SPE = 1 - T(s, a, s'), T the share of the stored next states of (s, a) equal to s'
    (call before the new outcome is stored; a pair never tried has T = 0)."""
    n = mem_n[s, a]
    if n == 0:
        return 1.0
    same = 0
    for j in range(n):
        if mem_next[s, a, j] == s2:
            same += 1
    return 1.0 - same / n


@numba.njit(cache=True)
def spe_bin(spe: float, spe_zero: float, lee: bool) -> int:
    """The bin of an SPE: 0 negative, 1 zero, 2 positive. ``lee``: the number of the
    thresholds (-spe_zero, spe_zero) strictly below SPE, as ``Bayesian_Arb.m``
    (-spe_zero < SPE <= spe_zero is zero); else zero when abs(SPE) < spe_zero."""
    if lee:
        return (1 if -spe_zero < spe else 0) + (1 if spe_zero < spe else 0)
    return 1 if abs(spe) < spe_zero else (0 if spe < 0.0 else 2)


@numba.njit(cache=True)
def chi_mb(n_neg: float, n_zero: float, n_pos: float) -> float:
    """chi_MB from the SPE-bin counts: the zero bin's mean/variance ratio over all three
    (Dirichlet posterior with a flat prior, K = 3)."""
    k = 3.0
    total = n_neg + n_zero + n_pos
    chis = np.empty(3)
    counts = (n_neg, n_zero, n_pos)
    for i in range(3):
        n = counts[i]
        mean = (1.0 + n) / (k + total)
        var = (1.0 + n) * (k + total - 1.0 - n) / ((k + total) ** 2 * (k + total + 1.0))
        chis[i] = mean / var
    return chis[1] / (chis[0] + chis[1] + chis[2])


@numba.njit(cache=True)
def chi_mf(omega: float, delta_max: float) -> float:
    """chi_MF = (delta_max - Omega) / delta_max, clipped to [0, 1] (the lab code has no
    clip: its abs(RPE), hence Omega, cannot exceed its normaliser)."""
    return min(1.0, max(0.0, (delta_max - omega) / delta_max))


@numba.njit(cache=True)
def p_update(p: float, alpha: float, beta: float, dt: float) -> float:
    """P_MB after ``dt`` of dP/dt = alpha (1 - P) - beta P, integrated exactly (the lab
    code's P_inf + (P - P_inf) exp(-dt / tau), tau = 1 / (alpha + beta))."""
    rate = alpha + beta
    if rate <= 0.0:
        return p
    p_inf = alpha / rate
    return p_inf + (p - p_inf) * math.exp(-dt * rate)


@numba.njit(cache=True)
def reliability_update(
    state: np.ndarray,
    delta: float,
    spe: float,
    has_spe: bool,
    spe_zero: float,
    lee_bins: bool,
    eta: float,
    delta_max: float,
    a_alpha: float,
    b_alpha: float,
    a_beta: float,
    b_beta: float,
    dt: float,
) -> None:
    """One transition: Omega from abs(delta); the SPE's bin into the window (when the planner
    exists, ``has_spe``); both reliabilities; the rates; P_MB ``dt`` on."""
    state[R_OMEGA] += eta * (abs(delta) - state[R_OMEGA])
    window = len(state) - R_RING
    if has_spe:
        b = spe_bin(spe, spe_zero, lee_bins)
        head = int(state[R_HEAD])
        if state[R_FILL] >= window:  # the oldest event leaves the window
            state[R_COUNTS + int(state[R_RING + head])] -= 1.0
        else:
            state[R_FILL] += 1.0
        state[R_RING + head] = b
        state[R_COUNTS + b] += 1.0
        state[R_HEAD] = (head + 1) % window
    c_mb = chi_mb(state[R_COUNTS], state[R_COUNTS + 1], state[R_COUNTS + 2])
    c_mf = chi_mf(state[R_OMEGA], delta_max)
    state[R_CHI_MB] = c_mb
    state[R_CHI_MF] = c_mf
    alpha = a_alpha / (1.0 + math.exp(b_alpha * c_mf))
    beta = a_beta / (1.0 + math.exp(b_beta * c_mb))
    state[R_ALPHA] = alpha
    state[R_BETA] = beta
    state[R_P] = p_update(state[R_P], alpha, beta, dt)


@numba.njit(cache=True)
def choose_reliability(
    has_pav: bool,
    has_mf: bool,
    has_mb: bool,
    d_neg: float,
    last_reward: float,
    kappa_pav_dneg: float,
    kappa_pav_r: float,
    p_mb: float,
    draw: float,
) -> int:
    """The Pavlovian test of Eq. 5, then model-based when ``draw < p_mb`` (``draw`` = 0.5
    for the threshold rule, a uniform number for sampling), else model-free."""
    if has_pav and d_neg < kappa_pav_dneg and last_reward < kappa_pav_r:
        return 0
    if has_mb and has_mf:
        return 2 if draw < p_mb else 1
    if has_mf:
        return 1
    if has_mb:
        return 2
    return 0


class ReliabilityArbitrator(PaperArbitrator):
    """Lee et al.'s (2014) reliability-based arbitration between the model-based and
    model-free systems, with Eq. 5's Pavlovian override (:class:`ReliabilityConfig`).

    The surprise filters of Eq. 4 are still kept (the Pavlovian test reads d_neg).
    :meth:`observe_spe` must see each transition before the planner stores it.
    """

    def __init__(
        self, config: ArbitratorConfig, systems: frozenset[System], delta_max: float
    ) -> None:
        super().__init__(config, systems)
        self.delta_max = float(delta_max)
        """chi_MF's normaliser (:meth:`ReliabilityConfig.normaliser` of the critic's gamma)."""
        self.state = reliability_state(config.reliability, self.delta_max)
        """Omega, P_MB, chi_MB, chi_MF, the SPE-bin counts and their window."""
        self._spe = 0.0
        self._has_spe = False
        self.draw_state: np.ndarray | None = None
        """The generator state the ``sample`` choice draws from (the planner's)."""

    @property
    def p_mb(self) -> float:
        """P_MB: the probability (or, with the threshold rule, the weight) of model-based control."""
        return float(self.state[R_P])

    @property
    def chi_mb(self) -> float:
        """The model-based system's reliability, 0..1."""
        return float(self.state[R_CHI_MB])

    @property
    def chi_mf(self) -> float:
        """The model-free system's reliability, 0..1."""
        return float(self.state[R_CHI_MF])

    @property
    def rates(self) -> tuple[float, float]:
        """(alpha, beta) of the last step: the model-free -> model-based and model-based ->
        model-free transition rates (0, 0 before the first)."""
        return float(self.state[R_ALPHA]), float(self.state[R_BETA])

    def choose(self, last_reward: float) -> System:
        """The Pavlovian test of Eq. 5, then model-based or model-free by P_MB."""
        c = self.config
        r = c.reliability
        draw = 0.5
        if r.choice == "sample" and self._flags[1] and self._flags[2]:
            assert self.draw_state is not None, "the sample rule draws from the planner's generator"
            draw = uniform_draw(self.draw_state)
        return System(
            choose_reliability(
                *self._flags, self.d_neg, last_reward, c.pav_dneg_threshold, c.kappa_pav_r,
                self.p_mb, draw,
            )
        )  # fmt: skip

    def observe_spe(self, spe: float) -> None:
        """The state prediction error of the coming transition (before it is stored)."""
        self._spe, self._has_spe = spe, True

    def update(self, delta: float) -> None:
        """Eq. 4's filters, then the reliabilities and P_MB from this step's errors."""
        super().update(delta)
        r = self.config.reliability
        reliability_update(
            self.state, delta, self._spe, self._has_spe, r.spe_zero, r.zero_bin == "lee", r.eta,
            self.delta_max, r.a_alpha, r.b_alpha, r.a_beta, r.b_beta, r.dt,
        )  # fmt: skip
        self._has_spe = False

    def episode_start(self) -> None:
        """Reset the filters (``reset_filters``) and the reliabilities (``reset_each_episode``)."""
        super().episode_start()
        r = self.config.reliability
        if r.reset_each_episode:
            reset_reliability(self.state, r.p0, self.delta_max)
