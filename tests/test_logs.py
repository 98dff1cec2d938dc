"""What a CI log of a command shows (stderr and stdout not a terminal, merged as a CI
runner merges them): whole lines, each bar's lines in one block, no duplicate final
line, nothing from a library among a bar's lines."""

from __future__ import annotations

import itertools
import os
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).parents[1]
BAR = re.compile(r"^(?P<desc>[\w ]+?): +(?P<pct>\d+)%\|[^|]*\| (?P<n>\d+)/(?P<total>\d+) \[")


def log_problems(log: str) -> list[str]:
    """What is wrong with ``log`` as a CI log (an empty list: nothing)."""
    problems = []
    if "\r" in log:
        problems.append("a carriage return (a bar redrawn in place)")
    lines = log.splitlines()
    bars = [(i, BAR.match(line)) for i, line in enumerate(lines)]
    for i, line in enumerate(lines):
        if "%|" in line and (bars[i][1] is None or line.count("%|") > 1 or not line.endswith("]")):
            problems.append(f"line {i + 1} holds a bar and something else: {line!r}")
    shown = [(i, m) for i, m in bars if m is not None]
    for (i, a), (j, b) in itertools.pairwise(shown):
        same_bar = a["desc"] == b["desc"] and int(b["n"]) >= int(a["n"]) and a["n"] != a["total"]
        if same_bar and j > i + 1:
            problems.append(f"lines {i + 2}..{j} sit among the lines of bar {a['desc']!r}: {lines[i + 1:j]}")
        if a["desc"] == b["desc"] and a["n"] == b["n"] == a["total"] == b["total"] and j == i + 1:
            problems.append(f"the final line of bar {a['desc']!r} twice (lines {i + 1}, {j + 1})")
    return problems


def _logged(*args: str) -> str:
    env = {**os.environ, "ROBOTSIM_LOG_INTERVAL": "1"}  # a line a second: many to check
    p = subprocess.run([sys.executable, "-m", "scenarios.cli", *args], cwd=ROOT, env=env,
                       stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=900)  # fmt: skip
    assert p.returncode == 0, p.stdout[-3000:]
    return p.stdout


def test_a_quick_reproduction_logs_whole_lines(tmp_path: Path) -> None:
    log = _logged("paper", "--quick", "--out", str(tmp_path / "p"))
    assert log_problems(log) == [], log
    descs = {m["desc"] for line in log.splitlines() if (m := BAR.match(line))}
    assert "runs" in descs  # the bars did print (a line a second), and were checked
    assert log.splitlines()[-1].startswith("report: ")


def test_a_run_on_ray_logs_ray_s_start_outside_the_bars(tmp_path: Path) -> None:
    log = _logged("paper", "--quick", "--only", "fig4", "--backend", "ray", "--workers", "2",
                  "--out", str(tmp_path / "p"))  # fmt: skip
    assert log_problems(log) == [], log
    assert any(BAR.match(line) for line in log.splitlines())


def test_the_checker_finds_what_it_looks_for() -> None:
    bar = "runs:  {p}%|#         | {n}/6 [00:01<00:05,  1.00s/run]"
    good = "\n".join([bar.format(p=17, n=1), bar.format(p=100, n=6), "done"])
    assert log_problems(good) == []
    glued = bar.format(p=17, n=1) + "run x failed: boom"
    assert "holds a bar and something else" in log_problems(glued + "\n")[0]
    among = "\n".join([bar.format(p=17, n=1), "Started a local Ray instance.", bar.format(p=33, n=2)])
    assert "sit among the lines of bar 'runs'" in log_problems(among)[0]
    twice = "\n".join([bar.format(p=100, n=6), bar.format(p=100, n=6)])
    assert "twice" in log_problems(twice)[0]
