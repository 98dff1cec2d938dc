"""Faults during long runs: a killed run leaves no workers behind; a damaged stored run
heals; a second process on the same folder is refused. (Linux: reads /proc.)"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).parents[2]


def _children(pid: int) -> list[int]:
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                out.append(int(entry.name))
    return out


def _alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


def test_workers_die_with_a_killed_parent(tmp_path: Path) -> None:
    cmd = [sys.executable, "-m", "scenarios.cli", "paper", "--quick", "--only", "fig4",
           "--workers", "2", "--out", str(tmp_path / "out")]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    workers: list[int] = []
    while time.time() < deadline and len(workers) < 2:
        # the pool's workers are the children that run the spawn entry point
        workers = [
            c
            for c in _children(proc.pid)
            if b"spawn_main" in Path(f"/proc/{c}/cmdline").read_bytes()
        ]
        time.sleep(0.2)
    assert len(workers) == 2, "the worker pool never started"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    deadline = time.time() + 15
    while time.time() < deadline and any(_alive(w) for w in workers):
        time.sleep(0.2)
    assert not any(_alive(w) for w in workers), "workers outlived their parent"


def test_damaged_stored_run_is_recomputed(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from controllers.agent import BrainConfig
    from robotsim import WorldConfig
    from scenarios.runs.spec import RunSpec
    from scenarios.runs.store import RunStore

    store = RunStore(tmp_path)
    spec = RunSpec(BrainConfig(), WorldConfig(), episodes=5, seed=0)
    for damage in (b"", b"PK\x03\x04 truncated", b"\x93NUMPY not a zip"):
        store.path(spec).write_bytes(damage)
        assert not RunStore(tmp_path).has(spec)
        assert not store.path(spec).exists()
        assert "is damaged" in capsys.readouterr().err
    store.save(spec, {"x": np.arange(3)})  # a file the store wrote, but not this run's result
    assert not RunStore(tmp_path).has(spec)
    assert "array 'steps' is missing" in capsys.readouterr().err
    from scenarios.runs.execute import execute

    store.save(spec, execute(spec))
    assert RunStore(tmp_path).has(spec)


def test_second_process_on_one_folder_is_refused(tmp_path: Path) -> None:
    from robotsim.files import folder_lock

    code = (
        "import sys, time; from robotsim.files import folder_lock\n"
        f"with folder_lock({str(tmp_path)!r}):\n    print('held', flush=True); time.sleep(30)\n"
    )
    holder = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout is not None and holder.stdout.readline().strip() == "held"
        with pytest.raises(OSError, match=r"in use by another robotsim process \(pid \d+\)"):
            with folder_lock(tmp_path):
                pass
    finally:
        holder.kill()
        holder.wait()
    with folder_lock(tmp_path):  # free again once the holder is gone
        pass


def test_second_train_on_one_folder_is_refused(tmp_path: Path) -> None:
    """train, evolve, demo, agreement and depth-study lock their --out folder as paper does."""
    out = tmp_path / "o"
    cmd = [sys.executable, "-m", "scenarios.cli", "train", "--episodes", "20000", "--out", str(out)]
    first = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=ROOT)
    try:
        deadline = time.time() + 60
        while not (out / ".robotsim.lock").exists() and time.time() < deadline:
            time.sleep(0.1)
        second = subprocess.run([*cmd[:-4], "--episodes", "1", "--out", str(out)], capture_output=True,
                                text=True, timeout=60, cwd=ROOT)  # fmt: skip
        assert second.returncode == 2, second.stderr
        assert "is in use by another robotsim process" in second.stderr
    finally:
        first.send_signal(signal.SIGTERM)
        first.wait(timeout=60)
