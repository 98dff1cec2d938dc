"""A study's statistics say what they measure: time-outs beside escapes, a survival
measure the cap does not flatten, what "no difference" could have detected, null
controls left out of the counts, and a count of conditions that is not sold as
independent evidence."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from robotsim.percept import Termination
from scenarios.analysis.stats import min_detectable, t95
from scenarios.studies.analyse import (
    _judge,
    escape_curve,
    run_metrics,
    summary_sentences,
    timing_text,
)
from scenarios.studies.config import (
    METRICS,
    Comparison,
    Condition,
    load_study,
    metric_label,
    null_control,
)

STUDY = """
name = "s"
question = "q"
episodes = 0
eval_episodes = 4
seeds = 10
[world]
max_steps = 10
[[arms]]
name = "a"
systems = ["mf"]
[[arms]]
name = "b"
systems = ["mf"]
[noise.levels]
pose_heading = [0.2]
slip = [0.2]
[[compare]]
a = "a"
b = "b"
metric = "escape_rate"
"""
#: The controller that steers from the true pose: pose heading noise then reaches nothing
#: (the percept and the chase read positions only), a null control.
TRUE_POSE = '[robot.control]\npose = "true"\n'


def _run(steps: list[int], cap: int) -> dict[str, np.ndarray]:
    reason = [Termination.TIMEOUT if s == cap else Termination.ESCAPED_DISTANCE for s in steps]
    n = len(steps)
    return {"steps": np.array(steps), "reason": np.array(reason, dtype=np.int64),
            "reward_sum": -np.ones(n), "contacts": np.zeros(n)}  # fmt: skip


def test_time_outs_and_the_restricted_mean_come_from_the_same_episodes() -> None:
    res = _run([2, 4, 10, 10, 6], cap=10)
    m = run_metrics(res, slice(0, None), 0.5)
    assert m["escape_rate"] == pytest.approx(0.6) and m["timeout_share"] == pytest.approx(0.4)
    assert m["rmst"] == pytest.approx(np.mean([2, 4, 10, 10, 6]) * 0.5)
    assert m["time_to_escape"] == pytest.approx(np.mean([2, 4, 6]) * 0.5)  # escapes only
    curve = escape_curve([np.stack([res["steps"], np.isin(res["reason"], (1, 2))])], 10)
    assert curve[0] == 1.0 and curve[2] == pytest.approx(0.8) and curve[-1] == pytest.approx(0.4)
    assert float(np.sum(curve[:-1]) * 0.5) == pytest.approx(m["rmst"])  # the area under it


def test_a_later_escape_moves_the_restricted_mean_not_the_escape_rate() -> None:
    quick, slow = _run([2, 2, 10], 10), _run([9, 9, 10], 10)
    a, b = run_metrics(quick, slice(0, None), 0.5), run_metrics(slow, slice(0, None), 0.5)
    assert a["escape_rate"] == b["escape_rate"] and a["rmst"] < b["rmst"]


def test_the_smallest_detectable_difference_is_the_t_test_at_80_percent_power() -> None:
    d = np.array([0.1, -0.05, 0.0, 0.2, 0.05, -0.1, 0.15, 0.0, 0.05, 0.1])
    sd = d.std(ddof=1)
    assert min_detectable(d) == pytest.approx((t95(10) + 0.883) * sd / np.sqrt(10))
    assert np.isnan(min_detectable([0.1]))


def test_pose_heading_is_a_null_control_unless_the_odometry_reads_it(tmp_path: Path) -> None:
    path = tmp_path / "s.toml"
    path.write_text(STUDY + TRUE_POSE)
    study = load_study(path)
    heading = Condition((("pose_heading", 0.2),))
    assert null_control(study, heading) and not null_control(study, Condition((("slip", 0.2),)))
    assert not null_control(study, Condition(()))
    path.write_text(STUDY)  # the default controller steers from odometry fixed to the sensed pose
    assert not null_control(load_study(path), heading)


def _random_study(tmp_path: Path, seed: int) -> tuple[Any, dict[str, Any]]:
    """:data:`STUDY` (steering from the true pose) and random per-seed values of every
    metric for its two arms."""
    path = tmp_path / "s.toml"
    path.write_text(STUDY + TRUE_POSE)
    study = load_study(path)
    rng = np.random.default_rng(seed)
    values = {arm: {c.name: {m: rng.uniform(0.4, 0.6, 10) for m in METRICS}
                    for c in study.conditions} for arm in ("a", "b")}  # fmt: skip
    return study, values


def test_comparisons_leave_null_controls_out_and_say_what_they_could_detect(tmp_path: Path) -> None:
    study, values = _random_study(tmp_path, seed=0)
    check, key = _judge(study, Comparison("a", "b", "escape_rate"), values, "paper", 0)
    assert key["judged"] == 2 and key["null_controls"] == ["pose_heading=0.2"]
    assert "null controls, not judged: pose_heading=0.2" in check.numbers
    assert "detectable" in check.numbers and key["average"] is not None
    label = metric_label(study, "escape_rate")
    assert label == "share escaped within 15 s (10 decisions)" and label in check.claim
    sentences = summary_sentences(study, {"paper": values}, [key])
    assert "no difference detected; the seeds could detect about" in sentences[1]
    assert "1 null controls left out" in sentences[1] and "averaged over them per seed" in sentences[1]
    assert "restricted mean time to escape" in sentences[0] and "within the cap of 15 s" in sentences[0]


def test_a_study_says_what_a_control_period_and_the_cap_are_in_seconds(tmp_path: Path) -> None:
    path = tmp_path / "s.toml"
    path.write_text(STUDY + "[robot]\nctrl_dt = 0.1\nsim_dt = 0.05\n")
    text = timing_text(load_study(path))
    assert "wheel control every 0.1 s" in text and "at 10 decisions (15 s)" in text


def test_a_baseline_where_every_seed_differs_alike_says_so(tmp_path: Path) -> None:
    study, values = _random_study(tmp_path, seed=2)
    values["b"]["baseline"] = {m: v - 0.05 for m, v in values["a"]["baseline"].items()}
    _, key = _judge(study, Comparison("a", "b", "escape_rate"), values, "paper", 0)
    sentence = summary_sentences(study, {"paper": values}, [key])[1]
    assert "at the baseline +0.050 [+0.050, +0.050] (all seeds equal)" in sentence


def test_conditions_where_the_arms_run_identically_are_not_judged(tmp_path: Path) -> None:
    study, values = _random_study(tmp_path, seed=1)
    values["b"]["baseline"] = {m: v.copy() for m, v in values["a"]["baseline"].items()}
    check, key = _judge(study, Comparison("a", "b", "rmst"), values, "paper", 0)
    assert key["identical"] == ["baseline"] and key["judged"] == 1
    assert "identical runs (the arms do not differ there), not judged: baseline" in check.numbers
    sentence = summary_sentences(study, {"paper": values}, [key])[1]
    assert "at the baseline: the same runs (not judged)" in sentence and "+0.000 [+0.000" not in sentence
    for c in study.conditions:  # the arms never differ: nothing to judge, so no verdict holds
        values["b"][c.name] = {m: v.copy() for m, v in values["a"][c.name].items()}
    check, key = _judge(study, Comparison("a", "b", "rmst"), values, "paper", 0)
    assert key["judged"] == 0 and not check.holds
