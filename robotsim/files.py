"""Atomic file writes: a result file is either complete under its name or absent.

Every result, checkpoint, table and figure of the project is written through
:func:`atomic_path`, so an interrupted run never leaves a half-written file under
a final name (the next run can trust whatever it finds).
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


@contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """A temporary sibling of ``path`` to write to, renamed to ``path`` on success.

    The temporary file is removed when the block raises (KeyboardInterrupt
    included). Its name is hidden, carries the process id (parallel workers never
    share one) and keeps the suffix (writers such as matplotlib pick the format from
    it): ``out/.fig3.1234.partial.png`` for ``out/fig3.png``.
    """
    final = Path(path)
    tmp = final.with_name(f".{final.stem}.{os.getpid()}.partial{final.suffix}")
    try:
        yield tmp
        os.replace(tmp, final)
    finally:
        tmp.unlink(missing_ok=True)


def write_text_atomic(path: str | Path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically; returns the path."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)
