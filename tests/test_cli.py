"""Smoke tests: every CLI command runs with a tiny budget."""

from __future__ import annotations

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
