"""How frames look: :class:`RenderStyle`, the renderer's one config (size, colours, scales),
its presets (:data:`PRESETS`: ``dark``, the default, and ``light``) and the WCAG 2.x
contrast ratio its colours are checked with (:func:`contrast`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from robotsim.config import ConfigError, check_range, from_mapping, load_toml

BGR = tuple[int, int, int]

#: The colour keys that may be left unset, and the key each then follows.
FOLLOWS = {"title": "prey", "card_edge": "prey", "card_box": "background", "card_text": "text"}


#: The cameras (``RenderStyle.camera``).
CAMERAS = ("map", "follow")


#: The HUD's presets (``RenderStyle.hud_preset``).
HUD_PRESETS = ("full", "simple")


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
    """Draw a legend in the HUD: the prey, the predator, the prey's target, the predator's
    area, an obstacle area, the 7x7 areas' lines, the cut line of sight and (in the
    physics world) the wheel speeds."""
    hud_preset: str = "full"
    """What the HUD shows: ``full`` (the episode, step and clock, fear, the system in
    control with the shares so far, the timeline, the surprise filters) or ``simple``, for
    lay audiences (the clock, who is in control in plain words, fear, the timeline; no
    equations)."""
    camera: str = "map"
    """What the map shows: ``map`` the whole arena, ``follow`` a window ``zoom`` times
    closer that follows the prey (kept within the arena; for single-brain clips)."""
    zoom: float = 2.5
    """How much closer the ``follow`` camera is (1..8: 2.5 shows 4 m of the paper's 10 m map)."""
    scale_bar: bool = True
    """Draw a scale bar at the map's bottom left: a round number of metres (1, 2, 3 or 5
    times a power of ten, 10-20% of the map's width: 2 m on the paper's 10 m map), in
    the HUD's text colour on a box of the background colour."""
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
        check_range(self, "zoom", 1.0, 8.0)
        if self.camera not in CAMERAS:
            raise ConfigError(f"RenderStyle.camera must be one of {', '.join(CAMERAS)}, got {self.camera!r}")
        if self.hud_preset not in HUD_PRESETS:
            raise ConfigError(
                f"RenderStyle.hud_preset must be one of {', '.join(HUD_PRESETS)}, got {self.hud_preset!r}"
            )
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
            if isinstance(c, list):  # a tuple, so the style stays hashable (a cache key)
                object.__setattr__(self, name, tuple(c))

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
    def preset(cls, name: str, **overrides: Any) -> RenderStyle:
        """The style of preset ``name`` (:data:`PRESETS`: ``dark``, the default look, or
        ``light``), with ``overrides`` (keyword arguments of this class) replacing its keys."""
        return dataclasses.replace(from_mapping(cls, {"preset": name}, where="style"), **overrides)

    @classmethod
    def expand_mapping(cls, data: Mapping[str, Any], key: str) -> Mapping[str, Any]:
        """What :func:`robotsim.config.from_mapping` builds from ``data``: with a ``preset``
        key (``preset = "light"`` in a style file), the preset's keys with ``data``'s laid
        over them (``key``: how an error names the preset key)."""
        if "preset" not in data:
            return data
        name = data["preset"]
        if not isinstance(name, str) or name not in PRESETS:
            raise ConfigError(f"{key} must be one of {', '.join(map(repr, PRESETS))}; got {name!r}")
        return {**PRESETS[name], **{k: v for k, v in data.items() if k != "preset"}}

    @classmethod
    def load(cls, source: str | Mapping[str, Any]) -> RenderStyle:
        """A style from a preset's name (``dark``, ``light``), a TOML file or a mapping
        (either may name a ``preset`` and change its keys); unknown keys are an error
        naming them, and so is a name that is neither a preset nor a file."""
        if isinstance(source, str) and source in PRESETS:
            return cls.preset(source)
        if isinstance(source, str):
            path = Path(source)
            if not path.suffix and not path.exists():  # a name, not a file's path
                raise ConfigError(
                    f"style {source!r} is neither a preset ({', '.join(PRESETS)}) nor a style file"
                )
            return from_mapping(cls, load_toml(source, "style file"), where=source)
        return from_mapping(cls, dict(source), where="style")


#: The names of the colour keys (every ``BGR`` field), in order.
COLOUR_KEYS = tuple(
    f.name for f in dataclasses.fields(RenderStyle) if f.type in ("BGR", "BGR | None")
)


#: The named looks, each the keys it changes from the defaults: ``dark`` is the default
#: look (the paper's Fig. 2 colours on a dark background), ``light`` one for light
#: slides and print, dark text and lines on a white background and light tiles (every
#: text at least 4.5:1 against what it is drawn on, every line and mark at least 3:1,
#: WCAG 2.x AA; a test checks this).
PRESETS: dict[str, dict[str, Any]] = {
    "dark": {},
    "light": {
        "background": (250, 248, 246),
        "text": (40, 32, 28),
        "free": (245, 225, 190),
        "obstacle": (175, 175, 175),
        "tile_edge": (225, 200, 160),
        "prey": (0, 80, 210),
        "pavlovian": (30, 30, 200),
        "model_free": (30, 120, 20),
        "model_based": (200, 100, 20),
        "map_paper": (255, 255, 255),
        "hatch": (70, 70, 70),
        "grid_line": (140, 100, 60),
        "outline": (60, 60, 60),
        "sight": (20, 20, 20),
        "sight_rest": (80, 80, 80),
        "cut_mark": (0, 0, 180),
        "predator_edge": (200, 200, 200),
        "predator_trail": (20, 20, 20),
        "trail_fade": (210, 210, 210),
        "wheel": (0, 0, 200),
        "map_label": (30, 30, 30),
        "status": (0, 90, 170),
        "bar_edge": (130, 130, 130),
        "fear_bar": (30, 30, 200),
        "reward_bar": (30, 120, 20),
        "d_pos_bar": (30, 120, 20),
        "d_neg_bar": (30, 30, 200),
        "banner_text": (0, 0, 170),
        "banner_box": (245, 245, 245),
        "title": (0, 70, 190),
        "card_box": (255, 255, 255),
    },
}


def luminance(colour: BGR) -> float:
    """The relative luminance of a BGR colour, WCAG 2.x (0 black .. 1 white; the sRGB
    channels linearised, https://www.w3.org/TR/WCAG21/#dfn-relative-luminance)."""

    def linear(v: int) -> float:
        c = v / 255
        return c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4

    b, g, r = colour
    return 0.2126 * linear(r) + 0.7152 * linear(g) + 0.0722 * linear(b)


def contrast(a: BGR, b: BGR) -> float:
    """The WCAG 2.x contrast ratio of two colours, 1 (none) .. 21 (black on white): at least
    4.5 for text, 3 for lines and marks (AA, https://www.w3.org/TR/WCAG21/#dfn-contrast-ratio)."""
    la, lb = sorted((luminance(a), luminance(b)))
    return (lb + 0.05) / (la + 0.05)
