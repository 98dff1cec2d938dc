"""The readings study: claims x readings of the paper's ambiguities."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from robotsim.config import ConfigError
from scenarios.analysis.matrix import CLAIMS
from scenarios.paper.experiments import experiment_specs, load_experiment
from scenarios.paper.readings import READINGS, parse_only, study_configs

BY_NAME = {r.name: r for r in READINGS}


def _specs(stem: str) -> dict[str, object]:
    return {s.label: s for s in experiment_specs(load_experiment(stem))}


def test_a_reading_changes_only_the_runs_it_can_affect() -> None:
    fig4 = _specs("fig4")
    alone = next(s for s in fig4.values() if s.brain.systems == ("mf",))  # type: ignore[attr-defined]
    pav = next(s for s in fig4.values() if "pav" in s.brain.systems)  # type: ignore[attr-defined]
    for name in ("filters reset", "kappa_pav_dneg = -4", "fear-only gate", "Eq. 5 as printed"):
        reading = BY_NAME[name]
        assert reading.apply(alone).key == alone.key, name  # type: ignore[arg-type,attr-defined]
    assert BY_NAME["kappa_pav_dneg = -4"].apply(pav).key != pav.key  # type: ignore[arg-type,attr-defined]
    fig5 = _specs("fig5")
    planner = next(s for s in fig5.values() if "mb" in s.brain.systems)  # type: ignore[attr-defined]
    # the Pavlovian gate does not act without the Pavlovian system
    assert BY_NAME["fear-only gate"].apply(planner).key == planner.key  # type: ignore[arg-type,attr-defined]
    for name in ("cap 200", "escapes bootstrapped", "uniform start pairs", "alternating moves"):
        assert BY_NAME[name].apply(alone).key != alone.key, name  # type: ignore[arg-type,attr-defined]
    # the reliability arbitrator acts only between the model-free and model-based systems
    lee = BY_NAME["reliability arbitrator"]
    assert lee.apply(pav).key == pav.key  # type: ignore[arg-type,attr-defined]
    assert lee.apply(planner).key != planner.key  # type: ignore[arg-type,attr-defined]
    assert lee.apply(planner).brain.arbitrator.kind == "reliability"  # type: ignore[arg-type,attr-defined]


def test_the_step_cap_reading_keeps_fig8s_reversal_window() -> None:
    spec = next(iter(_specs("fig8").values()))
    capped = BY_NAME["cap 200"].apply(spec)  # type: ignore[arg-type]
    assert capped.world.max_steps == 200
    assert capped.reversal is not None and capped.reversal.max_steps == 100
    assert spec.world.max_steps == 2000  # type: ignore[attr-defined]


def test_paper_reading_first_and_unknown_names_refused() -> None:
    assert READINGS[0].paper and sum(r.paper for r in READINGS) == 1
    assert [r.name for r in parse_only("cap 200")] == ["paper", "cap 200"]
    with pytest.raises(ConfigError, match="unknown reading 'nope'"):
        parse_only("nope")
    with pytest.raises(ConfigError, match="names no reading"):
        parse_only(" , ")
    configs = study_configs(quick=False)
    assert all(c.seeds == 10 and not c.sweep for c in configs.values())
    # the paper's reading is exactly the runs of `robotsim paper` (reused, same verdicts)
    from scenarios.paper.experiments import experiment_specs, load_experiment

    for stem, cfg in configs.items():
        own = {READINGS[0].apply(s).key for s in experiment_specs(cfg)}
        assert own <= {s.key for s in experiment_specs(load_experiment(stem))}, stem


def test_quick_matrix_is_complete_and_resumes(tmp_path: Path) -> None:
    cmd = [sys.executable, "-m", "scenarios.cli", "readings", "--quick", "--out", str(tmp_path)]
    first = subprocess.run(
        cmd, capture_output=True, text=True, timeout=500, cwd=Path(__file__).parents[1]
    )
    assert first.returncode == 0, first.stderr[-2000:]
    m = json.loads((tmp_path / "readings.json").read_text())
    assert [r["name"] for r in m["readings"]] == [r.name for r in READINGS]
    for r in READINGS:
        assert set(m["cells"][r.name]) == set(CLAIMS), r.name
        for claim, cell in m["cells"][r.name].items():
            if claim == "fig8" and not r.fig8_applies:
                # the reliability arbitrator never reads kappa_modb_pos: not applicable,
                # with the analogue (the OCD prey's B_alpha) judged by the same code
                assert cell["applicable"] is False and cell["holds"] is None, r.name
                cell = cell["analogue"]
                assert cell["lever"] == r.ocd_reliability
            assert cell["keys"] and all(k["label"] for k in cell["keys"])
    md = (tmp_path / "readings.md").read_text()
    assert "| n/a; analogue (b_alpha = 20 for OCD): " in md and "n/a: the claim's lever" in md
    for name in ("readings.md", "readings.csv", "readings.png"):
        assert (tmp_path / name).stat().st_size > 100, name
    again = subprocess.run(
        cmd, capture_output=True, text=True, timeout=300, cwd=Path(__file__).parents[1]
    )
    assert again.returncode == 0, again.stderr[-2000:]
    m2 = json.loads((tmp_path / "readings.json").read_text())
    assert m2["meta"]["runs computed / reused / failed"].startswith("0 / ")
    assert m2["cells"] == m["cells"]  # every run reused: the same numbers
