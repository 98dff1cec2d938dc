"""A Ctrl-C or SIGTERM that lands as a command finishes ends it with its own exit code
(or 130 and "interrupted"), never by the signal: the end-of-run deaths (rc -2 with
complete outputs) came from a signal after ``main`` returned or while the interpreter
tore itself down. Each point is hit on purpose here, in a subprocess."""

from __future__ import annotations

import signal
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[1]

PROGRAM = """
import atexit, os, signal, sys, time
import scenarios.cli as cli
where, signum = sys.argv[1], getattr(signal, sys.argv[2])
if where == "atexit":  # while the interpreter runs its exit handlers
    atexit.register(lambda: os.kill(os.getpid(), signum))
elif where == "finalisation":  # as modules are torn down (CPython restores SIG_DFL then)
    class Late:
        def __del__(self, kill=os.kill, pid=os.getpid(), sleep=time.sleep):
            kill(pid, signum)
            sleep(0.2)
    cli._late = Late()
elif where == "after-main":  # as main returns, before the exit
    real = cli.main
    def main(argv=None):
        code = real(argv)
        os.kill(os.getpid(), signum)
        return code
    cli.main = main
sys.argv = ["robotsim", "map", "list"]
cli.run()
"""


@pytest.mark.parametrize("signame", ["SIGINT", "SIGTERM"])
@pytest.mark.parametrize("where", ["atexit", "finalisation", "after-main"])
def test_a_signal_at_the_end_of_a_command_does_not_kill_it(where: str, signame: str) -> None:
    p = subprocess.run([sys.executable, "-c", PROGRAM, where, signame], cwd=ROOT,
                       capture_output=True, text=True, timeout=120)  # fmt: skip
    assert p.returncode >= 0, f"died by signal {signal.Signals(-p.returncode).name}: {p.stderr}"
    assert "Traceback" not in p.stderr and "KeyboardInterrupt" not in p.stderr, p.stderr
    if where == "after-main" and p.returncode != 0:  # surfaced in robotsim's code: said, 130
        assert p.returncode == 130 and p.stderr.strip().endswith("robotsim: interrupted")
    else:  # (after-main too when another thread took the signal and Python saw it late)  # the command had finished: its own code
        assert p.returncode == 0 and "forest" in p.stdout, p.stderr
