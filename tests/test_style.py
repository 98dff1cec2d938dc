"""The look's keys: every colour drawn is a style key, presets (dark, light), the light
preset's contrast (WCAG 2.x), the cards' scale, the scale bar, the legend, text the font
cannot draw."""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

from robotsim import HexWorld, WorldConfig
from robotsim.physics import PhysicsConfig, PhysicsWorld
from robotsim.render import Frame, Robot, frame_of, map_picture, render, title_card
from robotsim.style import COLOUR_KEYS, FOLLOWS, RenderStyle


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
