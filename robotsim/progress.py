"""Progress bars that read well in a terminal and in a log file.

In a terminal a bar redraws itself in place. Written to a file or a pipe (a CI log,
``nohup``, a cluster job), tqdm's carriage returns would glue every update onto one
line; there each update becomes its own line, at most every
:data:`LOG_INTERVAL` seconds, so a log shows how the work went.
"""

from __future__ import annotations

import io
import sys
from typing import Any

from tqdm import tqdm

#: Seconds between two updates of a bar written to a file or a pipe.
LOG_INTERVAL = 30.0


class _Lines(io.TextIOBase):
    """A stream for tqdm that writes each redraw as a line of its own."""

    def __init__(self, stream: Any) -> None:
        self.stream = stream

    def write(self, text: str) -> int:
        line = text.replace("\r", "").rstrip()
        if line:
            self.stream.write(line + "\n")
        return len(text)

    def flush(self) -> None:
        self.stream.flush()


class _LogBar(tqdm):
    """In a log, a bar that finished leaves its last line (even with ``leave=False``)."""

    def close(self) -> None:
        if not self.disable and self.total is not None and self.n >= self.total:
            self.leave = True
        super().close()


def bar(iterable: Any = None, **kwargs: Any) -> tqdm:
    """A :class:`tqdm.tqdm` bar on stderr: redrawn in a terminal; elsewhere one line per
    update, every :data:`LOG_INTERVAL` s, the first after that long (work that ends
    sooner, or fails, prints no bar) and the last when the bar completes."""
    stream = kwargs.get("file", sys.stderr)
    if getattr(stream, "isatty", lambda: False)():
        return tqdm(iterable, **kwargs)
    kwargs["file"] = _Lines(stream)
    kwargs.setdefault("mininterval", LOG_INTERVAL)
    kwargs.setdefault("delay", LOG_INTERVAL)
    kwargs.setdefault("ascii", True)
    return _LogBar(iterable, **kwargs)
