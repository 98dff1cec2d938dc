"""The numba cache is keyed by the whole source: an edit of a compiled function that
another file's compiled function calls cannot leave the caller's stale machine code in
use (numba alone checks only the caller's own file)."""

from __future__ import annotations

from pathlib import Path

import pytest

import robotsim.jitcache as J


def test_the_projects_compiled_functions_cache_under_the_source_digest() -> None:
    from robotsim.physics import kernel
    from scenarios.engines import physics

    root = J.cache_root()
    assert root.name == f"numba-{J.source_digest()}"
    for fn in (physics._episode, kernel.run_ticks):
        assert Path(fn._cache._cache_path).is_relative_to(root), fn  # type: ignore[attr-defined]


def test_any_edit_of_any_package_file_changes_the_digest(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    for pkg in J.PACKAGES:
        (tmp_path / pkg).mkdir()
        (tmp_path / pkg / "a.py").write_text("x = 1\n")
    monkeypatch.setattr(J, "_ROOT", tmp_path)
    first = J.source_digest()
    (tmp_path / "robotsim" / "a.py").write_text("x = 2\n")
    second = J.source_digest()
    (tmp_path / "scenarios" / "b.py").write_text("")
    assert len({first, second, J.source_digest()}) == 3


def test_old_cache_folders_are_pruned_after_a_day(tmp_path: Path) -> None:
    import os
    import time

    keep, old, fresh = (tmp_path / n for n in ("numba-keep", "numba-old", "numba-fresh"))
    for d in (keep, old, fresh):
        d.mkdir()
    day_ago = time.time() - 2 * 86400
    os.utime(old, (day_ago, day_ago))
    os.utime(keep, (day_ago, day_ago))
    J._prune(keep)
    assert keep.exists() and fresh.exists() and not old.exists()
