"""Escape videos for a talk: episodes chosen from a pool, a title card, smooth hex
motion, comparisons in one synchronised grid, and clear errors before any work."""

from __future__ import annotations

import dataclasses
import itertools
from pathlib import Path

import numpy as np
import pytest

from robotsim.config import ConfigError
from robotsim.style import RenderStyle
from scenarios.video.config import TITLE_SECONDS, VideoConfig
from scenarios.video.episodes import (
    choose,
    frames_per_decision,
    play_candidate,
    playback_speed,
    speed_badge,
    train_brain,
    video_fps,
)
from scenarios.video.record import make_video, record
from tests.browser import console_errors, run_page, video_page

SMALL = RenderStyle(width=192, height=160, trail=5)


def _cfg(**kw: object) -> VideoConfig:
    base = {"train_episodes": 300, "max_steps": 12, "style": SMALL, "world": "hex"}
    return VideoConfig(**{**base, **kw})  # type: ignore[arg-type]


def _frames(cfg: VideoConfig) -> tuple[dict, list[np.ndarray]]:  # type: ignore[type-arg]
    agents = [train_brain(cfg, b.config, progress=False) for b in cfg.brains]
    images: list[np.ndarray] = []
    res = record(cfg, agents, [images.append], progress=False)
    return res, images


@pytest.mark.parametrize("world", ["hex", "physics"])
def test_select_escapes_records_the_first_escapes_of_the_pool_and_replays_them(world: str) -> None:
    cfg = _cfg(world=world, select="escapes", episodes=2, pool=12)
    agent = train_brain(cfg, cfg.brains[0].config, progress=False)
    pool = [play_candidate(cfg, agent, k)[0] for k in range(cfg.pool)]
    escapes = [o.candidate for o in pool if o.clear][:2]  # clear escapes only
    assert escapes, "the test needs a pool with clear escapes"
    for o in pool:  # clear: out of reach, or wholly hidden at least clear_distance away
        assert o.clear == (o.reason.label == "escaped_distance" or (
            o.reason.label == "escaped_hidden" and o.hidden >= 1.0 and o.shadow >= 1.0
            and o.distance >= cfg.clear_distance))
        assert o.near == (o.reason.label == "escaped_hidden" and o.distance < cfg.clear_distance)
    chosen = choose(cfg, [agent], progress=False)
    assert [o.candidate for o in chosen] == escapes
    res = record(cfg, agent, [], progress=False, chosen=chosen)
    # each candidate replays exactly as in the dry run (same brain, same start)
    assert res["outcomes"] == [pool[k].reason.label for k in escapes]
    assert all(o.startswith("escaped") for o in res["outcomes"])
    # and the choice is deterministic for the seed
    assert [o.candidate for o in choose(cfg, [agent], progress=False)] == escapes
    # a hidden escape's last frame marks where an obstacle cuts the predator's sight
    from robotsim.percept import Termination
    from scenarios.video.episodes import Recorder, episode_frames, hud_status, outcome_card

    for n, k in enumerate(escapes):
        out, frames = play_candidate(cfg, agent, k, Recorder(cfg, agent, []), shown=n + 1)
        hidden = out.reason == Termination.ESCAPED_HIDDEN
        assert (frames[-1].blocked_at is not None) == hidden
        assert all(f.blocked_at is None for f in frames[:-1])
        # the HUD numbers the episode by its place in the video and says how it ended
        # in the card's words
        assert {f.episode for f in frames} == {n + 1}
        assert len(frames) == episode_frames(cfg, out.steps)
        assert frames[-1].status == hud_status(out.reason, out.hidden, False, out.shadow)
        card = outcome_card(out.reason, out.steps, cfg, out.hidden, out.shadow)
        assert res["cards"][n] == f"{card[0]}, {card[1]}"
        if (out.hidden < 1.0 or out.shadow < 1.0) and hidden:  # seen past a corner
            assert "corner" in card[0] and frames[-1].status == "escaped: at a corner"
        elif hidden:
            assert card[0] == "escaped: hid behind an obstacle" and frames[-1].status == "escaped: hidden"
    assert hud_status(Termination.ESCAPED_HIDDEN, 1.0, False) == "escaped: hidden"
    assert hud_status(Termination.ESCAPED_DISTANCE, 0.0, True) == "escaped anyway: out of reach"
    assert hud_status(Termination.TIMEOUT, 0.0, False) == "time-out"


def test_best_n_takes_the_best_ranked_and_timeouts_select_timeouts() -> None:
    cfg = _cfg(best=2, pool=15)
    agent = train_brain(cfg, cfg.brains[0].config, progress=False)
    pool = [play_candidate(cfg, agent, k)[0] for k in range(cfg.pool)]
    # --best never records an escape that ends near the predator without hiding wholly
    best = sorted(sorted([o for o in pool if not o.near], key=lambda o: o.rank)[:2],
                  key=lambda o: o.candidate)  # fmt: skip
    assert [o.candidate for o in choose(cfg, [agent], progress=False)] == [o.candidate for o in best]
    # escapes rank first: the prey most hidden at the end first, then the one that began
    # in the most danger
    from typing import Any

    from scenarios.video.episodes import STORY_DECISIONS

    ranked = sorted(pool, key=lambda o: o.rank)
    esc = [o for o in ranked if o.reason.escaped]
    assert ranked[: len(esc)] == esc
    # clear escapes first, then, among each, escapes long enough to show the brain at work
    clear = [o.clear for o in esc]
    assert clear == sorted(clear, reverse=True)
    esc = [o for o in esc if o.clear] or esc
    long = [o.steps >= STORY_DECISIONS for o in esc]
    assert long == sorted(long, reverse=True)
    esc = [o for o in esc if o.steps >= STORY_DECISIONS]
    assert all(a.hidden >= b.hidden for a, b in itertools.pairwise(esc))
    # among whole-body hides, those hidden from the predator's whole body come first
    whole = [o for o in esc if o.hidden == 1.0]
    assert all(a.shadow >= b.shadow for a, b in itertools.pairwise(whole))
    # and of those, the ones with the most obstacle between them (to a tenth)
    plain = [o for o in whole if o.shadow == 1.0]
    assert all(round(a.depth, 1) >= round(b.depth, 1) for a, b in itertools.pairwise(plain))
    assert all(o.depth == 0.0 for o in esc if o.shadow < 1.0)
    def hide(o: Any) -> tuple[float, float, float]:
        return o.hidden, o.shadow, round(o.depth, 1)

    assert all(a.cover >= b.cover for a, b in itertools.pairwise(esc) if hide(a) == hide(b))
    assert all(a.start_fear <= b.start_fear for a, b in itertools.pairwise(esc)
               if (*hide(a), a.cover) == (*hide(b), b.cover))  # fmt: skip
    assert all((o.hidden > 0) == (o.reason.label == "escaped_hidden") for o in pool)
    t = dataclasses.replace(cfg, best=0, select="timeouts", episodes=1)
    chosen = choose(t, [agent], progress=False)
    if any(not o.reason.escaped for o in pool):
        assert not chosen[0].reason.escaped


def test_a_selection_that_finds_nothing_is_an_error_and_writes_no_file(tmp_path: Path) -> None:
    cfg = _cfg(pool=1, episodes=1, select="escapes")
    agent = train_brain(cfg, cfg.brains[0].config, progress=False)
    first = play_candidate(cfg, agent, 0)[0]
    missing = "timeouts" if first.reason.escaped else "escapes"  # the one candidate is not that
    if missing == "timeouts" and not first.clear:
        missing = "escapes"
    bad = dataclasses.replace(cfg, select=missing)
    out = tmp_path / "v.mp4"
    word = "no time-out" if missing == "timeouts" else "no clear escape"
    with pytest.raises(ValueError, match=f"--select {missing}: {word} among the 1 candidate"):
        make_video(bad, out, gif=tmp_path / "v.gif", frames_dir=tmp_path / "frames", progress=False)
    assert sorted(p.name for p in tmp_path.iterdir()) == []  # no partial file or folder


def test_the_title_card_opens_the_video() -> None:
    cfg = _cfg(title="Escape by hiding", episodes=1)
    res, images = _frames(cfg)
    n = round(TITLE_SECONDS * video_fps(cfg))
    assert res["frames"] == len(images) > n
    assert all(np.array_equal(images[0], images[i]) for i in range(n))
    assert not np.array_equal(images[0], images[n])
    prey = np.abs(images[0].astype(int) - np.array(SMALL.prey)).sum(axis=2) < 40
    assert prey.sum() > 30  # the title, in the prey's colour
    no_title, _ = _frames(dataclasses.replace(cfg, title=""))
    assert no_title["frames"] == res["frames"] - n


def test_hex_motion_is_interpolated_between_tiles() -> None:
    from robotsim import HexWorld, WorldConfig

    # by default a hex decision lasts the robots' decision_dt on screen: 1.5 s, 45 frames
    assert frames_per_decision(_cfg()) == 45 and playback_speed(_cfg()) == 1.0
    cfg = _cfg(episodes=1, max_steps=10, select="all", hex_pace=3.75)  # 3.75 a second: 8 frames
    assert video_fps(cfg) == 30 and frames_per_decision(cfg) == 8
    assert playback_speed(cfg) == 5.625 and speed_badge(cfg) == "hex grid: 1 decision = 1.5 s, 5.6x"
    agent = train_brain(cfg, cfg.brains[0].config, progress=False)
    from scenarios.video.episodes import Recorder

    rec = Recorder(cfg, agent, [])
    out, frames = play_candidate(cfg, agent, 0, rec)
    assert len(frames) == 1 + out.steps * 8
    grid = HexWorld(WorldConfig(), np.random.default_rng(0)).grid
    spacing = float(np.sqrt(3.0) * grid.size)  # between neighbouring tile centres
    xy = np.array([(f.prey.x, f.prey.y) for f in frames])
    jumps = np.hypot(*np.diff(xy, axis=0).T)
    assert jumps.max() <= 2 * spacing / 8 * 1.01 + 1e-9  # two tiles a decision, in 8 steps
    off_centre = np.min(np.hypot(*(xy[:, None, :] - grid.centres[None]).transpose(2, 0, 1)), axis=1)
    if out.steps and jumps.max() > 0:
        assert (off_centre > 1e-6).sum() > 0  # frames between tiles
    # the frame after the last decision sits on the tile the world ended on
    assert np.allclose(xy[-1], grid.centres[frames[-1].prey_tile])


def test_compare_is_a_synchronised_grid_from_the_same_starts() -> None:
    style = RenderStyle(width=384, height=160, trail=5)
    # two identical brains: both panels equal in every frame (same starts, same clock)
    same = _cfg(compare=("mf", "mf"), episodes=2, style=style)
    res, images = _frames(same)
    assert images[0].shape == (160, 384, 3)
    assert all(np.array_equal(im[:, :192], im[:, 192:]) for im in images)
    # two different brains: each panel plays what that brain plays alone on those starts
    cmp = _cfg(compare=("mf", "pav,mf,mb"), episodes=2, style=style)
    res, images = _frames(cmp)
    assert list(res["panels"]) == ["MF", "Pav + MF + MB"]
    for name, systems in (("MF", ("mf",)), ("Pav + MF + MB", ("pav", "mf", "mb"))):
        alone, _ = _frames(_cfg(systems=systems, episodes=2))
        assert res["panels"][name] == alone["outcomes"], name
    # four panels: a 2 x 2 grid
    four = _cfg(compare=("mf", "mb", "pav,mf", "healthy"), episodes=1,
                style=RenderStyle(width=384, height=320))  # fmt: skip
    res4, images4 = _frames(four)
    assert images4[0].shape == (320, 384, 3) and len(res4["panels"]) == 4


def test_select_contrast_keeps_the_starts_where_only_the_first_brain_escapes() -> None:
    cfg = _cfg(compare=("pav,mf,mb", "mf"), select="contrast", episodes=2, pool=30,
               train_episodes=150, max_steps=10, style=RenderStyle(width=384, height=160))  # fmt: skip
    agents = [train_brain(cfg, b.config, progress=False) for b in cfg.brains]
    pool = [[play_candidate(cfg, a, k)[0] for a in agents] for k in range(cfg.pool)]
    want = [k for k, (a, b) in enumerate(pool) if a.clear and not b.reason.escaped][:2]
    assert want, "the test needs a pool where the planner escapes and model-free does not"
    chosen = choose(cfg, agents, progress=False)
    assert [o.candidate for o in chosen] == want
    res = record(cfg, agents, [], progress=False, chosen=chosen)
    assert all(o.startswith("escaped") for o in res["panels"]["Pav + MF + MB"])
    assert not any(o.startswith("escaped") for o in res["panels"]["MF"])
    same = dataclasses.replace(cfg, compare=("mf", "mf"), pool=5)  # the same brain twice: never
    with pytest.raises(ValueError, match="no episode where mf escapes clearly and mf do not escape"):
        choose(same, [agents[1], agents[1]], progress=False)


def test_healthy_and_ocd_after_the_reversal() -> None:
    cfg = _cfg(compare=("healthy", "ocd"), reversal=True, reversal_episodes=50, episodes=1,
               style=RenderStyle(width=384, height=160))  # fmt: skip
    assert cfg.world_config().reward == "reversed"
    brains = cfg.brains
    assert [b.config.arbitrator.kappa_modb_pos for b in brains] == [1.0, 10.0]
    res, _ = _frames(cfg)
    assert len(res["panels"]) == 2


@pytest.mark.parametrize(
    ("kw", "message"),
    [
        ({"compare": ("mf", "pav,xx")}, "'pav,xx' is not a brain"),
        ({"compare": ("mf", "happy")}, "'happy' is not a brain"),
        ({"compare": ("mf",)}, "takes 2 to 4 brains, got 1"),
        ({"compare": ("mf", "mb", "pav", "healthy", "ocd")}, "takes 2 to 4 brains, got 5"),
        ({"select": "some"}, "select"),
        ({"pool": 2, "episodes": 3}, "pool"),
        ({"select": "contrast"}, "--select contrast needs --compare"),
    ],
)
def test_bad_video_input_is_an_error_before_any_work(kw: dict, message: str) -> None:  # type: ignore[type-arg]
    with pytest.raises(ConfigError, match=message):
        _cfg(**kw)


def test_cli_errors_name_the_flag_and_write_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from scenarios.cli import main

    out = tmp_path / "v.mp4"
    for argv, message in (
        (["--compare", "mf", "nope"], "'nope' is not a brain"),
        (["--compare", "mf", "mb", "pav", "ocd", "healthy"], "2 to 4 brains, got 5"),
        (["--best", "2", "--episodes", "3"], "not both"),
        (["--style", str(tmp_path / "s.toml")], "robot_scale"),
        (["--tables", str(tmp_path / "none.npz")], "--tables: agent tables file not found"),
        (["--fps", "0.05"], "--fps must be 0 (automatic) or 0.1..240"),
        (["--size", "0x0"], "--size must be 64..8192 pixels each way, got 0x0"),
        (["--select", "contrast"], "--select contrast needs --compare"),
    ):
        (tmp_path / "s.toml").write_text("robot_scale = 40.0\n")
        assert main(["video", *argv, "--out", str(out)]) == 2
        assert message in capsys.readouterr().err
        assert not out.exists()


@pytest.fixture(scope="module")
def comparison_clip(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:  # type: ignore[type-arg]
    folder = tmp_path_factory.mktemp("compare")
    cfg = VideoConfig(compare=("mf", "pav,mf,mb"), train_episodes=300, episodes=1, max_steps=8,
                      title="What the planner adds", style=RenderStyle(width=640, height=360))  # fmt: skip
    return folder / "compare.mp4", make_video(cfg, folder / "compare.mp4", progress=False)


def test_the_comparison_clip_plays_in_headless_chromium(
    comparison_clip: tuple[Path, dict],  # type: ignore[type-arg]
) -> None:
    path, res = comparison_clip
    report, log = run_page(video_page(path.parent, path.name))
    assert "error" not in report, report
    assert report["width"] == 640 and report["height"] == 360
    assert report["duration"] == pytest.approx(res["frames"] / res["fps"], abs=0.1)
    assert report["ready"] >= 2 and report["brightness"] > 20, report
    assert report["errors"] == [] and console_errors(log) == []


def test_a_comparison_is_1920x1080_unless_sized(tmp_path: Path) -> None:
    from scenarios.cli import parse
    from scenarios.commands import video_config

    def cfg(*argv: str) -> VideoConfig:
        return video_config(parse(["video", *argv, "--out", "x.mp4"]))

    assert (
        cfg("--compare", "mf", "mb").style.width,
        cfg("--compare", "mf", "mb").style.height,
    ) == (1920, 1080)
    assert cfg().style.width == 640  # one brain: the style's default
    assert cfg("--compare", "mf", "mb", "--size", "1280x720").style.height == 720
    (tmp_path / "s.toml").write_text("width = 800\nheight = 600\nfont_scale = 0.7\n")
    sized = cfg("--compare", "mf", "mb", "--style", str(tmp_path / "s.toml")).style
    assert (sized.width, sized.height, sized.font_scale) == (800, 600, 0.7)
    (tmp_path / "t.toml").write_text("font_scale = 0.7\n")
    assert cfg("--compare", "mf", "mb", "--style", str(tmp_path / "t.toml")).style.width == 1920


def test_outcome_cards_say_how_and_when() -> None:
    from robotsim.percept import Termination
    from scenarios.video.episodes import outcome_card

    phys, hexw = _cfg(world="physics"), _cfg(world="hex")
    assert outcome_card(Termination.ESCAPED_HIDDEN, 1, phys) == (
        "escaped: hid behind an obstacle", "after 1.5 s, 1 decision")  # fmt: skip
    assert outcome_card(Termination.TIMEOUT, 12, hexw) == (
        "time-out: still within reach", "after 12 decisions")  # fmt: skip
    rev = dataclasses.replace(phys, reversal=True)
    assert outcome_card(Termination.ESCAPED_DISTANCE, 2, rev)[0] == "escaped anyway: went out of reach"
    # only the prey's centre hidden, at a corner: the card says so
    assert outcome_card(Termination.ESCAPED_HIDDEN, 3, phys, hidden=0.6)[0] == (
        "escaped: out of sight at an obstacle's corner")  # fmt: skip


def test_a_long_title_wraps_instead_of_shrinking() -> None:
    from robotsim.render import title_card

    style = RenderStyle(width=640, height=360)
    sub = ("prey brain: Pav + MF + MB", "physics world, map paper, seed 0")

    def bands(img: np.ndarray, colour: tuple[int, int, int]) -> list[int]:
        rows = (np.abs(img.astype(int) - np.array(colour)).sum(axis=2) < 60).any(axis=1)
        edges = np.flatnonzero(np.diff(rows.astype(int)))
        return list(np.diff(edges)[::2])  # the height of each band of text

    long = "What the planner adds when the predator is fast and the arena is crowded"
    title = bands(title_card(style, long, sub), style.prey)
    short = bands(title_card(style, "Escape by hiding", sub), style.prey)
    lines = bands(title_card(style, long, sub), style.text)
    assert len(short) == 1 and len(title) == 3, (short, title)
    # each wrapped line is set at the title's size, larger than the subtitle's lines
    assert max(title) >= 0.9 * short[0] and min(title) > max(lines)


def test_fault_compare_shows_one_brain_with_and_without_its_fault() -> None:
    from robotsim.config import from_mapping
    from robotsim.physics import PhysicsConfig

    style = RenderStyle(width=384, height=160, trail=5)
    fault = {"kind": "wheel_stuck", "hold": "zero", "wheel": "left", "onset": 1.5}
    cfg = _cfg(world="physics", fault_compare=True, episodes=1, max_steps=6, style=style,
               physics=from_mapping(PhysicsConfig, {"faults": [fault]}))  # fmt: skip
    assert [b.name for b in cfg.brains] == ["no fault", "left wheel stuck"]
    agent = train_brain(cfg, cfg.brains[0].config, progress=False)
    trajectory: list = []
    res = record(cfg, [agent, agent], [lambda img: None], progress=False, trajectory=trajectory)
    assert list(res["panels"]) == ["no fault", "left wheel stuck"]
    # the same start in both panels, and the fault's panel says so once it struck
    from scenarios.video.episodes import Recorder, panel_world

    a, b = panel_world(cfg, 0, 0), panel_world(cfg, 0, 1)
    a.reset(), b.reset()
    assert a.robot_states() == b.robot_states() and not a.physics.faults and b.physics.faults
    _, frames = play_candidate(cfg, agent, 0, Recorder(cfg, agent, [], "x"), world=panel_world(cfg, 0, 1))
    banners = [f.faults for f in frames]
    assert banners[0] == () and ("wheel stuck since 1.5 s",) in banners
    with pytest.raises(ConfigError, match="needs a fault"):
        _cfg(world="physics", fault_compare=True)
