"""Subtitles (``robotsim video --subtitles``): the events said at their frames, WebVTT and
SRT written and read back, on the MP4's clock, and shown by Chromium on the MP4."""

from __future__ import annotations

import contextlib
import io
import itertools
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from robotsim import hex_grid
from robotsim.maps import Map
from robotsim.render import Frame, Robot
from robotsim.style import RenderStyle
from robotsim.subtitles import CONTROL_TEXT, Cue, Track, parse, read, to_srt, to_vtt, write
from robotsim.video import probe
from scenarios.cli import main
from scenarios.video.config import TITLE_SECONDS, VideoConfig
from scenarios.video.record import make_video
from tests.browser import PROBE, run_page

TINY = Map(name="tiny", side=2.0, obstacles=(((0.9, 0.9), (1.3, 0.9), (1.3, 1.3), (0.9, 1.3)),))
GRID = hex_grid(TINY, 14)
PLANNER, HABITS, REFLEX = CONTROL_TEXT[2], CONTROL_TEXT[1], CONTROL_TEXT[0]


def frame(**kw: Any) -> Frame:
    """A frame of the tiny map with the HUD fields given (episode 1 unless told)."""
    c = GRID.centres
    kw.setdefault("episode", 1)
    return Frame(grid=GRID, prey=Robot(*c[0]), predator=Robot(*c[1]), prey_tile=0, predator_tile=1, **kw)


def feed(track: Track, shown: list[tuple[Frame, ...] | None]) -> list[Cue]:
    for i, panels in enumerate(shown):
        track(i, panels)
    return track.cues()


def appear(cues: list[Cue]) -> list[tuple[float, str]]:
    """When each line comes on screen: (the cue's start, the line) for a line that the cue
    before, ending where it starts, did not show (as often as it did not)."""
    out = []
    for i, c in enumerate(cues):
        before = cues[i - 1].text.split("\n") if i and cues[i - 1].end == c.start else []
        for line in c.text.split("\n"):
            if line in before:
                before.remove(line)
            else:
                out.append((c.start, line))
    return out


def lines_at(cues: list[Cue], t: float) -> list[str]:
    """The lines on screen at ``t`` (s)."""
    return [line for c in cues if c.start <= t < c.end for line in c.text.split("\n")]


# -- the events ---------------------------------------------------------------------------------
def test_each_event_is_said_at_its_frame() -> None:
    """At 10 fps: a title card of 5 frames, then an episode whose first decision the planner
    takes, habits taking over at frame 30, the fear rising from -2 to -4 at frame 12 (held)
    and flickering to -5 for two frames (not said), and the outcome card from frame 60."""
    card = ("escaped: hid behind an obstacle", "after 11 decisions")
    shown: list[tuple[Frame, ...] | None] = [None] * 5
    for k in range(75):
        fear = -2.0 if k < 12 else (-5.0 if 40 <= k < 42 else -4.0)
        system = None if k == 0 else (2 if k < 30 else 1)
        shown.append((frame(system=system, fear=fear, step=k // 3, card=card if k >= 60 else ()),))
    cues = feed(Track(10.0, "Escape  by hiding"), shown)
    assert cues[0] == Cue(0.0, 0.5, "Escape by hiding")  # the whole title card
    said = appear(cues)
    assert (0.5, "episode 1") in said
    assert (0.6, PLANNER) in said  # the first decision's frame (the start has no system)
    assert (1.7, "fear rises: -4") in said
    assert (3.5, HABITS) in said
    assert (6.5, "escaped: hid behind an obstacle, after 11 decisions") in said
    assert not any("-5" in line for _, line in said)  # two frames at -5: not a level that held
    assert cues[-1].end == 8.0  # the last frame's end: 80 frames at 10 fps
    # events within a second are shown together, the older first, never before their frame
    assert lines_at(cues, 0.65) == ["episode 1", PLANNER]
    assert lines_at(cues, 0.55) == ["episode 1"]
    assert lines_at(cues, 1.65) == ["episode 1", PLANNER]  # until the next event, 1 s or more on
    assert lines_at(cues, 1.75) == ["fear rises: -4"]


def test_a_line_stays_one_to_three_seconds() -> None:
    shown: list[tuple[Frame, ...] | None] = []
    systems = [2] * 10 + [1] * 5 + [2] * 100  # habits for half a second, then the planner again
    for s in [None, *systems]:
        shown.append((frame(system=s, fear=-1.0),))
    cues = feed(Track(10.0), shown)
    assert lines_at(cues, 1.05) == ["episode 1", PLANNER]
    assert lines_at(cues, 1.15) == [HABITS]  # the planner's line went with an event 1 s after it
    # habits' line (at 1.1 s) stays though the planner came back at 1.6 s: both, in order
    assert lines_at(cues, 1.65) == [HABITS, PLANNER]
    assert lines_at(cues, 4.05) == [HABITS, PLANNER]  # no event after them: each stays 3 s
    assert lines_at(cues, 4.15) == [PLANNER] and lines_at(cues, 4.65) == []


def test_the_reward_reversed_is_said_as_reward() -> None:
    fears = [0.0] * 5 + [3.0] * 20 + [1.0] * 20
    shown: list[tuple[Frame, ...] | None] = [(frame(system=2, fear=f),) for f in fears]
    said = [line for c in feed(Track(10.0), shown) for line in c.text.split("\n")]
    assert "reward rises: +3" in said and "reward falls: +1" in said
    assert not any(line.startswith("fear") for line in said)


def test_fear_falls_and_each_episode_starts_afresh() -> None:
    card = ("time-out: still within reach", "after 5 decisions")
    shown: list[tuple[Frame, ...] | None] = []
    for ep in (1, 2):
        for k in range(40):
            shown.append((frame(episode=ep, system=None if k == 0 else 0, fear=-5.0 if k < 10 else -3.0,
                                card=card if k >= 25 else ()),))  # fmt: skip
    cues = feed(Track(10.0), shown)
    said = appear(cues)
    starts = {line: [t for t, s in said if s == line] for _, line in said}
    assert starts["episode 1"] == [0.0] and starts["episode 2"] == [4.0]
    assert starts[REFLEX][0] == 0.1 and 4.1 in starts[REFLEX]  # said again in episode 2
    assert 1.0 in starts["fear falls: -3"] and 5.0 in starts["fear falls: -3"]
    assert 2.5 in starts["time-out: still within reach, after 5 decisions"]


def test_a_grid_names_each_panel() -> None:
    """Two panels: what both say at one frame is said once; the rest with the panel's label."""
    a, b = "Pav + MF + MB", "MF"
    card_a, card_b = ("escaped: out of reach", "after 3 decisions"), ("caught: a predator reached it", "after 6 decisions")
    shown: list[tuple[Frame, ...] | None] = []
    for k in range(60):
        shown.append((frame(label=a, system=None if k == 0 else 2, fear=-2.0, card=card_a if k >= 20 else ()),
                      frame(label=b, system=None if k == 0 else (2 if k < 10 else 1), fear=-2.0,
                            card=card_b if k >= 35 else ())))  # fmt: skip
    cues = feed(Track(10.0), shown)
    said = appear(cues)
    assert (0.0, "episode 1") in said and (0.1, f"both: {PLANNER}") in said
    assert (1.0, f"MF: {HABITS}") in said
    assert (2.0, f"{a}: escaped: out of reach, after 3 decisions") in said
    assert (3.5, "MF: caught: a predator reached it, after 6 decisions") in said


# -- the files ------------------------------------------------------------------------------------
CUES = [
    Cue(0.0, 2.5, "Escape & hide <fast>"),
    Cue(2.5, 2.533, "episode 1"),
    Cue(2.533, 4.4, "episode 1\nthe planner takes control"),
    Cue(3725.004, 3727.999, "MF: fear rises: -4\nall: escaped: out of reach, after 3 decisions"),
]


@pytest.mark.parametrize("suffix", [".vtt", ".srt"])
def test_the_files_read_back(tmp_path: Path, suffix: str) -> None:
    path = write(tmp_path / f"a{suffix}", CUES)
    assert read(path) == CUES
    text = path.read_text(encoding="utf-8")
    if suffix == ".vtt":
        assert text.startswith("WEBVTT\n\n00:00:00.000 --> 00:00:02.500\nEscape &amp; hide &lt;fast&gt;\n")
        assert "01:02:05.004 --> 01:02:07.999\n" in text
    else:
        assert text.startswith("1\n00:00:00,000 --> 00:00:02,500\nEscape & hide <fast>\n\n2\n")
        assert "\n4\n01:02:05,004 --> 01:02:07,999\n" in text
    assert not list(tmp_path.glob(".*"))  # no temporary file left


def test_the_parser_takes_what_other_tools_write() -> None:
    vtt = ("\ufeffWEBVTT - made elsewhere\r\nKind: captions\r\n\r\nNOTE a comment\r\nover two lines\r\n\r\n"
           "one\r\n00:01.500 --> 00:02.000 line:90%\r\nhello &amp; bye\r\n\r\n\r\n"
           "01:00:00.000 --> 01:00:01.250\r\nlast\r\n")  # fmt: skip
    assert parse(vtt) == [Cue(1.5, 2.0, "hello & bye"), Cue(3600.0, 3601.25, "last")]
    assert parse(to_srt(CUES)) == CUES and parse(to_vtt(CUES)) == CUES
    with pytest.raises(ValueError, match="line 2: not a cue timing"):
        parse("1\n00:00:01,000 --> soon\nhi\n")


def test_a_bad_subtitles_path_is_an_error_before_any_work(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import scenarios.video.record as video_module

    def no_training(*args: object, **kwargs: object) -> None:
        raise AssertionError("trained before the path was checked")

    monkeypatch.setattr(video_module, "train_brain", no_training)
    cfg = VideoConfig(world="hex", train_episodes=20, episodes=1, max_steps=8)
    with pytest.raises(ValueError, match=r"--subtitles .*events\.txt must end in \.vtt or \.srt"):
        make_video(cfg, tmp_path / "v.mp4", subtitles=tmp_path / "events.txt", progress=False)
    args = ["video", "--world", "hex", "--out", str(tmp_path / "v.mp4")]
    assert main([*args, "--subtitles", str(tmp_path / "events.txt")]) == 2
    assert "--subtitles" in capsys.readouterr().err
    assert main([*args, "--subtitles", str(tmp_path)]) == 2  # a folder
    assert f"--subtitles {tmp_path} is a folder" in capsys.readouterr().err
    assert main([*args, "--subtitles", ""]) == 2
    assert "--subtitles must not be empty" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())
    # the live viewer writes no video to time them to: refused by name, before any work
    assert main(["view", "--subtitles", str(tmp_path / "a.vtt")]) == 2
    assert "--subtitles is robotsim video's" in capsys.readouterr().err


# -- a recorded video ----------------------------------------------------------------------------
@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """``robotsim video --subtitles`` on two short hex episodes with a title, and the frames it
    rendered, in order (a spy on the renderer: the MP4's frames after the title card)."""
    import scenarios.video.record as video_module

    folder = tmp_path_factory.mktemp("subtitles")
    mp4, vtt = folder / "escape.mp4", folder / "escape.vtt"
    drawn: list[Frame] = []
    draw = video_module.render

    def spy(f: Frame, style: RenderStyle) -> np.ndarray:
        drawn.append(f)
        return draw(f, style)

    out = io.StringIO()
    with pytest.MonkeyPatch.context() as mp, contextlib.redirect_stdout(out):
        mp.setattr(video_module, "render", spy)
        code = main(["video", "--world", "hex", "--train-episodes", "20", "--episodes", "2",
                     "--max-steps", "8", "--size", "320x320", "--title", "Escape & hide",
                     "--out", str(mp4), "--subtitles", str(vtt)])  # fmt: skip
    assert code == 0
    return {"mp4": mp4, "vtt": vtt, "out": out.getvalue(), "drawn": drawn, "cues": read(vtt)}


def test_the_command_says_it_wrote_them(recorded: dict[str, Any]) -> None:
    assert f"wrote {recorded['mp4']}, {recorded['vtt']}" in recorded["out"]
    assert recorded["vtt"].read_text(encoding="utf-8").startswith("WEBVTT\n\n00:00:00.000 --> ")


def test_cues_are_on_the_video_s_clock(recorded: dict[str, Any]) -> None:
    cues, info = recorded["cues"], probe(recorded["mp4"])
    fps = 30.0
    title = round(TITLE_SECONDS * fps)
    assert info["frames"] == title + len(recorded["drawn"])  # the title card, then the drawn frames
    assert cues and all(0 <= c.start < c.end for c in cues)
    assert all(a.end <= b.start for a, b in itertools.pairwise(cues))  # monotone, no overlap
    assert cues[-1].end == round(info["frames"] / fps, 3)  # the last frame's end
    assert cues[-1].end <= info["duration"] + 0.005  # (ffmpeg says it to 1/100 s)
    assert cues[0] == Cue(0.0, TITLE_SECONDS, "Escape & hide")
    # every line stays 1 to 3 s (the title: its card), or until the video ends
    for i, c in enumerate(cues):
        for line in c.text.split("\n"):
            if i and line in cues[i - 1].text.split("\n") and cues[i - 1].end == c.start:
                continue  # on screen already
            j = i
            while j + 1 < len(cues) and cues[j + 1].start == cues[j].end and line in cues[j + 1].text.split("\n"):
                j += 1
            shown = cues[j].end - c.start
            assert shown >= min(1.0, cues[-1].end - c.start) - 1e-6, (line, c.start, shown)
            assert shown <= 3.0 + 1e-6 or i == 0, (line, c.start, shown)


def test_cues_say_what_the_frames_show(recorded: dict[str, Any]) -> None:
    """A control switch at the frame where the system in control changes (the first of an
    episode too), the episodes' starts, the outcome at its card's first frame in its words."""
    cues, drawn = recorded["cues"], recorded["drawn"]
    fps, title = 30.0, round(TITLE_SECONDS * 30.0)
    said = appear(cues)
    switches = outcomes = 0
    system: int | None = None
    for k, f in enumerate(drawn):
        t = round((title + k) / fps, 3)
        prev = drawn[k - 1] if k else None
        if prev is None or (prev.card and not f.card):
            assert (t, f"episode {f.episode}") in said
            system = None
        if f.system is not None and f.system != system:
            assert (t, CONTROL_TEXT[f.system]) in said, (k, f.system)
            system, switches = f.system, switches + 1
        if f.card and not (prev is not None and prev.card):
            assert (t, ", ".join(f.card)) in said
            outcomes += 1
    assert switches >= 2 and outcomes == 2  # (the first system of each episode at least)
    for t, line in said:  # a fear line: where the level changed to it, held 1 s (30 frames)
        if line.startswith("fear"):
            k = round(t * fps) - title
            level = round(drawn[k].fear)
            assert line.endswith(f": {level}") and round(drawn[k - 1].fear) != level
            assert all(round(f.fear) == level for f in drawn[k : k + 30])
    # the printed card, less the measures after it in brackets
    cards = [line.split("): ", 1)[1].rsplit(" (", 1)[0] for line in recorded["out"].splitlines()
             if "(candidate" in line]  # fmt: skip
    assert len(cards) == 2 and all(c in [line for _, line in said] for c in cards)  # as printed


def test_chromium_shows_the_track_on_the_mp4(recorded: dict[str, Any]) -> None:
    folder, cues = recorded["mp4"].parent, recorded["cues"]
    page = folder / "subtitles.html"
    page.write_text(_TRACK_PAGE.format(probe=PROBE, mp4=recorded["mp4"].name, vtt=recorded["vtt"].name))
    report, _ = run_page(page)
    assert not report.get("error") and not report.get("stuck"), report
    assert report["errors"] == []
    assert report["ready"] == 2 and report["mode"] == "showing"  # loaded, and shown
    assert [Cue(round(s, 3), round(e, 3), text) for s, e, text in report["cues"]] == cues
    assert report["duration"] >= cues[-1].end - 0.001
    # seeking into each cue makes it the one active cue
    assert len(report["seeks"]) == len(cues)
    for (at, active), c in zip(report["seeks"], cues, strict=True):
        assert c.start <= at < c.end and active == [c.text], (at, active, c)


# The MP4 is played from a Blob: Python's http.server answers no byte ranges, and Chromium
# cannot seek a video served without them (currentTime stays 0).
_TRACK_PAGE = """<!doctype html><html><head><meta charset='utf-8'><title>subtitles</title>{probe}
</head><body>
<video id='v' muted preload='auto'><track id='t' kind='subtitles' src='{vtt}' srclang='en'
 label='events' default></video>
<script>
const v = document.getElementById('v'), el = document.getElementById('t');
const out = {{seeks: []}};
// Headless Chromium runs the page on virtual time (run_page's budget), which leaps over
// any timer while a seek is decoded in real time: the page waits by passing messages
// (no timers: virtual time stands still) until it is done or has waited too long (a
// message takes some 40 us: a million, half a minute; the page needs a few thousand).
let finished = false, spins = 0, started = false;
const ch = new MessageChannel();
function done(o) {{ if (!finished) {{ finished = true; o.spins = spins; __report(o); }} }}
ch.port1.onmessage = () => {{
  if (finished) return;
  if (++spins > 1e6) {{ done(Object.assign(out, {{stuck: true, track: el.readyState, video: v.readyState}})); return; }}
  if (!started && el.readyState === 3) {{ done({{error: 'the track did not load'}}); return; }}
  if (!started && el.readyState === 2 && v.readyState >= 1) {{ started = true; go(); }}
  ch.port2.postMessage(0);
}};
ch.port2.postMessage(0);
fetch('{mp4}').then(r => r.blob()).then(b => {{ v.src = URL.createObjectURL(b); }});
v.addEventListener('error', () => done({{error: 'video ' + (v.error ? v.error.code : -1)}}));
function go() {{
  const cues = Array.from(el.track.cues);
  Object.assign(out, {{ready: el.readyState, mode: el.track.mode, duration: v.duration,
    cues: cues.map(c => [c.startTime, c.endTime, c.getCueAsHTML().textContent])}});
  let i = 0;
  v.addEventListener('seeked', () => {{
    out.seeks.push([v.currentTime, Array.from(el.track.activeCues).map(c => c.getCueAsHTML().textContent)]);
    i++; next();
  }});
  function next() {{ if (i >= cues.length) done(out); else v.currentTime = (cues[i].startTime + cues[i].endTime) / 2; }}
  next();
}}
</script></body></html>"""


def test_a_comparison_grid_names_its_panels_in_an_srt(tmp_path: Path) -> None:
    cfg = VideoConfig(world="hex", train_episodes=20, episodes=1, max_steps=8, compare=("pav,mf,mb", "mf"),
                      style=RenderStyle(width=640, height=320))  # fmt: skip
    res = make_video(cfg, None, subtitles=tmp_path / "grid.srt", progress=False)
    text = (tmp_path / "grid.srt").read_text(encoding="utf-8")
    assert text.startswith("1\n00:00:00,000 --> ")
    cues = read(tmp_path / "grid.srt")
    assert cues[-1].end == round(res["frames"] / res["fps"], 3)
    labels = list(res["panel_cards"])
    lines = {line for c in cues for line in c.text.split("\n")}
    for line in lines:
        assert line == "episode 1" or line.startswith(tuple(f"{w}: " for w in ["both", *labels])), line
    for label, said in res["panel_cards"].items():  # each panel's outcome, in its card's words
        assert f"{label}: {said[0]}" in lines or f"both: {said[0]}" in lines
