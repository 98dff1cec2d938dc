"""The HUD's layout: computed from the frame size and font scale, nothing overlaps or
leaves the frame; robots legible, told apart by shape; legend; hatched obstacle areas."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from robotsim import HexWorld, WorldConfig
from robotsim.layout import layout
from robotsim.physics import PhysicsConfig, PhysicsWorld
from robotsim.render import (
    Frame,
    Robot,
    card_layout,
    frame_of,
    hud_font,
    render,
    robot_radius,
    static_layer,
)
from robotsim.style import HUD_PRESETS, RenderStyle

SIZES = [(640, 360), (640, 480), (640, 640), (800, 600), (960, 540), (960, 1080), (1024, 768),
         (1280, 720), (1920, 1080), (2560, 1440), (3840, 2160),
         (360, 640), (720, 1280), (1080, 1920)]  # portrait  # fmt: skip
FONTS = [0.5, 0.75, 1.0, 1.5, 2.0]
LABELS = ["", "physics world, map paper", "hex world, map /a/very/long/path/to/some/map_file.toml"]
LEGEND = ["legend_prey", "legend_predator", "legend_size", "legend_target", "legend_area", "legend_hatch",
          "legend_grid", "legend_cut"]  # fmt: skip
#: The outcome cards' widest lines (a reversal's corner hide is the longest first line).
CARDS = [("escaped anyway: out of sight at an obstacle's corner", "after 150.0 s, 100 decisions"),
         ("time-out: still within reach", "after 15.0 s, 30 decisions"),
         ("caught: a predator reached it", "after 3 decisions")]  # fmt: skip


@pytest.mark.parametrize(("size", "font"), list(itertools.product(SIZES, FONTS)))
def test_no_two_hud_elements_overlap_and_none_leaves_the_frame(
    size: tuple[int, int], font: float
) -> None:
    for label, reliability, wheels, preset in itertools.product(LABELS, (False, True), (False, True),
                                                               HUD_PRESETS):  # fmt: skip
        style = RenderStyle(width=size[0], height=size[1], font_scale=font, hud_preset=preset)
        lay = layout(style, label, reliability, wheels)
        boxes = [*lay.boxes, lay.map_box]
        names = {b.name for b in lay.boxes}
        assert {"system", "fear", "fear_bar", "timeline", *LEGEND} <= names, names
        assert ("clock" in names) if preset == "simple" else {"episode"} <= names, names
        assert ("legend_wheels" in names) == wheels  # the physics world's wheel arrows
        if preset == "full":
            assert ("P_MB" in names or "signals" in names) if reliability else "P_MB" not in names
        for b in boxes:
            assert b.w > 0 and b.h > 0, b
            assert b.inside(*size), (b, size)
        for a, b in itertools.combinations(boxes, 2):
            assert not a.overlaps(b), (a, b, size, font)
        assert lay.font > 0.2 and lay.map_size >= 0.6 * min(size)  # still legible, map first
        # the outcome cards are set at the HUD's scale (fitted with it), inside the map, and
        # cover under 45% of it and under half its height: more than half the map (the
        # chase, the hiding place) stays in view, and the card's place above or below the
        # centre leaves half the map's height clear for the robots (at font_scale 2, the
        # cards at text_scale covered up to 48% of the map and 48% of its height)
        assert hud_font(lay, style) == lay.font
        for card in CARDS:
            c = card_layout(lay, card, style)
            assert lay.map_x <= c.x0 < c.x1 <= lay.map_x + lay.map_size, (c, size, font)
            assert lay.map_y <= c.y0 < c.y1 <= lay.map_y + lay.map_size, (c, size, font)
            assert (c.x1 - c.x0) * (c.y1 - c.y0) <= 0.45 * lay.map_size**2, (c, size, font)
            assert c.y1 - c.y0 <= 0.5 * lay.map_size, (c, size, font)


@pytest.mark.parametrize(("size", "font"), [((640, 360), 2.0), ((640, 640), 0.9), ((1280, 720), 0.9),
                                            ((960, 1080), 2.0), ((3840, 2160), 2.0),
                                            ((720, 1280), 0.5), ((360, 640), 2.0)])  # fmt: skip
def test_nothing_is_drawn_outside_the_boxes_the_layout_returns(
    size: tuple[int, int], font: float
) -> None:
    world = HexWorld(WorldConfig(), np.random.default_rng(0))
    world.reset()
    for rel, preset in itertools.product((None, (0.999, 0.999, 0.999)), HUD_PRESETS):
        style = RenderStyle(width=size[0], height=size[1], font_scale=font, hud_preset=preset)
        # the widest values the HUD shows, a timeline full of switches
        history = tuple((k % 3, -5.0 + k % 6) for k in range(60))
        f = frame_of(world, label="physics world, map paper", episode=99999, system=2,
                     shares=(1.0, 1.0, 1.0), d_pos=-999.99, d_neg=-999.99, reliability=rel,
                     clock=9999.9, history=history, horizon=60)  # fmt: skip
        f = Frame(**{**f.__dict__, "step": 99999, "fear": -99.0, "status": "escaped_distance"})
        img = render(f, style)
        lay = layout(style, f.label, rel is not None)
        inside = np.zeros(img.shape[:2], bool)
        for b in (*lay.boxes, lay.map_box):
            inside[b.y : b.y + b.h, b.x : b.x + b.w] = True
        stray = np.any(img != np.array(style.background, np.uint8), axis=2) & ~inside
        assert not stray.any(), (size, font, np.argwhere(stray)[:5])
        # and every text box holds ink (nothing was laid out and left blank)
        for b in lay.boxes:
            roi = img[b.y : b.y + b.h, b.x : b.x + b.w]
            assert np.any(roi != np.array(style.background, np.uint8)), b


def _physics_frame(style: RenderStyle) -> tuple[Frame, np.ndarray]:
    world = PhysicsWorld(WorldConfig(), PhysicsConfig(), np.random.default_rng(0))
    world.reset()
    f = frame_of(world)
    return f, render(f, style)


def _roundness(img: np.ndarray, colour: tuple[int, int, int], box: object) -> float:
    """Area of the pixels of ``colour`` in ``box`` over that of their smallest enclosing
    circle: ~1 for a disc, ~0.41 for an equilateral triangle."""
    import cv2

    b = box
    roi = img[b.y : b.y + b.h, b.x : b.x + b.w]  # type: ignore[attr-defined]
    ys, xs = np.nonzero(np.abs(roi.astype(int) - np.array(colour)).sum(axis=2) < 30)
    _, r = cv2.minEnclosingCircle(np.stack([xs, ys], axis=1).astype(np.float32))
    return len(xs) / (np.pi * max(r, 0.5) ** 2)


@pytest.mark.parametrize("size", [(640, 640), (1280, 720), (1920, 1080)])
def test_robots_are_at_least_3_percent_of_the_arena_and_differ_in_shape(
    size: tuple[int, int],
) -> None:
    style = RenderStyle(width=size[0], height=size[1], trail=0, show_target=False,
                        show_areas=False)  # fmt: skip
    f, _ = _physics_frame(style)
    lay = layout(style, f.label, False)
    away = Robot(-50.0, -50.0)  # off the map: not drawn
    none = render(Frame(**{**f.__dict__, "prey": away, "predator": away}), style)
    for who, other in (("prey", "predator"), ("predator", "prey")):
        alone = render(Frame(**{**f.__dict__, other: away}), style)
        ys, xs = np.nonzero(np.any(alone != none, axis=2))
        # the robot as drawn (outline and heading line included) is 3% of the arena across
        assert xs.size, who
        w, h = xs.max() - xs.min() + 1, ys.max() - ys.min() + 1
        assert min(w, h) >= 0.03 * lay.map_size, (who, w, h, lay.map_size)
    # the prey is a disc (less its heading line), the predator a triangle
    disc = _roundness(render(Frame(**{**f.__dict__, "predator": away}), style), style.prey,
                      lay.map_box)  # fmt: skip
    tri = _roundness(render(Frame(**{**f.__dict__, "prey": away}), style), style.predator,
                     lay.map_box)  # fmt: skip
    assert disc > 0.65 and tri < 0.6, (disc, tri)  # (a 7 px disc less its heading line: 0.70)
    # robot_scale changes the drawn size
    big = RenderStyle(**{**style.__dict__, "robot_scale": 2.0})
    assert robot_radius(lay, f.grid, f.prey, big) == pytest.approx(
        2 * robot_radius(lay, f.grid, f.prey, style), abs=1
    )


def test_the_legend_is_drawn_and_can_be_turned_off() -> None:
    style = RenderStyle(width=1280, height=720)
    f, img = _physics_frame(style)
    lay = layout(style, f.label, False)
    off = RenderStyle(width=1280, height=720, legend=False)
    assert all(layout(off, f.label, False).box(n) is None for n in LEGEND)
    for name in LEGEND:
        b = lay.box(name)
        assert b is not None
        roi = img[b.y : b.y + b.h, b.x : b.x + b.w].reshape(-1, 3)
        # each symbol sits on a free tile's colour; the prey's symbol shows the prey's colour
        assert (np.abs(roi.astype(int) - np.array(style.free)).sum(axis=1) < 30).mean() > 0.2
    b = lay.box("legend_prey")
    roi = img[b.y : b.y + b.h, b.x : b.x + b.w].reshape(-1, 3)  # type: ignore[union-attr]
    assert (np.abs(roi.astype(int) - np.array(style.prey)).sum(axis=1) < 30).sum() > 10


def test_obstacle_areas_are_hatched() -> None:
    from robotsim import areas as A
    from robotsim.hexworld import world_tables

    world = HexWorld(WorldConfig(), np.random.default_rng(0))
    grid = world.grid
    size = 700
    img = static_layer(grid, size, RenderStyle()).astype(int)
    blocked = world_tables(grid, 0.5, False).area_is_obstacle
    cell = size // A.AREAS_PER_SIDE
    dark = img.sum(axis=2) < 250  # hatch lines are dark; tiles and their outlines are not

    def share(a: int) -> float:
        x0, y0 = (a % 7) * cell, size - (a // 7 + 1) * cell
        return float(dark[y0 + 3 : y0 + cell - 3, x0 + 3 : x0 + cell - 3].mean())

    hatched = [share(a) for a in np.flatnonzero(blocked)]
    plain = [share(a) for a in np.flatnonzero(~blocked)]
    # (the obstacle polygons' dark outlines cross some plain areas too)
    assert hatched and min(hatched) > 0.2 and max(plain) < 0.05, (min(hatched), max(plain))


def test_style_keys_out_of_range_are_named() -> None:
    from robotsim.config import ConfigError

    with pytest.raises(ConfigError, match="robot_scale"):
        RenderStyle.load({"robot_scale": 9.0})
    with pytest.raises(ConfigError, match="font_scale"):
        RenderStyle.load({"font_scale": float("nan")})


def test_the_outcome_card_leaves_the_robots_visible() -> None:
    from robotsim.render import _px

    world = HexWorld(WorldConfig(), np.random.default_rng(0))
    world.reset()
    style = RenderStyle(width=640, height=640)
    side = world.grid.side
    card = ("time-out: still within reach", "after 15.0 s, 30 decisions")
    for y in (0.5, 0.3, 0.7):  # robots at the map's centre, above it, below it
        f = frame_of(world, label="x")
        f = Frame(**{**f.__dict__, "prey": Robot(side * 0.45, side * y),
                     "predator": Robot(side * 0.55, side * y)})  # fmt: skip
        plain = render(f, style)
        shown = render(Frame(**{**f.__dict__, "card": card}), style)
        lay = layout(style, "x", False)
        assert np.any(plain != shown)  # the card is drawn
        for r in (f.prey, f.predator):
            x, yy = _px(lay, f.grid, r.x, r.y)
            assert np.array_equal(plain[yy, x], shown[yy, x]), (y, r)  # not under the card


@pytest.mark.parametrize("size", [(1280, 720), (640, 640), (640, 360)])
def test_robots_at_the_rim_stay_in_the_map_margin(size: tuple[int, int]) -> None:
    world = HexWorld(WorldConfig(), np.random.default_rng(0))
    world.reset()
    side = world.grid.side
    for scale in (1.0, 2.0):
        style = RenderStyle(width=size[0], height=size[1], robot_scale=scale)
        f = frame_of(world, label="x")
        for corner in ((0.0, 0.0), (side, side), (side, 0.0)):
            g = Frame(**{**f.__dict__, "prey": Robot(*corner, heading=0.0),
                         "predator": Robot(*corner, heading=0.8)})  # fmt: skip
            img = render(g, style)
            lay = layout(style, "x", False)
            inside = np.zeros(img.shape[:2], bool)
            for b in (*lay.boxes, lay.map_box):
                inside[b.y : b.y + b.h, b.x : b.x + b.w] = True
            stray = np.any(img != np.array(style.background, np.uint8), axis=2) & ~inside
            assert not stray.any(), (size, scale, corner)
            assert lay.margin > 0 and lay.map_box.inside(*size)


def test_a_hidden_escape_shows_where_the_line_of_sight_is_cut() -> None:
    from robotsim.render import _clip

    world = HexWorld(WorldConfig(), np.random.default_rng(0))
    world.reset()
    f = frame_of(world)
    style = RenderStyle(width=640, height=640)
    cut = Frame(**{**f.__dict__, "blocked_at": ((f.prey.x + f.predator.x) / 2,
                                                (f.prey.y + f.predator.y) / 2)})  # fmt: skip
    a, b = render(f, style), render(cut, style)
    changed = np.any(a != b, axis=2)
    assert changed.sum() > 50
    red = np.abs(b.astype(int) - np.array((40, 40, 230))).sum(axis=2) < 60
    assert (red & changed).sum() > 5  # the cross where sight is cut
    assert f"{_clip(-0.04, digits=1):+.1f}" == "+0.0" and f"{_clip(-0.004):+.2f}" == "+0.00"


def test_a_larger_font_scale_never_gives_smaller_text() -> None:
    # where the HUD does not fit, its text is set at the largest scale that fits (to 1%):
    # asking for a larger font_scale never ends smaller than asking for a smaller one
    for size, label in itertools.product([*SIZES, (720, 1280), (360, 640)], LABELS):
        fonts = [layout(RenderStyle(width=size[0], height=size[1], font_scale=f), label).font
                 for f in (0.5, 0.75, 0.9, 1.0, 1.5, 2.0, 3.0)]  # fmt: skip
        assert all(b >= 0.99 * a for a, b in itertools.pairwise(fonts)), (size, label, fonts)


def test_lines_keep_their_weight_in_large_frames() -> None:
    # the target's box and cross and the trails: their share of the map's pixels stays
    # about the same from 640x640 to 4K (1-2 px lines would be a third as heavy at 4K)
    world = HexWorld(WorldConfig(), np.random.default_rng(0))
    world.reset()
    side = world.grid.side
    trail = tuple((side * (0.2 + 0.01 * i), side * 0.3) for i in range(30))
    share = []
    for w, h in ((640, 640), (3840, 2160)):
        style = RenderStyle(width=w, height=h, hud=False)
        plain = render(frame_of(world, target=None), style)
        img = render(frame_of(world, target=(side * 0.5, side * 0.5), trail_prey=trail), style)
        changed = (np.abs(img.astype(int) - plain.astype(int)).sum(axis=2) > 0).sum()
        share.append(changed / layout(style).map_size ** 2)
    assert share[1] > 0.6 * share[0], share


def test_a_portrait_frame_puts_the_whole_hud_below_the_map() -> None:
    style = RenderStyle(width=720, height=1280)
    lay = layout(style, "physics world, map paper")
    assert lay.box("share_stack") is None and lay.box("shares_title") is not None  # the panel
    assert lay.label == "physics world, map paper"  # not shortened
    assert lay.map_y + lay.map_size + lay.margin <= min(b.y for b in lay.boxes)  # below the map
    assert lay.map_size >= 0.9 * 720
