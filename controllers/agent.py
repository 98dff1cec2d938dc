"""The composed brain: any subset of the three systems under an arbitrator (Sec. III-E).

Every learner observes every transition, whichever system acted, with the executed
action; the same TD error (Eq. 1) feeds the critic, the actor and the surprise
filters. The critic is kept whatever the subset, because the arbitrator's surprise
is its TD error; the actor only exists with the model-free system. V(terminal) = 0,
no TD error spans a reset, and the filters carry over between episodes unless
``reset_filters`` is set. Each step is recorded: which system acted, the TD error,
both filters and the reward.
"""

from __future__ import annotations

import json
from array import array
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from controllers.actor_critic import ActorCritic, ActorCriticConfig, ac_update
from controllers.arbitration import (
    ArbitratorConfig,
    PaperArbitrator,
    ReliabilityArbitrator,
    System,
    reliability_state_problem,
    spe_of,
)
from controllers.base import Transition, check_percept, check_transition
from controllers.fastrng import seeded_state
from controllers.pavlovian import WeightsError, checked_genome, load_genome, shipped_weights_path
from controllers.planner import TERMINAL, MonteCarloPlanner, PlannerConfig, greedy_table
from robotsim.areas import N_STATES
from robotsim.config import ConfigError, check_range
from robotsim.files import atomic_path, check_input_file, load_npz
from robotsim.percept import Percept

if TYPE_CHECKING:  # torch is imported when a net is built, not with the configs
    from controllers.pavlovian_net import PavlovianNet  # torch: only when a net is built


@dataclass(frozen=True)
class PavlovianConfig:
    """Where the Pavlovian net's weights come from (Sec. III-B)."""

    weights: str = "shipped"
    """``shipped`` (the evolved genome in the package), ``random`` (U[-init_scale,
    init_scale], from the run's seed) or a path to a genome ``.npz``."""
    hidden_layers: tuple[int, ...] = (10,)
    """Hidden layer sizes; the paper uses one layer whose size it does not give."""
    init_scale: float = 0.1
    """Half-width of the uniform range of random weights (Sec. III-B: 0.1)."""

    def __post_init__(self) -> None:
        check_range(self, "init_scale", 0.0, 1e3, low_open=True)
        if not isinstance(self.weights, str) or not self.weights.strip():
            raise ConfigError(
                "PavlovianConfig.weights must be 'shipped', 'random' or a genome file path, "
                f"got {self.weights!r}"
            )
        if self.weights not in ("shipped", "random"):  # a path: it must be there now

            check_input_file(self.weights, "PavlovianConfig.weights: genome file", ConfigError)
        if (
            not self.hidden_layers
            or len(self.hidden_layers) > 8
            or any(isinstance(h, bool) or not isinstance(h, int) or not 0 < h <= 10_000
                   for h in self.hidden_layers)
        ):  # fmt: skip
            raise ConfigError(
                "PavlovianConfig.hidden_layers must be 1 to 8 layer sizes of 1..10000 neurons, "
                f"got {self.hidden_layers}"
            )


@dataclass(frozen=True)
class BrainConfig:
    """Which systems the prey has and the parameters of each."""

    systems: tuple[str, ...] = ("pav", "mf", "mb")
    """Any non-empty subset of ``pav``, ``mf``, ``mb``."""
    actor_critic: ActorCriticConfig = field(default_factory=ActorCriticConfig)
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    arbitrator: ArbitratorConfig = field(default_factory=ArbitratorConfig)
    pavlovian: PavlovianConfig = field(default_factory=PavlovianConfig)

    def __post_init__(self) -> None:
        if isinstance(self.systems, str) or not isinstance(self.systems, (tuple, list)):
            raise ConfigError(
                f"BrainConfig.systems must be a list of names such as ('pav', 'mf'), "
                f"got {self.systems!r}"
            )
        for name, cls in (
            ("actor_critic", ActorCriticConfig), ("planner", PlannerConfig),
            ("arbitrator", ArbitratorConfig), ("pavlovian", PavlovianConfig),
        ):  # fmt: skip
            if not isinstance(getattr(self, name), cls):
                raise ConfigError(
                    f"BrainConfig.{name} must be a {cls.__name__} (from a mapping: "
                    f"robotsim.config.from_mapping), got {type(getattr(self, name)).__name__}"
                )
        if not self.systems:
            raise ConfigError("BrainConfig.systems must name at least one of pav, mf, mb")
        for name in self.systems:
            try:
                System.parse(name)
            except ConfigError as exc:
                raise ConfigError(f"BrainConfig.systems: {exc}") from None
        if len(set(self.systems)) != len(self.systems):
            raise ConfigError(f"BrainConfig.systems lists a system twice: {self.systems}")
        if self.arbitrator.kind == "reliability":
            try:
                self.arbitrator.reliability.normaliser(self.actor_critic.gamma)
            except ConfigError as exc:
                raise ConfigError(f"BrainConfig.arbitrator.reliability.delta_max: {exc}") from None

    @property
    def system_set(self) -> frozenset[System]:
        """The systems as :class:`~controllers.arbitration.System` members."""
        return frozenset(System.parse(s) for s in self.systems)


def build_pavlovian(config: PavlovianConfig, rng: np.random.Generator) -> PavlovianNet:
    """The Pavlovian net a config asks for."""
    from controllers.pavlovian_net import PavlovianNet  # torch: only when a net is built

    if config.weights == "random":
        return PavlovianNet.random(rng, config.hidden_layers, config.init_scale)
    path = shipped_weights_path() if config.weights == "shipped" else Path(config.weights)
    genome, hidden, _ = load_genome(path, config.hidden_layers)
    return PavlovianNet(genome, hidden)


class StepLog:
    """Per-step record of an agent: system, TD error, both filters, reward and whether the
    aggregated state stayed the same (compact arrays)."""

    def __init__(self) -> None:
        self.system = array("b")
        self.delta = array("d")
        self.d_pos = array("d")
        self.d_neg = array("d")
        self.reward = array("d")
        self.same = array("b")

    def __len__(self) -> int:
        return len(self.system)

    def as_arrays(self) -> dict[str, np.ndarray]:
        """The log as numpy arrays (copies): system, TD error, filters, reward, ``same``."""
        return {
            "system": np.frombuffer(self.system, dtype=np.int8).copy(),
            "delta": np.frombuffer(self.delta, dtype=np.float64).copy(),
            "d_pos": np.frombuffer(self.d_pos, dtype=np.float64).copy(),
            "d_neg": np.frombuffer(self.d_neg, dtype=np.float64).copy(),
            "reward": np.frombuffer(self.reward, dtype=np.float64).copy(),
            "same": np.frombuffer(self.same, dtype=np.int8).copy(),
        }


class Agent:
    """Pavlovian, model-free and model-based systems under an arbitrator: the paper's
    (Eq. 5) or, with ``arbitrator.kind = "reliability"``, Lee et al.'s (2014).

    ``rngs``: one generator per stochastic system (``mf``, ``mb``; ``pav`` for a
    random-weight net), e.g. from :func:`agent_rngs`.
    """

    def __init__(
        self,
        config: BrainConfig,
        rngs: dict[str, np.random.Generator],
        pavlovian: PavlovianNet | None = None,
        record: bool = True,
    ) -> None:
        if not isinstance(config, BrainConfig):
            raise TypeError(f"Agent needs a BrainConfig, got {type(config).__name__}")
        if not isinstance(rngs, dict) or not all(
            isinstance(rngs.get(k), np.random.Generator) for k in ("mf", "mb", "pav")
        ):
            raise TypeError(
                "Agent needs rngs = {'mf', 'mb', 'pav': numpy Generator}, e.g. "
                "agent_rngs(np.random.SeedSequence(seed))"
            )
        self.config = config
        systems = config.system_set
        self.systems = systems
        # The critic (and, with mf, the actor) always exists: its TD error is the surprise.
        self.actor_critic = ActorCritic(config.actor_critic, rngs["mf"])
        self.planner = (
            MonteCarloPlanner(config.planner, rngs["mb"]) if System.MODEL_BASED in systems else None
        )
        self.pavlovian: PavlovianNet | None = None
        if System.PAVLOVIAN in systems:
            self.pavlovian = pavlovian or build_pavlovian(config.pavlovian, rngs["pav"])
        self.arbitrator: PaperArbitrator
        if config.arbitrator.kind == "reliability":
            rel = ReliabilityArbitrator(
                config.arbitrator, systems,
                config.arbitrator.reliability.normaliser(config.actor_critic.gamma),
            )  # fmt: skip
            if self.planner is not None:
                rel.draw_state = self.planner.rng_state
            self.arbitrator = rel
        else:
            self.arbitrator = PaperArbitrator(config.arbitrator, systems)
        self._has_mf = System.MODEL_FREE in systems
        self.log = StepLog() if record else None
        self.last_system = System.MODEL_FREE
        self.last_delta = 0.0
        self.learning = True
        """``False``: a frozen brain (evaluation). The critic, the actor and the planner's
        memory stay as they are; the TD error is still computed and the arbitrator's
        filters still follow it, so control passes between the systems as it would."""

    def reseed(self, rngs: dict[str, np.random.Generator]) -> None:
        """Draw from new generators (``rngs`` as at construction): the actor's
        epsilon-greedy choices and the planner's simulations (its state array is
        rewritten in place, so a reliability arbitrator that shares it follows)."""
        self.actor_critic.rng = rngs["mf"]
        if self.planner is not None:
            self.planner.rng_state[:] = seeded_state(rngs["mb"])

    def episode_start(self) -> None:
        """Call at each reset (the filters may be reset)."""
        self.arbitrator.episode_start()

    def act(self, percept: Percept) -> int:
        """Arbitrate (Eq. 5) from the filters and the last reward, then ask that system."""
        if not isinstance(percept, Percept):
            raise TypeError(
                f"Agent.act needs a Percept (from a world's reset/step), got {percept!r}"
            )
        check_percept(percept, "Agent.act")
        system = self.arbitrator.choose(percept.reward)
        self.last_system = system
        if system == System.PAVLOVIAN:
            assert self.pavlovian is not None
            return self.pavlovian.act(percept)
        if system == System.MODEL_BASED:
            assert self.planner is not None
            return self.planner.act(percept)
        return self.actor_critic.act(percept)

    def observe(self, transition: Transition) -> float:
        """Every learner learns from the transition; returns the TD error."""
        check_transition(transition, "Agent.observe")
        ac = self.actor_critic
        delta = ac.td_error(transition)
        c = ac.config
        if self.learning:
            ac_update(
                ac.v,
                ac.pref,
                transition.percept.state,
                transition.action,
                delta,
                c.alpha,
                c.beta,
                self._has_mf,
            )
        if self.planner is not None:
            if isinstance(self.arbitrator, ReliabilityArbitrator):  # before it is stored
                nxt = transition.next_percept
                p = self.planner
                s2 = TERMINAL if nxt.terminated else nxt.state
                self.arbitrator.observe_spe(
                    spe_of(p.mem_next, p.mem_n, transition.percept.state, transition.action, s2)
                )
            if self.learning:
                self.planner.observe(transition)
        self.arbitrator.update(delta)
        self.last_delta = delta
        if self.log is not None:
            log = self.log
            log.system.append(int(self.last_system))
            log.delta.append(delta)
            log.d_pos.append(self.arbitrator.d_pos)
            log.d_neg.append(self.arbitrator.d_neg)
            log.reward.append(transition.next_percept.reward)
            nxt = transition.next_percept
            log.same.append(int(nxt.state == transition.percept.state and not nxt.terminated))
        return delta


def agent_rngs(seed_sequence: np.random.SeedSequence) -> dict[str, np.random.Generator]:
    """Independent generators for the stochastic systems, split from one seed."""
    if not isinstance(seed_sequence, np.random.SeedSequence):
        raise TypeError(
            f"agent_rngs needs a numpy.random.SeedSequence (e.g. SeedSequence(0)), got {seed_sequence!r}"
        )
    mf, mb, pav = seed_sequence.spawn(3)
    return {
        "mf": np.random.default_rng(mf),
        "mb": np.random.default_rng(mb),
        "pav": np.random.default_rng(pav),
    }


# -- learned tables on disk ---------------------------------------------------------------
TABLES_FORMAT = "robotsim-agent-tables/1"


def table_arrays(agent: Agent) -> dict[str, np.ndarray]:
    """The agent's learned tables (critic, actor, planner memory, filters, Pavlovian
    net) as named arrays: what :func:`save_tables` writes and :func:`apply_tables` reads."""

    arrays: dict[str, np.ndarray] = {
        "format": np.array(TABLES_FORMAT),
        "systems": np.array(json.dumps(sorted(s.short for s in agent.systems))),
        "v": agent.actor_critic.v.copy(),
        "pref": agent.actor_critic.pref.copy(),
        "filters": np.array([agent.arbitrator.d_pos, agent.arbitrator.d_neg]),
    }
    if agent.planner is not None:
        p = agent.planner
        arrays.update(
            mem_next=p.mem_next.copy(),
            mem_r=p.mem_r.copy(),
            mem_n=p.mem_n.copy(),
            mem_head=p.mem_head.copy(),
            mem_mean=p.mem_mean.copy(),
        )
    if isinstance(agent.arbitrator, ReliabilityArbitrator):
        arrays["reliability"] = agent.arbitrator.state.copy()
    if agent.pavlovian is not None:
        arrays["pav_genome"] = agent.pavlovian.genome()
        arrays["pav_hidden"] = np.asarray(agent.pavlovian.hidden, dtype=np.int64)
    return arrays


def save_tables(agent: Agent, path: str | Path) -> None:
    """Write the agent's learned tables (critic, actor, planner memory, filters) as ``.npz``."""
    target = Path(path)
    with atomic_path(target) as tmp, tmp.open("wb") as fh:
        np.savez(fh, **table_arrays(agent))  # type: ignore[arg-type]


def load_tables(agent: Agent, path: str | Path) -> None:
    """Load tables written by :func:`save_tables` into ``agent`` (same systems); never unpickles."""

    p = Path(path)
    apply_tables(agent, load_npz(p, "agent tables file", WeightsError), p)


def apply_tables(agent: Agent, data: dict[str, np.ndarray], p: str | Path = "tables") -> None:
    """Put tables (as :func:`table_arrays` gives them) into ``agent``, after checking every
    array (shape, kind, finite, in range) against it; ``p`` names the source in errors.
    Nothing is changed when a check fails."""

    if str(data.get("format", "")) != TABLES_FORMAT:
        raise WeightsError(f"{p}: not an agent tables file (format {data.get('format')!r})")
    try:
        listed = json.loads(str(data["systems"]))
    except (KeyError, ValueError) as exc:
        raise WeightsError(f"{p}: unreadable 'systems' entry ({exc})") from None
    if not isinstance(listed, list) or not all(isinstance(s, str) for s in listed):
        raise WeightsError(f"{p}: 'systems' must be a JSON list of names, got {listed!r}")
    systems = set(listed)
    want = {s.short for s in agent.systems}
    if systems != want:
        raise WeightsError(
            f"{p}: tables are for systems {sorted(systems)}, the agent has {sorted(want)}"
        )

    def take(
        name: str, like: np.ndarray, low: float | None = None, high: float | None = None
    ) -> np.ndarray:
        # Checked before any kernel indexes with it: shape, dtype kind (no silent float ->
        # int truncation, no complex), finiteness and range.
        if name not in data:
            raise WeightsError(f"{p}: missing array {name!r}")
        arr = data[name]
        if arr.shape != like.shape:
            raise WeightsError(f"{p}: {name!r} has shape {arr.shape}, expected {like.shape}")
        want_int = like.dtype.kind in "iu"
        if want_int and arr.dtype.kind not in "iu":
            raise WeightsError(f"{p}: {name!r} must hold integers, got dtype {arr.dtype}")
        if not want_int and arr.dtype.kind not in "fiu":
            raise WeightsError(f"{p}: {name!r} must hold real numbers, got dtype {arr.dtype}")
        if arr.dtype.kind == "f" and not np.isfinite(arr).all():
            raise WeightsError(f"{p}: {name!r} holds NaN or infinite values")
        if arr.size and (
            (low is not None and arr.min() < low) or (high is not None and arr.max() > high)
        ):
            raise WeightsError(
                f"{p}: {name!r} holds values outside {low}..{high} (found {arr.min()}..{arr.max()})"
            )
        return arr.astype(like.dtype)

    ac = agent.actor_critic
    new_v, new_pref = take("v", ac.v), take("pref", ac.pref)
    filters = take("filters", np.zeros(2))
    planner_arrays = {}
    if agent.planner is not None:
        pl = agent.planner
        L = pl.config.memory
        ranges = {
            "mem_next": (TERMINAL, N_STATES - 1),
            "mem_r": (None, None),
            "mem_n": (0, L),
            "mem_head": (0, L - 1),
            "mem_mean": (None, None),
        }
        for name, (low, high) in ranges.items():
            planner_arrays[name] = take(name, getattr(pl, name), low, high)
    pavlovian = _stored_pavlovian(p, data) if agent.pavlovian is not None else None
    reliability = None
    if isinstance(agent.arbitrator, ReliabilityArbitrator) and "reliability" in data:
        if data["reliability"].shape == (len(agent.arbitrator.state) - 2,):
            raise WeightsError(
                f"{p}: 'reliability' has the layout of robotsim before 2026-12-21 (no "
                "transition rates, P_MB integrated over dt = 1); train the brain again"
            )
        reliability = take("reliability", agent.arbitrator.state)
        problem = reliability_state_problem(reliability)
        if problem:
            raise WeightsError(f"{p}: 'reliability' {problem}")
    ac.v[:], ac.pref[:] = new_v, new_pref
    if reliability is not None:
        agent.arbitrator.state[:] = reliability  # type: ignore[attr-defined]
    agent.arbitrator.d_pos, agent.arbitrator.d_neg = float(filters[0]), float(filters[1])
    for name, arr in planner_arrays.items():
        getattr(agent.planner, name)[...] = arr
    if agent.planner is not None:
        agent.planner.greedy[...] = greedy_table(agent.planner.mem_mean)
    if pavlovian is not None:
        agent.pavlovian = pavlovian


def _stored_pavlovian(p: str | Path, data: dict[str, np.ndarray]) -> PavlovianNet | None:
    """The Pavlovian net saved with the tables (older files without one keep the agent's)."""
    from controllers.pavlovian_net import PavlovianNet  # torch: only when a net is built

    if "pav_genome" not in data and "pav_hidden" not in data:
        return None
    if "pav_genome" not in data or "pav_hidden" not in data:
        raise WeightsError(f"{p}: 'pav_genome' and 'pav_hidden' must be stored together")
    if data["pav_hidden"].ndim != 1:
        raise WeightsError(
            f"{p}: 'pav_hidden' must be a list of integers, got {data['pav_hidden']!r}"
        )
    genome, sizes = checked_genome(
        str(p), data["pav_genome"], data["pav_hidden"], ("pav_genome", "pav_hidden")
    )
    return PavlovianNet(genome, sizes)
