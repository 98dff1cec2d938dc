"""Atomic file writes: a result file is either complete under its name or absent.

Every result, checkpoint, table and figure of the project is written through
:func:`atomic_path`, so an interrupted run never leaves a half-written file under
a final name (the next run can trust whatever it finds).
"""

from __future__ import annotations

import itertools
import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

_serial = itertools.count()


def temporary_sibling(path: str | Path) -> Path:
    """A hidden, unique temporary name beside ``path`` with the same suffix:
    ``out/.fig3.1234-0.partial.png`` for ``out/fig3.png`` (process id and a per-process
    counter, so neither two processes nor two writers in one process share one)."""
    final = Path(path)
    return final.with_name(f".{final.stem}.{os.getpid()}-{next(_serial)}.partial{final.suffix}")


def fsync_file(path: Path) -> None:
    """Flush a written file to disk (before it is renamed into place)."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


@contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """A temporary sibling of ``path`` to write to, renamed to ``path`` on success.

    The temporary file is removed when the block raises (KeyboardInterrupt
    included). Its name is :func:`temporary_sibling`'s (unique, keeps the suffix:
    writers such as matplotlib pick the format from it). The data is fsynced before
    the rename, so a crash never leaves a renamed but empty file.
    """
    final = Path(path)
    tmp = temporary_sibling(final)
    try:
        yield tmp
        if tmp.exists():
            fsync_file(tmp)
        os.replace(tmp, final)
    finally:
        tmp.unlink(missing_ok=True)


def write_text_atomic(path: str | Path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically; returns the path."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)


@contextmanager
def folder_lock(folder: str | Path) -> Iterator[None]:
    """Hold ``folder/.robotsim.lock`` for the block.

    A second process that wants the same output folder gets a clear :class:`OSError`
    at once instead of sharing half-written files with the first. The lock is the
    kernel's (``flock``): it is released when the holder exits, however it exits.
    """
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX: no lock
        yield
        return
    path = Path(folder)
    path.mkdir(parents=True, exist_ok=True)
    fh = (path / ".robotsim.lock").open("a+")
    try:
        fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        fh.seek(0)
        pid = fh.read().strip() or "?"
        fh.close()
        raise OSError(
            f"{path} is in use by another robotsim process (pid {pid}); wait for it to finish "
            "or use another --out folder"
        ) from None
    try:
        fh.seek(0)
        fh.truncate()
        fh.write(str(os.getpid()))
        fh.flush()
        yield
    finally:
        fcntl.flock(fh, fcntl.LOCK_UN)
        fh.close()
