"""The run store: one ``.npz`` per run under ``runs/``, written atomically, keyed by the
spec's content hash.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from robotsim.files import atomic_path
from scenarios.runs.spec import RESULT_FORMAT, RunSpec


class RunStore:
    """Finished runs as ``DIR/runs/<key>.npz``; writes are atomic."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder / "runs"
        if self.folder.exists() and not self.folder.is_dir():
            raise OSError(f"cannot store runs in {self.folder}: it exists and is not a folder")
        self.folder.mkdir(parents=True, exist_ok=True)
        self._checked: set[str] = set()

    def path(self, spec: RunSpec) -> Path:
        """Where the run's ``.npz`` lives."""
        return self.folder / f"{spec.key}.npz"

    def has(self, spec: RunSpec) -> bool:
        """True when the run is stored and reads back; a damaged file (truncated, empty,
        another format) is named on stderr, removed, and the run counts as not done."""
        path = self.path(spec)
        if not path.exists():
            return False
        if spec.key in self._checked:
            return True
        try:
            with np.load(path, allow_pickle=False) as z:
                ok = "format" in z.files and str(z["format"]) == RESULT_FORMAT
                for name in z.files:
                    z[name]  # reads (and CRC-checks) every array
        except Exception as exc:  # any failure to read it back means: compute it again
            ok, why = False, f"{type(exc).__name__}: {exc}"
        else:
            why = "not a robotsim run file"
        if not ok:
            print(
                f"robotsim: stored run {path} is damaged ({why}); discarding and recomputing it",
                file=sys.stderr,
            )
            path.unlink(missing_ok=True)
        else:
            self._checked.add(spec.key)
        return ok

    def save(self, spec: RunSpec, arrays: dict[str, np.ndarray]) -> None:
        """Store a finished run's arrays (atomically, with the result format)."""
        target = self.path(spec)
        with atomic_path(target) as tmp, tmp.open("wb") as fh:
            np.savez_compressed(fh, format=np.array(RESULT_FORMAT), **arrays)  # type: ignore[arg-type]

    def load(self, spec: RunSpec) -> dict[str, np.ndarray]:
        """A stored run's arrays."""
        with np.load(self.path(spec), allow_pickle=False) as z:
            return {k: np.array(z[k]) for k in z.files if k != "format"}
