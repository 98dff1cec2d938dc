"""Robustness studies as data: the schema's errors, the runs, the outputs, resume and Ray."""

from __future__ import annotations

import gzip
import json
from pathlib import Path

import numpy as np
import pytest

from robotsim.config import ConfigError
from scenarios.studies.config import SOURCES, load_study
from scenarios.studies.plan import study_runs
from scenarios.studies.run import run_study

TINY = """
name = "tiny"
question = "smoke"
episodes = 4
eval_episodes = 3
seeds = 2
[world]
max_steps = 15
[robot]
sim_dt = 0.016666666666666666
ctrl_dt = 0.1
[[arms]]
name = "hex-trained"
systems = ["pav", "mf", "mb"]
pretrain = { world = "hex", episodes = 40 }
[[arms]]
name = "robots"
systems = ["mf"]
pretrain = { world = "robots", episodes = 3 }
[noise]
grid = ["pose_position", "slip"]
[noise.levels]
pose_position = [0.1]
slip = [0.3]
latency_s = [0.2]
[[compare]]
a = "robots"
b = "hex-trained"
metric = "escape_rate"
"""


def write(tmp_path: Path, text: str, name: str = "s.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_shipped_studies_load_and_count_their_runs() -> None:
    early = load_study("early_advantage")
    assert early.n_runs == 16 * 3 * 5 and early.transfer is not None  # today's study: 240 runs
    deg = load_study("degradation")
    assert deg.n_runs >= 1000 and deg.noise.grid == ("pose_position", "slip")
    assert len(study_runs(deg).pretrain) == 3 * 10


def test_conditions_one_at_a_time_and_grid_each_once(tmp_path: Path) -> None:
    study = load_study(write(tmp_path, TINY))
    names = [c.name for c in study.conditions]
    assert names == [
        "baseline",
        "pose_position=0.1",
        "slip=0.3",
        "latency_s=0.2",
        "pose_position=0.1, slip=0.3",
    ]
    grid_only = load_study(
        write(tmp_path, TINY.replace("[noise]", "[noise]\none_at_a_time = false"))
    )
    assert [c.name for c in grid_only.conditions] == [
        "baseline", "slip=0.3", "pose_position=0.1", "pose_position=0.1, slip=0.3",
    ]  # fmt: skip
    slip = study.physics_of(study.conditions[2]).noise
    assert slip.slip_longitudinal == 0.3 and slip.slip_lateral == 0.15 and slip.pose_position == 0


BAD = [
    ('map = "forest"', "unknown key 'map'"),
    ('[world]\nmap = "forest"', "world.map: list the study's maps"),
    ("seeds = 'five'", "seeds must be an integer"),
    ("seeds = 1", "seeds must be >= 2"),
    ('maps = ["atlantis"]', r"maps\[0\]"),
    ("[noise]\ngrid = []", "an empty grid"),
    (
        '[noise]\ngrid = ["pose_position", "slip"]\n[noise.levels]\npose_position = [0.1]',
        "levels.slip is empty",
    ),
    ('[noise]\ngrid = ["pose_position", "gps"]', "unknown source 'gps'"),
    ("[noise.levels]\ngps = [1.0]", "unknown key 'gps'"),
    ("[noise.levels]\nslip = [0.0]", "levels must be > 0"),
    ("[noise.levels]\nslip = [0.2, 0.2]", "lists a level twice"),
    ("[noise.levels]\nslip = [nan]", "finite"),
    ("[noise.levels]\npredator_speed = [1.5]", "predator_speed"),
    ("[noise.base]\nrange_sensor = 0.1", "range_sensor"),
    ("[robot.noise]\nslip_lateral = 0.1", "robot.noise"),
    ('[[compare]]\na = "all three"\nb = "nobody"', r"compare\[0\]\.b: no arm named 'nobody'"),
    ('[[compare]]\na = "all three"\nb = "all three"', "with itself"),
    ('[[compare]]\na = "all three"\nb = "model-free"\nmetric = "speed"', "metric must be one of"),
    ('[[arms]]\nname = "all three"\nsystems = ["mf"]', "two arms are named 'all three'"),
    ('[[arms]]\nname = "x"\nsystems = ["mf", "xx"]', "systems"),
    (
        '[[arms]]\nname = "x"\nsystems = ["mf"]\n[arms.brain]\nsystems = ["mf"]',
        r"arms\[2\]\.brain\.systems",
    ),
    ('[[arms]]\nname = "x"\nsystems = ["mf"]\ntables = "missing.npz"', r"arms\[2\]\.tables \('x'\): .*does not exist"),
    ('name = ""', "name must not be empty"),
    ("[noise]\none_at_a_time = false\n[noise.levels]\nslip = [0.2]", "neither one_at_a_time nor a grid"),
    ('[[arms]]\nname = "x"\nsystems = ["mf"]\n[arms.pretrain]\nepisodes = -1', "episodes"),
    ("episodes = 0\neval_episodes = 0", "nothing to measure"),
]
BASE = """
[[arms]]
name = "model-free"
systems = ["mf"]
[[arms]]
name = "all three"
systems = ["pav", "mf", "mb"]
"""


@pytest.mark.parametrize(("extra", "match"), BAD, ids=[m for _, m in BAD])
def test_bad_study_files_name_the_key(tmp_path: Path, extra: str, match: str) -> None:
    head, tables = (extra, "") if not extra.startswith("[") else ("", extra)
    path = write(tmp_path, head + "\n" + BASE + "\n" + tables)
    with pytest.raises(ConfigError, match=match) as err:
        load_study(path)  # every error is found when the file is read
    assert "s.toml" in str(err.value)


def test_no_arms_is_an_error(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="at least one arm"):
        load_study(write(tmp_path, 'name = "x"\n'))


def test_tables_from_robotsim_train_start_the_runs(tmp_path: Path) -> None:
    from controllers.agent import BrainConfig, save_tables
    from robotsim.hexworld import WorldConfig
    from scenarios.train import TrainConfig, train

    result = train(
        TrainConfig(
            brain=BrainConfig(systems=("mf",)), world=WorldConfig(max_steps=20), episodes=30
        )
    )
    save_tables(result.agent, tmp_path / "tables.npz")
    text = BASE.replace('systems = ["mf"]', 'systems = ["mf"]\ntables = "tables.npz"', 1)
    runs = study_runs(load_study(write(tmp_path, text)))
    first = next(iter(runs.runs.values()))
    assert first.initial.startswith("file:") and first.initial in runs.files
    wrong = BASE.replace(
        'systems = ["pav", "mf", "mb"]', 'systems = ["pav", "mf", "mb"]\ntables = "tables.npz"'
    )
    with pytest.raises(ConfigError, match=r"s.toml: arms\[1\]\.tables \('all three'\): .*tables are for"):
        load_study(write(tmp_path, wrong))


def test_a_frozen_evaluation_learns_nothing() -> None:
    from controllers.agent import Agent, BrainConfig, agent_rngs
    from robotsim.hexworld import WorldConfig
    from robotsim.physics import PhysicsConfig, PhysicsWorld
    from scenarios.engines.objects import play_objects

    agent = Agent(BrainConfig(), agent_rngs(np.random.SeedSequence(0)), record=False)
    world = PhysicsWorld(WorldConfig(max_steps=15), PhysicsConfig(), np.random.default_rng(0))
    play_objects(agent, world, 3)
    assert agent.planner is not None
    before = agent.actor_critic.v.copy(), agent.actor_critic.pref.copy(), agent.planner.mem_r.copy()
    agent.learning = False
    play_objects(agent, world, 3)
    after = agent.actor_critic.v, agent.actor_critic.pref, agent.planner.mem_r
    assert all(np.array_equal(a, b) for a, b in zip(before, after, strict=True))
    agent.learning = True
    play_objects(agent, world, 3)
    assert not np.array_equal(before[0], agent.actor_critic.v)


def test_a_study_writes_its_figures_tidy_rows_and_verdicts_and_resumes(tmp_path: Path) -> None:
    import pandas as pd

    study = load_study(write(tmp_path, TINY))
    out = tmp_path / "out"
    (outcome,) = run_study(study, out, workers=2, progress=False)
    for name in ("degradation.png", "grid.png", "escape_curves.png"):
        assert (out / name).stat().st_size > 20_000, name
    episodes = pd.read_csv(out / "study_episodes.csv.gz")
    assert len(episodes) == study.n_runs * (study.episodes + study.eval_episodes)
    assert set(episodes["phase"]) == {"learning", "evaluation"}
    # only the varied sources get a column; a run's condition is its levels
    assert [c for c in episodes.columns if c in SOURCES] == ["pose_position", "slip", "latency_s"]
    row = episodes[episodes["condition"] == "pose_position=0.1, slip=0.3"].iloc[0]
    assert row["pose_position"] == 0.1 and row["slip"] == 0.3 and row["latency_s"] == 0
    escaped = episodes[episodes["escaped"] == 1]
    assert (
        escaped["time_to_escape_s"].notna().all()
        and episodes[episodes["escaped"] == 0]["time_to_escape_s"].isna().all()
    )
    assert np.allclose(
        episodes[["share_pavlovian", "share_model_free", "share_model_based"]].sum(axis=1), 1
    )
    runs = pd.read_csv(out / "study_runs.csv")
    assert len(runs) == study.n_runs and {
        "escape_rate",
        "timeout_share",
        "rmst",
        "mean_fear",
        "time_to_escape_s",
        "contacts",
    } <= set(runs.columns)
    # episodes end by an escape or at the cap: the time-out share is the rest, and the
    # restricted mean time to escape is the mean of min(time to escape, cap)
    assert np.allclose(runs["timeout_share"], 1 - runs["escape_rate"])
    measured = episodes[episodes["phase"] == "evaluation"]
    capped = measured["decisions"].clip(upper=study.world.max_steps) * study.robot.decision_dt
    by_run = capped.groupby([measured["arm"], measured["condition"], measured["seed"]]).mean()
    got = runs.set_index(["arm", "condition", "seed"])["rmst"]
    assert np.allclose(by_run.sort_index().to_numpy(), got.sort_index().to_numpy())
    # the metrics come from the evaluation episodes
    ev = episodes[
        (episodes["phase"] == "evaluation")
        & (episodes["arm"] == "robots")
        & (episodes["condition"] == "baseline")
    ]
    mine = runs[(runs["arm"] == "robots") & (runs["condition"] == "baseline")].sort_values("seed")
    assert np.allclose(
        ev.groupby("seed")["escaped"].mean().to_numpy(), mine["escape_rate"].to_numpy()
    )
    data = json.loads((out / "study.json").read_text())
    assert data["runs"] == study.n_runs and len(data["summary"]) == 2
    (check,) = data["outcomes"]["study"]["checks"]
    assert ("robots does better than hex-trained on the share escaped within 22.5 s (15 decisions)"
            in check["claim"])  # fmt: skip
    # an interval per condition, and one of the per-seed average over them
    assert check["numbers"].count("[") == len(study.conditions) + 1
    assert "averaged over the 5 conditions per seed" in check["numbers"]
    assert "not independent evidence" in data["summary"][1]
    assert outcome.checks[0].holds == check["holds"]
    md = (out / "study.md").read_text()
    assert "| claim | verdict |" in md and "| escaped within the cap | time-out share |" in md
    stored = {p.name: p.stat().st_mtime_ns for p in (out / "runs").glob("*.npz")}
    assert len(stored) == study.n_runs + 4  # and the 2 arms x 2 seeds pretraining runs
    run_study(study, out, workers=2, progress=False)  # resumes: nothing recomputed
    assert {p.name: p.stat().st_mtime_ns for p in (out / "runs").glob("*.npz")} == stored
    with gzip.open(out / "study_episodes.csv.gz", "rt") as fh:
        assert fh.readline().startswith(
            "study,map,arm,condition,pose_position,slip,latency_s,seed,phase"
        )


def test_a_study_on_ray_stores_the_same_runs_as_on_local_processes(tmp_path: Path) -> None:
    pytest.importorskip("ray")
    study = load_study(write(tmp_path, TINY.replace("[[compare]]", "seeds = 2\n[[compare]]", 0)))
    local, ray_out = tmp_path / "local", tmp_path / "ray"
    run_study(study, local, workers=2, progress=False)
    run_study(study, ray_out, backend="ray", workers=2, progress=False)
    files = sorted(p.name for p in (local / "runs").glob("*.npz"))
    assert len(files) == study.n_runs + 4
    assert files == sorted(p.name for p in (ray_out / "runs").glob("*.npz"))
    for name in files:
        with np.load(local / "runs" / name) as x, np.load(ray_out / "runs" / name) as y:
            for k in x.files:
                if k != "seconds":
                    assert np.array_equal(x[k], y[k]), (name, k)
    assert (local / "study_runs.csv").read_bytes() == (ray_out / "study_runs.csv").read_bytes()


def test_the_docs_study_example_is_a_valid_study(tmp_path: Path) -> None:
    import re

    page = (Path(__file__).resolve().parents[1] / "docs" / "studies.md").read_text()
    section = page[page.index("# Robustness studies as data") :]
    block = re.search(r"```toml\n(.*?)```", section, re.S)
    assert block is not None
    text = re.sub(r'tables = "[^"]*"', "", block.group(1))  # no such file here
    study = load_study(write(tmp_path, text))
    assert study.maps == ("paper", "forest") and len(study.arms) == 3
    assert study.noise.base.latency_s == 0.1 and study.n_runs == 2 * 3 * 10 * len(study.conditions)
    assert study.arms[1].control is not None and study.arms[1].control.assumed_latency_s == 0.0


def test_a_killed_study_resumes_without_repeating_finished_runs(tmp_path: Path) -> None:
    import signal
    import subprocess
    import sys
    import time

    path = write(tmp_path, TINY.replace("eval_episodes = 3", "eval_episodes = 12"))
    out, fresh = tmp_path / "out", tmp_path / "fresh"
    code = (
        "from pathlib import Path; from scenarios.studies.config import load_study; from scenarios.studies.run import run_study; "
        f"run_study(load_study({str(path)!r}), Path({str(out)!r}), workers=1, progress=False)"
    )
    proc = subprocess.Popen([sys.executable, "-c", code])
    runs = out / "runs"

    def results() -> list[Path]:  # final names only: a killed writer's .partial stays hidden
        return [p for p in runs.glob("*.npz") if not p.name.startswith(".")] if runs.exists() else []

    deadline = time.time() + 240
    while time.time() < deadline and len(results()) < 7:  # the 4 pretraining runs and some more
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    before = {p.name: p.stat().st_mtime_ns for p in results()}
    study = load_study(path)
    assert 7 <= len(before) < study.n_runs + 4, len(before)
    run_study(study, out, workers=1, progress=False)
    after = {p.name: p.stat().st_mtime_ns for p in results()}
    assert all(after[n] == before[n] for n in before)  # finished runs were kept, not recomputed
    assert len(after) == study.n_runs + 4
    run_study(study, fresh, workers=2, progress=False)  # an uninterrupted study: the same numbers
    assert (out / "study_runs.csv").read_bytes() == (fresh / "study_runs.csv").read_bytes()


def test_a_tie_across_all_seeds_needs_a_sign_test_to_count() -> None:
    from scenarios.analysis.stats import SIGN_TEST_SEEDS, better

    assert not better(np.array([0.1, 0.1]), 1.0)  # two equal differences: a zero-width interval
    assert better(np.full(SIGN_TEST_SEEDS, 0.1), 1.0)
    assert not better(np.full(SIGN_TEST_SEEDS, -0.1), 1.0)
    assert better(np.array([0.1, 0.2, 0.15]), 1.0) and better(np.array([-0.1, -0.2, -0.15]), -1.0)
    assert not better(np.array([0.1, -0.1, 0.05]), 1.0)
    assert not better(np.array([0.3 - 0.2, 0.4 - 0.3]), 1.0)  # equal up to rounding: a tie


def test_an_unknown_study_name_lists_the_shipped_ones() -> None:
    with pytest.raises(ConfigError, match="shipped studies, by name: compensator, degradation, early_advantage"):
        load_study("early_advantag")


def test_a_bad_study_leaves_no_folder(tmp_path: Path) -> None:
    import subprocess
    import sys

    bad = write(tmp_path, BASE.replace('systems = ["mf"]', 'systems = ["mf"]\ntables = "nope.npz"', 1))
    out = tmp_path / "out"
    done = subprocess.run(
        [sys.executable, "-m", "scenarios.cli", "robustness", "--config", str(bad), "--out", str(out)],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert done.returncode == 2 and "arms[0].tables" in done.stderr and not out.exists()


def test_an_arm_steers_its_own_way_over_the_studys_control_and_shares_its_pretraining(
    tmp_path: Path,
) -> None:
    text = TINY.replace("ctrl_dt = 0.1\n", "ctrl_dt = 0.1\n[robot.control]\ngain = 20.0\n").replace(
        'pretrain = { world = "robots", episodes = 3 }\n',
        'pretrain = { world = "robots", episodes = 3 }\ncontrol = { assumed_latency_s = 0.0 }\n',
    )
    study = load_study(write(tmp_path, text))
    robots = next(a for a in study.arms if a.name == "robots")
    assert robots.control is not None and robots.control.gain == 20.0  # the study's key kept
    assert robots.control.assumed_latency_s == 0.0
    lat = next(c for c in study.conditions if c.name == "latency_s=0.2")
    assert study.physics_of(lat, robots).assumed_latency_periods == 0
    assert study.physics_of(lat).assumed_latency_periods == study.physics_of(lat).latency_periods == 2
    # the compensator study's three arms evaluate one learned brain per seed
    comp = study_runs(load_study("compensator"))
    assert len(comp.pretrain) == 30 and len({s.key for s in comp.pretrain.values()}) == 10
