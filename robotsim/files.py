"""Atomic file writes: a result file is either complete under its name or absent.

Every result, checkpoint, table and figure of the project is written through
:func:`atomic_path`, so an interrupted run never leaves a half-written file under
a final name (the next run can trust whatever it finds).
"""

from __future__ import annotations

import itertools
import os
import shutil
import stat
import tempfile
import zipfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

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


def remove_stale_partials(path: str | Path) -> None:
    """Remove temporary siblings of ``path`` (see :func:`temporary_sibling`) left by a
    process that no longer runs (killed with -9, say): files or folders."""

    final = Path(path)
    pattern = f".{final.stem}.*.partial{final.suffix}"
    for stale in final.parent.glob(pattern) if final.parent.is_dir() else ():
        try:
            pid = int(stale.name[len(final.stem) + 2 :].split("-", 1)[0])
        except ValueError:
            continue
        if pid == os.getpid():
            continue
        try:
            os.kill(pid, 0)
            continue  # its writer is alive
        except ProcessLookupError:
            pass
        except PermissionError:
            continue  # another user's live process
        if stale.is_dir() and not stale.is_symlink():
            shutil.rmtree(stale, ignore_errors=True)
        else:
            stale.unlink(missing_ok=True)


@contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """A temporary sibling of ``path`` to write to, renamed to ``path`` on success.

    The temporary file is removed when the block raises (KeyboardInterrupt
    included). Its name is :func:`temporary_sibling`'s (unique, keeps the suffix:
    writers such as matplotlib pick the format from it). The data is fsynced before
    the rename, so a crash never leaves a renamed but empty file.
    """
    final = Path(path)
    if final.is_symlink() or (final.exists() and not final.is_file()):
        # renaming over it would replace a device, a FIFO or a link's target-to-be
        raise OSError(f"cannot write {final}: it exists and is not a regular file")
    tmp = temporary_sibling(final)
    try:
        final.parent.mkdir(parents=True, exist_ok=True)
        remove_stale_partials(final)
        yield tmp
        if tmp.exists():
            fsync_file(tmp)
        os.replace(tmp, final)
    except OSError as exc:
        # "No space left on device" alone does not say which file could not be written
        if exc.filename is None or str(final) not in str(exc):
            raise OSError(exc.errno, f"cannot write {final}: {exc.strerror or exc}") from None
        raise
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
    The lock file is removed on release, and the folder too if the block left it
    empty (a refused run leaves nothing behind). Removing it is safe because a
    holder checks, after locking, that the name still refers to the file it locked.
    """
    try:
        import fcntl  # POSIX only: elsewhere the folder is not locked
    except ImportError:  # pragma: no cover - not POSIX: no lock
        yield
        return
    path = Path(folder)
    created = not path.exists()
    path.mkdir(parents=True, exist_ok=True)
    lock = path / ".robotsim.lock"
    while True:
        fh = lock.open("a+")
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
            same = os.fstat(fh.fileno()).st_ino == os.stat(lock).st_ino
        except FileNotFoundError:
            same = False
        if same:
            break
        fh.close()  # the holder before us removed it after we opened it: lock the new one
    try:
        fh.seek(0)
        fh.truncate()
        fh.write(str(os.getpid()))
        fh.flush()
        yield
    finally:
        lock.unlink(missing_ok=True)
        fcntl.flock(fh, fcntl.LOCK_UN)
        fh.close()
        if created:
            try:
                path.rmdir()  # only if empty
            except OSError:
                pass


def check_writable(path: str | Path) -> Path:
    """Fail early, without creating anything, when ``path`` could not be written: the
    nearest folder that exists must be a writable folder that takes new entries (the
    writer makes the rest when it starts), and ``path`` must not be a folder."""
    p = Path(path)
    parent = p.parent if str(p.parent) else Path(".")
    existing = parent
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        raise OSError(f"cannot write {p}: {existing} is not a folder")
    if not os.access(existing, os.W_OK):
        raise OSError(f"cannot write {p}: {existing} is not writable")
    if p.is_dir():
        raise OSError(f"cannot write {p}: it is a folder")
    probe_folder(existing, p)
    return p


def probe_folder(existing: Path, path: Path) -> None:
    """Create and remove an empty folder in ``existing``: a file system that refuses new
    entries (``/proc``, a read-only mount that access() calls writable) fails here,
    before any work, instead of after it."""

    try:
        os.rmdir(tempfile.mkdtemp(prefix=".robotsim-probe-", dir=existing))
    except OSError as exc:
        raise OSError(
            f"cannot write {path}: {existing} does not take new files ({exc.strerror})"
        ) from None


def check_input_file(
    path: str | Path, what: str, error: type[Exception] = ValueError, max_bytes: int | None = None
) -> Path:
    """``path`` as a regular, readable file, or ``error`` saying what it is instead (missing,
    a folder, a FIFO or device that would block a reader, too large)."""

    p = Path(path)
    try:
        st = p.stat()
    except FileNotFoundError:
        raise error(f"{what} not found: {p}") from None
    except OSError as exc:
        raise error(f"{what} {p}: cannot be read ({_short(exc)})") from None
    if stat.S_ISDIR(st.st_mode):
        raise error(f"{what} {p} is a folder, not a file")
    if not stat.S_ISREG(st.st_mode):
        raise error(f"{what} {p} is not a regular file (a FIFO, socket or device)")
    if max_bytes is not None and st.st_size > max_bytes:
        raise error(f"{what} {p}: {st.st_size:,} bytes, more than the limit of {max_bytes:,}")
    if not os.access(p, os.R_OK):
        raise error(f"{what} {p}: no permission to read it")
    return p


def read_text_file(
    path: str | Path, what: str, error: type[Exception] = ValueError, max_bytes: int = 16 << 20
) -> str:
    """A small UTF-8 text input file (a config, a style, a map), checked first with
    :func:`check_input_file`; undecodable bytes are an ``error`` naming the file."""
    p = check_input_file(path, what, error, max_bytes)
    try:
        return p.read_bytes().decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(
            f"{what} {p}: not UTF-8 text (byte {exc.start} is 0x{exc.object[exc.start]:02x}); "
            "is it the right file?"
        ) from None
    except OSError as exc:
        raise error(f"{what} {p}: cannot be read ({_short(exc)})") from None


#: The most an ``.npz`` input file (a tables, genome or checkpoint file) may hold once
#: decompressed; the largest this project writes is a GA checkpoint of a few MB.
MAX_NPZ_BYTES = 512 << 20


def load_npz(path: str | Path, what: str, error: type[Exception] = ValueError) -> dict[str, Any]:
    """Every array of an ``.npz`` archive, never unpickling; ``error`` (naming the file and
    ``what`` it should be) for a missing, truncated, non-zip or ``.npy`` file, an object
    array, or arrays that would decompress to more than ``MAX_NPZ_BYTES`` (each
    member's header is read first, so a crafted shape or a zip bomb allocates nothing)."""


    p = check_input_file(path, what, error)
    try:
        if zipfile.is_zipfile(p):
            with zipfile.ZipFile(p) as archive:
                total = 0
                for info in archive.infolist():
                    total += info.file_size
                    if total > MAX_NPZ_BYTES:
                        raise error(
                            f"{p}: its arrays hold more than {MAX_NPZ_BYTES >> 20} MiB once "
                            f"decompressed, far more than any {what}"
                        )
                    with archive.open(info) as fh:
                        version = np.lib.format.read_magic(fh)
                        read_header = (
                            np.lib.format.read_array_header_1_0
                            if version == (1, 0)
                            else np.lib.format.read_array_header_2_0
                        )
                        shape, _, dtype = read_header(fh)
                    name = info.filename.removesuffix(".npy")
                    if dtype.hasobject:
                        raise error(f"{p}: array {name!r} holds Python objects (never loaded)")
                    size = int(np.prod(shape, dtype=object)) * dtype.itemsize
                    if size > MAX_NPZ_BYTES:
                        raise error(
                            f"{p}: array {name!r} declares shape {shape} ({size:,} bytes), more "
                            f"than the limit of {MAX_NPZ_BYTES >> 20} MiB"
                        )
        z = np.load(p, allow_pickle=False)
        if not isinstance(z, np.lib.npyio.NpzFile):  # a .npy file under another name
            raise error(f"{p}: a single .npy array, not an .npz {what}")
        with z:
            return {name: np.array(z[name]) for name in z.files}
    except error:
        raise
    except (zipfile.BadZipFile, OSError, ValueError, EOFError, KeyError) as exc:
        if "pickle" in str(exc):  # numpy's guess for bytes that are neither zip nor .npy
            raise error(
                f"{p}: not an .npz {what} (neither a zip archive nor a .npy array)"
            ) from None
        raise error(f"{p}: corrupted or not an .npz {what} ({_short(exc)})") from None


def _short(exc: BaseException) -> str:
    return " ".join(str(exc).split())[:200] or type(exc).__name__
