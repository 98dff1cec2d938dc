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


def bar(iterable: Any = None, **kwargs: Any) -> tqdm:
    """A :class:`tqdm.tqdm` bar on stderr: redrawn in a terminal, one line per update
    (every :data:`LOG_INTERVAL` s) elsewhere."""
    stream = kwargs.get("file", sys.stderr)
    if not getattr(stream, "isatty", lambda: False)():
        kwargs["file"] = _Lines(stream)
        kwargs.setdefault("mininterval", LOG_INTERVAL)
        kwargs.setdefault("ascii", True)
    return tqdm(iterable, **kwargs)
