"""Off-screen OpenCV rendering: a pure function of a read-only :class:`Frame` -> BGR image.

The static map layer (tiles, obstacle tiles, the 7x7 grid and the areas that are
``obstacle`` by the 20% rule) is drawn once per (grid, size, style) and reused; each
frame copies it and draws the dynamic parts: the predator's area, the prey's
target area, fading trails, the robots (in the physics world with their heading
and wheel-speed arrows) and the HUD (episode, step, fear bar, which system is in
control with its share so far, both surprise filters). Rendering reads a frame
snapshot only, so turning it on never changes a trajectory (a test checks this).
Colours follow the paper's Fig. 2 by default: blue free tiles, grey obstacles,
yellow prey, black predator.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import cv2
import numpy as np

from robotsim import areas as A
from robotsim.config import ConfigError, check_range, from_mapping, load_toml
from robotsim.hexgrid import HexGrid
from robotsim.percept import Termination

_HIDDEN = Termination.ESCAPED_HIDDEN

BGR = tuple[int, int, int]
SYSTEM_NAMES = ("Pavlovian", "model-free", "model-based")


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

    def __post_init__(self) -> None:
        check_range(self, "width", 64, 8192)
        check_range(self, "height", 64, 8192)
        check_range(self, "trail", 0, 10000)
        check_range(self, "font_scale", 0.1, 10.0)
        check_range(self, "robot_scale", 0.25, 5.0)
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


@dataclass(frozen=True)
class Robot:
    """What a frame shows of one agent: position (m), heading (rad), wheel speeds (rad/s)."""

    x: float
    y: float
    heading: float | None = None
    wheels: tuple[float, float] | None = None
    radius: float = 0.0
    max_wheel_speed: float = 1.0


@dataclass(frozen=True)
class Frame:
    """A read-only snapshot of one moment of an episode, all a frame needs."""

    grid: HexGrid
    prey: Robot
    predator: Robot
    prey_tile: int
    predator_tile: int
    episode: int = 0
    step: int = 0
    fear: float = 0.0
    system: int | None = None
    """The system that chose the current action (0 Pavlovian, 1 model-free, 2 model-based)."""
    shares: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Share of steps each system has controlled so far."""
    d_pos: float = 0.0
    d_neg: float = 0.0
    reliability: tuple[float, float, float] | None = None
    """(P_MB, chi_MB, chi_MF) of the reliability-based arbitrator (``None``: the paper's)."""
    target: tuple[float, float] | None = None
    trail_prey: tuple[tuple[float, float], ...] = ()
    trail_predator: tuple[tuple[float, float], ...] = ()
    label: str = ""
    """Free text for the HUD (e.g. the world and map)."""
    status: str = ""
    """The episode's state: running, escaped_hidden, ..."""
    card: tuple[str, ...] = ()
    """Lines of an outcome card drawn over the map's centre (empty: none)."""
    hex_world: bool = False
    """A hex-world frame: the agents' tiles are outlined (their discrete state)."""
    blocked_at: tuple[float, float] | None = None
    """Where an obstacle cuts the line of sight from the predator to the prey (m), drawn
    on a hidden escape's frames; ``None``: not drawn."""
    extra: dict[str, float] = field(default_factory=dict)


FONT = cv2.FONT_HERSHEY_SIMPLEX

#: The longest values the HUD's numbers take; the layout reserves their width, so the
#: layout stays put while the numbers change.
_TEMPLATES = {
    "episode": "episode 99999   step 99999",
    "status": "escaped anyway: out of reach",
    "fear": "reward -99",
    "system": "model-based",
    "pct": "100%",
    "signal": "chi_MB +999.99",
    "band_head": "ep 99999  step 99999",
    "band_signals": "P_MB 0.00 chiMB 0.00 chiMF 0.00",
}
#: The HUD's words for an episode's end (``Frame.status`` holds the termination's
#: label, or these words themselves).
STATUS_TEXT = {"escaped_hidden": "escaped: hidden", "escaped_distance": "escaped: out of reach",
               "timeout": "time-out"}  # fmt: skip
_LEGEND = (("prey", "prey"), ("predator", "predator"), ("target", "prey's target"),
           ("area", "predator's area"))  # fmt: skip


@dataclass(frozen=True)
class Box:
    """The rectangle of the frame one HUD element is drawn into (pixels, top-left corner)."""

    name: str
    x: int
    y: int
    w: int
    h: int

    def overlaps(self, other: Box) -> bool:
        """Whether the two rectangles share a pixel."""
        return (
            self.x < other.x + other.w
            and other.x < self.x + self.w
            and self.y < other.y + other.h
            and other.y < self.y + self.h
        )

    def inside(self, width: int, height: int) -> bool:
        """Whether the rectangle lies within a ``width`` x ``height`` frame."""
        return self.x >= 0 and self.y >= 0 and self.x + self.w <= width and self.y + self.h <= height


@dataclass(frozen=True)
class Layout:
    """Where the map and every HUD element go in the frame.

    Computed from the frame size, the font scale and what the HUD shows
    (:func:`layout`): a side panel when the frame is much wider than tall, a band on
    top otherwise. When the HUD would not fit at the style's ``font_scale`` its text
    is set smaller (``font``), so no two elements overlap and none leaves the frame.
    """

    map_x: int
    map_y: int
    map_size: int
    hud_x: int = 0
    hud_y: int = 0
    hud_w: int = 0
    hud_h: int = 0
    font: float = 0.5
    """The HUD's font scale after fitting (the style's, or smaller where it would not fit)."""
    boxes: tuple[Box, ...] = ()
    """Every HUD element's rectangle."""
    label: str = ""
    """The label as it fits (shortened with "..." where it is too long)."""
    margin: int = 0
    """Background around the map, wide enough for a robot drawn at the rim."""

    @property
    def map_box(self) -> Box:
        """The map's square with its margin (where robots at the rim are drawn)."""
        m = self.margin
        return Box("map", self.map_x - m, self.map_y - m, self.map_size + 2 * m, self.map_size + 2 * m)

    def box(self, name: str) -> Box | None:
        """The rectangle of the element ``name`` (``None``: not drawn in this layout)."""
        return self._index.get(name)

    @functools.cached_property
    def _index(self) -> dict[str, Box]:
        return {b.name: b for b in self.boxes}


def _text_size(text: str, scale: float, thickness: int = 1) -> tuple[int, int, int]:
    """Width, height above the baseline and depth below it of ``text`` (pixels); the
    depth is the font's deepest descender, whatever the text, so rows line up."""
    (w, h), _ = cv2.getTextSize(text, FONT, scale, thickness)
    _, base = cv2.getTextSize("gjpqy_", FONT, scale, thickness)
    return w, h, base


# A HUD element before placement: (name, kind, text or "", size multiplier). Kinds:
# "text" (measured), "bar" (takes the row's free width), "swatch" (a legend symbol).
_Item = tuple[str, str, str, float]


def _row_boxes(
    items: list[_Item], x0: int, y0: int, width: int, f: float
) -> tuple[list[Box], int] | None:
    """Place one row's items left to right from ``(x0, y0)`` within ``width``; bars
    share what is left. ``None`` when the row does not fit; else its boxes and height."""
    gap = max(2, round(12 * f))
    sizes = []
    for _, kind, text, mult in items:
        if kind == "text":
            w, h, base = _text_size(text, f * mult)
            sizes.append((w + 1, h + base + 3))  # 1 px above and 2 below for antialiasing
        else:
            th = _text_size("Ag", f)[1]
            side = round(th * 1.5) + 2
            sizes.append((side, side) if kind == "swatch" else (0, th + 2))
    bars = sum(1 for it in items if it[1] == "bar")
    fixed = sum(w for w, _ in sizes) + gap * (len(items) - 1)
    free = width - fixed
    min_bar = max(8, round(60 * f))
    if (bars and free < bars * min_bar) or (not bars and free < 0):
        return None
    row_h = max(h for _, h in sizes)
    boxes, x = [], x0
    for (name, kind, _, _), (w, h) in zip(items, sizes, strict=True):
        if kind == "bar":
            w = free // bars
        boxes.append(Box(name, x, y0 + (row_h - h) // 2, w, h))
        x += w + gap
    return boxes, row_h


def _flow_boxes(
    groups: list[list[_Item]], x0: int, y0: int, width: int, f: float
) -> tuple[list[Box], int] | None:
    """Legend groups (a symbol and its name) placed in rows, wrapping at ``width``."""
    gap = max(4, round(24 * f))
    boxes: list[Box] = []
    y, x, row_h = y0, x0, 0
    for group in groups:
        placed = _row_boxes(group, 0, 0, 10**6, f)
        assert placed is not None
        gb, gh = placed
        gw = gb[-1].x + gb[-1].w
        if gw > width:
            return None
        if x > x0 and x + gw > x0 + width:  # wrap
            y, x, row_h = y + row_h + max(2, round(6 * f)), x0, 0
        boxes += [Box(b.name, b.x + x, b.y + y, b.w, b.h) for b in gb]
        x += gw + gap
        row_h = max(row_h, gh)
    return boxes, y + row_h - y0


def _legend_groups() -> list[list[_Item]]:
    return [[(f"legend_{k}", "swatch", "", 1.0), (f"legend_{k}_text", "text", t, 1.0)]
            for k, t in _LEGEND]  # fmt: skip


def _fit_label(label: str, f: float, width: int) -> str:
    if _text_size(label, f)[0] <= width:
        return label
    while label and _text_size(label + "...", f)[0] > width:
        label = label[:-1]
    return label + "..." if label else ""


def _side_rows(label: str, reliability: bool) -> list[list[_Item] | float]:
    """The side panel's rows, top to bottom; a float is a vertical gap in line heights."""
    T = _TEMPLATES
    rows: list[list[_Item] | float] = []
    if label:
        rows.append([("label", "text", label, 1.0)])
    rows += [
        [("episode", "text", T["episode"], 1.0)],
        [("status", "text", T["status"], 1.0)],
        [("fear", "text", T["fear"], 1.0), ("fear_bar", "bar", "", 1.0)],
        0.6,
        [("control_title", "text", "in control:", 1.0)],
        [("system", "text", T["system"], 1.5)],
        0.6,
        [("shares_title", "text", "share of steps so far", 1.0)],
    ]
    for k in range(3):
        rows.append([(f"share{k}_name", "text", T["system"], 1.0), (f"share{k}_bar", "bar", "", 1.0),
                     (f"share{k}_pct", "text", T["pct"], 1.0)])  # fmt: skip
    rows += [0.6, [("filters_title", "text", "surprise filters, Eq. 4", 1.0)]]
    for name in ("d_pos", "d_neg"):
        rows.append([(name, "text", T["signal"], 1.0), (f"{name}_bar", "bar", "", 1.0)])
    if reliability:
        rows += [0.6, [("reliability_title", "text", "reliability, Lee et al.", 1.0)]]
        for name in ("P_MB", "chi_MB", "chi_MF"):
            rows.append([(name, "text", T["signal"], 1.0), (f"{name}_bar", "bar", "", 1.0)])
    return rows


def _panel_boxes(
    style: RenderStyle, f: float, label: str, reliability: bool, px: int, py: int, pw: int, ph: int
) -> tuple[list[Box], str] | None:
    """The full HUD's rows (:func:`_side_rows` and the legend) in the panel at ``(px, py)``
    of ``pw`` x ``ph`` pixels, with the label as it fits; ``None`` when they do not fit."""
    pad = max(4, round(16 * f))
    vgap = max(1, round(6 * f))
    line = _text_size("Ag", f)[1] + _text_size("Ag", f)[2] + vgap
    label = _fit_label(label, f, pw - 2 * pad)
    boxes: list[Box] = []
    y = py + pad
    for row in _side_rows(label, reliability):
        if isinstance(row, float):
            y += round(row * line)
            continue
        placed = _row_boxes(row, px + pad, y, pw - 2 * pad, f)
        if placed is None:
            return None
        boxes += placed[0]
        y += placed[1] + vgap
    if style.legend:
        y += round(0.6 * line)
        flow = _flow_boxes(_legend_groups(), px + pad, y, pw - 2 * pad, f)
        if flow is None:
            return None
        boxes += flow[0]
        y += flow[1]
    if y + pad > py + ph:
        return None
    return boxes, label


def _try_layout(style: RenderStyle, f: float, label: str, reliability: bool) -> Layout | None:
    """The layout at font scale ``f``, or ``None`` when the HUD does not fit."""
    w, h = style.width, style.height
    pad = max(4, round(16 * f))
    vgap = max(1, round(6 * f))
    if w - h >= 220:  # a side panel right of the map
        panel = _panel_boxes(style, f, label, reliability, h, 0, w - h, h)
        if panel is None:
            return None
        m = _margin(style, h)
        return Layout(m, m, h - 2 * m, h, 0, w - h, h, f, tuple(panel[0]), panel[1], m)
    if h - w >= 220:  # a portrait frame: the panel below the map, else the band on top
        panel = _panel_boxes(style, f, label, reliability, 0, w, w, h - w)
        if panel is not None:
            m = _margin(style, w)
            return Layout(m, m, w - 2 * m, 0, w, w, h - w, f, tuple(panel[0]), panel[1], m)
    # a band on top of the map
    T = _TEMPLATES
    inner = w - 2 * pad
    label = _fit_label(label, f, max(0, inner // 3))
    rows: list[list[_Item]] = [
        [("episode", "text", T["band_head"], 1.0)]
        + ([("label", "text", label, 1.0)] if label else [])
        + [("system", "text", T["system"], 1.2)],
        [("fear", "text", T["fear"], 1.0), ("fear_bar", "bar", "", 1.0),
         ("signals", "text", T["band_signals"] if reliability else "d_pos +99.9 d_neg -99.9", 1.0)],
    ]  # fmt: skip
    boxes = []
    y = pad // 2
    for row in rows:
        placed = _row_boxes(row, pad, y, inner, f)
        if placed is None:
            return None
        boxes += placed[0]
        y += placed[1] + vgap
    stack_h = max(3, round(10 * f))
    boxes.append(Box("share_stack", pad, y, inner, stack_h))
    y += stack_h + vgap
    if style.legend:
        flow = _flow_boxes(_legend_groups(), pad, y, inner, f)
        if flow is None:
            return None
        boxes += flow[0]
        y += flow[1]
    band = y + pad // 2
    if band > 0.3 * h:
        return None
    side = min(w, h - band)
    m = _margin(style, side)
    return Layout((w - side) // 2 + m, band + m, side - 2 * m, 0, 0, w, band, f, tuple(boxes),
                  label, m)  # fmt: skip


def text_scale(style: RenderStyle) -> float:
    """The font scale text is set at before fitting: the style's ``font_scale`` in frames
    up to 540 px on their smaller side, times that side over 540 px in larger ones (so
    text keeps its share of a 720p, 1080p or 4K frame, landscape or portrait)."""
    return style.font_scale * max(1.0, min(style.width, style.height) / 540)


#: The smallest font scale the HUD is set at (below it, the map is drawn alone).
_MIN_FONT = 0.12


@functools.lru_cache(maxsize=64)
def layout(style: RenderStyle, label: str = "", reliability: bool = False) -> Layout:
    """Where the map and the HUD's elements go in a frame of this style (see :class:`Layout`).

    ``label`` is the HUD's free text and ``reliability`` whether the reliability-based
    arbitrator's rows are shown; both change what must fit. The font scale is
    :func:`text_scale`'s. Where the HUD does not fit at that scale its
    text is set at the largest scale that fits, to 1% (found on fixed ladders, so a larger
    ``font_scale`` never gives text more than 1% smaller); a frame too small for any
    legible HUD draws the map alone.
    """
    w, h = style.width, style.height
    if style.hud:
        want = text_scale(style)
        lay = _try_layout(style, want, label, reliability)
        if lay is not None:
            return lay
        # The largest scale that fits, on fixed ladders (so that a larger ``want`` never
        # ends smaller): down a coarse ladder of 8% steps to the first that fits, then up
        # in 1% steps while it still fits. (The fit is not monotone in the scale, since the
        # label is shortened and the legend wraps to fit; fixed ladders keep the result
        # monotone in ``want``.)
        k = math.floor(math.log(want / _MIN_FONT) / math.log(1.08)) if want > _MIN_FONT else -1
        while k >= 0:
            lay = _try_layout(style, _MIN_FONT * 1.08**k, label, reliability)
            if lay is not None:
                f = _MIN_FONT * 1.08**k
                for _ in range(8):
                    up = _try_layout(style, f * 1.01, label, reliability) if f * 1.01 < want else None
                    if up is None:
                        break
                    f, lay = f * 1.01, up
                return lay
            k -= 1
    side = min(w, h)
    m = _margin(style, side)
    return Layout((w - side) // 2 + m, (h - side) // 2 + m, side - 2 * m, margin=m)


def _margin(style: RenderStyle, side: int) -> int:
    """The margin around a map in a ``side`` px square: a robot at the rim, drawn at
    least 1.5% of the map's width in radius times ``robot_scale``, reaches 1.7 radii
    (the predator's tip) plus its outline beyond its centre."""
    r = 0.015 * style.robot_scale
    return math.ceil(side * 1.9 * r / (1 + 2 * 1.9 * r)) + 1


@functools.lru_cache(maxsize=16)
def _hex_corners(grid: HexGrid, size: int) -> np.ndarray:
    """Pixel corners ``(n, 6, 2)`` of every tile on a ``size`` px map, 4 fractional bits
    (y flipped: +y up; read-only)."""
    scale = size / grid.side
    angles = np.deg2rad(30.0 + 60.0 * np.arange(6))
    cx = grid.centres[:, 0:1] + grid.size * np.cos(angles)[None, :]
    cy = grid.centres[:, 1:2] + grid.size * np.sin(angles)[None, :]
    out = np.round(np.stack([cx * scale, size - cy * scale], axis=2) * 16).astype(np.int32)
    out.setflags(write=False)
    return out


#: The colour of the hatching over obstacle areas.
HATCH: BGR = (40, 40, 40)
#: The colour of the obstacle polygons' outlines.
OUTLINE: BGR = (50, 50, 50)


@functools.lru_cache(maxsize=16)
def static_layer(grid: HexGrid, size: int, style: RenderStyle | None = None) -> np.ndarray:
    """The map drawn once (``size`` x ``size``): tiles, obstacles, static area overlay (read-only).

    Areas that count as ``obstacle`` (20% of their tiles or more, Sec. III-A) are
    hatched with dark diagonal lines; the 7x7 grid is drawn in white.
    """
    style = style or RenderStyle()
    scale = size / grid.side
    img = np.full((size, size, 3), 255, dtype=np.uint8)
    corners = _hex_corners(grid, size)
    for mask, colour in ((~grid.obstacle, style.free), (grid.obstacle, style.obstacle)):
        polys = list(corners[mask])
        if polys:
            cv2.fillPoly(img, polys, colour, lineType=cv2.LINE_AA, shift=4)
    if scale * grid.size > 4:
        cv2.polylines(img, list(corners), True, style.tile_edge, 1, lineType=cv2.LINE_AA, shift=4)
    if style.show_areas:
        from robotsim.hexworld import world_tables

        blocked = world_tables(grid, 0.5, False).area_is_obstacle
        cell = size / A.AREAS_PER_SIDE
        hatch = img.copy()
        spacing = max(6, round(cell / 7))
        thick = max(2, round(size / 360))
        for a in np.flatnonzero(blocked):
            x0, y0 = round((a % 7) * cell), round(size - (a // 7 + 1) * cell)
            x1, y1 = round((a % 7 + 1) * cell), round(size - (a // 7) * cell)
            roi = hatch[y0:y1, x0:x1]  # lines drawn into the cell's view are clipped to it
            n = x1 - x0
            for k in range(-n, n, spacing):
                cv2.line(roi, (k, y1 - y0), (k + (y1 - y0), 0), HATCH, thick, cv2.LINE_AA)
        img = np.asarray(cv2.addWeighted(hatch, 0.6, img, 0.4, 0), dtype=np.uint8)
        grid_line = _line_unit(size)
        for i in range(1, A.AREAS_PER_SIDE):
            p = round(i * cell)
            cv2.line(img, (p, 0), (p, size), (255, 255, 255), grid_line, cv2.LINE_AA)
            cv2.line(img, (0, p), (size, p), (255, 255, 255), grid_line, cv2.LINE_AA)
    # the map's obstacle polygons, which the robots collide with and sight is tested
    # against (the grey tiles are their discretisation)
    polys = [np.round(np.array([(x * scale, size - y * scale) for x, y in poly]) * 16).astype(np.int32)
             for poly in grid.map.obstacles]  # fmt: skip
    if polys:
        cv2.polylines(img, polys, True, OUTLINE, max(1, round(size / 400)), cv2.LINE_AA, shift=4)
    img.setflags(write=False)
    return img


@functools.lru_cache(maxsize=16)
def _base(grid: HexGrid, style: RenderStyle, lay: Layout) -> np.ndarray:
    """The whole static frame: background, map layer in place, HUD panel background."""
    img = np.full((style.height, style.width, 3), style.background, dtype=np.uint8)
    img[lay.map_y : lay.map_y + lay.map_size, lay.map_x : lay.map_x + lay.map_size] = static_layer(
        grid, lay.map_size, style
    )
    img.setflags(write=False)
    return img


def _line_unit(map_size: int) -> int:
    """The width (px) of a thin line on a ``map_size`` px map: 1 up to a 540 px map, and
    growing with it, so lines keep their weight at 1080p and 4K."""
    return max(1, round(map_size / 540))


def _px(lay: Layout, grid: HexGrid, x: float, y: float) -> tuple[int, int]:
    s = lay.map_size / grid.side
    return round(lay.map_x + x * s), round(lay.map_y + lay.map_size - y * s)


def _area_rect(lay: Layout, area_x: int, area_y: int) -> tuple[tuple[int, int], tuple[int, int]]:
    cell = lay.map_size / A.AREAS_PER_SIDE
    x0 = lay.map_x + area_x * cell
    y1 = lay.map_y + lay.map_size - area_y * cell
    return (round(x0), round(y1 - cell)), (round(x0 + cell), round(y1))


def _trail(
    img: np.ndarray, lay: Layout, grid: HexGrid, pts: tuple[tuple[float, float], ...], colour: BGR
) -> None:
    n = len(pts)
    if n < 2:
        return
    px = [_px(lay, grid, x, y) for x, y in pts]
    thick = 2 * _line_unit(lay.map_size)
    for i in range(1, n):
        f = i / n  # older segments fade toward the background
        c = tuple(int(v * f + 255 * (1 - f) * 0.6) for v in colour)
        cv2.line(img, px[i - 1], px[i], c, thick, cv2.LINE_AA)


def _prey_shape(
    img: np.ndarray, c: tuple[int, int], rad: int, heading: float | None, colour: BGR, edge: BGR
) -> None:
    """The prey: a disc, with a line to its heading."""
    cv2.circle(img, c, rad, colour, -1, cv2.LINE_AA)
    cv2.circle(img, c, rad, edge, max(1, rad // 8), cv2.LINE_AA)
    if heading is not None:
        tip = (round(c[0] + math.cos(heading) * rad * 1.4), round(c[1] - math.sin(heading) * rad * 1.4))
        cv2.line(img, c, tip, edge, max(2, rad // 5), cv2.LINE_AA)


def _predator_shape(
    img: np.ndarray, c: tuple[int, int], rad: int, heading: float | None, colour: BGR, edge: BGR
) -> None:
    """The predator: a triangle pointing where it heads (up when it has no heading)."""
    h = math.pi / 2 if heading is None else heading
    pts = [
        (c[0] + math.cos(h + da) * rad * k, c[1] - math.sin(h + da) * rad * k)
        for da, k in ((0.0, 1.7), (2.45, 1.35), (-2.45, 1.35))
    ]
    poly = np.round(np.array(pts) * 16).astype(np.int32)
    cv2.fillPoly(img, [poly], colour, cv2.LINE_AA, shift=4)
    cv2.polylines(img, [poly], True, edge, max(1, rad // 8), cv2.LINE_AA, shift=4)


def robot_radius(lay: Layout, grid: HexGrid, r: Robot, style: RenderStyle) -> int:
    """The drawn radius (px) of a robot: its true size, but at least 1.5% of the map's
    width (a robot 3% across), times the style's ``robot_scale``."""
    true = r.radius * lay.map_size / grid.side
    return max(2, math.ceil(style.robot_scale * max(true, 0.015 * lay.map_size)))


def _robot(
    img: np.ndarray, lay: Layout, grid: HexGrid, r: Robot, style: RenderStyle, predator: bool
) -> None:
    c = _px(lay, grid, r.x, r.y)
    rad = robot_radius(lay, grid, r, style)
    if predator:
        _predator_shape(img, c, rad, r.heading, style.predator, (200, 200, 200))
    else:
        _prey_shape(img, c, rad, r.heading, style.prey, (0, 0, 0))
    if r.wheels is not None and r.heading is not None:  # an arrow per wheel, length ~ speed
        hx, hy = math.cos(r.heading), math.sin(r.heading)
        off = rad * 0.7 / (lay.map_size / grid.side)  # in metres, so the arrows sit on the shape
        for side, w in ((1.0, r.wheels[0]), (-1.0, r.wheels[1])):
            base = _px(lay, grid, r.x - hy * side * off, r.y + hx * side * off)
            length = rad * 1.6 * w / max(r.max_wheel_speed, 1e-9)
            end = (round(base[0] + hx * length), round(base[1] - hy * length))
            cv2.arrowedLine(img, base, end, (40, 40, 220), max(1, rad // 10), cv2.LINE_AA,
                            tipLength=0.35)  # fmt: skip


def _dashed(img: np.ndarray, a: tuple[int, int], b: tuple[int, int], colour: BGR, thick: int,
            dash: int) -> None:  # fmt: skip
    """A dashed line from ``a`` to ``b``."""
    n = max(1, round(math.hypot(b[0] - a[0], b[1] - a[1]) / dash))
    for i in range(0, n, 2):
        p = (round(a[0] + (b[0] - a[0]) * i / n), round(a[1] + (b[1] - a[1]) * i / n))
        q = (round(a[0] + (b[0] - a[0]) * (i + 1) / n), round(a[1] + (b[1] - a[1]) * (i + 1) / n))
        cv2.line(img, p, q, colour, thick, cv2.LINE_AA)


def _tile_outline(img: np.ndarray, lay: Layout, grid: HexGrid, tile: int, colour: BGR) -> None:
    """The outline of an agent's tile (the hex world's discrete state)."""
    corners = _hex_corners(grid, lay.map_size).copy()[tile]
    corners[:, 0] += lay.map_x * 16
    corners[:, 1] += lay.map_y * 16
    cv2.polylines(img, [corners], True, colour, 2 * _line_unit(lay.map_size), cv2.LINE_AA, shift=4)


def render(frame: Frame, style: RenderStyle | None = None) -> np.ndarray:
    """The BGR image of a frame (a fresh array; the inputs are not modified)."""
    style = style or RenderStyle()
    grid = frame.grid
    lay = layout(style, frame.label, frame.reliability is not None)
    img = _base(grid, style, lay).copy()
    unit = _line_unit(lay.map_size)
    if style.show_areas:
        pa = int(grid.tile_area[frame.predator_tile])
        a, b = _area_rect(lay, pa % 7, pa // 7)  # inset: the frame stays on the map
        cv2.rectangle(img, (a[0] + unit, a[1] + unit), (b[0] - 1 - unit, b[1] - 1 - unit),
                      style.predator, 2 * unit)  # fmt: skip
    if style.show_target and frame.target is not None:
        # a target beyond the rim (the prey heads out of the arena) is drawn on the rim:
        # nothing is drawn outside the map, over the HUD
        tx = min(max(frame.target[0], 0.0), grid.side)
        ty = min(max(frame.target[1], 0.0), grid.side)
        last = A.AREAS_PER_SIDE - 1
        ax = min(max(int(tx * A.AREAS_PER_SIDE // grid.side), 0), last)
        ay = min(max(int(ty * A.AREAS_PER_SIDE // grid.side), 0), last)
        a, b = _area_rect(lay, ax, ay)
        inset = 2 + unit
        cv2.rectangle(img, (a[0] + inset, a[1] + inset), (b[0] - inset, b[1] - inset), style.prey,
                      unit, cv2.LINE_AA)  # fmt: skip
        mx, my = _px(lay, grid, tx, ty)
        size, thick = 10 * unit, 2 * unit
        m = size // 2 + thick  # half the cross and its line: it stays inside the map at the rim
        mx = min(max(mx, lay.map_x + m), lay.map_x + lay.map_size - 1 - m)
        my = min(max(my, lay.map_y + m), lay.map_y + lay.map_size - 1 - m)
        cv2.drawMarker(img, (mx, my), style.prey, cv2.MARKER_CROSS, size, thick)
    if style.trail:
        _trail(img, lay, grid, frame.trail_predator[-style.trail :], (20, 20, 20))
        _trail(img, lay, grid, frame.trail_prey[-style.trail :], style.prey)
    if frame.blocked_at is not None:  # a hidden escape: the predator's sight, cut
        q = _px(lay, grid, frame.predator.x, frame.predator.y)
        hit = _px(lay, grid, *frame.blocked_at)
        prey = _px(lay, grid, frame.prey.x, frame.prey.y)
        t = max(1, round(lay.map_size / 300))
        cv2.line(img, q, hit, (255, 255, 255), t, cv2.LINE_AA)
        _dashed(img, hit, prey, (200, 200, 200), t, max(4, 4 * t))
        cv2.drawMarker(img, hit, (40, 40, 230), cv2.MARKER_TILTED_CROSS, max(8, 6 * t), 2 * t)
    if frame.hex_world:  # the tiles the agents are on: the discrete state
        _tile_outline(img, lay, grid, frame.predator_tile, style.predator)
        _tile_outline(img, lay, grid, frame.prey_tile, style.prey)
    _robot(img, lay, grid, frame.predator, style, predator=True)
    _robot(img, lay, grid, frame.prey, style, predator=False)
    if frame.card:
        robots = tuple((*_px(lay, grid, r.x, r.y), 2 * robot_radius(lay, grid, r, style))
                       for r in (frame.prey, frame.predator))  # fmt: skip
        _card(img, lay, frame.card, style, robots)
    if style.hud and lay.boxes:
        _hud(img, lay, frame, style)
    return img


def _put(
    img: np.ndarray, lay: Layout, name: str, text: str, colour: BGR, mult: float = 1.0
) -> None:
    """Write ``text`` into the box ``name`` (set smaller if it would not fit the box)."""
    box = lay.box(name)
    if box is None:
        return
    scale = lay.font * mult
    w, h, _ = _text_size(text, scale)
    if w + 1 > box.w:
        scale *= (box.w - 1) / w
        h = _text_size(text, scale)[1]
    cv2.putText(img, text, (box.x, box.y + 1 + h), FONT, scale, colour, 1, cv2.LINE_AA)


def _bar(img: np.ndarray, lay: Layout, name: str, frac: float, colour: BGR) -> None:
    """A horizontal bar filled to ``frac`` (0..1) inside the box ``name``, vertically centred."""
    box = lay.box(name)
    if box is None:
        return
    bh = max(3, round(box.h * 0.6))
    y = box.y + (box.h - bh) // 2
    cv2.rectangle(img, (box.x, y), (box.x + box.w - 1, y + bh - 1), (90, 90, 90), 1)
    fill = round(max(0.0, min(1.0, frac)) * (box.w - 2))
    if fill > 0:
        cv2.rectangle(img, (box.x + 1, y + 1), (box.x + fill, y + bh - 2), colour, -1)


def _legend(img: np.ndarray, lay: Layout, style: RenderStyle) -> None:
    """The symbols and names of the prey, the predator, the prey's target and the
    predator's area (each symbol on a free tile's colour, as on the map)."""
    for key, text in _LEGEND:
        box = lay.box(f"legend_{key}")
        if box is None:
            continue
        x0, y0, s = box.x, box.y, box.w
        cv2.rectangle(img, (x0, y0), (x0 + s - 1, y0 + s - 1), style.free, -1)
        # the shapes reach 1.7 radii from their centre (the predator's tip), and half their
        # outline (r / 8 wide) beyond
        c, r = (x0 + s // 2, y0 + s // 2), max(1, int((s // 2 - 1) / 1.85))
        if key == "prey":
            _prey_shape(img, c, r, math.pi / 2, style.prey, (0, 0, 0))
        elif key == "predator":
            _predator_shape(img, c, r, math.pi / 2, style.predator, (200, 200, 200))
        elif key == "target":
            cv2.rectangle(img, (x0 + 1, y0 + 1), (x0 + s - 2, y0 + s - 2), style.prey, 1)
            cv2.drawMarker(img, c, style.prey, cv2.MARKER_CROSS, max(3, s // 2), 1)
        else:
            cv2.rectangle(img, (x0 + 1, y0 + 1), (x0 + s - 2, y0 + s - 2), style.predator, 2)
        _put(img, lay, f"legend_{key}_text", text, style.text)


def _hud(img: np.ndarray, lay: Layout, f: Frame, style: RenderStyle) -> None:
    names, cols, text = SYSTEM_NAMES, style.system_colours, style.text
    fear_frac = min(1.0, abs(f.fear) / 5.0)
    sys_colour = cols[f.system] if f.system is not None else text
    sys_name = names[f.system] if f.system is not None else "-"
    if lay.label:
        _put(img, lay, "label", lay.label, text)
    # the reward of the last decision: fear (-5 with the predator adjacent .. 0) or, with
    # the reward reversed, a positive reward (a green bar)
    word = "reward" if f.fear > 0 else "fear"
    _put(img, lay, "fear", f"{word} {_clip(f.fear, 99.0, 0):+.0f}", text)
    _bar(img, lay, "fear_bar", fear_frac, (80, 190, 60) if f.fear > 0 else (40, 40, 230))
    if lay.box("share_stack") is None:  # the side panel
        _put(img, lay, "episode", f"episode {f.episode}   step {f.step}", text)
        if f.status and f.status != "running":
            _put(img, lay, "status", STATUS_TEXT.get(f.status, f.status.replace("_", " ")),
                 (80, 220, 255))  # fmt: skip
        _put(img, lay, "control_title", "in control:", text)
        if f.system is not None:
            _put(img, lay, "system", sys_name, sys_colour, 1.5)
        _put(img, lay, "shares_title", "share of steps so far", text)
        for k in range(3):
            _put(img, lay, f"share{k}_name", names[k], cols[k])
            _bar(img, lay, f"share{k}_bar", f.shares[k], cols[k])
            _put(img, lay, f"share{k}_pct", f"{f.shares[k]:4.0%}", text)
        _put(img, lay, "filters_title", "surprise filters, Eq. 4", text)
        _put(img, lay, "d_pos", f"d_pos {_clip(f.d_pos):+7.2f}", text)
        _bar(img, lay, "d_pos_bar", f.d_pos / 3.0, (80, 190, 60))
        _put(img, lay, "d_neg", f"d_neg {_clip(f.d_neg):+7.2f}", text)
        _bar(img, lay, "d_neg_bar", -f.d_neg / 10.0, (60, 60, 230))
        if f.reliability is not None:  # the reliability-based arbitrator (Lee et al. 2014)
            _put(img, lay, "reliability_title", "reliability, Lee et al.", text)
            for name, value, colour in zip(
                ("P_MB", "chi_MB", "chi_MF"), f.reliability, (cols[2], cols[2], cols[1]), strict=True
            ):
                _put(img, lay, name, f"{name} {_clip(value):5.2f}", text)
                _bar(img, lay, f"{name}_bar", value, colour)
    else:  # the band on top
        _put(img, lay, "episode", f"ep {f.episode}  step {f.step}", text)
        _put(img, lay, "system", sys_name, sys_colour, 1.2)
        signals = f"d_pos {_clip(f.d_pos, 99.9, 1):+.1f} d_neg {_clip(f.d_neg, 99.9, 1):+.1f}"
        if f.reliability is not None:
            p_mb, c_mb, c_mf = f.reliability
            signals = f"P_MB {p_mb:.2f} chiMB {c_mb:.2f} chiMF {c_mf:.2f}"
        _put(img, lay, "signals", signals, text)
        box = lay.box("share_stack")
        assert box is not None
        bx = box.x
        for k in range(3):  # stacked share bar
            seg = min(round(f.shares[k] * box.w), box.x + box.w - bx)
            if seg > 0:
                cv2.rectangle(img, (bx, box.y), (bx + seg - 1, box.y + box.h - 1), cols[k], -1)
            bx += seg
    if style.legend:
        _legend(img, lay, style)


def _clip(v: float, limit: float = 999.99, digits: int = 2) -> float:
    """``v`` within +-``limit``, rounded to the digits shown (+0.0 for a tiny negative, so
    the HUD never shows "-0.0"); 0 for NaN."""
    return round(max(-limit, min(limit, v)), digits) + 0.0 if math.isfinite(v) else 0.0


def _card(img: np.ndarray, lay: Layout, lines: tuple[str, ...], style: RenderStyle,
          avoid: tuple[tuple[int, int, int], ...] = ()) -> None:  # fmt: skip
    """An outcome card: the lines centred on a dark box over the map, the first larger;
    the box is sized to the text, kept inside the map and placed where it covers none of
    the ``avoid`` circles (the robots: x, y, radius in px) if it can: the map's centre,
    else higher or lower."""
    font = cv2.FONT_HERSHEY_SIMPLEX
    base = text_scale(style)

    def sized(rows: tuple[str, ...], big: int) -> tuple[list[float], list[tuple[int, int]], float]:
        scales = [base * 2.0] * big + [base * 1.3] * (len(rows) - big)
        sizes: list[tuple[int, int]] = []
        for t, sc in zip(rows, scales, strict=True):
            w, h = cv2.getTextSize(t, font, sc, 2)[0]
            sizes.append((int(w), int(h)))
        return scales, sizes, min(1.0, 0.9 * lay.map_size / (max(w for w, _ in sizes) + 40))

    scales, sizes, fit = sized(lines, 1)  # long lines shrink to fit the map ...
    if fit < 0.8 and lines and ": " in lines[0]:  # ... or the first breaks after its colon
        head, tail = lines[0].split(": ", 1)
        broken = (head + ":", tail, *lines[1:])
        b_scales, b_sizes, b_fit = sized(broken, 2)
        if b_fit > fit:
            lines, scales, sizes, fit = broken, b_scales, b_sizes, b_fit
    scales = [sc * fit for sc in scales]
    sizes = [(round(w * fit), round(h * fit)) for w, h in sizes]
    gap = round(14 * fit * base / 0.5)
    width = min(lay.map_size, max(w for w, _ in sizes) + 2 * gap)
    height = min(lay.map_size, sum(h for _, h in sizes) + gap * (len(lines) + 1))
    cx = lay.map_x + lay.map_size // 2
    x0 = max(lay.map_x, cx - width // 2)
    x1 = min(lay.map_x + lay.map_size, x0 + width)

    def covered(y0: int) -> int:  # how many robots the box at y0 would cover
        return sum(x0 - r <= x <= x1 + r and y0 - r <= y <= y0 + height + r for x, y, r in avoid)

    top, bottom = lay.map_y, lay.map_y + lay.map_size - height
    places = [lay.map_y + (lay.map_size - height) // 2]  # the centre, then up or down
    places += [round(top + (bottom - top) * f) for f in (0.25, 0.75, 0.08, 0.92)]
    y0 = min(places, key=covered)  # the first place with the fewest robots under it
    y1 = y0 + height
    roi = img[y0:y1, x0:x1]
    roi[:] = (roi * 0.25 + np.array(style.background) * 0.75).astype(np.uint8)
    cv2.rectangle(img, (x0, y0), (x1 - 1, y1 - 1), style.prey, 2)
    y = y0 + gap
    for text, sc, (w, h) in zip(lines, scales, sizes, strict=True):
        y += h
        cv2.putText(img, text, (cx - w // 2, y), font, sc, style.text, 2, cv2.LINE_AA)
        y += gap


def _wrap(text: str, scale: float, thick: int, width: float) -> list[str] | None:
    """``text`` broken at spaces into lines no wider than ``width`` at ``scale``
    (``None``: a single word is wider)."""
    lines: list[str] = []
    for word in text.split():
        trial = f"{lines[-1]} {word}" if lines else word
        if lines and cv2.getTextSize(trial, FONT, scale, thick)[0][0] <= width:
            lines[-1] = trial
        elif cv2.getTextSize(word, FONT, scale, thick)[0][0] <= width:
            lines.append(word)
        else:
            return None
    return lines or [""]


def _title_lines(title: str, scale: float, width: float) -> tuple[list[str], float]:
    """The title in at most three lines within ``width``: wrapped at its scale where it
    can be, set smaller (in 8% steps) only where three lines are not enough."""
    while scale > 0.1:
        lines = _wrap(title, scale, 2, width)
        if lines is not None and len(lines) <= 3:
            return lines, scale
        scale *= 0.92
    return [title], scale


def title_card(style: RenderStyle, title: str, lines: tuple[str, ...] = ()) -> np.ndarray:
    """A full frame with ``title`` large and centred (wrapped into up to three lines where
    it is wider than 90% of the frame) and ``lines`` below it (each set smaller where it
    would be wider than 90% of the frame); read-only."""
    w, h = style.width, style.height
    img = np.full((h, w, 3), style.background, dtype=np.uint8)
    base = text_scale(style)
    title_rows, title_scale = _title_lines(title, base * 3.0, 0.9 * w)
    texts = [(t, title_scale, 2, style.prey) for t in title_rows]
    texts += [(t, base * 1.4, 1, style.text) for t in lines]
    fitted = []
    for text, scale, thick, colour in texts:
        tw = cv2.getTextSize(text, FONT, scale, thick)[0][0]
        if tw > 0.9 * w:
            scale *= 0.9 * w / tw
        (tw, th), base_px = cv2.getTextSize(text, FONT, scale, thick)
        fitted.append((text, scale, thick, colour, tw, th, base_px))
    gap = round(h * 0.04)
    line_gap = round(h * 0.02)  # between the title's own lines
    n_title = len(title_rows)
    spacing = [line_gap if i < n_title - 1 else 2 * gap if i == n_title - 1 else gap
               for i in range(len(fitted))]  # fmt: skip
    total = sum(th + b for *_, th, b in fitted) + sum(spacing[:-1])
    y = max(0, (h - total) // 2)
    for i, (text, scale, thick, colour, tw, th, base_px) in enumerate(fitted):
        y += th
        cv2.putText(img, text, ((w - tw) // 2, y), FONT, scale, colour, thick, cv2.LINE_AA)
        y += base_px + spacing[i]
    img.setflags(write=False)
    return img


# -- conveniences --------------------------------------------------------------------------------
def frame_of(world: Any, **hud: Any) -> Frame:
    """A :class:`Frame` of a HexWorld or PhysicsWorld's current state (plus HUD fields)."""
    grid = world.grid
    p = world.percept
    if hasattr(world, "robot_states"):
        prey, pred = world.robot_states()
        ph = world.physics
        r1 = Robot(
            prey.x,
            prey.y,
            prey.heading,
            (prey.w_left, prey.w_right),
            ph.prey.radius,
            ph.prey.max_wheel_speed,
        )
        r2 = Robot(
            pred.x,
            pred.y,
            pred.heading,
            (pred.w_left, pred.w_right),
            ph.predator.radius,
            ph.prey.max_wheel_speed,
        )
        target = world.target
    else:
        c = grid.centres
        r1 = Robot(float(c[world.prey, 0]), float(c[world.prey, 1]))
        r2 = Robot(float(c[world.predator, 0]), float(c[world.predator, 1]))
        target = None
        if p is not None and world.last_action >= 0 and hud.get("prev_area") is not None:
            target = A.action_target(hud.pop("prev_area"), world.last_action, grid.side)
        hud.pop("prev_area", None)
    hud.setdefault("hex_world", not hasattr(world, "robot_states"))
    if p is not None and p.reason == _HIDDEN and "blocked_at" not in hud:
        if hasattr(world, "sight_blocked_at"):
            hud["blocked_at"] = world.sight_blocked_at()
        else:  # the hex grid: the first obstacle tile on the line, sampled
            hud["blocked_at"] = _first_obstacle(grid, (r2.x, r2.y), (r1.x, r1.y))
    return Frame(
        grid=grid,
        prey=r1,
        predator=r2,
        prey_tile=p.prey_tile if p is not None else 0,
        predator_tile=p.predator_tile if p is not None else 0,
        fear=p.reward if p is not None else 0.0,
        step=p.step if p is not None else 0,
        status=p.reason.label if p is not None else "",
        target=hud.pop("target", target),
        **hud,
    )


def _first_obstacle(
    grid: HexGrid, a: tuple[float, float], b: tuple[float, float]
) -> tuple[float, float] | None:
    """The first point from ``a`` to ``b`` on an obstacle tile (sampled every third of a
    tile), or ``None``."""
    on, _ = grid.obstacle_samples(a, b)
    return on[0] if on else None


def render_rgb(world: Any, size: int = 480) -> np.ndarray:
    """RGB image of a world without HUD (Gymnasium's ``rgb_array``)."""
    style = _env_style(size)
    return cv2.cvtColor(render(frame_of(world), style), cv2.COLOR_BGR2RGB)


@functools.lru_cache(maxsize=4)
def _env_style(size: int) -> RenderStyle:
    return RenderStyle(width=size, height=size, hud=False, trail=0)


def map_picture(grid: HexGrid, size: int = 640, style: RenderStyle | None = None) -> np.ndarray:
    """A map with its 7x7 areas, each labelled with its category (O obstacle, E empty) and fraction."""
    from robotsim.hexworld import world_tables

    style = style or RenderStyle()
    img = static_layer(grid, size, style).copy()
    t = world_tables(grid, 0.5, False)
    total = np.bincount(t.tile_area, minlength=A.N_AREAS)
    blocked = np.bincount(t.tile_area, weights=grid.obstacle.astype(float), minlength=A.N_AREAS)
    cell = size / A.AREAS_PER_SIDE
    for a in range(A.N_AREAS):
        x, y = int((a % 7) * cell) + 4, int(size - (a // 7) * cell) - 6
        frac = blocked[a] / max(total[a], 1)
        label = f"{'O' if t.area_is_obstacle[a] else 'E'} {frac:.0%}"
        cv2.putText(
            img,
            label,
            (x, y),
            cv2.FONT_HERSHEY_SIMPLEX,
            0.32 * size / 480,
            (255, 255, 255),
            1,
            cv2.LINE_AA,
        )
    cv2.putText(img, f"{grid.map.name}: O = obstacle area (>= 20% obstacle tiles), E = empty", (6, 14),
                cv2.FONT_HERSHEY_SIMPLEX, 0.4 * size / 480, (255, 255, 255), 1, cv2.LINE_AA)  # fmt: skip
    return img
