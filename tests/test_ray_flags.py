"""The Ray backend's flags fail fast, before any output folder is made: an address where
nothing listens (within seconds, not Ray's minutes of retries), one that is not an
address, ``--workers`` beside ``--address``, and ``RAY_ADDRESS`` when it is what Ray
would read."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from scenarios.cli import main

ROOT = Path(__file__).parents[1]
COMMANDS = {
    "paper": ["paper", "--quick", "--only", "fig4"],
    "readings": ["readings", "--quick"],
    "robustness": ["robustness", "--quick"],
    "arms-race": ["arms-race", "--quick"],
    "sweep": ["sweep", "--param", "arbitrator.rho", "--values", "0.1,0.2"],
}


def _dead_port() -> int:
    """A port nothing listens on (bound and released)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_an_address_where_nothing_listens_is_an_error_within_seconds(tmp_path: Path) -> None:
    port, out = _dead_port(), tmp_path / "never"
    env = {k: v for k, v in os.environ.items() if k != "RAY_ADDRESS"}
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-m", "scenarios.cli", "paper", "--quick", "--backend", "ray",
                        "--address", f"127.0.0.1:{port}", "--out", str(out)],
                       capture_output=True, text=True, timeout=120, cwd=ROOT, env=env)  # fmt: skip
    seconds = time.perf_counter() - t0
    assert p.returncode == 2, p.stderr
    assert seconds < 10, seconds
    assert p.stderr.strip() == (
        f"robotsim: error: --address 127.0.0.1:{port}: no Ray cluster answers at 127.0.0.1:{port} "
        f"(connection refused); start one (`ray start --head --port {port}`) or check the address"
    )
    assert not out.exists()


@pytest.mark.parametrize("command", list(COMMANDS))
def test_every_command_checks_its_ray_flags_before_making_its_folder(
    command: str, tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    out, port = tmp_path / "never", _dead_port()
    cases = {
        ("--address", f"127.0.0.1:{port}"): "no Ray cluster answers at",
        ("--address", "head.example:notaport"): "is not a Ray address: give host:port",
        ("--address", f"127.0.0.1:{port}", "--workers", "2"): "--workers 2 does nothing with --address",
    }
    for flags, message in cases.items():
        code = main([*COMMANDS[command], "--backend", "ray", *flags, "--out", str(out)])
        err = capsys.readouterr().err
        assert code == 2 and message in err, (flags, err)
        assert not out.exists(), flags
    monkeypatch.setenv("RAY_ADDRESS", f"127.0.0.1:{port}")  # what ray.init() would read
    assert main([*COMMANDS[command], "--backend", "ray", "--out", str(out)]) == 2
    assert f"RAY_ADDRESS 127.0.0.1:{port}: no Ray cluster answers" in capsys.readouterr().err
    assert not out.exists()
