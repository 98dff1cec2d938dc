"""The README's cookbook: every block runs as written, with the smallest settings appended
(argparse keeps a repeated flag's last value), and writes what the README says. The same
small settings serve the documentation's blocks (tests/test_guide.py)."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: Appended to the commands that start with these words, to keep the test small.
SMALL = {
    # (--select all: a prey of 30 episodes may find no escape in a 6-decision episode)
    # (--best N and --episodes N exclude each other: the one the command gives is made 1)
    "robotsim video": "--train-episodes 30 {count} --max-steps 6 --size 320x180 --select all",
    "robotsim view": "--train-episodes 30 --episodes 1 --max-steps 6 --size 320x180 "
    "--select all --speed 64",
    # (the smoke scale; with --world physics about 80 s, so that block's test is marked slow)
    "robotsim paper": "--quick",
    "robotsim train": "--episodes 30",
    "robotsim robustness": "--config {tmp}/tiny_robustness.toml",
    "python examples/ppo_physics.py": "--steps 256 --eval-episodes 2 --episode-seconds 6 "
    "--n-envs 2 --n-steps 64 --batch-size 64",
}
#: Appended to the commands that contain these flags.
SMALL_FLAGS = {
    "--reversal": "--reversal-episodes 5",
    # (the local backend: `--address auto` needs a running Ray cluster, a Ray instance of
    # its own costs 30 s to start here, and tests/test_study.py shows that Ray's runs are
    # the local backend's bit for bit; the empty address keeps --address's check quiet)
    "--backend ray": "--backend local --address ''",
}
TINY_ROBUSTNESS = """
name = "tiny"
episodes = 12
seeds = 2
[world]
max_steps = 30
[robot]
sim_dt = 0.016666666666666666
ctrl_dt = 0.1
[[arms]]
name = "model-free"
systems = ["mf"]
[[arms]]
name = "all three"
systems = ["pav", "mf", "mb"]
[noise.levels]
slip = [0.4]
[[compare]]
a = "all three"
b = "model-free"
[transfer]
starts = 8
population = 4
generations = 2
episodes = 2
steps = 15
"""


def recipes() -> dict[str, tuple[str, str]]:
    """name -> (language, code) of every ``<!-- cookbook: name -->`` block of the README."""
    text = (ROOT / "README.md").read_text()
    found = re.findall(r"<!-- cookbook: ([\w-]+) -->\n```(\w+)\n(.*?)```", text, flags=re.S)
    return {name: (lang, code) for name, lang, code in found}


def commands(code: str, tmp: Path) -> list[str]:
    """The block's command lines (continuations joined), each with its small settings."""
    out = []
    for line in code.replace("\\\n", " ").splitlines():
        line = line.split("  #")[0].strip()
        if not line:
            continue
        command, redirect = [*line.split(" > "), ""][:2]
        for prefix, extra in SMALL.items():
            # (the live viewer runs under xvfb-run in tests/test_guide.py)
            if command.removeprefix("xvfb-run -a ").startswith(prefix):
                count = "--best 1 --pool 3" if "--best" in command else "--episodes 1"
                command = f"{command} {extra.format(tmp=tmp, count=count)}"
        for flag, extra in SMALL_FLAGS.items():
            if f" {flag} " in f"{command} ":
                command = f"{command} {extra}"
        out.append(command + (f" > {redirect}" if redirect else ""))
    return out


def run_block(code: str, cwd: Path) -> str:
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"}
    env["PYTHONPATH"] = str(ROOT)
    (cwd / "examples").mkdir(exist_ok=True)
    if not (cwd / "examples" / "ppo_physics.py").exists():
        (cwd / "examples" / "ppo_physics.py").symlink_to(ROOT / "examples" / "ppo_physics.py")
    printed = []
    for command in commands(code, cwd):
        command = command.replace("python ", f"{sys.executable} ", 1)
        done = subprocess.run(
            ["bash", "-c", command], cwd=cwd, env=env, capture_output=True, text=True
        )
        assert done.returncode == 0, (command, done.stdout[-2000:], done.stderr[-2000:])
        printed.append(done.stdout)
    return "\n".join(printed)


def test_the_cookbook_has_the_recipes_the_readme_promises() -> None:
    assert set(recipes()) == {"video", "robustness", "faults", "check", "ppo", "brain", "brain-python"}


def test_video_recipe(tmp_path: Path) -> None:
    printed = run_block(recipes()["video"][1], tmp_path)
    assert "wrote results/talk/escape.mp4" in printed
    assert (tmp_path / "results/talk/escape.mp4").stat().st_size > 1000
    assert (tmp_path / "results/talk/escape.gif").stat().st_size > 1000
    assert "wrote results/talk/planner.mp4" in printed and "MF:" in printed


def test_robustness_recipe(tmp_path: Path) -> None:
    (tmp_path / "tiny_robustness.toml").write_text(TINY_ROBUSTNESS)
    printed = run_block(recipes()["robustness"][1], tmp_path)
    assert "holds" in printed
    for name in ("degradation.png", "study.json", "study.md", "study_episodes.csv.gz"):
        assert (tmp_path / "results/rob" / name).exists(), name


def test_faults_recipe(tmp_path: Path) -> None:
    printed = run_block(recipes()["faults"][1], tmp_path)
    assert 'preset = "epuck"' in (tmp_path / "results/epuck/config.toml").read_text()
    assert "wrote results/talk/wheel.mp4" in printed
    assert "no fault:" in printed and "left wheel at 10%:" in printed
    # the e-puck brain on e-pucks: 6.5 s decisions
    seconds, decisions = re.search(r"after ([\d.]+) s, (\d+) decision", printed).groups()  # type: ignore[union-attr]
    assert float(seconds) == pytest.approx(6.5 * int(decisions))
    assert (tmp_path / "results/talk/wheel.mp4").stat().st_size > 1000


def test_check_recipe(tmp_path: Path) -> None:
    printed = run_block(recipes()["check"][1], tmp_path)
    assert "FAIL" not in printed and printed.count(" pass ") >= 7 + 2  # the suite, the example twice
    assert "saved the baseline to results/base.json" in printed
    assert "against the baseline of suite 'example'" in printed and "no regression" in printed
    root = ET.parse(tmp_path / "results/ci.xml").getroot()  # the last command's: the example suite
    assert root.tag == "testsuites" and root.find("testsuite").get("name") == "example"  # type: ignore[union-attr]
    cases = root.find("testsuite").findall("testcase")  # type: ignore[union-attr]
    assert cases and not any(tc.find("failure") is not None for tc in cases)
    assert {"escape_rate", "mean_fear", "nan_count"} <= {p.get("name") for p in cases[0].iter("property")}


def test_ppo_recipe(tmp_path: Path) -> None:
    pytest.importorskip("stable_baselines3")
    printed = run_block(recipes()["ppo"][1], tmp_path)
    assert "mean fear/step" in printed
    assert (tmp_path / "results/ppo/ppo_model.zip").exists()
    assert (tmp_path / "results/ppo/results.json").exists()


def test_brain_recipes(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    run_block(recipes()["brain"][1], tmp_path)
    for name in ("episodes.csv", "tables.npz", "config.toml", "replay.mp4"):
        assert (tmp_path / "results/brain" / name).exists(), name
    monkeypatch.chdir(tmp_path)
    exec(compile(recipes()["brain-python"][1], "README.md", "exec"), {})
    assert (tmp_path / "results/brain/copy.npz").exists()
