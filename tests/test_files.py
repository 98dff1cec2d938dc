"""Atomic writes: complete under the final name, or nothing there at all."""

from __future__ import annotations

from pathlib import Path

import pytest

from robotsim.files import atomic_path, write_text_atomic


def test_success_replaces_and_leaves_no_temporary(tmp_path: Path) -> None:
    target = tmp_path / "fig.png"
    target.write_text("old")
    with atomic_path(target) as tmp:
        assert tmp.parent == tmp_path and tmp.suffix == ".png" and tmp.name.startswith(".")
        tmp.write_text("new")
        assert target.read_text() == "old"  # nothing changes until the block ends
    assert target.read_text() == "new"
    assert [p.name for p in tmp_path.iterdir()] == ["fig.png"]


@pytest.mark.parametrize("error", [RuntimeError, KeyboardInterrupt])
def test_failure_keeps_the_old_file_and_removes_the_temporary(
    tmp_path: Path, error: type[BaseException]
) -> None:
    target = tmp_path / "runs.csv"
    write_text_atomic(target, "complete\n")
    with pytest.raises(error), atomic_path(target) as tmp:
        tmp.write_text("half")
        raise error
    assert target.read_text() == "complete\n"
    assert [p.name for p in tmp_path.iterdir()] == ["runs.csv"]


def test_failure_before_any_file_leaves_nothing(tmp_path: Path) -> None:
    with pytest.raises(ValueError), atomic_path(tmp_path / "x.json"):
        raise ValueError
    assert list(tmp_path.iterdir()) == []


def test_atomic_write_refuses_devices_links_and_folders(tmp_path: Path) -> None:
    import os

    real = tmp_path / "real.json"
    real.write_text("{}")
    (tmp_path / "link.json").symlink_to(real)
    os.mkfifo(tmp_path / "fifo")
    (tmp_path / "dir").mkdir()
    for name in ("link.json", "fifo", "dir"):
        with pytest.raises(OSError, match="not a regular file"):
            write_text_atomic(tmp_path / name, "x")
    assert real.read_text() == "{}" and (tmp_path / "link.json").is_symlink()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dir", "fifo", "link.json", "real.json"]


def test_stale_partials_of_dead_writers_are_removed(tmp_path: Path) -> None:
    """kill -9 leaves ``.name.PID-N.partial.ext``; the next writer of that name removes it."""
    import os
    import subprocess
    import sys

    from robotsim.files import write_text_atomic

    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    (tmp_path / f".r.{dead.pid}-0.partial.json").write_text("half")
    (tmp_path / f".r.{os.getppid()}-0.partial.json").write_text("a live writer's")
    write_text_atomic(tmp_path / "r.json", "{}")
    assert sorted(p.name for p in tmp_path.iterdir()) == [f".r.{os.getppid()}-0.partial.json", "r.json"]
