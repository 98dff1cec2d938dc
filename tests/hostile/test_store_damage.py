"""Every kind of damage to a stored run is found when the store reads it, named in one
line, and the run is computed again: through ``robotsim paper --quick --only fig4``, as a
user meets it (one first run, each of its six stored runs damaged another way, a rerun)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).parents[2]


def _cut_steps(p: Path) -> None:
    """Arrays of inconsistent shapes: the per-episode steps cut to half their length."""
    with np.load(p) as z:
        arrays = {k: z[k] for k in z.files}
    arrays["steps"] = arrays["steps"][: len(arrays["steps"]) // 2]
    np.savez_compressed(p, **arrays)


def _retype(p: Path) -> None:
    """Another dtype: the rewards stored as float32."""
    with np.load(p) as z:
        arrays = {k: z[k] for k in z.files}
    arrays["reward_sum"] = arrays["reward_sum"].astype(np.float32)
    np.savez_compressed(p, **arrays)


def _old_format(p: Path) -> None:
    """A run of another result format (what an older robotsim wrote)."""
    with np.load(p) as z:
        arrays = {k: z[k] for k in z.files}
    arrays["format"] = np.array("robotsim-run/2")
    np.savez_compressed(p, **arrays)


def _truncate(p: Path) -> None:
    data = p.read_bytes()
    p.write_bytes(data[: len(data) // 2])


def _folder(p: Path) -> None:
    p.unlink()
    p.mkdir()
    (p / "inside.txt").write_text("not a run")


def _symlink_to_another_run(p: Path) -> None:
    """A symlink to another stored run's file: readable, of the right shapes, and wrong."""
    other = sorted(q for q in p.parent.glob("*.npz") if q != p and not q.is_symlink())[0]
    p.unlink()
    p.symlink_to(other.name)


DAMAGE = {
    "truncated": (_truncate, "BadZipFile"),
    "inconsistent shapes": (_cut_steps, "array 'steps' has shape (1000,), not (2000,)"),
    "wrong dtype": (_retype, "array 'reward_sum' is float32, not float64"),
    "a folder": (_folder, "a folder, not a file"),
    "a symlink": (_symlink_to_another_run, "a symbolic link"),
    "another result format": (_old_format, "result format 'robotsim-run/2'"),
}


def _paper(out: Path) -> subprocess.CompletedProcess[str]:
    cmd = [sys.executable, "-m", "scenarios.cli", "paper", "--quick", "--only", "fig4", "--out", str(out)]
    env = {**os.environ, "PYTHONHASHSEED": "0"}
    return subprocess.run(cmd, capture_output=True, text=True, timeout=600, cwd=ROOT, env=env)


@pytest.fixture(scope="module")
def healed(tmp_path_factory: pytest.TempPathFactory) -> dict[str, object]:
    out = tmp_path_factory.mktemp("store") / "paper"
    first = _paper(out)
    assert first.returncode == 0, first.stderr
    runs = sorted((out / "runs").glob("*.npz"))
    assert len(runs) == len(DAMAGE), [r.name for r in runs]
    before = {r.name: dict(np.load(r)) for r in runs}
    csv = (out / "fig4.csv").read_bytes()
    damaged = {}
    for (kind, (hurt, _)), run in zip(DAMAGE.items(), runs, strict=True):
        hurt(run)
        damaged[kind] = run
    second = _paper(out)
    return {"first": first, "second": second, "before": before, "damaged": damaged, "csv": csv, "out": out}


@pytest.mark.parametrize("kind", list(DAMAGE))
def test_a_damaged_stored_run_is_named_and_recomputed(healed: dict, kind: str) -> None:
    second, path = healed["second"], healed["damaged"][kind]
    assert second.returncode == 0, second.stderr
    lines = [ln for ln in second.stderr.splitlines() if str(path) in ln]
    assert len(lines) == 1, second.stderr  # one line names the file ...
    assert "is damaged" in lines[0] and "recomputing it" in lines[0]
    assert DAMAGE[kind][1] in lines[0], lines[0]  # ... and what is wrong with it
    assert path.is_file() and not path.is_symlink()  # the run is stored again, whole
    again, was = dict(np.load(path)), healed["before"][path.name]
    assert sorted(again) == sorted(was)
    for name in was:
        if name != "seconds":  # wall time; everything else is the same run, bit for bit
            assert np.array_equal(again[name], was[name]), name


def test_the_healed_results_are_the_first_run_s(healed: dict) -> None:
    assert (healed["out"] / "fig4.csv").read_bytes() == healed["csv"]
    assert not any(p.name.startswith(".") for p in (healed["out"] / "runs").iterdir())
    shutil.rmtree(healed["out"])
