"""How frames look: :class:`RenderStyle`, the renderer's one config (size, colours, scales).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from robotsim.config import ConfigError, check_range, from_mapping, load_toml

BGR = tuple[int, int, int]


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
    """Draw a legend in the HUD: the prey, the predator, the prey's target, the predator's area."""
    hud_preset: str = "full"
    """What the HUD shows: ``full`` (the episode, step and clock, fear, the system in
    control with the shares so far, the timeline, the surprise filters) or ``simple``, for
    lay audiences (the clock, who is in control in plain words, fear, the timeline; no
    equations)."""

    def __post_init__(self) -> None:
        check_range(self, "width", 64, 8192)
        check_range(self, "height", 64, 8192)
        check_range(self, "trail", 0, 10000)
        check_range(self, "font_scale", 0.1, 10.0)
        check_range(self, "robot_scale", 0.25, 5.0)
        if self.hud_preset not in HUD_PRESETS:
            raise ConfigError(
                f"RenderStyle.hud_preset must be one of {', '.join(HUD_PRESETS)}, got {self.hud_preset!r}"
            )
        for name in ("free", "obstacle", "prey", "predator", "tile_edge", "background", "text",
                     "pavlovian", "model_free", "model_based"):  # fmt: skip
            c = getattr(self, name)
            if (
                not isinstance(c, tuple | list)
                or len(c) != 3
                or not all(isinstance(v, int) and not isinstance(v, bool) and 0 <= v <= 255 for v in c)
            ):
                raise ConfigError(
                    f"RenderStyle.{name} must be three integers 0..255 (B, G, R), got {c}"
                )

    @property
    def system_colours(self) -> tuple[BGR, BGR, BGR]:
        """The HUD colours of the Pavlovian, model-free and model-based systems, in order."""
        return (self.pavlovian, self.model_free, self.model_based)

    @classmethod
    def load(cls, source: str | Mapping[str, Any]) -> RenderStyle:
        """A style from a TOML file or a mapping; unknown keys are an error naming them."""
        data = load_toml(source, "style file") if isinstance(source, str) else dict(source)
        return from_mapping(cls, data, where=str(source) if isinstance(source, str) else "style")
