"""The paper's experiments on the robots: physics runs (reversal, a hex-trained brain),
the conditions x claims matrix from the verdict code, tidy per-episode rows."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

import scenarios.paper.physics as pp
from controllers.agent import BrainConfig
from robotsim.hexworld import WorldConfig
from robotsim.percept import Termination
from robotsim.physics import PhysicsConfig
from scenarios.runs.execute import execute
from scenarios.runs.spec import RunSpec
from scenarios.runs.store import RunStore

TINY = pp.Scale(episodes=6, fig8_episodes=4, fig8_reversal=3, pretrain_episodes=50, seeds=2)


def _spec(**kw: object) -> RunSpec:
    base = {
        "brain": BrainConfig(systems=("mf",)),
        "world": WorldConfig(max_steps=40),
        "episodes": 5,
        "seed": 3,
        "physics": PhysicsConfig(),
    }
    return RunSpec(**{**base, **kw})  # type: ignore[arg-type]


def test_a_physics_run_has_its_reversal_phase_and_the_mechanism_summaries() -> None:
    rev = WorldConfig(max_steps=15, reward="reversed")
    r = execute(_spec(reversal_episodes=4, reversal=rev))
    assert len(r["steps"]) == 9 and r["steps"][5:].max() <= 15
    assert r["system_steps"].sum() == r["steps"].sum() == len(r["step_system"])
    assert any(k.startswith("mech_") for k in r) and len(r["contacts"]) == 9
    # reversed rewards: fear turns into reward after the reversal
    assert (r["reward_sum"][5:] >= 0).all() and (r["reward_sum"][:5] <= 0).all()


def test_a_hex_trained_brain_is_another_run_and_learns_first() -> None:
    scratch, trained = _spec(), _spec(pretrain_episodes=300)
    assert scratch.key != trained.key
    assert _spec().key == scratch.key  # the field left at 0 keeps old runs' keys
    a, b = execute(scratch), execute(trained)
    assert len(a["steps"]) == len(b["steps"]) == 5  # only the robot episodes are stored
    assert not np.array_equal(a["steps"], b["steps"])
    assert np.array_equal(execute(trained)["steps"], b["steps"])  # seeded: bit for bit


def test_the_study_writes_the_matrix_the_report_and_tidy_episodes(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(pp, "QUICK", TINY)
    out = tmp_path / "physics"  # inside a paper folder: its report shows the matrix
    matrix = pp.run_physics_paper(out, quick=True, progress=False)
    names = [r["name"] for r in matrix["rows"]]
    assert names == ["hex grid", "robots, no noise", "robots, default noise", "robots, hex-trained"]
    for name in names:
        cells = matrix["cells"][name]
        assert {"fig3", "fig5", "fig6", "fig7", "fig8"} <= set(cells), (name, sorted(cells))
        assert all(isinstance(c["holds"], bool) for c in cells.values())
    for f in ("physics.json", "physics.md", "physics.csv", "physics.png", "physics_report.html"):
        assert (out / f).stat().st_size > 100, f
    html = (out / "physics_report.html").read_text()
    assert "Quick smoke run" in html and "robots, hex-trained" in html

    import pandas as pd

    df = pd.read_csv(out / "physics_episodes.csv.gz")  # no options
    assert list(df.columns) == list(pp.EPISODE_FIELDS)
    # the four worlds, and Fig. 8 with each noise source alone
    assert set(df["world"]) == set(names) | {c.name for c in pp.FIG8_CONDITIONS}
    assert set(matrix["fig8_breakdown"]) == {c.name for c in pp.FIG8_CONDITIONS}
    only = df[df["world"] == "robots, latency only"]
    assert set(only["kappa_modb_pos"]) == {1, 10} and len(only) == 2 * 2 * (4 + 3)  # arms x seeds x episodes
    assert "one noise source at a time" in (out / "physics.md").read_text()
    assert (out / "physics.md").read_text().startswith("QUICK SMOKE RUN")  # copied alone, it says so
    robots = df[df["world"] != "hex grid"]
    escaped = robots[robots["escaped"]]
    # time to escape in simulated seconds: decisions x the decision period
    dt = PhysicsConfig().decision_dt
    assert np.allclose(escaped["time_to_escape_s"], escaped["decisions"] * dt)
    assert robots.loc[~robots["escaped"], "time_to_escape_s"].isna().all()
    shares = df[["share_pavlovian", "share_model_free", "share_model_based"]].sum(axis=1)
    assert np.allclose(shares, 1.0, atol=2e-3)
    assert set(df["phase"]) == {"learning", "reversed"}
    # how episodes end, from the same episodes: the time-outs are the episodes the cap cuts
    ends = {(r["world"], r["experiment"], r["systems"], r["kappa_modb_pos"], r["phase"]): r
            for r in matrix["episode_ends"]}  # fmt: skip
    healthy = ends[("robots, no noise", "Fig. 8", "pav+mf+mb", 1.0, "after the reversal (cap 100)")]
    rev = df[(df["world"] == "robots, no noise") & (df["phase"] == "reversed")
             & (df["kappa_modb_pos"] == 1)]  # fmt: skip
    assert healthy["timeout_share"][0] == pytest.approx((rev["termination"] == "timeout").mean())
    assert healthy["escaped"][0] + healthy["timeout_share"][0] == pytest.approx(1.0)
    assert healthy["rmst_s"][0] == pytest.approx(healthy["rmst_decisions"][0] * dt)
    # who was in control: the decision-weighted shares, per seed, then averaged
    per_seed = rev.groupby("seed").apply(
        lambda g: (g["share_model_free"] * g["decisions"]).sum() / g["decisions"].sum()
    )
    assert healthy["control"]["model_free"] == pytest.approx(per_seed.mean(), abs=1e-3)
    assert sum(healthy["control"].values()) == pytest.approx(1.0)
    md = (out / "physics.md").read_text()
    assert "| escaped within the cap | time-out share |" in md
    # Fig. 8's learning episodes, apart from the other experiments', give the length ratio
    fig8 = [r for r in matrix["episode_ends"] if r["experiment"] == "Fig. 8"
            and r["world"] == "hex grid" and r["phase"].startswith("learning")]  # fmt: skip
    assert len(fig8) == 2 and f"takes {np.mean([r['rmst_decisions'][0] for r in fig8]):.1f} decisions" in md
    # a second invocation reuses every run and gives the same matrix
    again = pp.run_physics_paper(out, quick=True, progress=False)
    import json

    assert json.dumps(again["cells"]) == json.dumps(matrix["cells"])  # (NaN != NaN in ==)
    assert again["meta"]["runs computed / reused / failed"].startswith("0 / ")
    from scenarios.analysis.report import write_report

    report = write_report(tmp_path, [], {}, None).read_text()
    assert "The paper on the robots" in report and "physics/physics_report.html" in report
    assert report.count("<tr><th title=") == 4 and "physics/physics.png" in report


def test_the_full_scale_is_what_the_readme_says() -> None:
    cfgs = pp.FULL.configs()
    assert {c.episodes for s, c in cfgs.items() if s != "fig8"} == {pp.FULL.episodes}
    assert cfgs["fig8"].reversal_episodes == pp.FULL.fig8_reversal
    assert all(c.seeds == 10 and c.sweep == () for c in cfgs.values())
    assert PhysicsConfig(noise=pp.DEFAULT_NOISE).latency_periods == 1


def test_fig8_window_reruns_fig8_at_each_window_and_reports_what_it_cuts(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(pp, "QUICK", TINY)
    out = tmp_path / "physics"
    rows = pp.fig8_window(out, (2, 6), seeds=2, conditions=("hex grid", "robots, no noise"),
                          quick=True, progress=False)  # fmt: skip
    assert [(r["world"], r["window"]) for r in rows] == [
        ("hex grid", 2), ("hex grid", 6), ("robots, no noise", 2), ("robots, no noise", 6)
    ]
    assert rows[0]["window_s"] is None and rows[2]["window_s"] == 2 * PhysicsConfig().decision_dt
    store = RunStore(out)
    for r in rows:  # the time-out share is the stored runs' own, episode by episode
        cfg = dataclasses.replace(TINY.configs()["fig8"], reversal_max_steps=r["window"], sweep=())
        cond = next(c for c in pp.CONDITIONS if c.name == r["world"])
        for arm in cfg.arms:
            runs = [store.load(cond.apply(s, TINY)) for s in pp.experiment_specs(
                dataclasses.replace(cfg, arms=(arm,)))]  # fmt: skip
            after = [x["steps"][cfg.episodes:] for x in runs]
            assert all(a.max() <= r["window"] for a in after)  # the window caps the episodes
            share = np.mean([np.mean(x["reason"][cfg.episodes:] == int(Termination.TIMEOUT)) for x in runs])
            assert r["timeout_share"][arm.name] == pytest.approx(share)
    md = (out / "fig8_window.md").read_text()
    assert "| robots, no noise | 6 (9 s) |" in md and "time-out share: healthy / OCD" in md
    assert md.startswith("QUICK SMOKE RUN")
    with pytest.raises(ValueError, match="unknown world"):
        pp.fig8_window(out, (2,), conditions=("moon",), quick=True, progress=False)
    with pytest.raises(ValueError, match="positive numbers"):
        pp.fig8_window(out, (0,), quick=True, progress=False)


def test_fig8_window_is_a_flag_of_the_robots_paper(capsys: pytest.CaptureFixture[str]) -> None:
    from scenarios.cli import main

    assert main(["paper", "--fig8-window", "300", "--out", "results/never"]) == 2
    assert "add --world physics" in capsys.readouterr().err
    assert main(["paper", "--world", "physics", "--seeds", "3", "--out", "results/never"]) == 2
    assert "--seeds sets the runs per arm of --fig8-window only" in capsys.readouterr().err
    with pytest.raises(SystemExit):  # argparse names the flag and the bad value
        main(["paper", "--world", "physics", "--fig8-window", "100,0", "--out", "results/never"])
    assert "--fig8-window: must be in 1..100,000, got 0" in capsys.readouterr().err
