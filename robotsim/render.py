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
    """OpenCV font scale of the HUD's text (0.5: about 11 px high)."""

    def __post_init__(self) -> None:
        check_range(self, "width", 64, 8192)
        check_range(self, "height", 64, 8192)
        check_range(self, "trail", 0, 10000)
        check_range(self, "font_scale", 0.1, 10.0)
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
        return from_mapping(cls, data, where="style")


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
    extra: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class Layout:
    """Where the map and the HUD go in the frame."""

    map_x: int
    map_y: int
    map_size: int
    hud_x: int
    hud_y: int
    hud_w: int
    hud_h: int


def layout(style: RenderStyle) -> Layout:
    """Where the map and the HUD go in a frame of this style: a side panel when the
    frame is much wider than tall, a band on top otherwise, none without a HUD."""
    w, h = style.width, style.height
    if not style.hud:
        side = min(w, h)
        return Layout((w - side) // 2, (h - side) // 2, side, 0, 0, 0, 0)
    if w - h >= 220:  # a side panel
        return Layout(0, 0, h, h, 0, w - h, h)
    band = max(56, int(h * 0.11))  # a band on top
    side = min(w, h - band)
    return Layout((w - side) // 2, band, side, 0, 0, w, band)


def _hex_corners(grid: HexGrid, scale: float, size: int) -> np.ndarray:
    """Pixel corners ``(n, 6, 2)`` of every tile, 4 fractional bits (y flipped: +y up)."""
    angles = np.deg2rad(30.0 + 60.0 * np.arange(6))
    cx = grid.centres[:, 0:1] + grid.size * np.cos(angles)[None, :]
    cy = grid.centres[:, 1:2] + grid.size * np.sin(angles)[None, :]
    return np.round(np.stack([cx * scale, size - cy * scale], axis=2) * 16).astype(np.int32)


@functools.lru_cache(maxsize=16)
def static_layer(grid: HexGrid, size: int, style: RenderStyle | None = None) -> np.ndarray:
    """The map drawn once (``size`` x ``size``): tiles, obstacles, static area overlay (read-only)."""
    style = style or RenderStyle()
    scale = size / grid.side
    img = np.full((size, size, 3), 255, dtype=np.uint8)
    corners = _hex_corners(grid, scale, size)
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
        for a in np.flatnonzero(blocked):
            x0, y1 = (a % 7) * cell, size - (a // 7) * cell
            x1, y0 = x0 + cell, y1 - cell
            for k in range(-int(cell), int(cell), 8):
                cv2.line(
                    hatch,
                    (int(x0 + k), int(y1)),
                    (int(x0 + k + cell), int(y0)),
                    (90, 90, 90),
                    1,
                    cv2.LINE_AA,
                )
            cv2.rectangle(hatch, (int(x0), int(y0)), (int(x1), int(y1)), (90, 90, 90), -1)
        img = np.asarray(cv2.addWeighted(hatch, 0.18, img, 0.82, 0), dtype=np.uint8)
        for i in range(1, A.AREAS_PER_SIDE):
            p = round(i * cell)
            cv2.line(img, (p, 0), (p, size), (255, 255, 255), 1, cv2.LINE_AA)
            cv2.line(img, (0, p), (size, p), (255, 255, 255), 1, cv2.LINE_AA)
    img.setflags(write=False)
    return img


@functools.lru_cache(maxsize=16)
def _base(grid: HexGrid, style: RenderStyle) -> np.ndarray:
    """The whole static frame: background, map layer in place, HUD panel background."""
    lay = layout(style)
    img = np.full((style.height, style.width, 3), style.background, dtype=np.uint8)
    img[lay.map_y : lay.map_y + lay.map_size, lay.map_x : lay.map_x + lay.map_size] = static_layer(
        grid, lay.map_size, style
    )
    img.setflags(write=False)
    return img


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
    for i in range(1, n):
        f = i / n  # older segments fade toward the background
        c = tuple(int(v * f + 255 * (1 - f) * 0.6) for v in colour)
        cv2.line(img, px[i - 1], px[i], c, 2, cv2.LINE_AA)


def _robot(
    img: np.ndarray, lay: Layout, grid: HexGrid, r: Robot, tile: int, colour: BGR, edge: BGR
) -> None:
    s = lay.map_size / grid.side
    if r.heading is None:  # the hex world: fill the agent's tile
        corners = _hex_corners(grid, s, lay.map_size)[tile].copy()
        corners[:, 0] += lay.map_x * 16
        corners[:, 1] += lay.map_y * 16
        cv2.fillPoly(img, [corners], colour, lineType=cv2.LINE_AA, shift=4)
        return
    c = _px(lay, grid, r.x, r.y)
    rad = max(3, round(r.radius * s))
    cv2.circle(img, c, rad, colour, -1, cv2.LINE_AA)
    cv2.circle(img, c, rad, edge, 1, cv2.LINE_AA)
    hx, hy = math.cos(r.heading), math.sin(r.heading)
    tip = (round(c[0] + hx * rad * 1.4), round(c[1] - hy * rad * 1.4))
    cv2.line(img, c, tip, edge, 2, cv2.LINE_AA)
    if r.wheels is not None:  # an arrow per wheel, length ~ wheel speed
        for side, w in ((1.0, r.wheels[0]), (-1.0, r.wheels[1])):
            wx, wy = r.x - hy * side * r.radius * 0.7, r.y + hx * side * r.radius * 0.7
            base = _px(lay, grid, wx, wy)
            length = rad * 1.6 * w / max(r.max_wheel_speed, 1e-9)
            end = (round(base[0] + hx * length), round(base[1] - hy * length))
            cv2.arrowedLine(img, base, end, (40, 40, 220), 1, cv2.LINE_AA, tipLength=0.35)


def _text(
    img: np.ndarray,
    s: str,
    org: tuple[int, int],
    style: RenderStyle,
    colour: BGR | None = None,
    scale: float = 1.0,
) -> None:
    cv2.putText(
        img,
        s,
        org,
        cv2.FONT_HERSHEY_SIMPLEX,
        style.font_scale * scale,
        colour or style.text,
        1,
        cv2.LINE_AA,
    )


def _bar(img: np.ndarray, x: int, y: int, w: int, h: int, frac: float, colour: BGR) -> None:
    cv2.rectangle(img, (x, y), (x + w, y + h), (90, 90, 90), 1)
    fill = round(max(0.0, min(1.0, frac)) * (w - 2))
    if fill > 0:
        cv2.rectangle(img, (x + 1, y + 1), (x + 1 + fill, y + h - 1), colour, -1)


def _hud(img: np.ndarray, lay: Layout, f: Frame, style: RenderStyle) -> None:
    x0, y0, w = lay.hud_x + 10, lay.hud_y, lay.hud_w - 20
    line = int(22 * style.font_scale / 0.5)
    names = SYSTEM_NAMES
    cols = style.system_colours
    fear_frac = min(1.0, abs(f.fear) / 5.0)
    if lay.hud_h >= 240:  # side panel
        y = y0 + line
        if f.label:
            _text(img, f.label, (x0, y), style)
            y += line
        _text(img, f"episode {f.episode}   step {f.step}", (x0, y), style)
        y += line
        if f.status and f.status != "running":
            _text(img, f.status.replace("_", " "), (x0, y), style, (80, 220, 255))
        y += line
        _text(img, f"fear {f.fear:+.0f}", (x0, y), style)
        _bar(img, x0 + 80, y - line // 2 - 2, w - 80, line // 2 + 4, fear_frac, (40, 40, 230))
        y += int(line * 1.6)
        _text(img, "in control:", (x0, y), style)
        y += line
        if f.system is not None:
            _text(img, names[f.system], (x0, y + 4), style, cols[f.system], 1.5)
        y += int(line * 1.6)
        _text(img, "share of steps so far", (x0, y), style)
        y += line // 2
        for k in range(3):
            y += line
            _text(img, names[k], (x0, y), style, cols[k])
            _bar(img, x0 + 110, y - line // 2, w - 160, line // 2 + 2, f.shares[k], cols[k])
            _text(img, f"{f.shares[k]:4.0%}", (x0 + w - 45, y), style)
        y += int(line * 1.8)
        _text(img, "surprise filters (Eq. 4)", (x0, y), style)
        y += line
        _text(img, f"d_pos {f.d_pos:+7.2f}", (x0, y), style)
        _bar(img, x0 + 120, y - line // 2, w - 120, line // 2 + 2, f.d_pos / 3.0, (80, 190, 60))
        y += line
        _text(img, f"d_neg {f.d_neg:+7.2f}", (x0, y), style)
        _bar(img, x0 + 120, y - line // 2, w - 120, line // 2 + 2, -f.d_neg / 10.0, (60, 60, 230))
        if f.reliability is not None:  # the reliability-based arbitrator (Lee et al. 2014)
            y += int(line * 1.6)
            _text(img, "reliability (Lee et al.)", (x0, y), style)
            for name, value, colour in zip(
                ("P_MB", "chi_MB", "chi_MF"), f.reliability, (cols[2], cols[2], cols[1]), strict=True
            ):
                y += line
                _text(img, f"{name} {value:5.2f}", (x0, y), style)
                _bar(img, x0 + 120, y - line // 2, w - 120, line // 2 + 2, value, colour)
        return
    # a compact band on top
    y = y0 + line
    sys_name = names[f.system] if f.system is not None else "-"
    head = f"ep {f.episode}  step {f.step}  {f.label}"
    _text(img, head, (x0, y), style)
    _text(
        img,
        sys_name,
        (x0 + w // 2 + 20, y),
        style,
        cols[f.system] if f.system is not None else None,
        1.2,
    )
    y += line
    _text(img, f"fear {f.fear:+.0f}", (x0, y), style)
    _bar(img, x0 + 70, y - line // 2, w // 2 - 90, line // 2 + 2, fear_frac, (40, 40, 230))
    signals = f"d+ {f.d_pos:+.1f} d- {f.d_neg:+.1f}"
    if f.reliability is not None:
        p_mb, c_mb, c_mf = f.reliability
        signals = f"P_MB {p_mb:.2f} chiMB {c_mb:.2f} chiMF {c_mf:.2f}"
    _text(img, signals, (x0 + w // 2 + 20, y), style)
    y += 6
    bx = x0
    for k in range(3):  # stacked share bar
        seg = round(f.shares[k] * w)
        if seg > 0:
            cv2.rectangle(img, (bx, y), (bx + seg, y + 5), cols[k], -1)
        bx += seg


def render(frame: Frame, style: RenderStyle | None = None) -> np.ndarray:
    """The BGR image of a frame (a fresh array; the inputs are not modified)."""
    style = style or RenderStyle()
    grid = frame.grid
    lay = layout(style)
    img = _base(grid, style).copy()
    if style.show_areas:
        pa = int(grid.tile_area[frame.predator_tile])
        a, b = _area_rect(lay, pa % 7, pa // 7)
        cv2.rectangle(img, a, b, style.predator, 2)
    if style.show_target and frame.target is not None:
        # a target beyond the rim (the prey heads out of the arena) is drawn on the rim:
        # nothing is drawn outside the map, over the HUD
        tx = min(max(frame.target[0], 0.0), grid.side)
        ty = min(max(frame.target[1], 0.0), grid.side)
        last = A.AREAS_PER_SIDE - 1
        ax = min(max(int(tx * A.AREAS_PER_SIDE // grid.side), 0), last)
        ay = min(max(int(ty * A.AREAS_PER_SIDE // grid.side), 0), last)
        a, b = _area_rect(lay, ax, ay)
        cv2.rectangle(img, (a[0] + 3, a[1] + 3), (b[0] - 3, b[1] - 3), style.prey, 1, cv2.LINE_AA)
        mx, my = _px(lay, grid, tx, ty)
        m = 6  # half the cross and its line: the cross stays inside the map at the rim
        mx = min(max(mx, lay.map_x + m), lay.map_x + lay.map_size - 1 - m)
        my = min(max(my, lay.map_y + m), lay.map_y + lay.map_size - 1 - m)
        cv2.drawMarker(img, (mx, my), style.prey, cv2.MARKER_CROSS, 10, 2)
    if style.trail:
        _trail(img, lay, grid, frame.trail_predator[-style.trail :], (20, 20, 20))
        _trail(img, lay, grid, frame.trail_prey[-style.trail :], style.prey)
    _robot(img, lay, grid, frame.predator, frame.predator_tile, style.predator, (200, 200, 200))
    _robot(img, lay, grid, frame.prey, frame.prey_tile, style.prey, (0, 0, 0))
    if frame.card:
        _card(img, lay, frame.card, style)
    if style.hud:
        _hud(img, lay, frame, style)
    return img


def _card(img: np.ndarray, lay: Layout, lines: tuple[str, ...], style: RenderStyle) -> None:
    """An outcome card: the lines centred on a dark box over the map's centre, the first
    larger; the box is sized to the text and kept inside the map."""
    font = cv2.FONT_HERSHEY_SIMPLEX
    scales = [style.font_scale * 2.0] + [style.font_scale * 1.3] * (len(lines) - 1)
    sizes = [cv2.getTextSize(t, font, sc, 2)[0] for t, sc in zip(lines, scales, strict=True)]
    fit = min(1.0, 0.9 * lay.map_size / (max(w for w, _ in sizes) + 40))  # long lines shrink
    scales = [sc * fit for sc in scales]
    sizes = [(round(w * fit), round(h * fit)) for w, h in sizes]
    gap = round(14 * fit * style.font_scale / 0.5)
    width = max(w for w, _ in sizes) + 2 * gap
    height = sum(h for _, h in sizes) + gap * (len(lines) + 1)
    cx, cy = lay.map_x + lay.map_size // 2, lay.map_y + lay.map_size // 2
    x0, y0 = max(lay.map_x, cx - width // 2), max(lay.map_y, cy - height // 2)
    x1 = min(lay.map_x + lay.map_size, x0 + width)
    y1 = min(lay.map_y + lay.map_size, y0 + height)
    roi = img[y0:y1, x0:x1]
    roi[:] = (roi * 0.25 + np.array(style.background) * 0.75).astype(np.uint8)
    cv2.rectangle(img, (x0, y0), (x1 - 1, y1 - 1), style.prey, 2)
    y = y0 + gap
    for text, sc, (w, h) in zip(lines, scales, sizes, strict=True):
        y += h
        cv2.putText(img, text, (cx - w // 2, y), font, sc, style.text, 2, cv2.LINE_AA)
        y += gap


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
