"""Talk videos, second pass: clear escapes, bodies drawn apart, the clock and speed, slow
motion and freezes, the timeline, and the brain's layers drawn from what it computed."""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import pytest

from controllers.agent import Agent, BrainConfig, agent_rngs
from controllers.planner import NO_STATE, TERMINAL, plan
from robotsim import HexWorld, WorldConfig
from robotsim.layout import layout
from robotsim.percept import Termination
from robotsim.render import Frame, Robot, drawn_radii, render, robot_radius, sight_cut
from robotsim.style import RenderStyle
from scenarios.engines.play import play
from scenarios.video.config import LAYERS, VideoConfig
from scenarios.video.episodes import (
    Recorder,
    episode_frames,
    frames_per_decision,
    is_clear,
    play_candidate,
    playback_speed,
    slowed,
    speed_badge,
    train_brain,
)
from scenarios.video.record import record

SMALL = RenderStyle(width=192, height=160, trail=5)


def _cfg(**kw: object) -> VideoConfig:
    base = {"train_episodes": 200, "max_steps": 10, "style": SMALL, "world": "hex"}
    return VideoConfig(**{**base, **kw})  # type: ignore[arg-type]


def test_the_planner_layer_replays_the_rollouts_the_planner_imagined() -> None:
    """``imagine`` makes the draws of ``plan``: from the same generator state it returns the
    same action and values and leaves the generator where ``plan`` left it; its paths are
    states the memory holds."""
    agent = Agent(BrainConfig(systems=("mf", "mb")), agent_rngs(np.random.SeedSequence(3)))
    play(agent, HexWorld(WorldConfig(), np.random.default_rng(3)), 150)
    p = agent.planner
    assert p is not None
    c = p.config
    visited = np.flatnonzero(p.mem_n.sum(axis=1))
    assert len(visited) > 20
    for s in visited[:60]:
        rs = p.rng_state.copy()
        v1 = np.empty(9)
        a1 = plan(p.mem_next, p.mem_r, p.mem_n, p.greedy, int(s), c.rollouts, c.horizon, c.epsilon_m,
                  c.epsilon_g, c.gamma_m, rs, v1)  # fmt: skip
        a2, paths = p.imagined(int(s), p.rng_state)
        assert a1 == a2
        p.rng_state[:] = rs  # the next state draws on
        assert paths.shape == (9, c.rollouts, c.horizon)
        for a in range(9):
            for k in range(c.rollouts):
                row = paths[a, k]
                if row[0] == NO_STATE:
                    continue
                # each imagined step is an outcome the memory holds for the pair before it
                assert p.mem_n[s, a] > 0 and row[0] in p.mem_next[s, a, : p.mem_n[s, a]]
                ends = np.flatnonzero((row == TERMINAL) | (row == NO_STATE))
                if len(ends):
                    assert (row[ends[0] + 1 :] == NO_STATE).all()


def test_layers_draw_without_changing_a_single_number() -> None:
    """Every layer on: the same episodes, frame for frame the same robots; the layers'
    data are the brain's (the actor's probabilities, the percept, the planner's paths)."""
    plain = _cfg(episodes=2, select="all")
    shown = dataclasses.replace(plain, show=LAYERS)
    agent = train_brain(plain, plain.brains[0].config, progress=False)
    for k in range(2):
        a_out, a_fr = play_candidate(plain, agent, k, Recorder(plain, agent, []), shown=1)
        b_out, b_fr = play_candidate(shown, agent, k, Recorder(shown, agent, []), shown=1)
        assert a_out == b_out and len(a_fr) == len(b_fr)
        assert [(f.prey, f.predator, f.fear, f.system) for f in a_fr] == [
            (f.prey, f.predator, f.fear, f.system) for f in b_fr
        ]
        decided = [f for f in b_fr if f.decision_area >= 0]
        assert decided and all(abs(sum(f.policy) - 1.0) < 1e-9 for f in decided)
        assert all(len(f.percept_cells) == 9 and set(f.percept_cells) <= {0, 1, 2} for f in decided)
        assert all(f.sight for f in b_fr) and not any(f.sight for f in a_fr)
        for f in decided:
            assert (not f.imagined) or f.system == 2  # rollouts only for the planner's decisions
            for chosen, _, pts in f.imagined:
                assert isinstance(chosen, bool) and len(pts) >= 1
        img = render(b_fr[len(b_fr) // 2], SMALL)
        assert img.shape == (160, 192, 3)


def test_the_switch_note_appears_when_control_passes() -> None:
    cfg = _cfg(episodes=3, select="all", show=("switches",), max_steps=30)
    agent = train_brain(cfg, cfg.brains[0].config, progress=False)
    seen = 0
    for k in range(3):
        _, frames = play_candidate(cfg, agent, k, Recorder(cfg, agent, []), shown=1)
        for prev, f in itertools.pairwise(frames):
            if f.switch_label and not prev.switch_label:
                seen += 1
                # said as the new system takes control, in plain words
                assert f.switch_label.endswith("takes over") and f.history[-1:] != ()
    assert seen > 0


def test_robots_that_do_not_touch_are_never_drawn_overlapping() -> None:
    world = HexWorld(WorldConfig(), np.random.default_rng(0))
    grid = world.grid
    style = RenderStyle(width=640, height=640, robot_scale=2.0)
    lay = layout(style)
    s = lay.map_size / grid.side
    for d in (0.25, 0.3, 0.5, 1.0, 3.0):
        prey = Robot(5.0, 5.0, 0.0, None, 0.1)
        pred = Robot(5.0 + d, 5.0, math.pi, None, 0.1)
        f = Frame(grid=grid, prey=prey, predator=pred, prey_tile=0, predator_tile=0)
        r_prey, (r_pred,) = drawn_radii(lay, grid, f, style)
        assert r_prey + 1.7 * r_pred <= d * s  # the prey's disc and the triangle's tip apart
        if d >= 3.0:  # far apart: drawn at their usual size
            assert (r_prey, r_pred) == (robot_radius(lay, grid, prey, style),) * 2
    touching = Frame(grid=grid, prey=Robot(5.0, 5.0, 0.0, None, 0.1),
                     predator=Robot(5.19, 5.0, 0.0, None, 0.1), prey_tile=0, predator_tile=0)  # fmt: skip
    big = robot_radius(lay, grid, touching.prey, style)
    assert drawn_radii(lay, grid, touching, style) == (big, [big])  # a contact is drawn as it is


def test_the_sight_layer_cuts_where_the_polygons_begin() -> None:
    grid = HexWorld(WorldConfig(), np.random.default_rng(0)).grid
    rng = np.random.default_rng(1)
    free = grid.centres[grid.free_tiles]
    grazes = 0
    for _ in range(200):
        a, b = free[rng.integers(len(free), size=2)]
        cut = sight_cut(grid, (a[0], a[1]), (b[0], b[1]))
        t = np.linspace(0.0, 1.0, 2001)[:, None]
        inside = grid.map.contains(a + (b - a) * t)
        if cut is None:
            assert not inside.any()
        elif inside.any():  # the first sample inside an obstacle lies just past the cut
            first = np.argmax(inside)
            assert math.dist(cut, a + (b - a) * t[first]) <= math.dist(a, b) / 1000 + 1e-9
        else:  # a graze of a corner, thinner than the samples' spacing: counts as cut
            grazes += 1
    assert grazes <= 10


def test_the_clock_counts_simulated_seconds_and_the_badge_says_the_speed() -> None:
    phys = _cfg(world="physics", episodes=1, select="all", max_steps=3)
    agent = train_brain(phys, phys.brains[0].config, progress=False)
    out, frames = play_candidate(phys, agent, 0, Recorder(phys, agent, []), shown=1)
    dt = phys.physics.ctrl_dt
    assert [f.clock for f in frames[:-1]] == pytest.approx([i * dt for i in range(len(frames) - 1)])
    assert frames[-1].clock == pytest.approx(out.steps * phys.physics.decision_dt)
    assert playback_speed(phys) == pytest.approx(1.0) and speed_badge(phys) == ""
    assert frames[0].badge == ""
    # half speed: each control period interpolated into two frames, none skipped
    slow = dataclasses.replace(phys, slow_motion=2.0)
    assert playback_speed(slow) == pytest.approx(0.5) and speed_badge(slow) == "0.5x, slow motion"
    out2, frames2 = play_candidate(slow, agent, 0, Recorder(slow, agent, []), shown=1)
    assert out2 == out and len(frames2) == episode_frames(slow, out.steps) == 2 * len(frames) - 1
    # every frame of the real-time video, in order (with the badge)
    assert frames2[::2] == [dataclasses.replace(f, badge="0.5x, slow motion") for f in frames]
    mid = frames2[1]
    assert mid.prey.x == pytest.approx((frames[0].prey.x + frames[1].prey.x) / 2)
    assert mid.clock == pytest.approx(dt / 2)
    # --fps 15 plays half as fast as real time, and says so
    assert speed_badge(dataclasses.replace(phys, fps=15.0)) == "0.5x, slow motion"
    # the hex world's clock counts a decision per decision_dt
    hexc = _cfg(episodes=1, select="all", max_steps=4)
    out, frames = play_candidate(hexc, agent, 0, Recorder(hexc, agent, []), shown=1)
    k = frames_per_decision(hexc)
    assert [f.clock for f in frames[:: k]] == pytest.approx([i * 1.5 for i in range(out.steps + 1)])
    assert speed_badge(hexc) == "hex grid: 1 decision = 1.5 s, real time"


def test_slowed_frames_interpolate_and_keep_every_frame() -> None:
    grid = HexWorld(WorldConfig(), np.random.default_rng(0)).grid
    fr = [Frame(grid=grid, prey=Robot(float(i), 0.0, 3.0 if i == 0 else -3.0), predator=Robot(0.0, float(i)),
                prey_tile=0, predator_tile=0, clock=float(i)) for i in range(4)]  # fmt: skip
    out = slowed(fr, 3.0)
    assert len(out) == 10 and out[::3] == fr
    assert out[1].prey.x == pytest.approx(1 / 3) and out[1].predator.y == pytest.approx(1 / 3)
    # the heading turns the short way, through pi, not through 0
    assert abs(out[1].prey.heading) > 3.0  # type: ignore[arg-type]
    assert slowed(fr, 1.0) is fr


def test_freeze_and_hold_times() -> None:
    cfg = _cfg(select="escapes", episodes=1, pool=20, outcome_seconds=0.5, freeze=1.0)
    agent = train_brain(cfg, cfg.brains[0].config, progress=False)
    images: list[np.ndarray] = []
    res = record(cfg, agent, [images.append], progress=False)
    _, frames = play_candidate(cfg, agent, res["candidates"][0], Recorder(cfg, agent, []), shown=1)
    assert res["frames"] == len(frames) + 30 + 15  # the escape held 1 s, then the card 0.5 s
    n = len(frames)
    assert all(np.array_equal(images[n - 1], images[i]) for i in range(n, n + 30))  # frozen, no card
    assert not np.array_equal(images[n + 29], images[n + 30])  # then the card
    assert res["clear"] == [True]


def test_clear_escapes() -> None:
    assert is_clear(Termination.ESCAPED_DISTANCE, 0.5, 0.0, 0.0, 2.0)  # out of reach: always clear
    assert is_clear(Termination.ESCAPED_HIDDEN, 2.0, 1.0, 1.0, 2.0)
    assert not is_clear(Termination.ESCAPED_HIDDEN, 1.1, 1.0, 1.0, 2.0)  # hidden, but next to it
    assert not is_clear(Termination.ESCAPED_HIDDEN, 3.0, 0.6, 0.6, 2.0)  # at a corner
    assert not is_clear(Termination.ESCAPED_HIDDEN, 3.0, 1.0, 0.8, 2.0)  # seen by part of the predator
    assert not is_clear(Termination.TIMEOUT, 9.0, 0.0, 0.0, 2.0)


def test_the_follow_camera_keeps_the_prey_in_view_and_draws_nothing_beyond_the_map() -> None:
    from robotsim.physics import PhysicsConfig, PhysicsWorld
    from robotsim.render import _base, frame_of, scale_bar_length

    world = PhysicsWorld(WorldConfig(), PhysicsConfig(), np.random.default_rng(0))
    world.reset()
    style = RenderStyle(width=1280, height=720, camera="follow", zoom=2.5)
    lay = layout(style, "x", False, True)
    for x, y in ((5.0, 5.0), (0.4, 9.6), (9.7, 0.3)):  # the centre, and two corners
        f = dataclasses.replace(frame_of(world, label="x"), prey=Robot(x, y, 0.0, (0.0, 0.0), 0.1, 1.0),
                                trail_prey=(), trail_predator=())  # fmt: skip
        img = render(f, style)
        yellow = np.all(np.abs(img.astype(int) - np.array(style.prey)) < 30, axis=2)
        ys, xs = np.nonzero(yellow[lay.map_y : lay.map_y + lay.map_size, lay.map_x : lay.map_x + lay.map_size])
        assert len(xs) > 200  # the prey is in the window, drawn 2.5 times larger
        if (x, y) == (5.0, 5.0):  # at the window's centre
            assert abs(np.median(xs) - lay.map_size / 2) < 3 and abs(np.median(ys) - lay.map_size / 2) < 3
        # beyond the map's square the frame is the static one, then the HUD
        base = _base(f.grid, style, lay)
        outside = np.ones(img.shape[:2], bool)
        outside[lay.map_y : lay.map_y + lay.map_size, lay.map_x : lay.map_x + lay.map_size] = False
        for b in lay.boxes:
            outside[b.y : b.y + b.h, b.x : b.x + b.w] = False
        assert np.array_equal(img[outside], base[outside])
    # the scale bar measures the zoomed map: 4 m across shows, a 50 cm bar
    assert scale_bar_length(10.0 / 2.5) == 0.5


@pytest.mark.parametrize("size", [(640, 640), (1280, 720), (1920, 1080), (720, 1280)])
def test_the_legend_names_the_layers_shown_and_still_fits(size: tuple[int, int]) -> None:
    from robotsim.layout import LAYER_LEGEND

    style = RenderStyle(width=size[0], height=size[1])
    lay = layout(style, "physics world, map paper", False, True, LAYERS)
    names = {b.name for b in lay.boxes}
    assert {f"legend_{k}" for k, _ in LAYER_LEGEND} <= names
    assert not {f"legend_{k}" for k, _ in LAYER_LEGEND} & {b.name for b in layout(style).boxes}
    boxes = [*lay.boxes, lay.map_box]
    for a, b in itertools.combinations(boxes, 2):
        assert not a.overlaps(b), (a, b)
    assert all(b.inside(*size) for b in boxes)
    # drawn: each layer's symbol and name hold ink
    grid = HexWorld(WorldConfig(), np.random.default_rng(0)).grid
    f = Frame(grid=grid, prey=Robot(2.0, 2.0), predator=Robot(8.0, 8.0, None, (0.0, 0.0)), prey_tile=0,
              predator_tile=0, label="physics world, map paper", layers=LAYERS)  # fmt: skip
    img = render(dataclasses.replace(f, prey=Robot(2.0, 2.0, 0.0, (0.0, 0.0), 0.1, 1.0)), style)
    for k, _ in LAYER_LEGEND:
        for name in (f"legend_{k}", f"legend_{k}_text"):
            b = lay.box(name)
            assert b is not None
            roi = img[b.y : b.y + b.h, b.x : b.x + b.w]
            assert np.any(roi != np.array(style.background, np.uint8)), name
