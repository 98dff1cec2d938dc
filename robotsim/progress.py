"""Progress bars that read well in a terminal and in a log file.

In a terminal a bar redraws itself in place. Written to a file or a pipe (a CI log,
``nohup``, a cluster job), tqdm's carriage returns would glue every update onto one
line; there each update becomes its own line, at most every
:data:`LOG_INTERVAL` seconds, so a log shows how the work went.
"""

from __future__ import annotations

import io
import math
import os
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
    """A bar in a log: whole lines only, the first after ``delay`` s, then at most one
    every ``mininterval`` s (``set_postfix`` and ``refresh`` included), and at the end
    one last line, unless the last line written already showed the final count. A
    bar that finished leaves its last line (even with ``leave=False``)."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        self._shown: str | None = None  # the last line written
        self._shown_at = -math.inf
        self._shown_n = -1
        self._closing = False
        super().__init__(*args, **kwargs)

    def display(self, msg: str | None = None, pos: int | None = None) -> bool:
        if msg == "":  # tqdm clearing its line: a log has nothing to clear
            return True
        now = self._time()
        if self._closing:
            if self._shown_n == self.n:  # the last line said it already
                return True
        elif now - getattr(self, "start_t", now) < self.delay or now - self._shown_at < self.mininterval:
            return True
        line = self.__str__() if msg is None else msg
        if line == self._shown:
            return True
        self._shown, self._shown_at, self._shown_n = line, now, self.n
        return bool(super().display(msg=line, pos=pos))

    def close(self) -> None:
        if not self.disable and self.total is not None and self.n >= self.total:
            self.leave = True
        self._closing = True
        super().close()


def log_interval() -> float:
    """Seconds between two lines of a bar in a log: ``ROBOTSIM_LOG_INTERVAL`` when set
    (a positive number), else :data:`LOG_INTERVAL`."""
    text = os.environ.get("ROBOTSIM_LOG_INTERVAL", "").strip()
    if not text:
        return LOG_INTERVAL
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"ROBOTSIM_LOG_INTERVAL must be a positive number of seconds, got {text!r}")
    return value


def bar(iterable: Any = None, **kwargs: Any) -> tqdm:
    """A :class:`tqdm.tqdm` bar on stderr: redrawn in a terminal; elsewhere one line per
    update, every :func:`log_interval` s (:data:`LOG_INTERVAL` unless
    ``ROBOTSIM_LOG_INTERVAL`` says), the first after that long (work that ends sooner, or
    fails, prints no bar) and the last when the bar completes or stops."""
    stream = kwargs.get("file", sys.stderr)
    if getattr(stream, "isatty", lambda: False)():
        return tqdm(iterable, **kwargs)
    kwargs["file"] = _Lines(stream)
    interval = log_interval()
    kwargs.setdefault("mininterval", interval)
    kwargs.setdefault("delay", interval)
    kwargs.setdefault("ascii", True)
    return _LogBar(iterable, **kwargs)
