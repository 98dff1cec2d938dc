"""`robotsim check`: the default suite passes, an impossible one fails, JUnit XML, bad suites."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from robotsim.config import ConfigError
from scenarios.check.suite import load_suite
from scenarios.cli import main

ROOT = Path(__file__).resolve().parents[1]


def parse_junit(path: Path) -> ET.Element:
    """Parse JUnit XML and check it against the usual schema's structure and attributes."""
    root = ET.parse(path).getroot()
    assert root.tag == "testsuites"
    suites = root.findall("testsuite")
    assert len(suites) == 1
    ts = suites[0]
    for attr in ("name", "tests", "failures", "errors", "time"):
        assert attr in ts.attrib, attr
    cases = ts.findall("testcase")
    assert int(ts.get("tests")) == len(cases)  # type: ignore[arg-type]
    failed = 0
    for tc in cases:
        assert {"classname", "name", "time"} <= set(tc.attrib)
        float(tc.get("time"))  # type: ignore[arg-type]
        kids = {c.tag for c in tc}
        assert kids <= {"properties", "failure", "error", "skipped", "system-out", "system-err"}
        for f in tc.findall("failure"):
            assert f.get("message")
            failed += 1
    assert int(ts.get("failures")) == failed  # type: ignore[arg-type]
    return root


# The packaged suite (scenarios/check/ci.toml) passing with its JUnit file is the first
# command of the README's check recipe: tests/test_cookbook.py::test_check_recipe.


def test_impossible_threshold_fails(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    suite = tmp_path / "bad.toml"
    suite.write_text(
        'name = "impossible"\n[[scenario]]\nname = "too good"\ntrain_episodes = 50\neval_episodes = 20\n'
        "[scenario.thresholds]\nmean_fear = { min = 0.5 }\nnan_count = { max = 0 }\n"
    )
    junit = tmp_path / "bad.xml"
    assert main(["check", str(suite), "--junit", str(junit)]) == 1
    assert "FAIL" in capsys.readouterr().out
    root = parse_junit(junit)
    fails = root.findall(".//failure")
    assert len(fails) == 1 and "mean_fear" in fails[0].get("message", "")


@pytest.mark.parametrize(
    ("body", "needle"),
    [
        (
            '[[scenario]]\nname = "a"\n[scenario.thresholds]\nspeed = { min = 1 }\n',
            "unknown metric 'speed'",
        ),
        ('[[scenario]]\nname = "a"\nwrld = "hex"\n', "unknown key 'wrld'"),
        (
            '[[scenario]]\nname = "a"\n[scenario.thresholds]\nmean_fear = { min = "high" }\n',
            "must be a number, got str",
        ),
        (
            '[[scenario]]\nname = "a"\n[scenario.thresholds]\nmean_fear = 3\n',
            "must be a table like",
        ),
        (
            '[[scenario]]\nname = "a"\n[scenario.thresholds]\nmean_fear = { low = 3 }\n',
            "unknown key 'low'",
        ),
        ('[[scenario]]\nname = "a"\nmap = "atlantis"\n', "unknown map 'atlantis'"),
        ('[[scenario]]\nname = "a"\nworld = "mujoco"\n', "world must be one of"),
        (
            '[[scenario]]\nname = "a"\nthresholds = {}\n[[scenario]]\nname = "a"\nthresholds = {}\n',
            "duplicate scenario name",
        ),
        ('[[scenario]]\nname = "a"\n', "write thresholds = {} to run it unjudged"),
        (
            '[[scenario]]\nname = "a"\nthresholds = {}\n[scenario.brain]\nsystems = ["mf"]\n',
            "brain.systems: set it with the scenario's own key 'systems'",
        ),
        (
            '[[scenario]]\nname = "a"\nthresholds = {}\n[scenario.task]\nmap = "open"\n',
            "task.map: set it with the scenario's own key 'map'",
        ),
        (
            '[[scenario]]\nname = "a"\nthresholds = {}\n[scenario.physics]\nsim_dt = 0.01\n',
            "write coarse_time = false",
        ),
        (
            '[[scenario]]\nname = "a"\nthresholds = {}\n[scenario.brain.planner]\nrolouts = 3\n',
            "brain.planner: unknown key 'rolouts'",
        ),
        (
            '[[scenario]]\nname = "a"\nthresholds = {}\n[scenario.physics.prey]\nradius = -1.0\n',
            "radius",
        ),
        ('name = "x"\n', "at least one [[scenario]]"),
    ],
)
def test_bad_suite_is_named(tmp_path: Path, body: str, needle: str) -> None:
    p = tmp_path / "s.toml"
    p.write_text(body)
    with pytest.raises(ConfigError) as err:
        load_suite(p)
    assert needle in str(err.value)


def test_suite_sets_what_train_config_sets(tmp_path: Path) -> None:
    p = tmp_path / "s.toml"
    p.write_text(
        '[[scenario]]\nname = "tuned"\nworld = "physics"\nsystems = ["mf", "mb"]\n'
        "coarse_time = false\nmax_steps = 50\nthresholds = {}\n"
        "[scenario.brain.planner]\nrollouts = 3\n[scenario.brain.arbitrator]\nkappa_modb_pos = 2.0\n"
        '[scenario.task]\nschedule = "alternating"\n'
        "[scenario.physics]\nctrl_dt = 0.05\n[scenario.physics.prey]\nmax_wheel_speed = 40.0\n"
        "[scenario.noise]\nwheel_speed = 0.1\n"
    )
    sc = load_suite(p).scenarios[0]
    assert sc.brain_config.systems == ("mf", "mb") and sc.brain_config.planner.rollouts == 3
    assert sc.brain_config.arbitrator.kappa_modb_pos == 2.0
    assert sc.world_config.schedule == "alternating" and sc.world_config.max_steps == 50
    ph = sc.physics_config
    assert ph.ctrl_dt == 0.05 and ph.prey.max_wheel_speed == 40.0 and ph.noise.wheel_speed == 0.1


def test_default_suite_is_found_from_any_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import scenarios.check.run as run_module
    import scenarios.check.suite as check_module

    monkeypatch.chdir(tmp_path)
    suite = load_suite(check_module.default_suite())
    assert suite.name == "ci" and len(suite.scenarios) >= 7
    seen: list[object] = []
    monkeypatch.setattr(run_module, "run_suite", lambda s, progress=True, **kw: seen.append(s) or [])
    assert main(["check"]) == 0
    assert seen == [suite]


def test_table_shows_whole_names_and_unjudged_scenarios(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    name = "a scenario with a name much longer than thirty-four characters"
    p = tmp_path / "s.toml"
    p.write_text(
        f'[[scenario]]\nname = "{name}"\ntrain_episodes = 0\neval_episodes = 3\n'
        "max_steps = 20\nthresholds = {}\n"
    )
    assert main(["check", str(p)]) == 0
    out = capsys.readouterr().out
    assert "has thresholds = {}: it is run, not judged" in out
    line = next(x for x in out.splitlines() if x.startswith(name))
    assert " ran " in line and "no thresholds" in line


def test_a_missing_suite_fails_before_torch_is_imported(tmp_path: Path) -> None:
    import subprocess
    import sys

    code = (
        "import sys; from scenarios.cli import main; "
        f"rc = main(['check', {str(tmp_path / 'none.toml')!r}]); "
        "print(rc, 'torch' in sys.modules)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=True
    )
    assert out.stdout.split() == ["2", "False"], out
    assert "suite file not found" in out.stderr


@pytest.mark.parametrize("world", ["hex", "physics"])
def test_a_suite_whose_map_has_no_valid_start_is_an_error_at_load(tmp_path: Path, world: str) -> None:
    p = tmp_path / "s.toml"
    p.write_text(
        f'[[scenario]]\nname = "ok"\nmap = "open"\nworld = "{world}"\nthresholds = {{}}\n'
        f'[[scenario]]\nname = "cramped"\nmap = "forest"\nworld = "{world}"\nthresholds = {{}}\n'
        "[scenario.task]\nstart_max_distance = 0.01\n"
    )
    with pytest.raises(ConfigError) as err:
        load_suite(p)
    assert str(err.value) == (
        "s.toml: scenario[1] (cramped): map 'forest': no valid episode start (no two free tiles "
        "in sight within 0.01 l)"
    )


def test_a_suite_whose_robots_do_not_fit_the_map_is_an_error_at_load(tmp_path: Path) -> None:
    p = tmp_path / "s.toml"
    p.write_text('[[scenario]]\nname = "wide"\nmap = "forest"\nworld = "physics"\nthresholds = {}\n'
                 "[scenario.physics.prey]\nradius = 0.4\n")  # fmt: skip
    with pytest.raises(ConfigError, match=r"^s\.toml: scenario\[0\] \(wide\): robots 0\.8 m across .* map 'forest'"):
        load_suite(p)
