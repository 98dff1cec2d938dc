"""The reliability-based arbitrator (Lee, Shimojo and O'Doherty 2014): hand-computed
reliabilities and P_MB, range checks, and the fused engine equal to the objects."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from controllers.agent import Agent, BrainConfig, PavlovianConfig, agent_rngs
from controllers.arbitration import (
    R_ALPHA,
    R_BETA,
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
    spe_bin,
    spe_of,
    td_error_bound,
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
    assert p_update(0.7, a, b, 1.0) == pytest.approx(expected, rel=1e-12)
    assert p_update(0.4, 0.0, 0.0, 1.0) == 0.4  # no rates: P stays
    # Lee's time step: a tenth of the way (in time) to the fixed point
    slow = 1 / 3 + (0.7 - 1 / 3) * math.exp(-0.03)
    assert p_update(0.7, a, b, 0.1) == pytest.approx(slow, rel=1e-12)


def test_one_update_by_hand() -> None:
    cfg = ReliabilityConfig(window=2)
    state = reliability_state(cfg, 5.0)
    # |delta| = 2: Omega 0.2; SPE 0.25 is "zero"
    reliability_update(state, -2.0, 0.25, True, 0.5, True, 0.1, 5.0, 1.2, 10.0, 1.0, 2.0, 0.1)
    c_mf, c_mb = chi_mf(0.2, 5.0), chi_mb(0.0, 1.0, 0.0)
    alpha = 1.2 / (1 + math.exp(10.0 * c_mf))
    beta = 1.0 / (1 + math.exp(2.0 * c_mb))
    assert (state[R_ALPHA], state[R_BETA]) == pytest.approx((alpha, beta), rel=1e-12)
    assert state[R_P] == pytest.approx(p_update(0.7, alpha, beta, 0.1), rel=1e-12)
    # two positive SPEs push the zero out of the 2-event window
    for _ in range(2):
        reliability_update(state, 0.0, 1.0, True, 0.5, True, 0.1, 5.0, 1.2, 10.0, 1.0, 2.0, 0.1)
    assert list(state[R_COUNTS : R_COUNTS + 3]) == [0.0, 0.0, 2.0]


def test_spe_bins_lee_and_open() -> None:
    # Bayesian_Arb.m: the bin is 1 + the number of thresholds (-0.5, 0.5) strictly below SPE
    lee = [spe_bin(x, 0.5, True) for x in (-1.0, -0.5, -0.49, 0.0, 0.5, 0.51, 1.0)]
    assert lee == [0, 0, 1, 1, 1, 2, 2]
    open_ = [spe_bin(x, 0.5, False) for x in (-1.0, -0.5, -0.49, 0.0, 0.5, 0.51, 1.0)]
    assert open_ == [0, 0, 1, 1, 2, 2, 2]  # an SPE of exactly 0.5 was positive


def test_the_normaliser_is_the_bound_on_the_td_error() -> None:
    assert td_error_bound(0.99) == pytest.approx(500.0)
    assert ReliabilityConfig().normaliser(0.99) == pytest.approx(500.0)
    assert ReliabilityConfig(delta_max=50.0).normaliser(0.99) == 50.0
    agent = Agent(
        BrainConfig(arbitrator=ArbitratorConfig(kind="reliability")),
        agent_rngs(np.random.SeedSequence(0)),
    )
    assert agent.arbitrator.delta_max == pytest.approx(500.0)  # type: ignore[attr-defined]
    from controllers.actor_critic import ActorCriticConfig

    with pytest.raises(ConfigError, match=r"reliability\.delta_max: .*gamma < 1"):
        BrainConfig(
            actor_critic=ActorCriticConfig(gamma=1.0),
            arbitrator=ArbitratorConfig(kind="reliability"),
        )
    # the derivation: TD(0) from V = 0 with rewards in [-5, 0] and any rate in (0, 1]
    # keeps V in [-F / (1 - gamma), 0] and abs(delta) within the bound. Its edges are
    # reached: states 0-2 under the largest fear for long (V -> -500), then a step to
    # state 3 (never learned, V = 0) with no fear, and from state 3 back into the fear
    rng = np.random.default_rng(0)
    gamma, bound = 0.99, td_error_bound(0.99)
    v = np.zeros(4)
    deltas = []
    for t in range(100_000):
        s = int(rng.integers(3)) if t % 5000 else 3
        s2 = 3 if t % 5000 == 4999 else int(rng.integers(3))
        r = 0.0 if s2 == 3 else -5.0
        delta = r + gamma * v[s2] - v[s]
        deltas.append(delta)
        if s != 3:
            v[s] += rng.uniform(0.5, 1.0) * delta
        assert -bound - 1e-9 <= v.min() and v.max() <= 0.0
    assert max(deltas) <= bound + 1e-9 and min(deltas) >= -bound - 1e-9
    assert max(deltas) > 0.99 * bound and min(deltas) < -0.99 * bound


def _lab_code_transcription(
    spes: list[float], rpes: list[float], *, tol: float, lr: float, normaliser: float,
    a12: float, b12: float, a21: float, b21: float, dt: float, p0: float, T: int,
) -> list[dict[str, float]]:  # fmt: skip
    """Bayesian_Arb.m (github.com/aktivhoon/arbitration-OCD; modelOpt = 2 "mixedArb",
    opt_ArbModel = 0 "dynamical transition"), transcribed from its equations with its
    names: model 1 is the model-based system, model 2 the model-free one. One addition:
    chi_MF is clipped to [0, 1] (the lab code's (40 - absPE) / 40 has no clip because its
    abs(RPE) cannot exceed 40). Initial values as Bayesian_Arb_Init.m, no discount."""
    K = 3
    thr = tol * np.array([-1.0, 1.0])
    history = np.zeros((K, T))
    discount = np.ones(T)
    abs_pe = 0.0
    prob_prev = p0
    out = []
    for spe, rpe in zip(spes, rpes, strict=True):
        # (1) find the corresponding row: ind_neg = find((thr - SPE) < 0)
        ind_update = int(np.sum((thr - spe) < 0)) + 1  # 1: neg, 2: zero, 3: pos
        # (2) shift the PE history one column toward the past, count 1 in the first
        history[:, 1:] = history[:, :-1].copy()
        history[:, 0] = 0.0
        history[ind_update - 1, 0] = 1.0
        num = history @ discount
        # (3) posterior mean & var
        sum_k = num.sum()
        sum_k_excl = sum_k - num
        mean = (1 + num) / (K + sum_k)
        var = ((1 + num) / ((K + sum_k) ** 2)) / (K + sum_k + 1) * (K + sum_k_excl - 1)
        inv_fano = mean / var
        # MF model (m2), mixedArb
        abs_pe = abs_pe + lr * (abs(rpe) - abs_pe)
        m2_inv_fano = min(1.0, max(0.0, (normaliser - abs_pe) / normaliser))
        # Dynamic arbitration
        input1 = inv_fano[1]  # m1_wgt = [0 1 0]
        rate12 = a12 / (1 + np.exp(b12 * input1 / inv_fano.sum()))
        rate21 = a21 / (1 + np.exp(b21 * m2_inv_fano / 1.0))
        tau = 1 / (rate12 + rate21)
        prob_inf = rate21 * tau
        prob = prob_inf + (prob_prev - prob_inf) * np.exp(-dt / tau)
        prob_prev = prob
        out.append({"chi_mb": input1 / inv_fano.sum(), "chi_mf": m2_inv_fano,
                     "alpha": rate21, "beta": rate12, "p_mb": prob})  # fmt: skip
    return out


def test_the_update_equals_a_transcription_of_the_lab_code() -> None:
    # 64 steps: SPEs in every bin and on both boundaries (-0.5, 0.5), the window filled and
    # then sliding (its count clip), and TD errors that drive Omega past the normaliser
    # (chi_MF's clip at 0) and back
    rng = np.random.default_rng(7)
    edges = [-1.0, -0.5, -0.49, 0.0, 0.25, 0.5, 0.5, 0.51, 0.75, 1.0]
    spes = edges + list(rng.choice(edges + list(rng.uniform(-1, 1, 8)), 54))
    rpes = list(rng.uniform(-3, 3, 20)) + [60.0, -55.0] * 10 + list(rng.uniform(-1, 1, 24))
    cfg = ReliabilityConfig(dt=0.1, p0=0.7)
    normaliser = 20.0
    ref = _lab_code_transcription(
        spes, rpes, tol=cfg.spe_zero, lr=cfg.eta, normaliser=normaliser, a12=cfg.a_beta,
        b12=cfg.b_beta, a21=cfg.a_alpha, b21=cfg.b_alpha, dt=cfg.dt, p0=cfg.p0, T=cfg.window,
    )  # fmt: skip
    arb = ReliabilityArbitrator(
        ArbitratorConfig(kind="reliability", reliability=cfg),
        frozenset({System.MODEL_FREE, System.MODEL_BASED}),
        normaliser,
    )
    clipped = bins = 0
    for spe, rpe, want in zip(spes, rpes, ref, strict=True):
        arb.observe_spe(spe)
        arb.update(rpe)
        got = {"chi_mb": arb.chi_mb, "chi_mf": arb.chi_mf, "alpha": arb.rates[0],
               "beta": arb.rates[1], "p_mb": arb.p_mb}  # fmt: skip
        for name, value in want.items():
            assert got[name] == pytest.approx(value, abs=1e-12, rel=0), name
        clipped += arb.chi_mf == 0.0
        bins |= 1 << spe_bin(spe, 0.5, True)
    assert len(spes) >= 50 and bins == 0b111 and clipped > 0
    assert arb.state[R_COUNTS : R_COUNTS + 3].sum() == cfg.window  # the window is full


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
        ({"reliability": {"dt": 0.0}}, "dt must be > 0"),
        ({"reliability": {"zero_bin": "closed"}}, "zero_bin must be one of 'lee', 'open'"),
        ({"reliability": {"choice": "coin"}}, "choice must be one of 'threshold', 'sample'"),
        ({"reliability": {"a_alfa": 1.0}}, "unknown key 'a_alfa'"),
    ],
)
def test_bad_reliability_configs_are_named(table: dict, needle: str) -> None:  # type: ignore[type-arg]
    with pytest.raises(ConfigError, match=needle):
        from_mapping(ArbitratorConfig, table)


def test_agent_uses_the_reliability_arbitrator_and_pavlovian_override() -> None:
    assert ReliabilityConfig().choice == "sample"  # the default (tested in the engines below)
    arb = ArbitratorConfig(kind="reliability", reliability=ReliabilityConfig(choice="threshold"))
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
    data["reliability"] = data["reliability"][:-2]  # the layout before the rates were kept
    np.savez(tmp_path / "old.npz", **data)
    with pytest.raises(WeightsError, match="layout of robotsim before 2026-12-21"):
        load_tables(fresh, tmp_path / "old.npz")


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
    from robotsim.layout import layout

    lay = layout(style, "", True)
    below = lay.box("d_neg")
    assert below is not None
    for name in ("reliability_title", "P_MB", "chi_MB", "chi_MF"):  # below the filters, with ink
        box = lay.box(name)
        assert box is not None and box.y > below.y, name
        roi = b[box.y : box.y + box.h, box.x : box.x + box.w]
        assert np.any(roi != np.array(style.background, np.uint8)), name
    # the map is untouched (above its scale bar, whose label follows the HUD's font)
    assert np.array_equal(a[:500, :600], b[:500, :600])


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
    # Eq. 5's model-based test is not read under the reliability arbitrator: Fig. 8's
    # "OCD" prey (kappa_modb_pos raised) is the healthy one
    lee_ocd = spec(ArbitratorConfig(kind="reliability", kappa_modb_pos=10.0))
    assert lee_ocd.key == lee.key
    assert spec(ArbitratorConfig(kappa_modb_pos=10.0)).key != paper.key


def test_video_config_refuses_an_unknown_arbitrator() -> None:
    from scenarios.video.config import VideoConfig

    with pytest.raises(ConfigError, match=r"VideoConfig\.arbitrator must be one of"):
        VideoConfig(arbitrator="lee")  # type: ignore[arg-type]


def test_p_mb_traces_follow_the_time_step_and_the_run() -> None:
    from scenarios.paper.experiments import experiment_world, load_experiment
    from scenarios.paper.reliability import p_mb_trace
    from scenarios.train import TrainConfig, train

    (slow, slow_steps, deltas), (fast, _, _) = p_mb_trace(5.0, 0.1, 30, 1), p_mb_trace(5.0, 1.0, 30, 1)
    assert len(deltas) > 30 and (deltas >= 0).all()
    assert slow.shape == (30,) and not np.array_equal(slow, fast)
    assert slow_steps[0] == 0.7 and len(slow_steps) == 301  # P0, then the first 300 steps
    # one episode at a time is the same run as one call
    rel = ReliabilityConfig(delta_max=5.0, dt=0.1)
    brain = BrainConfig(systems=("mf", "mb"), arbitrator=ArbitratorConfig(kind="reliability", reliability=rel))
    world = experiment_world(load_experiment("fig5"))
    whole = train(TrainConfig(world=world, brain=brain, episodes=30, seed=1)).agent
    assert whole.arbitrator.p_mb == slow[-1]  # type: ignore[attr-defined]


def test_reliability_study_quick(tmp_path) -> None:  # type: ignore[no-untyped-def]
    import json
    import subprocess
    import sys
    from pathlib import Path

    cmd = [sys.executable, "-m", "scenarios.cli", "reliability", "--quick", "--out", str(tmp_path)]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=500,
                          cwd=Path(__file__).parents[1])  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    assert "QUICK SMOKE RUN" in done.stdout and "delta_max = 500 (the bound)" in done.stdout
    result = json.loads((tmp_path / "reliability.json").read_text())
    rows = result["delta_max"]
    assert [r["delta_max"] for r in rows] == pytest.approx([5.0, 10.0, 20.0, 50.0, 100.0, 500.0])
    # the normaliser decides the split: the planner acts on most steps at 5, hardly at the bound
    assert rows[0]["mb_share"][0] > 0.3 and rows[-1]["mb_share"][0] < 0.05
    assert set(result["dt"]["traces"]) == {"the bound|0.1", "the bound|1", "5|0.1", "5|1"}
    for name in ("reliability.md", "reliability_delta_max.png", "reliability_dt.png"):
        assert (tmp_path / name).stat().st_size > 100, name
