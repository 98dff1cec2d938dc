"""Where a result came from: the package version and, in a git checkout, the commit."""

from __future__ import annotations

import subprocess
from importlib import metadata
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def version() -> str:
    """The installed package's version (``unknown`` when run from a bare source tree)."""
    try:
        return metadata.version("robotsim")
    except metadata.PackageNotFoundError:  # pragma: no cover
        return "unknown"


def commit() -> str:
    """The checkout's short commit, ``+ changes`` when the work tree differs from it;
    ``""`` outside a git checkout (an installed wheel)."""
    if not (ROOT / ".git").exists():
        return ""
    try:
        head = subprocess.run(
            ["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"],
            capture_output=True, text=True, timeout=5, check=True,
        ).stdout.strip()  # fmt: skip
        dirty = subprocess.run(
            ["git", "-C", str(ROOT), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True, text=True, timeout=5, check=True,
        ).stdout.strip()  # fmt: skip
    except (OSError, subprocess.SubprocessError):
        return ""
    return f"{head} + changes" if head and dirty else head
