"""Rendering and video: pure frames, trajectories untouched, H.264 that plays in a browser."""

from __future__ import annotations

import dataclasses
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import cv2
import numpy as np
import pytest

from robotsim import HexWorld, Termination, WorldConfig, hex_grid
from robotsim.config import ConfigError
from robotsim.layout import layout
from robotsim.maps import Map
from robotsim.physics import PhysicsConfig, PhysicsWorld
from robotsim.render import Frame, Robot, render
from robotsim.style import RenderStyle
from robotsim.video import VideoWriter, probe
from scenarios.video.config import VideoConfig
from scenarios.video.record import make_video
from tests.browser import console_errors, run_page, video_page

TINY = Map(name="tiny", side=2.0, obstacles=(((0.9, 0.9), (1.3, 0.9), (1.3, 1.3), (0.9, 1.3)),))


def tiny_frame(system: int | None = 1, **kw: object) -> tuple[Frame, RenderStyle]:
    grid = hex_grid(TINY, 14)
    free = grid.free_tiles
    prey, pred = int(free[0]), int(free[-1])
    c = grid.centres
    f = Frame(
        grid=grid, prey=Robot(*c[prey]), predator=Robot(*c[pred]), prey_tile=prey, predator_tile=pred,
        system=system, shares=(0.2, 0.5, 0.3), fear=-4.0, **kw,  # type: ignore[arg-type]
    )  # fmt: skip
    return f, RenderStyle(width=800, height=480, trail=0, show_target=False)


def px_of(style: RenderStyle, grid, x: float, y: float) -> tuple[int, int]:  # type: ignore[no-untyped-def]
    lay = layout(style)
    s = lay.map_size / grid.side
    return round(lay.map_x + x * s), round(lay.map_y + lay.map_size - y * s)


def test_frame_colours_on_tiny_map() -> None:
    f, style = tiny_frame()
    img = render(f, style)
    grid = f.grid
    col, row = px_of(style, grid, f.prey.x, f.prey.y)
    assert tuple(img[row, col]) == style.prey  # yellow prey
    col, row = px_of(style, grid, f.predator.x, f.predator.y)
    assert tuple(img[row, col]) == style.predator  # black predator
    obstacle = int(np.flatnonzero(grid.obstacle)[0])
    col, row = px_of(style, grid, *grid.centres[obstacle])
    patch = img[row - 3 : row + 4, col - 3 : col + 4].reshape(-1, 3).astype(int)
    b, g, r = patch.T  # grey (between the hatch lines and the polygon's outline)
    assert ((abs(b - g) < 12) & (abs(g - r) < 12) & (100 < g) & (g < 160)).any()
    free = int(grid.free_tiles[len(grid.free_tiles) // 2])
    col, row = px_of(style, grid, *grid.centres[free])
    assert img[row, col, 0] > img[row, col, 2] + 60  # blue


SYSTEM_LABELS = {0: "Pavlovian", 1: "model-free", 2: "model-based"}


@pytest.mark.parametrize("system", [0, 1, 2])
def test_hud_names_the_system_that_acted(system: int) -> None:
    f, style = tiny_frame(system)
    img = render(f, style)
    blank = render(tiny_frame(None)[0], style)
    label = np.any(img != blank, axis=2)  # what the "in control" line adds
    assert label.sum() > 100
    # it is the name of that system, written in that system's colour
    cols = style.system_colours
    hits = [
        int((np.abs(img[label].astype(int) - np.array(c)).sum(axis=1) < 40).sum()) for c in cols
    ]
    assert hits[system] > 5 * max(hits[k] for k in range(3) if k != system), hits
    lay = layout(style)
    _, xs = np.nonzero(label)
    assert xs.min() >= lay.hud_x  # in the HUD, not on the map
    # the label's width matches the rendered name of the system
    (w, _), _ = cv2.getTextSize(SYSTEM_LABELS[system], cv2.FONT_HERSHEY_SIMPLEX, lay.font * 1.5, 1)
    assert abs((xs.max() - xs.min() + 1) - w) <= 4
    # and it differs from the same frame with another system in control
    f2, _ = tiny_frame((system + 1) % 3)
    assert not np.array_equal(img, render(f2, style))


def test_render_does_not_modify_inputs_and_is_pure() -> None:
    f, style = tiny_frame()
    a, b = render(f, style), render(f, style)
    assert np.array_equal(a, b)
    a[:] = 0
    assert not np.array_equal(a, render(f, style))


def physics_trajectory(with_render: bool) -> list[tuple[float, ...]]:
    from scenarios.video.episodes import Recorder

    cfg = VideoConfig(train_episodes=0, episodes=1, max_steps=25)
    world = PhysicsWorld(WorldConfig(max_steps=25), PhysicsConfig(), np.random.default_rng(4))
    from controllers.agent import Agent, BrainConfig, PavlovianConfig, agent_rngs
    from controllers.base import Transition

    agent = Agent(
        BrainConfig(pavlovian=PavlovianConfig(weights="random")),
        agent_rngs(np.random.SeedSequence(1)),
    )
    frames: list[np.ndarray] = []
    if with_render:
        rec = Recorder(cfg, agent, [frames.append])
        world.on_tick = rec.emit
    out = []
    p = world.reset()
    while not p.done:
        a = agent.act(p)
        nxt = world.step(a)
        agent.observe(Transition(p, a, nxt))
        prey, pred = world.robot_states()
        out.append((*prey, *pred, nxt.reward, a))
        p = nxt
    assert (len(frames) > 0) == with_render
    return out


def test_rendering_does_not_change_trajectories() -> None:
    assert physics_trajectory(True) == physics_trajectory(False)


def test_hex_rendering_does_not_change_trajectories(tmp_path: Path) -> None:
    cfg = VideoConfig(
        world="hex",
        train_episodes=200,
        episodes=2,
        max_steps=40,
        style=RenderStyle(width=320, height=320),
    )
    a = make_video(cfg, tmp_path / "a.mp4", progress=False)
    b = make_video(
        dataclasses.replace(cfg, style=RenderStyle(width=640, height=360)),
        tmp_path / "b.mp4",
        progress=False,
    )
    assert a["outcomes"] == b["outcomes"] and a["frames"] == b["frames"]


@pytest.fixture(scope="module")
def sample_video(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    folder = tmp_path_factory.mktemp("video")
    cfg = VideoConfig(
        train_episodes=300, episodes=1, max_steps=20, style=RenderStyle(width=640, height=360)
    )
    res = make_video(
        cfg,
        folder / "escape.mp4",
        gif=folder / "escape.gif",
        frames_dir=folder / "frames",
        progress=False,
        still=folder / "still.png",
    )
    return folder / "escape.mp4", res


def test_mp4_decodes_back_as_h264(sample_video: tuple[Path, dict]) -> None:
    path, res = sample_video
    info = probe(path)
    assert info["codec"] == "h264" and info["pix_fmt_yuv420p"] and info["moov_first"]
    assert (info["width"], info["height"]) == (640, 360)
    assert info["frames"] == res["frames"]
    cap = cv2.VideoCapture(str(path))
    n = 0
    while True:
        ok, frame = cap.read()
        if not ok:
            break
        assert frame.shape == (360, 640, 3)
        n += 1
    assert n == res["frames"]
    assert len(list((path.parent / "frames").glob("*.png"))) == res["frames"]
    assert (path.parent / "escape.gif").stat().st_size > 1000


def test_gif_matches_the_mp4_frames(sample_video: tuple[Path, dict]) -> None:
    # Every third frame (10 fps of 30), half size, one palette: each GIF frame is the
    # recorded PNG frame at half size, within a few levels where the palette is exact.
    from PIL import Image, ImageSequence

    path, res = sample_video
    gif = Image.open(path.parent / "escape.gif")
    assert gif.size == (320, 180) and gif.info["loop"] == 0
    frames = []  # Pillow stores a run of identical frames (a held card) once, for longer
    for f in ImageSequence.Iterator(gif):
        assert f.info["duration"] % 100 == 0
        frames += [f.convert("RGB")] * (f.info["duration"] // 100)
    assert len(frames) == -(-res["frames"] // 3)
    for k in (0, len(frames) // 2, len(frames) - 1):
        png = cv2.imread(str(path.parent / "frames" / f"frame_{3 * k:05d}.png"))
        want = cv2.cvtColor(cv2.resize(png, (320, 180), interpolation=cv2.INTER_AREA),
                            cv2.COLOR_BGR2RGB).astype(int)  # fmt: skip
        got = np.asarray(frames[k]).astype(int)
        err = np.abs(got - want).max(axis=2)
        assert np.median(err) <= 4 and np.mean(err > 40) < 0.01


def test_the_still_is_the_last_frame_in_a_small_png(sample_video: tuple[Path, dict]) -> None:
    path, res = sample_video
    last = cv2.imread(str(path.parent / "frames" / f"frame_{res['frames'] - 1:05d}.png"))
    still = cv2.imread(str(path.parent / "still.png"))
    assert res["still"] == str(path.parent / "still.png") and still.shape == last.shape
    err = np.abs(still.astype(int) - last.astype(int)).max(axis=2)
    assert np.median(err) <= 2 and np.mean(err > 40) < 0.01
    full = len(cv2.imencode(".png", last)[1])
    assert (path.parent / "still.png").stat().st_size < 0.6 * full


def test_the_still_and_the_gif_keep_every_flat_colour_exactly(tmp_path: Path) -> None:
    """A median cut merged the small red cross of a hidden escape into its surroundings
    when little else in the frame was red (the reversed reward's green bars, in a
    comparison): every colour the renderer filled with keeps its exact value, in the
    still and in the GIF, however many anti-aliased colours the frame has."""
    from robotsim.video import GifWriter, write_still
    from scenarios.video.record import compose

    f, style = tiny_frame(status="escaped_hidden")
    mid = ((f.prey.x + f.predator.x) / 2, (f.prey.y + f.predator.y) / 2)
    style = dataclasses.replace(style, width=640, height=720)
    panels = [render(dataclasses.replace(f, fear=3.0, blocked_at=mid), style),
              render(dataclasses.replace(f, fear=4.0), style)]  # fmt: skip
    img = compose(panels, 1280, 720, style.background)
    noisy = img.copy()  # many more colours than a palette holds, as at the edges of text
    rng = np.random.default_rng(0)
    noisy[:40] = rng.integers(0, 256, (40, 1280, 3), dtype=np.uint8)
    # ... and 300 edge colours, each on more pixels than the cross but 1 px wide (as the
    # anti-aliased edges of a large frame's many tiles): the most frequent colours are
    # not the drawn ones
    noisy[40:400, 100:400] = rng.integers(0, 256, (1, 300, 3), dtype=np.uint8)
    cross = np.all(noisy == (40, 40, 230), axis=2)  # the red cross where sight is cut (and its legend's)
    assert 20 < cross.sum() < 500

    def flat_pixels(a: np.ndarray) -> np.ndarray:
        """Pixels of a colour that some pixel shares with its four neighbours."""
        p = (a.astype(np.int64) * (1 << 16, 1 << 8, 1)).sum(axis=2)
        c = p[1:-1, 1:-1]
        inner = (c == p[:-2, 1:-1]) & (c == p[2:, 1:-1]) & (c == p[1:-1, :-2]) & (c == p[1:-1, 2:])
        colours, counts = np.unique(c[inner], return_counts=True)
        return np.isin(p, colours[counts >= 20])

    write_still(tmp_path / "s.png", noisy)
    still = cv2.imread(str(tmp_path / "s.png"))
    assert (still[cross] == noisy[cross]).all()
    mask = flat_pixels(noisy)
    assert mask[400:].mean() > 0.75 and (still[mask] == noisy[mask]).all()
    g = GifWriter(tmp_path / "a.gif", 1280, 720, fps=30, every=1)
    g.write(noisy)
    g.close()
    from PIL import Image

    small = cv2.cvtColor(np.asarray(Image.open(tmp_path / "a.gif").convert("RGB")), cv2.COLOR_RGB2BGR)
    ref = cv2.resize(noisy, g.size, interpolation=cv2.INTER_AREA)
    mask = flat_pixels(ref)
    assert mask[200:].mean() > 0.6 and (small[mask] == ref[mask]).all()


def test_gif_is_small_and_atomic(tmp_path: Path) -> None:
    from robotsim.video import GIF_MAX_WIDTH, GifWriter

    f, style = tiny_frame()
    style = dataclasses.replace(style, width=1920, height=1080)
    img = render(f, style)
    g = GifWriter(tmp_path / "a.gif", 1920, 1080, fps=30, every=3)
    assert g.size == (GIF_MAX_WIDTH, 540)
    for _ in range(30):
        g.write(img)
    assert g.frames == 10
    g.close()
    # 10 identical frames: Pillow stores the first and nine tiny unchanged ones
    assert (tmp_path / "a.gif").stat().st_size < 2 * len(cv2.imencode(".png", img)[1])
    assert [p.name for p in tmp_path.iterdir()] == ["a.gif"]
    with pytest.raises(ValueError, match="no frames were written"):
        GifWriter(tmp_path / "b.gif", 64, 64, fps=30, every=3).close()
    assert not (tmp_path / "b.gif").exists()


def test_colours_survive_encoding(tmp_path: Path) -> None:
    # The style's colours, as flat blocks: decoded back (as a browser would, BT.601
    # limited range), each is within a few levels of what was drawn, greys stay grey.
    style = RenderStyle()
    colours = [style.prey, style.predator, style.obstacle, style.free, style.background, style.text]
    frame = np.zeros((64, 32 * len(colours), 3), np.uint8)
    for i, c in enumerate(colours):
        frame[:, 32 * i : 32 * (i + 1)] = c
    with VideoWriter(tmp_path / "c.mp4", frame.shape[1], frame.shape[0], crf=18) as w:
        for _ in range(3):
            w.write(frame)
    ok, back = cv2.VideoCapture(str(tmp_path / "c.mp4")).read()
    assert ok
    for i, c in enumerate(colours):
        got = back[32, 32 * i + 16].astype(int)
        assert np.abs(got - np.array(c)).max() <= 4, (c, got.tolist())


def test_video_plays_in_headless_chromium(sample_video: tuple[Path, dict]) -> None:
    path, _ = sample_video
    report, log = run_page(video_page(path.parent, path.name))
    assert "error" not in report, report
    assert report["duration"] > 0 and report["width"] == 640 and report["height"] == 360
    assert report["ready"] >= 2 and report["brightness"] > 20, report  # a real picture
    assert report["errors"] == [] and console_errors(log) == []


def test_writer_rejects_bad_paths_before_work(tmp_path: Path) -> None:
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        if os.access(ro, os.W_OK):  # root ignores permissions: use a path under a file instead
            target = tmp_path / "file"
            target.write_text("x")
            bad = target / "v.mp4"
        else:
            bad = ro / "v.mp4"
        t0 = time.perf_counter()
        with pytest.raises(OSError, match="cannot"):
            make_video(VideoConfig(train_episodes=100000), bad, progress=False)
        assert time.perf_counter() - t0 < 5  # failed before training
    finally:
        ro.chmod(0o700)
    with pytest.raises(ValueError, match=r"must end in \.mp4"):
        VideoWriter(tmp_path / "v.avi", 64, 64)


def test_unknown_map_and_style_key(tmp_path: Path) -> None:
    from robotsim import MapError

    with pytest.raises(MapError, match="unknown map"):
        make_video(
            VideoConfig(map="atlantis", train_episodes=10**6), tmp_path / "v.mp4", progress=False
        )
    with pytest.raises(ConfigError, match="unknown key 'colour'"):
        RenderStyle.load({"colour": [1, 2, 3]})
    style = tmp_path / "s.toml"
    style.write_text("width = 100\nprey = [0, 300, 0]\n")
    with pytest.raises(ConfigError, match=r"s\.toml: prey must be three integers"):
        RenderStyle.load(str(style))
    assert not (tmp_path / "v.mp4").exists()


def test_interrupted_writer_leaves_no_file(tmp_path: Path) -> None:
    target = tmp_path / "v.mp4"
    with pytest.raises(KeyboardInterrupt), VideoWriter(target, 64, 64) as w:
        for _ in range(5):
            w.write(np.zeros((64, 64, 3), np.uint8))
        raise KeyboardInterrupt
    assert not target.exists() and list(tmp_path.iterdir()) == []


def test_failed_encode_is_an_error_and_leaves_no_file(tmp_path: Path) -> None:
    # ffmpeg dies mid-recording (as on a full disk): the writer says so, nothing is renamed
    target = tmp_path / "v.mp4"
    w = VideoWriter(target, 64, 64)
    w.write(np.zeros((64, 64, 3), np.uint8))
    assert w._proc is not None
    w._proc.kill()
    with pytest.raises(OSError, match=r"v\.mp4.*ffmpeg"):
        for _ in range(200):
            w.write(np.zeros((64, 64, 3), np.uint8))
        w.close()
    assert list(tmp_path.iterdir()) == []


def test_two_writers_on_one_path_do_not_share_a_file(tmp_path: Path) -> None:
    target = tmp_path / "v.mp4"
    a, b = VideoWriter(target, 64, 64), VideoWriter(target, 64, 64)
    assert a.tmp != b.tmp
    for _ in range(10):
        a.write(np.full((64, 64, 3), 10, np.uint8))
        b.write(np.full((64, 64, 3), 200, np.uint8))
    a.close()
    b.close()
    assert probe(target)["frames"] == 10 and [p.name for p in tmp_path.iterdir()] == ["v.mp4"]


def test_damaged_sample_video_is_recorded_again(tmp_path: Path) -> None:
    from robotsim.video import is_valid_video
    from scenarios.paper.reproduce import _sample_video

    (tmp_path / "escape.mp4").write_bytes(b"\x00" * 5000)  # no moov atom: does not decode
    assert not is_valid_video(tmp_path / "escape.mp4")
    _sample_video(tmp_path, quick=True, progress=False)
    assert is_valid_video(tmp_path / "escape.mp4")


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_killed_recording_leaves_no_file(tmp_path: Path, sig: signal.Signals) -> None:
    """Ctrl-C or a scheduler's SIGTERM mid-recording: no video, no frames, no partial files."""
    target = tmp_path / "v.mp4"
    cmd = [sys.executable, "-m", "scenarios.cli", "video", "--train-episodes", "0", "--episodes", "3",
           "--max-steps", "200", "--out", str(target), "--frames", str(tmp_path / "frames")]  # fmt: skip
    # The child's output goes to a file, with faulthandler on: if it ever hangs or crashes
    # after the interrupt, the assertion shows every thread's Python stack.
    log_path = tmp_path / "child.log"
    log = log_path.open("w")

    def default_sigint() -> None:
        # A signal mask and an ignored disposition are inherited across exec: whatever an
        # earlier test left in this pytest process (threads of Ray, say), the child gets
        # Ctrl-C the way a shell's child does.
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT, signal.SIGTERM})
        signal.signal(signal.SIGINT, signal.SIG_DFL)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)

    proc = subprocess.Popen(
        cmd, stdout=log, stderr=log, env={**os.environ, "PYTHONFAULTHANDLER": "1"},
        preexec_fn=default_sigint,
    )  # fmt: skip
    parent_mask = next(
        ln for ln in Path("/proc/self/status").read_text().splitlines() if ln.startswith("SigBlk")
    )

    def partial() -> list[Path]:
        return [p for p in tmp_path.glob(".v.*.partial.mp4") if p.stat().st_size > 2000]

    deadline = time.time() + 180
    # interrupt it while it is encoding (past start-up and compilation)
    while time.time() < deadline and not partial():
        time.sleep(0.2)
    assert partial(), "the recording never started"
    proc.send_signal(sig)
    try:
        rc = proc.wait(timeout=60)
    except subprocess.TimeoutExpired:
        proc.send_signal(signal.SIGABRT)  # faulthandler prints every thread's stack
        rc = proc.wait(timeout=30)
    log.close()
    assert rc == 130, f"pytest's {parent_mask}\n" + log_path.read_text(errors="replace")[-4000:]
    assert not target.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["child.log"]


def test_hex_world_frame_shows_tiles() -> None:
    world = HexWorld(WorldConfig(), np.random.default_rng(0))
    world.reset()
    from robotsim.render import frame_of

    img = render(frame_of(world), RenderStyle(width=1280, height=720))
    assert img.shape == (720, 1280, 3)


@pytest.mark.parametrize("world", ["hex", "physics"])
def test_the_recording_bar_counts_frames(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, world: str
) -> None:
    import scenarios.video.episodes as episodes_module
    import scenarios.video.record as video_module

    bars: list[dict] = []  # type: ignore[type-arg]

    class Bar:
        def __init__(self, total: int = 0, desc: str = "", unit: str = "", **kw: object) -> None:
            self.total, self.desc, self.unit, self.n, self.steps = total, desc, unit, 0, []
            self.first_total = total
            bars.append(self.__dict__)

        def update(self, k: int) -> None:
            assert k >= 0
            self.n += k
            self.steps.append(self.n)

        def set_postfix_str(self, text: str) -> None:
            self.postfix = text

        def refresh(self) -> None:
            pass

        def close(self) -> None:
            pass

    monkeypatch.setattr(video_module, "tqdm", Bar)
    monkeypatch.setattr(episodes_module, "tqdm", Bar)
    cfg = VideoConfig(world=world, train_episodes=50, episodes=2, max_steps=15,  # type: ignore[arg-type]
                      style=RenderStyle(width=160, height=160))  # fmt: skip
    res = make_video(cfg, tmp_path / "v.mp4", progress=False)
    rec = next(b for b in bars if b["desc"] == "record")
    assert rec["unit"] == "frame" and rec["n"] == rec["total"]  # ends at 100%
    assert len(rec["steps"]) > cfg.episodes  # moves within an episode, not once per episode
    # the total is exact once an episode is played (before its frames are drawn), so the
    # bar never jumps ahead: it moves by at most 10 frames at a time
    assert res["frames"] == rec["total"] and "episode 2/2" in rec["postfix"]
    assert max(np.diff([0, *rec["steps"]])) <= 10
    # episodes measured by the dry run of --select count their own frames from the start
    bars.clear()
    cfg = dataclasses.replace(cfg, select="escapes", pool=40)
    res = make_video(cfg, tmp_path / "w.mp4", progress=False)
    rec = next(b for b in bars if b["desc"] == "record")
    assert rec["first_total"] == rec["total"] == rec["n"] == res["frames"]


def test_a_target_beyond_the_rim_is_drawn_inside_the_map() -> None:
    from robotsim import HexWorld, WorldConfig
    from robotsim.layout import layout
    from robotsim.render import frame_of, render

    world = HexWorld(WorldConfig(), np.random.default_rng(0))
    world.reset()
    style = RenderStyle(width=900, height=600)
    lay = layout(style)
    side = world.grid.side
    plain = render(frame_of(world, target=None), style)
    for target in ((-3.0, side / 2), (side + 3.0, side + 3.0), (side / 2, -0.5)):
        img = render(frame_of(world, target=target), style)
        changed = np.abs(img.astype(int) - plain.astype(int)).sum(axis=2) > 0
        ys, xs = np.nonzero(changed)
        assert xs.size, target  # drawn
        assert lay.map_x <= xs.min() and xs.max() < lay.map_x + lay.map_size, target
        assert lay.map_y <= ys.min() and ys.max() < lay.map_y + lay.map_size, target


@pytest.mark.parametrize(("size", "font"), [((640, 360), 0.5), ((1920, 1080), 0.5),
                                            ((640, 640), 2.0), ((3840, 2160), 1.0)])  # fmt: skip
def test_the_outcome_card_stays_inside_the_map(size: tuple[int, int], font: float) -> None:
    from robotsim import HexWorld, WorldConfig
    from robotsim.layout import layout
    from robotsim.render import frame_of, render

    world = HexWorld(WorldConfig(), np.random.default_rng(0))
    world.reset()
    style = RenderStyle(width=size[0], height=size[1], font_scale=font, hud=False)
    lay = layout(style)
    plain = render(frame_of(world), style)
    card = ("escaped: hid behind an obstacle", "after 6.5 s, 13 decisions")
    img = render(frame_of(world, card=card), style)
    ys, xs = np.nonzero(np.abs(img.astype(int) - plain.astype(int)).sum(axis=2) > 0)
    assert xs.size > 100
    assert lay.map_x <= xs.min() and xs.max() < lay.map_x + lay.map_size
    assert lay.map_y <= ys.min() and ys.max() < lay.map_y + lay.map_size


def test_a_larger_font_scale_gives_a_larger_card() -> None:
    """A card as wide as the map breaks its first line after the colon rather than
    shrink it, so a larger ``font_scale`` still gives larger text (the simple HUD's: the
    full HUD has no room for text twice as large at 720p, and the card follows it)."""
    from robotsim import HexWorld, WorldConfig
    from robotsim.render import frame_of, render

    world = HexWorld(WorldConfig(), np.random.default_rng(0))
    world.reset()
    card = ("escaped: hid behind an obstacle", "after 6.5 s, 13 decisions")
    text = []
    for font in (0.5, 1.0):  # the default, and twice it
        style = RenderStyle(width=1280, height=720, font_scale=font, hud=False, hud_preset="simple")
        img = render(frame_of(world, card=card), style)
        text.append(int(np.all(img == style.text, axis=2).sum()))  # the card's lettering
    assert text[1] > 1.5 * text[0], text


def test_each_episode_ends_on_its_outcome_card_for_about_1_5_s(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import scenarios.video.record as video_module
    from scenarios.video.episodes import OUTCOME_TEXT, video_fps

    cards: list[tuple[str, ...]] = []
    draw = video_module.render

    def spy(frame: Frame, style: RenderStyle) -> np.ndarray:
        cards.append(frame.card)
        return draw(frame, style)

    monkeypatch.setattr(video_module, "render", spy)
    cfg = VideoConfig(world="hex", train_episodes=50, episodes=2, max_steps=12,
                      style=RenderStyle(width=160, height=160))  # fmt: skip
    res = make_video(cfg, tmp_path / "v.mp4", progress=False)
    hold = round(1.5 * video_fps(cfg))
    assert len(cards) == res["frames"] and hold == 45
    ends = [i for i in range(len(cards)) if cards[i] and (i + 1 == len(cards) or not cards[i + 1])]
    assert len(ends) == cfg.episodes
    for end, outcome in zip(ends, res["outcomes"], strict=True):
        held = cards[end - hold + 1 : end + 1]
        assert all(c == held[0] for c in held) and not cards[end - hold]  # exactly `hold` frames
        assert held[0][0] in OUTCOME_TEXT.values() and held[0][1].startswith("after ")
        word = held[0][0].split(":")[0].replace("-", "")  # "escaped" / "timeout"
        assert word in outcome.replace("_", "").replace(" ", ""), (held[0], outcome)


def test_the_hud_shares_are_each_episode_s_own() -> None:
    """The HUD's shares of control restart at each recorded episode (they carried the
    previous episode's over), while the video's totals keep every episode."""
    from scenarios.video.episodes import Recorder, play_candidate, train_brain

    cfg = VideoConfig(world="hex", train_episodes=30, episodes=2, max_steps=12)
    agent = train_brain(cfg, cfg.brains[0].config, progress=False)
    rec = Recorder(cfg, agent, [])
    _, first = play_candidate(cfg, agent, 0, rec, shown=1)
    counted = rec.counts.copy()
    _, second = play_candidate(cfg, agent, 1, rec, shown=2)
    assert counted.sum() > 0 and first[-1].shares != (0.0, 0.0, 0.0)
    assert second[0].shares == (0.0, 0.0, 0.0) and second[0].system is None
    assert np.array_equal(rec.video_counts, counted)


@pytest.mark.parametrize("world", ["hex", "physics"])
def test_a_video_among_several_predators_draws_each_of_them(world: str) -> None:
    """``--predator random --predators 3``: every frame of the episode holds the nearest
    predator and the two others (interpolated on the grid, every control period on the
    robots), and the HUD says who the predators are."""
    from scenarios.engines.multi import PredatorConfig
    from scenarios.video.episodes import Recorder, episode_frames, play_candidate, train_brain

    cfg = VideoConfig(world=world, train_episodes=30, episodes=1, max_steps=6,
                      predator=PredatorConfig(policy="random", count=3))  # fmt: skip
    agent = train_brain(cfg, cfg.brains[0].config, progress=False)
    rec = Recorder(cfg, agent, [])
    out, frames = play_candidate(cfg, agent, 0, rec, shown=1)
    assert len(frames) == episode_frames(cfg, out.steps)
    assert all(len(f.others) == 2 for f in frames)
    assert rec.label == f"{'robots' if world == 'physics' else 'hex'}, 3 random predators"
    last = frames[-1]
    xs = {(round(r.x, 6), round(r.y, 6)) for r in (last.predator, *last.others)}
    assert len(xs) >= 2  # distinct robots, not one drawn three times


def test_select_captures_records_a_catch_with_the_captor_drawn_on_the_prey() -> None:
    """``--select captures`` picks an episode a played predator ends by catching the prey;
    its last frames are "caught" and draw the captor over the prey; the paper's chase, which
    never catches, is refused by name."""
    from robotsim.render import render
    from scenarios.engines.multi import PredatorConfig
    from scenarios.video.episodes import Recorder, choose, play_candidate, train_brain

    cfg = VideoConfig(world="hex", train_episodes=100, episodes=1, max_steps=40, select="captures",
                      pool=60, predator=PredatorConfig(policy="random", count=4))  # fmt: skip
    agent = train_brain(cfg, cfg.brains[0].config, progress=False)
    (picked,) = choose(cfg, [agent], progress=False)
    assert picked.reason == Termination.CAPTURED
    out, frames = play_candidate(cfg, agent, picked.candidate, Recorder(cfg, agent, []), shown=1)
    last = frames[-1]
    assert out.reason == Termination.CAPTURED and last.status == "caught"
    captor = min((last.predator, *last.others), key=lambda r: (r.x - last.prey.x) ** 2 + (r.y - last.prey.y) ** 2)
    assert (captor.x, captor.y) == (last.prey.x, last.prey.y)
    on_top = render(last, cfg.style)
    under = render(dataclasses.replace(last, status="running"), cfg.style)
    assert not np.array_equal(on_top, under)  # the drawing order changed where they overlap
    with pytest.raises(ConfigError, match="never catches"):
        VideoConfig(select="captures")
