"""Interrupts deferred out of compiled code.

The command line turns SIGINT and SIGTERM into ``KeyboardInterrupt`` so that partial
files are removed (``scenarios/cli.py``). Python raises it at the next bytecode, which
can be inside numba's dispatcher while it loads or compiles a kernel on its first call.
Once, a recording killed by SIGTERM crashed with a segmentation fault inside the physics
kernel's call; an exception that leaves numba's dispatcher half-built is the likely
cause (not proven: the crash is rare and did not recur in the runs since). Calls into
compiled kernels are therefore wrapped in :data:`critical`: a signal that arrives inside
is remembered and raised when the outermost block ends. A kernel cannot be interrupted
mid-call anyway, so nothing waits longer than before.
"""

from __future__ import annotations

from types import TracebackType

_depth = 0
_pending: list[int] = []


def defer(signum: int) -> bool:
    """Called by a signal handler: True when the signal is kept for the end of the current
    critical block (the handler must then return without raising)."""
    if _depth:
        _pending.append(signum)
        return True
    return False


class _Critical:
    """``with critical:`` around a call into compiled code (re-entrant, no allocation)."""

    def __enter__(self) -> None:
        global _depth
        _depth += 1

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        global _depth
        _depth -= 1
        if _depth == 0 and _pending and exc_type is None:
            signum = _pending[0]
            _pending.clear()
            raise KeyboardInterrupt(f"signal {signum}")


critical = _Critical()
