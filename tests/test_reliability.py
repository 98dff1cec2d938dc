"""The reliability-based arbitrator (Lee, Shimojo and O'Doherty 2014): hand-computed
reliabilities and P_MB, range checks, and the fused engine equal to the objects."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from controllers.agent import Agent, BrainConfig, PavlovianConfig, agent_rngs
from controllers.arbitration import (
    R_COUNTS,
    R_P,
    ArbitratorConfig,
    ReliabilityArbitrator,
    ReliabilityConfig,
    System,
    chi_mb,
    chi_mf,
    p_update,
    reliability_state,
    reliability_update,
    spe_of,
)
from robotsim.config import ConfigError, from_mapping


def test_chi_mb_by_hand() -> None:
    # K = 3, counts (0, 10, 0): zero bin mean 11/13, var 11 * 2 / (13^2 * 14);
    # the others mean 1/13, var 12 / (13^2 * 14): chi = 91 and 15.1666..., 91 / 121.33
    assert chi_mb(0.0, 10.0, 0.0) == pytest.approx(91.0 / (91.0 + 2 * 182.0 / 12.0), rel=1e-12)
    assert chi_mb(0.0, 10.0, 0.0) == pytest.approx(0.75, rel=1e-12)
    assert chi_mb(0.0, 0.0, 0.0) == pytest.approx(1.0 / 3.0, rel=1e-12)  # no evidence
    # (2, 3, 5): means 3/13, 4/13, 6/13; var_k = (1 + n)(12 - n)/(13^2 14)
    means = np.array([3, 4, 6]) / 13
    var = np.array([3 * 10, 4 * 9, 6 * 7]) / (13**2 * 14)
    chis = means / var
    assert chi_mb(2.0, 3.0, 5.0) == pytest.approx(chis[1] / chis.sum(), rel=1e-12)


def test_chi_mf_and_p_update_by_hand() -> None:
    assert chi_mf(1.0, 5.0) == pytest.approx(0.8)
    assert chi_mf(7.0, 5.0) == 0.0 and chi_mf(0.0, 5.0) == 1.0  # clipped
    # dP/dt = a(1 - P) - b P from P = 0.7 over one step: P_inf = a / (a + b)
    a, b = 0.1, 0.2
    expected = 1 / 3 + (0.7 - 1 / 3) * math.exp(-0.3)
    assert p_update(0.7, a, b) == pytest.approx(expected, rel=1e-12)
    assert p_update(0.4, 0.0, 0.0) == 0.4  # no rates: P stays


def test_one_update_by_hand() -> None:
    cfg = ReliabilityConfig(window=2)
    state = reliability_state(cfg)
    # |delta| = 2: Omega 0.2; SPE 0.25 is "zero"
    reliability_update(state, -2.0, 0.25, True, 0.5, 0.1, 5.0, 1.2, 10.0, 1.0, 2.0)
    c_mf, c_mb = chi_mf(0.2, 5.0), chi_mb(0.0, 1.0, 0.0)
    alpha = 1.2 / (1 + math.exp(10.0 * c_mf))
    beta = 1.0 / (1 + math.exp(2.0 * c_mb))
    assert state[R_P] == pytest.approx(p_update(0.7, alpha, beta), rel=1e-12)
    # two positive SPEs push the zero out of the 2-event window
    for _ in range(2):
        reliability_update(state, 0.0, 1.0, True, 0.5, 0.1, 5.0, 1.2, 10.0, 1.0, 2.0)
    assert list(state[R_COUNTS : R_COUNTS + 3]) == [0.0, 0.0, 2.0]


def test_spe_reads_the_planner_memory_before_storing() -> None:
    mem_next = np.full((2, 9, 4), -1, dtype=np.int32)
    mem_n = np.zeros((2, 9), dtype=np.int32)
    assert spe_of(mem_next, mem_n, 0, 3, 1) == 1.0  # never tried: T = 0
    mem_next[0, 3, :3] = [1, 1, 0]
    mem_n[0, 3] = 3
    assert spe_of(mem_next, mem_n, 0, 3, 1) == pytest.approx(1 - 2 / 3)


@pytest.mark.parametrize(
    ("table", "needle"),
    [
        ({"kind": "lee"}, "kind must be one of 'paper', 'reliability'"),
        ({"reliability": {"eta": 0.0}}, "eta"),
        ({"reliability": {"p0": 1.5}}, "p0"),
        ({"reliability": {"window": 0}}, "window"),
        ({"reliability": {"delta_max": float("nan")}}, "delta_max"),
        ({"reliability": {"choice": "coin"}}, "choice must be one of 'threshold', 'sample'"),
        ({"reliability": {"a_alfa": 1.0}}, "unknown key 'a_alfa'"),
    ],
)
def test_bad_reliability_configs_are_named(table: dict, needle: str) -> None:  # type: ignore[type-arg]
    with pytest.raises(ConfigError, match=needle):
        from_mapping(ArbitratorConfig, table)


def test_agent_uses_the_reliability_arbitrator_and_pavlovian_override() -> None:
    arb = ArbitratorConfig(kind="reliability")
    agent = Agent(BrainConfig(arbitrator=arb), agent_rngs(np.random.SeedSequence(0)))
    assert isinstance(agent.arbitrator, ReliabilityArbitrator)
    a = agent.arbitrator
    a.d_neg = -8.0
    assert a.choose(-4.0) == System.PAVLOVIAN  # Eq. 5's override stays
    a.d_neg = 0.0
    a.state[R_P] = 0.51
    assert a.choose(-4.0) == System.MODEL_BASED
    a.state[R_P] = 0.49
    assert a.choose(-4.0) == System.MODEL_FREE


@pytest.mark.parametrize("choice", ["threshold", "sample"])
@pytest.mark.parametrize("systems", [("mf", "mb"), ("pav", "mf", "mb"), ("mf",)])
def test_fused_engine_equals_objects_with_the_reliability_arbitrator(
    choice: str, systems: tuple[str, ...]
) -> None:
    from scenarios.train import TrainConfig, train

    rel = ReliabilityConfig(choice=choice, reset_each_episode=choice == "sample")
    arb = ArbitratorConfig(kind="reliability", reliability=rel)
    brain = BrainConfig(systems=systems, arbitrator=arb, pavlovian=PavlovianConfig(weights="random"))
    cfg = TrainConfig(brain=brain, episodes=60, seed=3)
    a = train(cfg, log_steps=True)
    b = train(dataclasses.replace(cfg, engine="python"), log_steps=True)
    assert a.rows() == b.rows()
    for name in ("system", "delta", "d_pos", "d_neg", "reward"):
        assert np.array_equal(getattr(a.steps, name), getattr(b.steps, name)), name
    assert np.array_equal(a.agent.arbitrator.state, b.agent.arbitrator.state)  # type: ignore[attr-defined]
    if len(systems) > 1:  # both systems get control
        counts = np.bincount(a.steps.system, minlength=3)  # type: ignore[union-attr]
        assert counts[1] > 0 and counts[2] > 0, counts


def test_tables_keep_the_reliability_state(tmp_path) -> None:  # type: ignore[no-untyped-def]
    from controllers.agent import load_tables, save_tables
    from controllers.pavlovian import WeightsError
    from scenarios.train import TrainConfig, train

    brain = BrainConfig(systems=("mf", "mb"), arbitrator=ArbitratorConfig(kind="reliability"))
    trained = train(TrainConfig(brain=brain, episodes=30, seed=1)).agent
    save_tables(trained, tmp_path / "t.npz")
    fresh = Agent(brain, agent_rngs(np.random.SeedSequence(9)))
    load_tables(fresh, tmp_path / "t.npz")
    assert np.array_equal(fresh.arbitrator.state, trained.arbitrator.state)  # type: ignore[attr-defined]
    data = dict(np.load(tmp_path / "t.npz"))
    data["reliability"] = data["reliability"].copy()
    data["reliability"][R_P] = 1.5
    np.savez(tmp_path / "bad.npz", **data)
    with pytest.raises(WeightsError, match="'reliability' has Omega"):
        load_tables(fresh, tmp_path / "bad.npz")


def test_hud_shows_the_reliabilities() -> None:
    from robotsim import HexWorld, WorldConfig
    from robotsim.render import frame_of, render
    from robotsim.style import RenderStyle

    world = HexWorld(WorldConfig(), np.random.default_rng(0))
    world.reset()
    style = RenderStyle(width=900, height=600)
    base = frame_of(world, d_pos=0.5, d_neg=-2.0)
    with_rel = frame_of(world, d_pos=0.5, d_neg=-2.0, reliability=(0.8, 0.3, 0.1))
    a, b = render(base, style), render(with_rel, style)
    hud = (slice(None), slice(600, 900))  # the side panel
    diff = np.abs(a[hud].astype(int) - b[hud].astype(int)).sum(axis=2) > 0
    rows = np.flatnonzero(diff.any(axis=1))
    assert rows.size > 0 and rows.min() > 300  # drawn below the filters, nowhere else
    assert np.array_equal(a[:, :600], b[:, :600])  # the map is untouched


def test_run_identity_ignores_the_reliability_table_under_the_paper_arbitrator() -> None:
    from robotsim.hexworld import WorldConfig
    from scenarios.runs.spec import RunSpec

    def spec(arb: ArbitratorConfig) -> RunSpec:
        return RunSpec(BrainConfig(arbitrator=arb), WorldConfig(), 100, 0)

    paper = spec(ArbitratorConfig())
    tuned = spec(ArbitratorConfig(reliability=ReliabilityConfig(a_alpha=3.0)))
    assert paper.key == tuned.key  # the paper's arbitrator never reads the table
    lee = spec(ArbitratorConfig(kind="reliability"))
    lee_tuned = spec(ArbitratorConfig(kind="reliability", reliability=ReliabilityConfig(a_alpha=3.0)))
    assert len({paper.key, lee.key, lee_tuned.key}) == 3


def test_video_config_refuses_an_unknown_arbitrator() -> None:
    from scenarios.video.config import VideoConfig

    with pytest.raises(ConfigError, match=r"VideoConfig\.arbitrator must be one of"):
        VideoConfig(arbitrator="lee")  # type: ignore[arg-type]
