"""A measured loop: Ctrl-C sent to a real command in the last moments of its run.

Before the fix in :func:`scenarios.cli.run` some of these runs died by SIGINT (rc -2)
with complete outputs. Each run starts ``robotsim train --episodes 300`` in its own
folder and sends SIGINT at a uniformly drawn time in the last 15% of the command's
measured duration (or just after it), then records the exit status. Every status
must be 0 (finished) or 130 (interrupted, said on stderr); a negative one is a death by
signal. Not a speed benchmark (``run_all`` leaves it out).

Run: ``python -m benchmarks.signals_at_exit --runs 200 [--tree PATH]``.
"""

from __future__ import annotations

import argparse
import collections
import random
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def one(tree: Path, out: Path, delay: float | None) -> tuple[int, float, str]:
    cmd = [sys.executable, "-m", "scenarios.cli", "train", "--episodes", "300", "--out", str(out)]
    t0 = time.perf_counter()
    p = subprocess.Popen(cmd, cwd=tree, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    if delay is not None:
        try:
            p.wait(timeout=delay)
        except subprocess.TimeoutExpired:
            p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=300)
    return p.returncode, time.perf_counter() - t0, err.strip().splitlines()[-1] if err.strip() else ""


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=200)
    ap.add_argument("--tree", type=Path, default=ROOT, help="the checkout to run (default: this one)")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    rng = random.Random(args.seed)
    with tempfile.TemporaryDirectory() as tmp:
        durations = [one(args.tree, Path(tmp) / f"warm{i}", None)[1] for i in range(3)]
        duration = sorted(durations)[1]
        codes: collections.Counter[int] = collections.Counter()
        for i in range(args.runs):
            delay = rng.uniform(0.85, 1.02) * duration
            rc, _, last = one(args.tree, Path(tmp) / f"run{i}", delay)
            codes[rc] += 1
            if rc < 0 or rc not in (0, 130):
                print(f"run {i}: rc {rc} after SIGINT at {delay:.2f} s: {last}", flush=True)
    deaths = sum(n for rc, n in codes.items() if rc < 0)
    print(f"{args.runs} runs of `train --episodes 300` ({duration:.2f} s each), SIGINT in its last 15%:")
    print("  exit statuses: " + ", ".join(f"{rc}: {n}" for rc, n in sorted(codes.items())))
    print(f"  deaths by signal: {deaths}")
    return 1 if deaths else 0


if __name__ == "__main__":
    sys.exit(main())
