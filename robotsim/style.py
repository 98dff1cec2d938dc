"""How frames look: :class:`RenderStyle`, the renderer's one config (size, colours, scales).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from robotsim.config import ConfigError, check_range, from_mapping, load_toml

BGR = tuple[int, int, int]

#: The colour keys that may be left unset, and the key each then follows.
FOLLOWS = {"title": "prey", "card_edge": "prey", "card_box": "background", "card_text": "text"}


@dataclass(frozen=True)
class RenderStyle:
    """Size and look of the frames (BGR colours)."""

    width: int = 640
    """Frame width in pixels."""
    height: int = 640
    """Frame height in pixels. The map is a square of this side (minus the HUD band
    when the frame is not wider than tall)."""
    free: BGR = (200, 120, 40)
    """Colour of free tiles (B, G, R; blue as in the paper's Fig. 2)."""
    obstacle: BGR = (128, 128, 128)
    """Colour of obstacle tiles (grey)."""
    prey: BGR = (0, 220, 255)
    """Colour of the prey (yellow)."""
    predator: BGR = (0, 0, 0)
    """Colour of the predator (black)."""
    tile_edge: BGR = (160, 95, 30)
    """Colour of the tile outlines."""
    background: BGR = (40, 32, 28)
    """Colour behind the map and of the HUD band."""
    text: BGR = (245, 245, 245)
    """Colour of the HUD's text."""
    pavlovian: BGR = (60, 60, 230)
    """Colour of the Pavlovian system in the HUD (red)."""
    model_free: BGR = (80, 190, 60)
    """Colour of the model-free system (green)."""
    model_based: BGR = (230, 150, 40)
    """Colour of the model-based system (blue)."""
    show_areas: bool = True
    """Draw the 7x7 areas: grid lines, obstacle areas hatched, the predator's area framed."""
    show_target: bool = True
    """Frame the area the prey is heading for."""
    trail: int = 40
    """Trail length in frames (0: none)."""
    hud: bool = True
    """Draw the HUD (episode, step, fear, the system in control, the surprise filters)."""
    font_scale: float = 0.5
    """OpenCV font scale of the HUD's text in a frame up to 540 px on its smaller side
    (0.5: about 11 px high; 0.1..10); larger frames scale it with that side. Where the
    HUD would not fit the frame at this scale its text is set smaller, with a note."""
    robot_scale: float = 1.0
    """Drawn size of the robots: 1 draws each at its true size but at least 3% of the
    map's width across (on the paper's 10 m map 1.5 times their 0.2 m bodies; 0.67
    draws them true to size); 2 twice that (0.25..5)."""
    legend: bool = True
    """Draw a legend in the HUD: the prey, the predator, the prey's target, the predator's area."""
    # -- the map's other colours (defaults: the look of the paper's figures) ------------------
    map_paper: BGR = (255, 255, 255)
    """Colour of the map's square behind the tiles (it shows between the half tiles at its rim)."""
    hatch: BGR = (40, 40, 40)
    """Colour of the diagonal lines hatching the obstacle areas (laid on at 60%)."""
    grid_line: BGR = (255, 255, 255)
    """Colour of the lines between the 7x7 areas."""
    outline: BGR = (50, 50, 50)
    """Colour of the outlines of the map's obstacle polygons (the shapes robots collide with)."""
    sight: BGR = (255, 255, 255)
    """Colour of the predator's line of sight up to where an obstacle cuts it (a hidden escape)."""
    sight_rest: BGR = (200, 200, 200)
    """Colour of the dashed rest of the cut line of sight, from the cut to the prey."""
    cut_mark: BGR = (40, 40, 230)
    """Colour of the cross where an obstacle cuts the line of sight (red)."""
    prey_edge: BGR = (0, 0, 0)
    """Colour of the prey's outline and heading line."""
    predator_edge: BGR = (200, 200, 200)
    """Colour of the predator's outline."""
    predator_trail: BGR = (20, 20, 20)
    """Colour of the predator's trail (the prey's is the prey's colour)."""
    trail_fade: BGR = (153, 153, 153)
    """The colour trails fade toward: their oldest segments (a mid grey)."""
    wheel: BGR = (40, 40, 220)
    """Colour of the wheel-speed arrows of the physics world's robots (red)."""
    map_label: BGR = (255, 255, 255)
    """Colour of the labels written on the map's picture (``robotsim map``)."""
    # -- the HUD's and the cards' other colours --------------------------------------------------
    status: BGR = (80, 220, 255)
    """Colour of the HUD's word for an episode's end ("escaped: hidden"; yellow)."""
    bar_edge: BGR = (90, 90, 90)
    """Colour of the HUD bars' outlines."""
    fear_bar: BGR = (40, 40, 230)
    """Colour of the fear bar (red)."""
    reward_bar: BGR = (80, 190, 60)
    """Colour of the fear bar where the reward is positive (the reward reversed; green)."""
    d_pos_bar: BGR = (80, 190, 60)
    """Colour of the positive surprise filter's bar (d_pos; green)."""
    d_neg_bar: BGR = (60, 60, 230)
    """Colour of the negative surprise filter's bar (d_neg; red)."""
    banner_text: BGR = (60, 60, 255)
    """Colour of the fault banner's text (red)."""
    banner_box: BGR = (25, 25, 25)
    """Colour of the fault banner's box."""
    title: BGR | None = None
    """Colour of the title card's title (not set: the prey's colour)."""
    card_edge: BGR | None = None
    """Colour of the outcome card's edge (not set: the prey's colour)."""
    card_box: BGR | None = None
    """Colour of the outcome card's box, laid over the map at 75% (not set: the background)."""
    card_text: BGR | None = None
    """Colour of the outcome card's text (not set: the HUD's text colour)."""

    def __post_init__(self) -> None:
        check_range(self, "width", 64, 8192)
        check_range(self, "height", 64, 8192)
        check_range(self, "trail", 0, 10000)
        check_range(self, "font_scale", 0.1, 10.0)
        check_range(self, "robot_scale", 0.25, 5.0)
        for name in COLOUR_KEYS:
            c = getattr(self, name)
            if c is None and name in FOLLOWS:
                continue
            if (
                not isinstance(c, tuple | list)
                or len(c) != 3
                or not all(isinstance(v, int) and not isinstance(v, bool) and 0 <= v <= 255 for v in c)
            ):
                raise ConfigError(
                    f"RenderStyle.{name} must be three integers 0..255 (B, G, R), got {c}"
                )

    def colour(self, name: str) -> BGR:
        """The colour key ``name``, or the key it follows where it is not set (``title``:
        the prey's colour, ...)."""
        c = getattr(self, name)
        return getattr(self, FOLLOWS[name]) if c is None else c

    @property
    def system_colours(self) -> tuple[BGR, BGR, BGR]:
        """The HUD colours of the Pavlovian, model-free and model-based systems, in order."""
        return (self.pavlovian, self.model_free, self.model_based)

    @classmethod
    def load(cls, source: str | Mapping[str, Any]) -> RenderStyle:
        """A style from a TOML file or a mapping; unknown keys are an error naming them."""
        data = load_toml(source, "style file") if isinstance(source, str) else dict(source)
        return from_mapping(cls, data, where=str(source) if isinstance(source, str) else "style")


#: The names of the colour keys (every ``BGR`` field), in order.
COLOUR_KEYS = tuple(
    f.name for f in dataclasses.fields(RenderStyle) if f.type in ("BGR", "BGR | None")
)
