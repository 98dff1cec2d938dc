"""Every output flag of every command refuses, naming the flag, a folder where it writes a
file, a file where it writes a folder, and a path under a file, before anything is made."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest

from scenarios.cli import FILE_OUT, _subparsers, build_parser, main

OUTPUT_FLAGS = ("out", "junit", "gif", "still", "frames")
#: What a command needs besides the flag under test.
NEEDS = {
    "map show": ["paper"],
    "sweep": ["--param", "kappa_modb_pos", "--values", "1"],
}
#: What a command needs when the flag under test is not its --out.
NEEDS_OUT = {"video": ["--out", "{tmp}/ok.mp4"]}
SUFFIX = {"map show": ".png", "assess-pavlovian": ".json", "video": ".mp4", "junit": ".xml",
          "gif": ".gif", "still": ".png"}  # fmt: skip


def cases() -> list[tuple[str, str, bool]]:
    """(command, flag, whether it names a file) for every output flag of the parser."""
    found = []
    for command, parser in _subparsers(build_parser()).items():
        for action in parser._actions:
            if isinstance(action, argparse._StoreAction) and action.dest in OUTPUT_FLAGS:
                is_file = action.dest in ("junit", "gif", "still") or (
                    action.dest == "out" and command in FILE_OUT
                )
                found.append((command, action.dest, is_file))
    return found


def test_every_command_with_an_output_is_covered() -> None:
    commands = {c for c, _, _ in cases()}
    assert {"train", "paper", "video", "check", "map show", "robustness", "sweep"} <= commands
    assert len(cases()) >= 16


@pytest.mark.parametrize(("command", "name", "is_file"), cases(),
                         ids=[f"{c} --{n}" for c, n, _ in cases()])  # fmt: skip
@pytest.mark.parametrize("how", ["wrong kind", "under a file"])
def test_an_output_of_the_wrong_kind_is_refused_naming_the_flag(
    command: str, name: str, is_file: bool, how: str, tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:  # fmt: skip
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    suffix = SUFFIX.get(name if name != "out" else command, "") if is_file else ""
    if how == "under a file":
        target = blocker / f"inside{suffix}"
    elif is_file:
        target = tmp_path / f"a_folder{suffix}"
        target.mkdir()
    else:
        target = blocker
    before = sorted(tmp_path.rglob("*"))
    needs = NEEDS.get(command, []) + (NEEDS_OUT.get(command, []) if name != "out" else [])
    extra = [a.format(tmp=tmp_path) for a in needs]
    rc = main([*command.split(), *extra, f"--{name}", str(target)])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert f"--{name} " in err and ("is a folder" in err or "is a file" in err), err
    assert sorted(tmp_path.rglob("*")) == before  # nothing made
