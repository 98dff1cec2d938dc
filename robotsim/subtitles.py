"""Subtitles of an escape video: what happens, in words, timed to the frames.

A :class:`Track` watches the frames as a recording emits them (the frame's index in the
video and the panel :class:`~robotsim.render.Frame` s shown, ``None`` for a title-card
frame) and notes the events: the title, each episode's start ("episode 2"), the system
in control when it changes from one decision to the next, the first of an episode too
("the planner takes control"), the fear level when it changes band ("fear rises: -4";
"reward rises: +3" with the reward reversed) and the outcome card's text ("escaped: hid
behind an obstacle, after 7 decisions"). With several panels (a comparison grid) each
panel's events start with its label ("MF: ..."), and an event every panel has at the
same frame is said once ("both: ...", "all: ..."). :meth:`Track.cues` turns the events
into :class:`Cue` s on the video's clock (frame index / fps, the title card included);
:func:`write` writes them as WebVTT (``.vtt``) or SRT (``.srt``), chosen by the suffix,
atomically; :func:`read` parses either back.

Timing. An event's line appears at its frame, never before, and stays on screen at least
:data:`MIN_SECONDS` (1 s, to be read) and at most :data:`MAX_SECONDS` (3 s: the HUD
says what holds now, and a line left longer reads as news when it is not); it goes when
an event comes :data:`MIN_SECONDS` or more after it. Events within a second of each
other are thus shown together, one line each, oldest first (roll-up: a line is added
below, none is replaced before it has been read), in cues that change as lines come and
go. A fear level is said only once it has held for :data:`MIN_SECONDS`, at the frame it
began (in the hex world, 4 decisions a second, the level can flicker between two bands
decision by decision: a line would be outdated before it is read); the control
switches are each said (they are the story). The title stays for the whole title card.
"""
from __future__ import annotations

import html
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from robotsim.files import write_text_atomic
from robotsim.render import Frame
from robotsim.video import check_output_path

#: The least time an event's line stays on screen (s), unless the video ends first.
MIN_SECONDS = 1.0

#: The most time an event's line stays on screen (s).
MAX_SECONDS = 3.0

#: What a control switch says, by system (0 Pavlovian, 1 model-free, 2 model-based).
CONTROL_TEXT = (
    "the Pavlovian reflex takes control",
    "habits (model-free) take control",
    "the planner takes control",
)

#: The subtitle formats, by suffix.
SUFFIXES = (".vtt", ".srt")


@dataclass(frozen=True)
class Cue:
    """One subtitle: shown from ``start`` to ``end`` (s), its ``text`` one or more lines."""

    start: float
    end: float
    text: str


@dataclass(frozen=True)
class _Event:
    frame: int
    text: str
    until: int | None = None
    """The frame it is shown until (the title: the card's end); ``None``: the timing rules."""


class Track:
    """The events of a recording as it is emitted; call it once per emitted frame with the
    frame's index and the panel frames shown (``None``: a title-card frame)."""

    def __init__(self, fps: float, title: str = "") -> None:
        if not (math.isfinite(fps) and fps > 0):
            raise ValueError(f"subtitles need a positive frame rate, got {fps}")
        self.fps = fps
        self.title = " ".join(title.split())
        self.frames = 0
        """Frames seen: the video's length."""
        self._events: list[_Event] = []
        self._title_from: int | None = None
        self._prev: Sequence[Frame] | None = None
        self._hold = math.ceil(MIN_SECONDS * fps - 1e-9)  # frames a fear level holds to be said
        self._system: list[int | None] = []
        self._said: list[int] = []  # the fear level said last (at the start: the start's)
        self._fear: list[tuple[int, int]] = []  # the level shown now, since which frame
        self._ended: list[bool] = []

    def __call__(self, index: int, panels: Sequence[Frame] | None) -> None:
        if index != self.frames:
            raise ValueError(f"subtitles: frame {index} came after {self.frames - 1}")
        self.frames = index + 1
        if panels is None:  # the title card
            if self._title_from is None and self.title:
                self._title_from = index
            self._prev = None
            return
        self._end_title(index)
        prev, self._prev = self._prev, panels
        if (prev is None or len(prev) != len(panels)
                or any(p.episode != f.episode for p, f in zip(prev, panels, strict=True))
                or (any(p.card for p in prev) and not any(f.card for f in panels))):  # fmt: skip
            self._events.append(_Event(index, f"episode {panels[0].episode}"))
            self._system = [None] * len(panels)
            self._said = [_band(f.fear) for f in panels]
            self._fear = [(b, index) for b in self._said]
            self._ended = [False] * len(panels)
        said: list[list[_Event]] = [[] for _ in panels]  # each panel's events of this frame
        for i, f in enumerate(panels):
            if f.system is not None and f.system != self._system[i]:
                self._system[i] = f.system
                said[i].append(_Event(index, CONTROL_TEXT[f.system]))
            band = _band(f.fear)
            if band != self._fear[i][0]:
                self._fear[i] = (band, index)
            level, since = self._fear[i]
            if level != self._said[i] and index + 1 - since >= self._hold:
                said[i].append(_Event(since, _fear_text(self._said[i], level)))
                self._said[i] = level
            if f.card and not self._ended[i]:
                self._ended[i] = True
                said[i].append(_Event(index, ", ".join(f.card)))
        self._note(panels, said)

    def _note(self, panels: Sequence[Frame], said: list[list[_Event]]) -> None:
        """Note each panel's events, prefixed with its label when there are several; one
        that every panel says at once is said once, as ``both: ...`` or ``all: ...``."""
        if len(panels) == 1:
            self._events += said[0]
            return
        common = [e for e in said[0] if all(e in other for other in said[1:])]
        who = "both" if len(panels) == 2 else "all"
        self._events += [_Event(e.frame, f"{who}: {e.text}") for e in common]
        for i, (f, events) in enumerate(zip(panels, said, strict=True)):
            label = f.label or f"panel {i + 1}"
            self._events += [_Event(e.frame, f"{label}: {e.text}") for e in events if e not in common]

    def _end_title(self, index: int) -> None:
        if self._title_from is not None:
            self._events.append(_Event(self._title_from, self.title, until=index))
            self._title_from = None

    def cues(self) -> list[Cue]:
        """The cues of the events seen so far (see the module's timing rules)."""
        events = list(self._events)
        if self._title_from is not None:  # (still on the title card)
            events.append(_Event(self._title_from, self.title, until=self.frames))
        events.sort(key=lambda e: e.frame)  # stable: at one frame, the order noted
        least, most = math.ceil(MIN_SECONDS * self.fps - 1e-9), max(1, round(MAX_SECONDS * self.fps))
        spans = []  # (from, until) frame of each event's line
        for k, e in enumerate(events):
            if e.until is not None:
                until = e.until
            else:
                until = min(e.frame + most, self.frames)
                later = next((o.frame for o in events[k + 1 :] if o.frame >= e.frame + least), None)
                if later is not None:
                    until = min(until, later)
            spans.append((e.frame, until))
        edges = sorted({t for span in spans for t in span})
        cues: list[Cue] = []
        open_from, open_text = 0, ""
        for a in edges:  # the lines on screen from each edge to the next
            text = "\n".join(e.text for e, (s, u) in zip(events, spans, strict=True) if s <= a < u)
            if text != open_text:
                if open_text and self._seconds(a) > self._seconds(open_from):
                    cues.append(Cue(self._seconds(open_from), self._seconds(a), open_text))
                open_from, open_text = a, text
        return cues

    def _seconds(self, frame: int) -> float:
        return round(frame / self.fps, 3)


def _band(fear: float) -> int:
    """The fear level a frame shows (the HUD's rounded reward; 0 for a non-number)."""
    return round(fear) if math.isfinite(fear) else 0


def _level(band: int) -> str:
    return f"+{band}" if band > 0 else str(band)


def _fear_text(old: int, new: int) -> str:
    """``fear rises: -4`` (closer to -5) / ``fear falls: -2``; with the reward reversed
    (a positive reward), ``reward rises: +3`` / ``reward falls: +1``."""
    if max(old, new) > 0:
        return f"reward {'rises' if new > old else 'falls'}: {_level(new)}"
    return f"fear {'rises' if new < old else 'falls'}: {_level(new)}"


# -- files ------------------------------------------------------------------------------------
def check_path(path: str | Path, name: str = "--subtitles") -> Path:
    """``path`` if it ends in .vtt or .srt and can be written, else a ValueError naming
    ``name`` (the flag); nothing is created."""
    return check_output_path(path, SUFFIXES, name)


def _stamp(seconds: float, sep: str) -> str:
    ms = round(seconds * 1000)
    h, ms = divmod(ms, 3_600_000)
    m, ms = divmod(ms, 60_000)
    s, ms = divmod(ms, 1000)
    return f"{h:02d}:{m:02d}:{s:02d}{sep}{ms:03d}"


def _lines(text: str) -> list[str]:
    """A cue's lines, without blank ones (a blank line would end the cue) or ``-->``."""
    return [" ".join(line.replace("-->", "->").split()) for line in text.splitlines() if line.strip()]


def to_vtt(cues: Sequence[Cue]) -> str:
    """The cues as a WebVTT file (``&``, ``<`` and ``>`` escaped)."""
    blocks = ["WEBVTT"]
    for c in cues:
        body = "\n".join(html.escape(line, quote=False) for line in _lines(c.text))
        blocks.append(f"{_stamp(c.start, '.')} --> {_stamp(c.end, '.')}\n{body}")
    return "\n\n".join(blocks) + "\n"


def to_srt(cues: Sequence[Cue]) -> str:
    """The cues as an SRT file (numbered from 1)."""
    blocks = [f"{n}\n{_stamp(c.start, ',')} --> {_stamp(c.end, ',')}\n" + "\n".join(_lines(c.text))
              for n, c in enumerate(cues, 1)]  # fmt: skip
    return "\n\n".join(blocks) + "\n"


def write(path: str | Path, cues: Sequence[Cue]) -> Path:
    """Write ``cues`` to ``path``, WebVTT or SRT by its suffix, atomically; returns the path."""
    p = check_path(path, "subtitles")
    return write_text_atomic(p, to_vtt(cues) if p.suffix.lower() == ".vtt" else to_srt(cues))


_TIME = r"(?:(\d+):)?(\d{1,2}):(\d{2})[.,](\d{3})"
_TIMING = re.compile(rf"^{_TIME}\s+-->\s+{_TIME}(?:\s.*)?$")


def _seconds_of(groups: Sequence[str | None]) -> float:
    h, m, s, ms = groups
    return int(h or 0) * 3600 + int(m or 0) * 60 + int(s or 0) + int(ms or 0) / 1000


def parse(text: str) -> list[Cue]:
    """The cues of a WebVTT (it starts with ``WEBVTT``) or SRT file's text; a block
    without a timing line (the header, a NOTE, STYLE or REGION block) is skipped; a
    malformed timing line is a ValueError naming its line."""
    lines = text.lstrip("\ufeff").replace("\r\n", "\n").replace("\r", "\n").split("\n")
    vtt = lines[0].startswith("WEBVTT")
    cues = []
    i = 0
    while i < len(lines):
        if not lines[i].strip():
            i += 1
            continue
        first = i
        while i < len(lines) and lines[i].strip():
            i += 1
        block = lines[first:i]
        at = next((k for k, line in enumerate(block) if "-->" in line), None)
        if at is None or (vtt and block[0].startswith(("WEBVTT", "NOTE", "STYLE", "REGION"))):
            continue
        m = _TIMING.match(block[at].strip())
        if m is None:
            raise ValueError(f"line {first + at + 1}: not a cue timing: {block[at]!r}")
        body = "\n".join(block[at + 1 :])
        cues.append(Cue(_seconds_of(m.groups()[:4]), _seconds_of(m.groups()[4:]),
                        html.unescape(body) if vtt else body))  # fmt: skip
    return cues


def read(path: str | Path) -> list[Cue]:
    """The cues of a .vtt or .srt file."""
    return parse(Path(path).read_text(encoding="utf-8"))
