"""`robotsim check`: the default suite passes, an impossible one fails, JUnit XML, bad suites."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from robotsim.config import ConfigError
from scenarios.check import load_suite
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


def test_default_suite_passes_and_writes_junit(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    junit = tmp_path / "ci.xml"
    assert main(["check", str(ROOT / "scenarios" / "ci.toml"), "--junit", str(junit)]) == 0
    out = capsys.readouterr().out
    assert "FAIL" not in out and out.count("pass") >= 7
    root = parse_junit(junit)
    cases = root.find("testsuite").findall("testcase")  # type: ignore[union-attr]
    assert len(cases) >= 7 and not any(tc.find("failure") is not None for tc in cases)
    props = {p.get("name") for p in cases[0].iter("property")}
    assert {"escape_rate", "mean_fear", "nan_count"} <= props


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
        ('[[scenario]]\nname = "a"\n[[scenario]]\nname = "a"\n', "duplicate scenario name"),
        ('name = "x"\n', "at least one [[scenario]]"),
    ],
)
def test_bad_suite_is_named(tmp_path: Path, body: str, needle: str) -> None:
    p = tmp_path / "s.toml"
    p.write_text(body)
    with pytest.raises(ConfigError) as err:
        load_suite(p)
    assert needle in str(err.value)
