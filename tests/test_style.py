"""The look's keys: every colour drawn is a style key, presets (dark, light), the light
preset's contrast (WCAG 2.x), the cards' scale, the scale bar, the legend, text the font
cannot draw."""

from __future__ import annotations

import dataclasses
import functools
from pathlib import Path

import numpy as np
import pytest

from robotsim import HexWorld, WorldConfig
from robotsim.physics import PhysicsConfig, PhysicsWorld
from robotsim.render import Frame, Robot, frame_of, map_picture, render, title_card
from robotsim.style import BGR, COLOUR_KEYS, FOLLOWS, PRESETS, RenderStyle, contrast


@functools.lru_cache(maxsize=1)
def _frames() -> tuple[Frame, ...]:
    """Frames that between them draw every element: a hex world's hidden escape (the
    sight line cut, trails, the target, an outcome card) and a physics world's frame
    (wheel arrows, a sensed pose held back by a fault, a positive reward, a status)."""
    hw = HexWorld(WorldConfig(), np.random.default_rng(0))
    hw.reset()
    side = hw.grid.side
    trail = tuple((side * (0.2 + 0.01 * i), side * 0.3) for i in range(30))
    hexf = frame_of(hw, label="hex world", system=0, shares=(0.2, 0.3, 0.5), d_pos=1.0,
                    d_neg=-2.0, target=(side / 2, side / 2), trail_prey=trail,
                    trail_predator=tuple((x, y + 2) for x, y in trail))  # fmt: skip
    hexf = dataclasses.replace(
        hexf, status="escaped_hidden", fear=-3.0, card=("escaped: hidden", "after 9 s"),
        blocked_at=((hexf.prey.x + hexf.predator.x) / 2, (hexf.prey.y + hexf.predator.y) / 2),
    )  # fmt: skip
    pw = PhysicsWorld(WorldConfig(), PhysicsConfig(), np.random.default_rng(0))
    pw.reset()
    physf = frame_of(pw, label="physics world", system=1, shares=(0.2, 0.3, 0.5), d_pos=1.0,
                     d_neg=-2.0)  # fmt: skip
    prey = dataclasses.replace(physf.prey, heading=0.4, wheels=(40.0, 20.0))
    physf = dataclasses.replace(
        physf, prey=prey, predator=dataclasses.replace(physf.predator, heading=2.0, wheels=(25.0, 45.0)),
        ghost=Robot(prey.x + 0.5, prey.y, 0.3, None, prey.radius, 1.0), fear=2.0, status="timeout",
        faults=("wheel authority since 3 s",), clock=4.2,
    )  # fmt: skip
    return hexf, physf


def _pictures(style: RenderStyle) -> list[np.ndarray]:
    hexf, physf = _frames()
    return [render(hexf, style), render(physf, style), title_card(style, "title", ("a line",)),
            map_picture(hexf.grid, 320, style)]  # fmt: skip


def test_every_colour_key_colours_something() -> None:
    # a key set to another colour changes what is drawn: no colour is hard-coded beside
    # the keys (and no key is dead)
    base = RenderStyle(width=800, height=480)  # a side panel: the status shows
    plain = _pictures(base)
    for name in COLOUR_KEYS:
        other = dataclasses.replace(base, **{name: (7, 77, 177)})
        assert any(np.any(a != b) for a, b in zip(plain, _pictures(other), strict=True)), name


def test_unset_colour_keys_follow_another() -> None:
    style = RenderStyle(prey=(1, 2, 3), background=(4, 5, 6), text=(7, 8, 9))
    assert [style.colour(k) for k in FOLLOWS] == [getattr(style, FOLLOWS[k]) for k in FOLLOWS]
    assert RenderStyle(title=(10, 20, 30)).colour("title") == (10, 20, 30)
    hash(RenderStyle(title=(10, 20, 30)))  # an lru_cache key


def _card_blend(style: RenderStyle) -> tuple[BGR, BGR]:
    """The outcome card's box as drawn, over the darkest and the lightest map (black and
    white under it: any map's blend lies between): roi * 0.25 + card_box * 0.75."""
    box = np.array(style.colour("card_box"))
    return tuple(  # type: ignore[return-value]
        tuple(int(v) for v in (np.full(3, under) * 0.25 + box * 0.75).astype(np.uint8))
        for under in (0, 255)
    )


def _hatched(style: RenderStyle, tile: BGR) -> BGR:
    """A tile under a hatch line, as the static layer blends them (60% hatch)."""
    return tuple(round(0.6 * h + 0.4 * t) for h, t in zip(style.hatch, tile, strict=True))  # type: ignore[return-value]


def contrast_pairs(style: RenderStyle) -> list[tuple[str, str, float, float]]:
    """Every text colour against what it is drawn on, and every line and mark against the
    map colours it is drawn over: (what, on what, WCAG 2.x contrast ratio, the ratio
    required: 4.5 for text, 3 for lines and marks, AA)."""
    bg, free, obst = style.background, style.free, style.obstacle
    out: list[tuple[str, str, float, float]] = []

    def pair(what: str, colour: BGR, on: str, under: BGR, need: float) -> None:
        out.append((what, on, contrast(colour, under), need))

    # text (4.5:1): the HUD (and its legend), the title card, the card, the banner, map labels
    for what, colour in (("HUD text", style.text), ("status", style.status),
                         ("Pavlovian (HUD)", style.pavlovian), ("model-free (HUD)", style.model_free),
                         ("model-based (HUD)", style.model_based),
                         ("title", style.colour("title"))):  # fmt: skip
        pair(what, colour, "background", bg, 4.5)
    for under, on in zip(_card_blend(style), ("card over black", "card over white"), strict=True):
        pair("card text", style.colour("card_text"), on, under, 4.5)
    pair("banner text", style.banner_text, "banner box", style.banner_box, 4.5)
    for on, under in (("free tile", free), ("obstacle tile", obst)):
        pair("map label", style.map_label, on, under, 4.5)
    # lines and marks (3:1) over the map
    for on, under in (("free tile", free), ("obstacle tile", obst)):
        pair("sight line", style.sight, on, under, 3.0)
        pair("sight's rest", style.sight_rest, on, under, 3.0)
        pair("cut mark", style.cut_mark, on, under, 3.0)
        pair("obstacle outline", style.outline, on, under, 3.0)
    pair("grid line", style.grid_line, "free tile", free, 3.0)
    pair("target", style.prey, "free tile", free, 3.0)
    pair("predator's area", style.predator, "free tile", free, 3.0)
    # the HUD's bars (3:1) on the background
    for what, colour in (("fear bar", style.fear_bar), ("reward bar", style.reward_bar),
                         ("d_pos bar", style.d_pos_bar), ("d_neg bar", style.d_neg_bar),
                         ("bar outline", style.bar_edge)):  # fmt: skip
        pair(what, colour, "background", bg, 3.0)
    return out


#: Where the default (dark) look falls short, kept as it is: the paper's figures and the
#: committed media use it (the light preset meets them all).
DARK_SHORT = {("Pavlovian (HUD)", "background"), ("map label", "obstacle tile"),
              ("sight's rest", "free tile"), ("sight's rest", "obstacle tile"),
              ("cut mark", "free tile"), ("cut mark", "obstacle tile"),
              ("obstacle outline", "free tile"), ("bar outline", "background")}  # fmt: skip


@pytest.mark.parametrize("name", ["dark", "light"])
def test_text_and_lines_contrast_with_what_they_are_drawn_on(name: str) -> None:
    short = {(w, on) for w, on, ratio, need in contrast_pairs(RenderStyle.preset(name)) if ratio < need}
    assert short == (DARK_SHORT if name == "dark" else set()), short


def test_presets_by_name_file_and_flag(tmp_path: Path) -> None:
    from robotsim.config import ConfigError
    from scenarios.cli import parse
    from scenarios.commands import video_config

    assert RenderStyle.preset("dark") == RenderStyle() == RenderStyle.load("dark")
    light = RenderStyle.preset("light")
    assert light != RenderStyle() and light == RenderStyle.load("light")
    assert light.free == PRESETS["light"]["free"] and light.width == 640
    assert RenderStyle.preset("light", width=1280).width == 1280
    # a style file names a preset and changes some of its keys (a list read as a tuple)
    (tmp_path / "s.toml").write_text('preset = "light"\nwidth = 800\nprey = [0, 200, 255]\n')
    mine = RenderStyle.load(str(tmp_path / "s.toml"))
    assert mine == dataclasses.replace(light, width=800, prey=(0, 200, 255))
    hash(mine)
    # an unknown name is an error naming the presets, in a file or on the command line
    (tmp_path / "t.toml").write_text('preset = "lite"\n')
    with pytest.raises(ConfigError, match=r"t\.toml: preset must be one of 'dark', 'light'; got 'lite'"):
        RenderStyle.load(str(tmp_path / "t.toml"))
    with pytest.raises(ConfigError, match=r"'lite' is neither a preset \(dark, light\) nor a style file"):
        RenderStyle.load("lite")

    def cfg(*argv: str) -> RenderStyle:
        return video_config(parse(["video", *argv, "--out", "x.mp4"])).style

    assert cfg("--style", "light") == light
    assert cfg("--style", "light", "--size", "1280x720") == dataclasses.replace(light, width=1280, height=720)
    assert cfg("--style", "light", "--compare", "mf", "mb").width == 1920  # a grid: 1080p
    with pytest.raises(ConfigError, match="neither a preset"):
        cfg("--style", "lite")


def test_cards_without_a_hud_are_set_as_the_hud_would_be() -> None:
    from robotsim.layout import layout
    from robotsim.render import card_layout, hud_font

    card = ("escaped anyway: out of sight at an obstacle's corner", "after 150.0 s, 100 decisions")
    for size in ((640, 640), (1280, 720), (1920, 1080)):
        for font in (0.5, 2.0):
            style = RenderStyle(width=size[0], height=size[1], font_scale=font)
            bare = dataclasses.replace(style, hud=False)
            assert hud_font(layout(bare), bare) == layout(style).font
            lay = layout(bare)
            c = card_layout(lay, card, bare)
            assert (c.x1 - c.x0) * (c.y1 - c.y0) <= 0.45 * lay.map_size**2, (size, font)


def test_a_scale_bar_of_round_metres_at_the_maps_bottom_left() -> None:
    from robotsim.layout import layout
    from robotsim.render import scale_bar_label, scale_bar_length

    assert [scale_bar_length(s) for s in (10.0, 7.0, 22.0, 3.7, 1.0)] == [2.0, 1.0, 3.0, 0.5, 0.2]
    assert [scale_bar_label(m) for m in (2.0, 0.5, 0.2, 20.0)] == ["2 m", "50 cm", "20 cm", "20 m"]
    hexf, physf = _frames()
    assert hexf.grid.side == physf.grid.side == 10.0  # the hex world's videos: the same metres
    for size in ((640, 640), (1920, 1080)):
        style = RenderStyle(width=size[0], height=size[1])
        for f in (hexf, physf):
            lay = layout(style, f.label, False, f.prey.wheels is not None)  # (wheels: one more legend entry)
            img = render(f, style)
            bare = render(f, dataclasses.replace(style, scale_bar=False))
            ys, xs = np.nonzero(np.any(img != bare, axis=2))
            assert xs.size and xs.max() < lay.map_x + 0.35 * lay.map_size, size
            assert ys.min() > lay.map_y + 0.85 * lay.map_size, size
            # the bar: the longest run of the text colour in a row, 20% of the map (2 m of
            # 10), and the end ticks' width (up to 4 px at 1080p)
            ink = np.all(img == np.array(style.text, np.uint8), axis=2)
            runs = [max((len(r) for r in "".join("x" if v else " " for v in row).split()), default=0)
                    for row in ink[ys.min() : ys.max() + 1]]  # fmt: skip
            assert -1 <= max(runs) - 0.2 * lay.map_size <= 6, (size, max(runs), lay.map_size)


def _near(img: np.ndarray, colour: BGR, tol: int = 40) -> np.ndarray:
    return np.abs(img.astype(int) - np.array(colour)).sum(axis=-1) < tol


@pytest.mark.parametrize("name", ["dark", "light"])
def test_the_legend_names_the_areas_the_cut_sight_and_the_wheels(name: str) -> None:
    from robotsim.layout import layout

    hexf, physf = _frames()
    style = RenderStyle.preset(name, width=1280, height=720)
    for f, wheels in ((hexf, False), (physf, True)):
        img = render(f, style)
        lay = layout(style, f.label, False, wheels)
        assert (lay.box("legend_wheels") is not None) == wheels
        # (the hatch is laid on at 60%, as on the map)
        for key, colour in (("hatch", _hatched(style, style.free)), ("grid", style.grid_line),
                            ("cut", style.cut_mark), ("wheels", style.wheel)):  # fmt: skip
            b = lay.box(f"legend_{key}")
            if b is None:
                continue
            ink = _near(img[b.y : b.y + b.h, b.x : b.x + b.w], colour)
            assert ink.sum() >= 0.05 * b.w * b.h, (key, ink.sum(), b)
    off = layout(dataclasses.replace(style, show_areas=False, show_target=False), "", False, True)
    assert {b.name for b in off.boxes if b.name.startswith("legend_") and "_text" not in b.name} == {
        "legend_prey", "legend_predator", "legend_size", "legend_cut", "legend_wheels"}  # fmt: skip


def test_wheel_arrows_are_legible_at_1080p() -> None:
    from robotsim.layout import layout
    from robotsim.render import _wheel_thickness, robot_radius

    _, physf = _frames()
    style = RenderStyle(width=1920, height=1080, show_areas=False, show_target=False, trail=0)
    lay = layout(style, physf.label, False, True)
    still = dataclasses.replace(physf, prey=dataclasses.replace(physf.prey, wheels=None),
                                predator=dataclasses.replace(physf.predator, wheels=None))  # fmt: skip
    m = lay.map_box
    arrows = render(physf, style)[m.y : m.y + m.h, m.x : m.x + m.w]
    none = render(still, style)[m.y : m.y + m.h, m.x : m.x + m.w]
    drawn = np.any(arrows != none, axis=2) & _near(arrows, style.wheel)
    rad = robot_radius(lay, physf.grid, physf.prey, style)
    assert _wheel_thickness(rad) >= 3  # 1 px before
    # four arrows, each at least 1.6 radii x the wheel's share of its top speed long
    # (0.4 .. 0.9 here) and 3 px wide
    assert drawn.sum() >= 4 * 0.4 * 1.6 * rad * 3 * 0.6, (drawn.sum(), rad)


def test_text_the_font_cannot_draw_is_warned_of_once() -> None:
    import warnings

    from robotsim.layout import UndrawableTextWarning, undrawable
    from scenarios.video.config import VideoConfig

    # OpenCV's Hershey font draws ASCII (OpenCV 5 some accented letters too) and a '?'
    # for the rest: CJK, emoji; a newline draws nothing (it breaks no line)
    assert undrawable("Escape! (ASCII 32..126) ~") == ""
    assert undrawable("東京 escape 東") == "東京" and undrawable("a 🙂") == "🙂"
    assert undrawable("two\nlines") == "\n"
    with pytest.warns(UndrawableTextWarning, match=r"--title.*'逃走'.*Hershey.*ASCII.*transliteration"):
        VideoConfig(title="逃走 (a test title)")
    with warnings.catch_warnings():  # once per text: recording the video warns no more
        warnings.simplefilter("error")
        title_card(RenderStyle(), "逃走 (a test title)")
        VideoConfig(title="Escape")
    hexf, _ = _frames()
    with pytest.warns(UndrawableTextWarning, match="HUD's label"):
        render(dataclasses.replace(hexf, label="地図 (a test label)"), RenderStyle())
    with pytest.warns(UndrawableTextWarning, match="outcome card"):
        render(dataclasses.replace(hexf, card=("逃げた (a test card)",)), RenderStyle())
    with pytest.warns(UndrawableTextWarning, match="title card's line"):
        title_card(RenderStyle(), "title", ("脳 (a test line)",))
