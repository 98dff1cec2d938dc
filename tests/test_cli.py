"""Smoke tests: every CLI command runs with a tiny budget."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from scenarios.cli import main


def test_map_list(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["map", "list"]) == 0
    assert "paper" in capsys.readouterr().out


def test_map_show(tmp_path: Path) -> None:
    assert main(["map", "show", "paper", "--out", str(tmp_path / "m.png"), "--size", "200"]) == 0
    assert (tmp_path / "m.png").stat().st_size > 1000


def test_demo(tmp_path: Path) -> None:
    assert main(["demo", "--episodes", "5", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "demo_episodes.csv").exists() and (tmp_path / "summary.txt").exists()


def test_train(tmp_path: Path) -> None:
    out = tmp_path / "run"
    args = ["train", "--systems", "pav,mf,mb", "--pavlovian", "random", "--episodes", "20"]
    assert main([*args, "--seed", "1", "--out", str(out)]) == 0
    for name in ("episodes.csv", "tables.npz", "config.toml"):
        assert (out / name).exists()
    assert len((out / "episodes.csv").read_text().splitlines()) == 21
    # the written config reproduces the run
    assert (
        main(["train", "--config", str(out / "config.toml"), "--out", str(tmp_path / "again")]) == 0
    )
    assert (tmp_path / "again" / "episodes.csv").read_bytes() == (out / "episodes.csv").read_bytes()


def test_train_bad_input(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["train", "--systems", "pav,xx", "--out", str(tmp_path)]) == 2
    assert "unknown system 'xx'" in capsys.readouterr().err
    assert (
        main(["train", "--map", "atlantis", "--pavlovian", "random", "--out", str(tmp_path)]) == 2
    )
    assert "unknown map" in capsys.readouterr().err


def test_evolve_and_resume(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    args = ["evolve", "--population", "12", "--map", "open", "--checkpoint-every", "2"]
    out = str(tmp_path / "evo")
    assert main([*args, "--generations", "3", "--out", out]) == 0
    assert main([*args, "--generations", "5", "--out", out, "--resume"]) == 0
    assert "generation 5/5" in capsys.readouterr().out
    rows = (tmp_path / "evo" / "history.csv").read_text().splitlines()
    assert rows[0] == "generation,best,mean,worst,held_out_best,held_out_best_so_far" and len(rows) == 6
    assert (tmp_path / "evo" / "best_genome.npz").exists()


def test_assess_pavlovian(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "assess.json"
    assert main(["assess-pavlovian", "--starts", "50", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "50 held-out" in text and "heuristic" in text and "random" in text
    assert '"pavlovian"' in out.read_text()


def test_depth_study(tmp_path: Path) -> None:
    args = ["depth-study", "--population", "8", "--generations", "2", "--out", str(tmp_path)]
    assert main(args) == 0
    assert (tmp_path / "depth.json").read_text().count('"net"') == 3


def test_agreement_quick(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["agreement", "--quick", "--map", "open", "--out", str(tmp_path)]) == 0
    assert "same 7x7 area" in capsys.readouterr().out
    data = json.loads((tmp_path / "agreement.json").read_text())
    assert data["agreement"]["pairs"] == 100 and data["contacts"]["touch_episodes"] == 0
    assert main(["agreement", "--map", "nowhere", "--out", str(tmp_path)]) == 2


def test_every_subcommand_has_examples_that_parse() -> None:
    import shlex

    from scenarios.cli import _subparsers, build_parser

    parser = build_parser()
    subs = _subparsers(parser)
    assert {"train", "video", "paper", "check", "map show", "example-config"} <= set(subs)
    for name, sub in subs.items():
        help_text = sub.format_help()
        assert "examples:" in help_text, name
        commands = [
            line.strip().split("#")[0].split(" > ")[0]
            for line in (sub.epilog or "").splitlines()
            if line.strip().startswith("robotsim ")
        ]
        assert commands, name
        for command in commands:
            argv = shlex.split(command)[1:]
            parser.parse_args(argv)  # a stale flag in an example fails here (SystemExit)


def test_example_config_prints_the_annotated_files(capsys: pytest.CaptureFixture[str]) -> None:
    from robotsim.config import from_mapping
    from scenarios.train import TrainConfig

    assert main(["example-config", "train"]) == 0
    text = capsys.readouterr().out
    import tomllib

    assert from_mapping(TrainConfig, tomllib.loads(text)) == TrainConfig()
    with pytest.raises(SystemExit) as exc:
        main(["example-config", "nothing"])
    assert exc.value.code == 2


def test_every_flag_has_help_and_the_version_names_the_commit() -> None:
    import argparse

    from scenarios.cli import build_parser, version_text

    missing = []

    def walk(parser: argparse.ArgumentParser, path: str) -> None:
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                for name, sub in action.choices.items():
                    walk(sub, f"{path} {name}")
            elif not action.help:
                missing.append(f"{path} {'/'.join(action.option_strings) or action.dest}")

    walk(build_parser(), "robotsim")
    assert missing == []
    text = version_text()
    assert text.startswith("robotsim 0.")
    if (Path(__file__).parents[1] / ".git").exists():
        assert "(commit " in text
