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

import dataclasses
import functools
import math
from dataclasses import dataclass, field
from typing import Any

import cv2
import numpy as np

from robotsim import areas as A
from robotsim.hexgrid import HexGrid
from robotsim.hexworld import world_tables
from robotsim.layout import (
    FONT,
    LAYER_LEGEND,
    LEGEND,
    STATUS_TEXT,
    Layout,
    fit_label,
    layout,
    text_scale,
    text_size,
    warn_undrawable,
)
from robotsim.percept import Termination
from robotsim.style import BGR, RenderStyle

_HIDDEN = Termination.ESCAPED_HIDDEN


SYSTEM_NAMES = ("Pavlovian", "model-free", "model-based")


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
    ghost: Robot | None = None
    """The prey's pose as it senses it, drawn as a hollow outline when a fault holds its
    pose fix back (``None``: the sensed pose is the true one, or not known)."""
    faults: tuple[str, ...] = ()
    """The faults acting now, each a short line (``wheel_authority since 3 s``), drawn
    as a banner on the map."""
    others: tuple[Robot, ...] = ()
    """The other predators, with several (``predator`` is the nearest: the prey's percept's),
    drawn as it is."""
    other_tiles: tuple[int, ...] = ()
    """Their tiles (outlined on a hex-world frame)."""
    clock: float | None = None
    """Simulated seconds since the episode's start, said in the fault banner."""
    layout_label: str = ""
    """Lay the HUD out as for this label (the longest of a grid's panels, so that every
    panel is laid out alike) and write ``label`` in it."""
    history: tuple[tuple[int, float], ...] = ()
    """The episode's decisions so far: the system in control and the reward earned (the
    HUD's timeline)."""
    horizon: int = 0
    """The episode's decision limit (the timeline's length; 0: no timeline)."""
    badge: str = ""
    """The video's speed, drawn in a corner of the map ("0.5x, slow motion"; empty: none)."""
    decision_area: int = -1
    """The prey's area when it took the current decision (where the ``policy`` and
    ``percept`` layers are drawn; -1: none)."""
    policy: tuple[float, ...] = ()
    """The actor's probability of each of the nine actions at that decision (the
    ``policy`` layer: a heat overlay on the nine areas; empty: not drawn)."""
    percept_cells: tuple[int, ...] = ()
    """The category of each of the prey's nine neighbouring areas as it perceived them
    at that decision (:class:`robotsim.areas.Category`; the ``percept`` layer; empty:
    not drawn)."""
    imagined: tuple[tuple[bool, bool, tuple[tuple[float, float], ...]], ...] = ()
    """The planner's rollouts of that decision (the ``planner`` layer): per rollout,
    whether it began with the action taken, whether it imagined an escape, and its
    points (m: the prey, then the centre of each imagined state's area)."""
    switch_label: str = ""
    """A note by the prey while control has just switched ("planner takes over")."""
    sight: bool = False
    """Draw the predator's line of sight to the prey (the ``sight`` layer): clear, or cut
    where an obstacle stops it."""
    layers: tuple[str, ...] = ()
    """The brain's layers the video draws (``VideoConfig.show``), which the legend names
    (the same every frame, so the layout stays put)."""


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


@functools.lru_cache(maxsize=16)
def static_layer(grid: HexGrid, size: int, style: RenderStyle | None = None) -> np.ndarray:
    """The map drawn once (``size`` x ``size``): tiles, obstacles, static area overlay (read-only).

    Areas that count as ``obstacle`` (20% of their tiles or more, Sec. III-A) are
    hatched with dark diagonal lines; the 7x7 grid is drawn in white (the style's
    ``hatch`` and ``grid_line``).
    """
    style = style or RenderStyle()
    scale = size / grid.side
    img = np.full((size, size, 3), style.map_paper, dtype=np.uint8)
    corners = _hex_corners(grid, size)
    for mask, colour in ((~grid.obstacle, style.free), (grid.obstacle, style.obstacle)):
        polys = list(corners[mask])
        if polys:
            cv2.fillPoly(img, polys, colour, lineType=cv2.LINE_AA, shift=4)
    if scale * grid.size > 4:
        cv2.polylines(img, list(corners), True, style.tile_edge, 1, lineType=cv2.LINE_AA, shift=4)
    if style.show_areas:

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
                cv2.line(roi, (k, y1 - y0), (k + (y1 - y0), 0), style.hatch, thick, cv2.LINE_AA)
        img = np.asarray(cv2.addWeighted(hatch, 0.6, img, 0.4, 0), dtype=np.uint8)
        grid_line = _line_unit(size)
        for i in range(1, A.AREAS_PER_SIDE):
            p = round(i * cell)
            cv2.line(img, (p, 0), (p, size), style.grid_line, grid_line, cv2.LINE_AA)
            cv2.line(img, (0, p), (size, p), style.grid_line, grid_line, cv2.LINE_AA)
    # the map's obstacle polygons, which the robots collide with and sight is tested
    # against (the grey tiles are their discretisation)
    polys = [np.round(np.array([(x * scale, size - y * scale) for x, y in poly]) * 16).astype(np.int32)
             for poly in grid.map.obstacles]  # fmt: skip
    if polys:
        thick = max(1, round(size / 400))
        cv2.polylines(img, polys, True, style.outline, thick, cv2.LINE_AA, shift=4)
    img.setflags(write=False)
    return img


@functools.lru_cache(maxsize=16)
def _base(grid: HexGrid, style: RenderStyle, lay: Layout) -> np.ndarray:
    """The whole static frame: background, map layer in place (with its scale bar), HUD
    panel background."""
    img = np.full((style.height, style.width, 3), style.background, dtype=np.uint8)
    img[lay.map_y : lay.map_y + lay.map_size, lay.map_x : lay.map_x + lay.map_size] = static_layer(
        grid, lay.map_size, style
    )
    if style.scale_bar:
        _scale_bar(img, lay, grid, style)
    if style.hud and lay.boxes:
        _hud_static(img, lay, style)
    img.setflags(write=False)
    return img


def scale_bar_length(side: float) -> float:
    """The length (m) of the scale bar on a map ``side`` metres wide: the largest round
    length (1, 2, 3 or 5 times a power of ten) at most 20% of the side, so 10-20% of it
    (2 m on the paper's 10 m map)."""
    most = 0.2 * side * (1 + 1e-9)
    k = math.floor(math.log10(most))
    return max(c * 10.0**j for j in (k - 1, k) for c in (1, 2, 3, 5) if c * 10.0**j <= most)


def scale_bar_label(metres: float) -> str:
    """``2 m``; under a metre in centimetres (``50 cm``)."""
    return f"{metres:g} m" if metres >= 1 else f"{metres * 100:.3g} cm"


def _scale_bar(img: np.ndarray, lay: Layout, grid: HexGrid, style: RenderStyle, zoom: float = 1.0) -> None:
    """A bar of :func:`scale_bar_length` metres at the map's bottom left, its length written
    beside it (the HUD's text colour, on a box of the background's); ``zoom``: the map is
    drawn that many times larger (the follow camera)."""
    metres = scale_bar_length(grid.side / zoom)
    length = round(metres * lay.map_size * zoom / grid.side)
    label = scale_bar_label(metres)
    f = 0.9 * hud_font(lay, style)
    tw, th, _ = text_size(label, f)
    unit = _line_unit(lay.map_size)
    pad = max(3, round(8 * f))
    tick = max(3, th // 2)
    h = max(th, 2 * tick) + 2 * pad
    thick = max(1, 2 * unit)
    w = pad + length + thick + pad + tw + pad
    x0 = lay.map_x + 2 * unit
    y1 = lay.map_y + lay.map_size - 2 * unit
    cv2.rectangle(img, (x0, y1 - h), (x0 + w - 1, y1 - 1), style.background, -1)
    y = y1 - h // 2
    a, b = x0 + pad, x0 + pad + length
    cv2.line(img, (a, y), (b, y), style.text, thick)
    for x in (a, b):
        cv2.line(img, (x, y - tick), (x, y + tick), style.text, thick)
    cv2.putText(img, label, (b + thick + pad, y + th // 2), FONT, f, style.text, 1, cv2.LINE_AA)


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
    img: np.ndarray, lay: Layout, grid: HexGrid, pts: tuple[tuple[float, float], ...], colour: BGR,
    fade: BGR,
) -> None:
    n = len(pts)
    if n < 2:
        return
    px = [_px(lay, grid, x, y) for x, y in pts]
    thick = 2 * _line_unit(lay.map_size)
    for i in range(1, n):
        f = i / n  # older segments fade toward ``fade`` (written so that the default, a mid
        # grey, gives exactly the earlier 0.6 x 255 x (1 - f))
        c = tuple(int(v * f + u / 153 * 255 * (1 - f) * 0.6)
                  for v, u in zip(colour, fade, strict=True))  # fmt: skip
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


#: How far the drawn shapes reach from their centre, in drawn radii: the prey's disc (its
#: heading line, thin, reaches 1.4) and the predator's triangle (its tip).
_PREY_REACH, _PREDATOR_REACH = 1.0, 1.7


def drawn_radii(lay: Layout, grid: HexGrid, frame: Frame, style: RenderStyle) -> tuple[int, list[int]]:
    """The drawn radii (px) of the prey and of each predator (``frame.predator``, then
    ``frame.others``): :func:`robot_radius`, shrunk near each other so that two robots
    whose bodies do not touch are never drawn overlapping (the enlarged markers of two
    robots a body apart would otherwise cover each other, and the audience would see a
    collision that did not happen). Robots that touch (a capture) keep their size."""
    prey = robot_radius(lay, grid, frame.prey, style)
    preds = (frame.predator, *frame.others)
    radii = [robot_radius(lay, grid, q, style) for q in preds]
    scale = lay.map_size / grid.side
    prey_f = 1.0
    for i, q in enumerate(preds):
        d = math.hypot(q.x - frame.prey.x, q.y - frame.prey.y)
        if d <= frame.prey.radius + q.radius:  # they touch: drawn as they are
            continue
        reach = _PREY_REACH * prey + _PREDATOR_REACH * radii[i]
        f = min(1.0, max(0.0, d * scale - 2.0) / reach)
        if f < 1.0:
            prey_f = min(prey_f, f)
            radii[i] = max(2, math.floor(radii[i] * f))
    return max(2, math.floor(prey * prey_f)), radii


def _robot(
    img: np.ndarray, lay: Layout, grid: HexGrid, r: Robot, style: RenderStyle, predator: bool,
    rad: int | None = None,
) -> None:  # fmt: skip
    c = _px(lay, grid, r.x, r.y)
    rad = robot_radius(lay, grid, r, style) if rad is None else rad
    if predator:
        _predator_shape(img, c, rad, r.heading, style.predator, style.predator_edge)
    else:
        _prey_shape(img, c, rad, r.heading, style.prey, style.prey_edge)
    if r.wheels is not None and r.heading is not None:  # an arrow per wheel, length ~ speed
        hx, hy = math.cos(r.heading), math.sin(r.heading)
        off = rad * 0.7 / (lay.map_size / grid.side)  # in metres, so the arrows sit on the shape
        for side, w in ((1.0, r.wheels[0]), (-1.0, r.wheels[1])):
            base = _px(lay, grid, r.x - hy * side * off, r.y + hx * side * off)
            length = rad * 1.6 * w / max(r.max_wheel_speed, 1e-9)
            end = (round(base[0] + hx * length), round(base[1] - hy * length))
            if end == base:  # a wheel at rest: no arrow (not a dot on the body)
                continue
            cv2.arrowedLine(img, base, end, style.wheel, _wheel_thickness(rad), cv2.LINE_AA,
                            tipLength=0.35)  # fmt: skip


def _wheel_thickness(rad: int) -> int:
    """The width (px) of a robot's wheel-speed arrows at drawn radius ``rad``: a fifth of
    it (1 px up to a 640 px map, 3 px at 1080p, 6 at 4K)."""
    return max(1, rad // 5)


def _ghost(img: np.ndarray, lay: Layout, grid: HexGrid, r: Robot, style: RenderStyle) -> None:
    """The prey's sensed pose: its outline and heading, hollow, in the prey's colour."""
    c = _px(lay, grid, r.x, r.y)
    rad = robot_radius(lay, grid, r, style)
    t = max(1, rad // 6)
    cv2.circle(img, c, rad, style.prey, t, cv2.LINE_AA)
    if r.heading is not None:
        tip = (round(c[0] + math.cos(r.heading) * rad * 1.4), round(c[1] - math.sin(r.heading) * rad * 1.4))
        cv2.line(img, c, tip, style.prey, t, cv2.LINE_AA)


def _fault_banner(img: np.ndarray, lay: Layout, lines: tuple[str, ...], style: RenderStyle) -> None:
    """The active faults (and what the ghost is), a line each, in a dark box at the map's
    top left corner."""
    scale = lay.font * 0.9
    pad = max(2, round(4 * lay.font))
    texts = list(lines)
    sizes = [text_size(t, scale) for t in texts]
    w = min(max(sz[0] for sz in sizes) + 2 * pad, lay.map_size - 2 * pad)
    line_h = max(sz[1] + sz[2] for sz in sizes) + pad
    x0, y0 = lay.map_x + pad, lay.map_y + pad
    cv2.rectangle(img, (x0, y0), (x0 + w, y0 + line_h * len(texts) + pad), style.banner_box, -1)
    for i, (t, sz) in enumerate(zip(texts, sizes, strict=True)):
        k = scale * min(1.0, (w - 2 * pad) / max(sz[0], 1))
        cv2.putText(img, t, (x0 + pad, y0 + pad + sz[1] + i * line_h), FONT, k, style.banner_text,
                    1, cv2.LINE_AA)  # fmt: skip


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
    warn_undrawable(frame.label, "the HUD's label")
    for line in frame.card:
        warn_undrawable(line, "the outcome card's line")
    lay = layout(style, frame.layout_label or frame.label, frame.reliability is not None,
                 frame.prey.wheels is not None, frame.layers)  # fmt: skip
    if frame.layout_label:  # laid out for another label (a grid's panels alike): write its own
        box = lay.box("label")
        lay = dataclasses.replace(lay, label=fit_label(frame.label, lay.font, box.w) if box else "")
    img = _base(grid, style, lay).copy()
    mlay = lay  # the map's layout: the frame's, or the follow camera's zoomed view of the map
    if style.camera == "follow":
        mlay = _follow(img, lay, frame, style)
    unit = _line_unit(mlay.map_size)
    if style.show_areas:
        pa = int(grid.tile_area[frame.predator_tile])
        a, b = _area_rect(mlay, pa % 7, pa // 7)  # inset: the frame stays on the map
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
        a, b = _area_rect(mlay, ax, ay)
        inset = 2 + unit
        cv2.rectangle(img, (a[0] + inset, a[1] + inset), (b[0] - inset, b[1] - inset), style.prey,
                      unit, cv2.LINE_AA)  # fmt: skip
        mx, my = _px(mlay, grid, tx, ty)
        size, thick = 10 * unit, 2 * unit
        m = size // 2 + thick  # half the cross and its line: it stays inside the map at the rim
        mx = min(max(mx, mlay.map_x + m), mlay.map_x + mlay.map_size - 1 - m)
        my = min(max(my, mlay.map_y + m), mlay.map_y + mlay.map_size - 1 - m)
        cv2.drawMarker(img, (mx, my), style.prey, cv2.MARKER_CROSS, size, thick)
    _layers(img, mlay, frame, style)
    if style.trail:
        _trail(img, mlay, grid, frame.trail_predator[-style.trail :], style.predator_trail,
               style.trail_fade)  # fmt: skip
        _trail(img, mlay, grid, frame.trail_prey[-style.trail :], style.prey, style.trail_fade)
    blocked_at = frame.blocked_at
    clear_sight = False
    if blocked_at is None and frame.sight:  # the sight layer: the line throughout the chase
        src, dst = (frame.predator.x, frame.predator.y), (frame.prey.x, frame.prey.y)
        blocked_at = _first_obstacle(grid, src, dst) if frame.hex_world else sight_cut(grid, src, dst)
        clear_sight = blocked_at is None
    if clear_sight:
        q = _px(mlay, grid, frame.predator.x, frame.predator.y)
        t = max(1, round(mlay.map_size / 300))
        _dashed(img, q, _px(mlay, grid, frame.prey.x, frame.prey.y), style.sight, t, max(4, 2 * t))
    if blocked_at is not None:  # a hidden escape (or the sight layer): the predator's sight, cut
        q = _px(mlay, grid, frame.predator.x, frame.predator.y)
        hit = _px(mlay, grid, *blocked_at)
        prey = _px(mlay, grid, frame.prey.x, frame.prey.y)
        t = max(1, round(mlay.map_size / 300))
        cv2.line(img, q, hit, style.sight, t, cv2.LINE_AA)
        _dashed(img, hit, prey, style.sight_rest, t, max(4, 4 * t))
        cv2.drawMarker(img, hit, style.cut_mark, cv2.MARKER_TILTED_CROSS, max(8, 6 * t), 2 * t)
    if frame.hex_world:  # the tiles the agents are on: the discrete state
        for tile in frame.other_tiles:
            _tile_outline(img, mlay, grid, tile, style.predator)
        _tile_outline(img, mlay, grid, frame.predator_tile, style.predator)
        _tile_outline(img, mlay, grid, frame.prey_tile, style.prey)
    if frame.ghost is not None:  # where the prey believes it is: a hollow outline
        _ghost(img, mlay, grid, frame.ghost, style)
    caught = frame.status in ("caught", "captured")  # the captor on the prey: drawn over it
    prey_rad, pred_rads = drawn_radii(mlay, grid, frame, style)
    if caught:
        _robot(img, mlay, grid, frame.prey, style, False, prey_rad)
    for other, rad in zip(frame.others, pred_rads[1:], strict=True):
        _robot(img, mlay, grid, other, style, True, rad)
    _robot(img, mlay, grid, frame.predator, style, True, pred_rads[0])
    if not caught:
        _robot(img, mlay, grid, frame.prey, style, False, prey_rad)
    if style.camera == "follow":  # the zoomed map is cut at the map's square
        _clip_to_map(img, _base(grid, style, lay), lay)
    if frame.faults or frame.ghost is not None:
        notes = [f"FAULT: {line}" for line in frame.faults]
        if frame.faults and frame.clock is not None:
            notes[-1] += f"  (t = {frame.clock:.1f} s)"
        if frame.ghost is not None:
            notes.append("hollow disc: where the prey senses it is")
        _fault_banner(img, lay, tuple(notes), style)
    if frame.switch_label:
        _switch_note(img, lay, frame, style, prey_rad, _px(mlay, grid, frame.prey.x, frame.prey.y))
    if frame.badge:
        _badge(img, lay, frame.badge, style)
    if frame.card:
        robots = tuple((*_px(mlay, grid, r.x, r.y), 2 * rad)
                       for r, rad in zip((frame.prey, frame.predator, *frame.others),
                                         (prey_rad, *pred_rads), strict=True))  # fmt: skip
        _card(img, lay, frame.card, style, robots)
    if style.hud and lay.boxes:
        _hud(img, lay, frame, style)
    return img


def _follow(img: np.ndarray, lay: Layout, frame: Frame, style: RenderStyle) -> Layout:
    """The follow camera: the map drawn ``zoom`` times larger, the window on it centred on
    the prey (kept within the map), blitted into the map's square of ``img`` with a scale
    bar of the zoomed map; returns the layout of the zoomed map in frame pixels (the map
    drawn at ``map_size * zoom``, offset so that the window shows)."""
    grid, side = frame.grid, lay.map_size
    size = round(side * style.zoom)
    s = size / grid.side
    cx, cy = frame.prey.x * s, size - frame.prey.y * s
    ox = min(max(round(cx - side / 2), 0), size - side)
    oy = min(max(round(cy - side / 2), 0), size - side)
    layer = static_layer(grid, size, style)
    img[lay.map_y : lay.map_y + side, lay.map_x : lay.map_x + side] = layer[oy : oy + side, ox : ox + side]
    if style.scale_bar:
        _scale_bar(img, lay, grid, style, style.zoom)
    return dataclasses.replace(lay, map_x=lay.map_x - ox, map_y=lay.map_y - oy, map_size=size)


def _clip_to_map(img: np.ndarray, base: np.ndarray, lay: Layout) -> None:
    """Restore from ``base`` every pixel outside the map's square (what a zoomed map
    drew beyond its window)."""
    x0, y0, n = lay.map_x, lay.map_y, lay.map_size
    img[:y0] = base[:y0]
    img[y0 + n :] = base[y0 + n :]
    img[y0 : y0 + n, :x0] = base[y0 : y0 + n, :x0]
    img[y0 : y0 + n, x0 + n :] = base[y0 : y0 + n, x0 + n :]


def sight_cut(grid: HexGrid, a: tuple[float, float], b: tuple[float, float]) -> tuple[float, float] | None:
    """Where the segment from ``a`` to ``b`` first enters one of the map's obstacle
    polygons (m), or ``None`` when it crosses none (the robots' sight test, drawn)."""
    (ax, ay), (bx, by) = a, b
    dx, dy = bx - ax, by - ay
    best = math.inf
    for poly in grid.map.obstacles:
        n = len(poly)
        for i in range(n):
            (px, py), (qx, qy) = poly[i], poly[(i + 1) % n]
            ex, ey = qx - px, qy - py
            den = dx * ey - dy * ex
            if abs(den) < 1e-12:
                continue
            t = ((px - ax) * ey - (py - ay) * ex) / den
            u = ((px - ax) * dy - (py - ay) * dx) / den
            if 0.0 <= t <= 1.0 and 0.0 <= u <= 1.0:
                best = min(best, t)
    return None if best == math.inf else (ax + dx * best, ay + dy * best)


def _cell_rect(lay: Layout, area: int) -> tuple[tuple[int, int], tuple[int, int]] | None:
    """The pixel rectangle of area ``area`` (``None`` off the 7x7 grid)."""
    if not 0 <= area < A.N_AREAS:
        return None
    return _area_rect(lay, area % 7, area // 7)


def _neighbours(area: int) -> list[int]:
    """The nine areas of the Moore neighbourhood of ``area``, in action order (-1 off
    the map)."""
    ax, ay = area % 7, area // 7
    out = []
    for dx, dy in A.MOORE_OFFSETS:
        x, y = ax + dx, ay + dy
        out.append(y * 7 + x if 0 <= x < 7 and 0 <= y < 7 else -1)
    return out


#: The least probability the policy layer writes beside its move (the rest show as heat).
POLICY_LABEL = 0.05


#: The percept layer's letter for each area category.
CATEGORY_LETTERS = {int(A.Category.OBSTACLE): "O", int(A.Category.PREDATOR): "P",
                    int(A.Category.EMPTY): "E"}  # fmt: skip


def _layers(img: np.ndarray, lay: Layout, frame: Frame, style: RenderStyle) -> None:
    """The brain at work: the actor's action probabilities as a heat over the nine areas
    (``policy``), the prey's percept of those areas (``percept``) and the planner's
    imagined rollouts (``planner``)."""
    unit = _line_unit(lay.map_size)
    scale = lay.font * 0.75
    if frame.policy and frame.decision_area >= 0:
        ax, ay = frame.decision_area % 7, frame.decision_area // 7
        side = frame.grid.side
        for (dx, dy), area, p in zip(A.MOORE_OFFSETS, _neighbours(frame.decision_area), frame.policy,
                                     strict=True):  # fmt: skip
            if p <= 0:
                continue
            text = f"{p:.0%}"
            w, h, _ = text_size(text, scale)
            rect = _cell_rect(lay, area)
            if rect is not None:  # a heat on the move's area, as strong as its probability
                (x0, y0), (x1, y1) = rect
                roi = img[y0 + unit : y1 - unit, x0 + unit : x1 - unit]
                alpha = 0.75 * p
                roi[:] = (roi * (1 - alpha) + np.array(style.model_free) * alpha).astype(np.uint8)
                if p >= POLICY_LABEL:
                    cv2.putText(img, text, (x1 - w - 3 * unit, y1 - 3 * unit), FONT, scale, style.map_label,
                                1, cv2.LINE_AA)  # fmt: skip
            elif p >= POLICY_LABEL:  # a move out of the arena: an arrow to the rim, labelled
                a = _px(lay, frame.grid, *A.area_centre(ax, ay, side))
                cx, cy = A.area_centre(ax + dx, ay + dy, side)
                b = _px(lay, frame.grid, min(max(cx, 0.0), side), min(max(cy, 0.0), side))
                cv2.arrowedLine(img, a, b, style.model_free, max(1, round(6 * unit * p)), cv2.LINE_AA,
                                tipLength=0.25)  # fmt: skip
                # the label beside the arrow's middle, inside the map
                mx, my = (a[0] + b[0]) // 2, (a[1] + b[1]) // 2
                edge = 4 * unit
                tx = min(max(mx + edge, lay.map_x + edge), lay.map_x + lay.map_size - w - edge)
                ty = min(max(my - edge, lay.map_y + h + edge), lay.map_y + lay.map_size - edge)
                cv2.putText(img, text, (tx, ty), FONT, scale, style.map_label, 1, cv2.LINE_AA)
    if frame.percept_cells and frame.decision_area >= 0:
        cells = _neighbours(frame.decision_area)
        for area, cat in zip(cells, frame.percept_cells, strict=True):
            rect = _cell_rect(lay, area)
            if rect is None:
                continue
            (x0, y0), _ = rect
            _, h, _ = text_size("O", scale * 1.3)
            cv2.putText(img, CATEGORY_LETTERS.get(cat, "?"), (x0 + 3 * unit, y0 + 3 * unit + h), FONT,
                        scale * 1.3, style.map_label, max(1, unit), cv2.LINE_AA)  # fmt: skip
        ax, ay = frame.decision_area % 7, frame.decision_area // 7
        (a0, _), (_, b1) = _area_rect(lay, max(ax - 1, 0), max(ay - 1, 0))
        (_, b0), (a1, _) = _area_rect(lay, min(ax + 1, 6), min(ay + 1, 6))
        cv2.rectangle(img, (a0 + unit, b0 + unit), (a1 - unit - 1, b1 - unit - 1), style.prey, 2 * unit)
    if frame.imagined:
        over = img.copy()
        grid = frame.grid
        for chosen, escaped, pts in sorted(frame.imagined, key=lambda r: r[0]):  # the chosen on top
            px = np.array([_px(lay, grid, x, y) for x, y in pts], np.int32)
            colour = style.model_based if chosen else style.map_label
            cv2.polylines(over, [px], False, colour, 2 * unit if chosen else unit, cv2.LINE_AA)
            if escaped:
                cv2.circle(over, tuple(px[-1]), 4 * unit, colour, unit, cv2.LINE_AA)
        img[:] = cv2.addWeighted(over, 0.6, img, 0.4, 0)


def _switch_note(img: np.ndarray, lay: Layout, frame: Frame, style: RenderStyle, rad: int,
                 at: tuple[int, int]) -> None:  # fmt: skip
    """The switch's note beside the prey (at pixel ``at``), in the new system's colour,
    kept on the map."""
    scale = lay.font
    w, h, base = text_size(frame.switch_label, scale)
    pad = max(2, round(3 * lay.font / 0.5))
    x, y = at
    x0 = min(max(x + 2 * rad, lay.map_x), lay.map_x + lay.map_size - w - 2 * pad)
    y0 = min(max(y - 2 * rad - h - 2 * pad, lay.map_y), lay.map_y + lay.map_size - h - base - 2 * pad)
    colour = style.system_colours[frame.system] if frame.system is not None else style.text
    cv2.rectangle(img, (x0, y0), (x0 + w + 2 * pad, y0 + h + base + 2 * pad), style.background, -1)
    cv2.rectangle(img, (x0, y0), (x0 + w + 2 * pad, y0 + h + base + 2 * pad), colour, 1)
    cv2.putText(img, frame.switch_label, (x0 + pad, y0 + pad + h), FONT, scale, colour, 1, cv2.LINE_AA)


def _put(
    img: np.ndarray, lay: Layout, name: str, text: str, colour: BGR, mult: float = 1.0
) -> None:
    """Write ``text`` into the box ``name`` (set smaller if it would not fit the box)."""
    box = lay.box(name)
    if box is None:
        return
    scale = lay.font * mult
    w, h, _ = text_size(text, scale)
    if w + 1 > box.w:
        scale *= (box.w - 1) / w
        h = text_size(text, scale)[1]
    cv2.putText(img, text, (box.x, box.y + 1 + h), FONT, scale, colour, 1, cv2.LINE_AA)


def _bar(img: np.ndarray, lay: Layout, name: str, frac: float, colour: BGR, edge: BGR) -> None:
    """A horizontal bar filled to ``frac`` (0..1) inside the box ``name``, vertically centred."""
    box = lay.box(name)
    if box is None:
        return
    bh = max(3, round(box.h * 0.6))
    y = box.y + (box.h - bh) // 2
    cv2.rectangle(img, (box.x, y), (box.x + box.w - 1, y + bh - 1), edge, 1)
    fill = round(max(0.0, min(1.0, frac)) * (box.w - 2))
    if fill > 0:
        cv2.rectangle(img, (box.x + 1, y + 1), (box.x + fill, y + bh - 2), colour, -1)


def _legend(img: np.ndarray, lay: Layout, style: RenderStyle) -> None:
    """The symbols and names of the prey, the predator, the prey's target, the predator's
    area, an obstacle area (hatched), the 7x7 areas' lines, the cut line of sight and
    the wheel-speed arrows, those the layout placed (each symbol on a free tile's
    colour, as on the map)."""
    for key, text in (*LEGEND, *LAYER_LEGEND):
        box = lay.box(f"legend_{key}")
        if box is None:
            continue
        x0, y0, s = box.x, box.y, box.w
        x1, y1 = x0 + s - 1, y0 + s - 1
        cv2.rectangle(img, (x0, y0), (x1, y1), style.free, -1)
        # the shapes reach 1.7 radii from their centre (the predator's tip), and half their
        # outline (r / 8 wide) beyond
        c, r = (x0 + s // 2, y0 + s // 2), max(1, int((s // 2 - 1) / 1.85))
        if key == "prey":
            _prey_shape(img, c, r, math.pi / 2, style.prey, style.prey_edge)
        elif key == "predator":
            _predator_shape(img, c, r, math.pi / 2, style.predator, style.predator_edge)
        elif key == "target":
            cv2.rectangle(img, (x0 + 1, y0 + 1), (x0 + s - 2, y0 + s - 2), style.prey, 1)
            cv2.drawMarker(img, c, style.prey, cv2.MARKER_CROSS, max(3, s // 2), 1)
        elif key == "area":
            cv2.rectangle(img, (x0 + 1, y0 + 1), (x0 + s - 2, y0 + s - 2), style.predator, 2)
        else:  # drawn into the symbol's own view, so that lines are clipped to it
            _legend_symbol(img[y0 : y1 + 1, x0 : x1 + 1], key, style)
        _put(img, lay, f"legend_{key}_text", text, style.text)


def _legend_symbol(roi: np.ndarray, key: str, style: RenderStyle) -> None:
    """The legend's symbol ``key`` of the 7x7 areas' hatching (``hatch``) and lines
    (``grid``), the robots drawn apart (``size``), the cut line of sight (``cut``) or the
    wheels (``wheels``), drawn into ``roi``, its square."""
    s = roi.shape[0]
    c, t = (s // 2, s // 2), max(1, s // 14)
    if key == "hatch":  # diagonal lines laid on at 60%, as on the map
        lines = roi.copy()
        for k in range(-s, s, max(3, s // 4)):
            cv2.line(lines, (k, s), (k + s, 0), style.hatch, max(1, s // 12), cv2.LINE_AA)
        roi[:] = cv2.addWeighted(lines, 0.6, roi, 0.4, 0)
    elif key == "grid":  # four areas' corners meeting
        cv2.line(roi, (c[0], 0), (c[0], s), style.grid_line, t, cv2.LINE_AA)
        cv2.line(roi, (0, c[1]), (s, c[1]), style.grid_line, t, cv2.LINE_AA)
    elif key == "size":  # the two markers shrunk to stay apart
        r = max(1, s // 7)
        _prey_shape(roi, (s // 2 - 2 * r, c[1]), r, 0.0, style.prey, style.prey_edge)
        _predator_shape(roi, (s // 2 + 2 * r, c[1]), r, math.pi, style.predator, style.predator_edge)
    elif key == "planner":  # two imagined paths, the move taken's in the planner's colour
        cv2.polylines(roi, [np.array([(1, s - 2), (s // 2, s // 3), (s - 2, s // 4)], np.int32)], False,
                      style.map_label, t, cv2.LINE_AA)  # fmt: skip
        cv2.polylines(roi, [np.array([(1, s - 2), (s // 2, 2 * s // 3), (s - 2, s // 2)], np.int32)], False,
                      style.model_based, 2 * t, cv2.LINE_AA)  # fmt: skip
    elif key == "policy":  # a move's area as heat
        roi[:] = (roi * 0.35 + np.array(style.model_free) * 0.65).astype(np.uint8)
    elif key == "percept":  # the 3x3 frame and a letter
        cv2.rectangle(roi, (1, 1), (s - 2, s - 2), style.prey, max(1, t))
        _, h, _ = text_size("O", s / 40)
        cv2.putText(roi, "O", (s // 4, s // 2 + h // 2), FONT, s / 40, style.map_label, 1, cv2.LINE_AA)
    elif key == "sight":  # the predator's line of sight, dashed while clear
        _dashed(roi, (0, c[1]), (s, c[1]), style.sight, t, max(2, s // 8))
    elif key == "cut":  # the line of sight from the left, cut at the centre
        cv2.line(roi, (0, c[1]), c, style.sight, t, cv2.LINE_AA)
        _dashed(roi, c, (s, c[1]), style.sight_rest, t, max(2, s // 8))
        cv2.drawMarker(roi, c, style.cut_mark, cv2.MARKER_TILTED_CROSS, max(4, s // 2), max(1, s // 10))
    else:  # the wheels: two arrows, as on a robot heading up
        for x in (s // 4, s - 1 - s // 4):
            cv2.arrowedLine(roi, (x, s - 1 - s // 6), (x, s // 6), style.wheel, _wheel_thickness(s // 2),
                            cv2.LINE_AA, tipLength=0.35)  # fmt: skip


def _hud(img: np.ndarray, lay: Layout, f: Frame, style: RenderStyle) -> None:
    simple = style.hud_preset == "simple"
    band = lay.hud_x == 0 and lay.hud_y == 0  # the band on top (else a side or bottom panel)
    cols, text, edge = style.system_colours, style.text, style.bar_edge
    names = SIMPLE_NAMES if simple else SYSTEM_NAMES
    fear_frac = min(1.0, abs(f.fear) / 5.0)
    sys_colour = cols[f.system] if f.system is not None else text
    sys_name = names[f.system] if f.system is not None else "-"
    clock = f"t {f.clock:.1f} s" if f.clock is not None else ""
    # the reward of the last decision: fear (-5 with the predator adjacent .. 0) or, with
    # the reward reversed, a positive reward (a green bar)
    word = "reward" if f.fear > 0 else "fear"
    _put(img, lay, "fear", f"{word} {_clip(f.fear, 99.0, 0):+.0f}", text)
    _bar(img, lay, "fear_bar", fear_frac, style.reward_bar if f.fear > 0 else style.fear_bar, edge)
    _put(img, lay, "clock", clock, text, 1.5 if simple and not band else 1.0)
    if not band:
        _put(img, lay, "episode", f"episode {f.episode}   step {f.step}", text)
        if f.status and f.status != "running":
            _put(img, lay, "status", STATUS_TEXT.get(f.status, f.status.replace("_", " ")),
                 style.status)  # fmt: skip
        if f.system is not None:
            _put(img, lay, "system", sys_name, sys_colour, 1.5)
        if not simple:
            for k in range(3):
                _bar(img, lay, f"share{k}_bar", f.shares[k], cols[k], edge)
                _put(img, lay, f"share{k}_pct", f"{f.shares[k]:4.0%}", text)
            _put(img, lay, "d_pos", f"d_pos {_clip(f.d_pos):+7.2f}", text)
            _bar(img, lay, "d_pos_bar", f.d_pos / 3.0, style.d_pos_bar, edge)
            _put(img, lay, "d_neg", f"d_neg {_clip(f.d_neg):+7.2f}", text)
            _bar(img, lay, "d_neg_bar", -f.d_neg / 10.0, style.d_neg_bar, edge)
        if f.reliability is not None and not simple:  # the reliability-based arbitrator (Lee et al. 2014)
            for name, value, colour in zip(
                ("P_MB", "chi_MB", "chi_MF"), f.reliability, (cols[2], cols[2], cols[1]), strict=True
            ):
                _put(img, lay, name, f"{name} {_clip(value):5.2f}", text)
                _bar(img, lay, f"{name}_bar", value, colour, edge)
    else:  # the band on top
        _put(img, lay, "episode", f"ep {f.episode}  step {f.step}  {clock}", text)
        _put(img, lay, "system", sys_name, sys_colour, 1.2)
        signals = f"d_pos {_clip(f.d_pos, 99.9, 1):+.1f} d_neg {_clip(f.d_neg, 99.9, 1):+.1f}"
        if f.reliability is not None:
            p_mb, c_mb, c_mf = f.reliability
            signals = f"P_MB {p_mb:.2f} chiMB {c_mb:.2f} chiMF {c_mf:.2f}"
        _put(img, lay, "signals", signals, text)
        box = lay.box("share_stack")
        if box is not None:
            bx = box.x
            for k in range(3):  # stacked share bar
                seg = min(round(f.shares[k] * box.w), box.x + box.w - bx)
                if seg > 0:
                    cv2.rectangle(img, (bx, box.y), (bx + seg - 1, box.y + box.h - 1), cols[k], -1)
                bx += seg
    _timeline(img, lay, f, style)


def _hud_static(img: np.ndarray, lay: Layout, style: RenderStyle) -> None:
    """The HUD's parts that every frame of a layout shares, drawn once into the static
    frame: the label, the titles, the systems' names and the legend."""
    text, cols = style.text, style.system_colours
    simple = style.hud_preset == "simple"
    if lay.label:
        _put(img, lay, "label", lay.label, text)
    _put(img, lay, "control_title", "in control:", text)
    _put(img, lay, "timeline_title", "who chose each move, and the fear" if simple
         else "timeline: system, reward", text)  # fmt: skip
    _put(img, lay, "shares_title", "share of steps so far", text)
    for k in range(3):
        _put(img, lay, f"share{k}_name", SYSTEM_NAMES[k], cols[k])
    _put(img, lay, "filters_title", "surprise filters, Eq. 4", text)
    _put(img, lay, "reliability_title", "reliability, Lee et al.", text)
    if style.legend:
        _legend(img, lay, style)


#: Short names of the systems, for the timeline's switch labels.
SHORT_NAMES = ("Pav", "MF", "MB")


#: The systems in plain words (the simple HUD, for lay audiences).
SIMPLE_NAMES = ("reflex (Pavlovian)", "habit (model-free)", "planning (model-based)")


#: The size of the rewards the timeline's trace spans: fear -5..0 below its zero line at
#: the top, a reversed reward 0..5 above its zero line at the bottom.
_TRACE_RANGE = 5.0


def _timeline(img: np.ndarray, lay: Layout, f: Frame, style: RenderStyle) -> None:
    """The episode so far along its decision limit: a strip coloured by the system that
    chose each decision, with a mark and a short label where control switched, and above
    it the reward of each decision as a trace (fear down from a zero line at the top, a
    reversed reward up from one at the bottom, 5 the full height), so that two panels
    that earn differently look different."""
    box = lay.box("timeline")
    if box is None or f.horizon <= 0:
        return
    cols = style.system_colours
    strip = max(2, round(box.h * 0.3))
    top, bottom = box.y, box.y + box.h - 1
    sy = bottom - strip + 1  # the strip's top
    cv2.rectangle(img, (box.x, top), (box.x + box.w - 1, bottom), (90, 90, 90), 1)
    per = (box.w - 2) / f.horizon
    thick = max(1, round(lay.font / 0.5))
    reversed_ = f.fear > 0 or any(r > 0 for _, r in f.history)
    inset = 2 + thick  # the trace's line stays inside the box
    span = sy - top - 2 * inset
    zero, span = (sy - inset, -span) if reversed_ else (top + inset, span)
    pts = []
    label_end = -(10**6)
    scale = lay.font * 0.8
    for i, (system, reward) in enumerate(f.history[: f.horizon]):
        x0 = box.x + 1 + round(i * per)
        x1 = max(x0, box.x + round((i + 1) * per))
        cv2.rectangle(img, (x0, sy), (x1, bottom - 1), cols[system], -1)
        r = max(-_TRACE_RANGE, min(_TRACE_RANGE, reward)) if math.isfinite(reward) else 0.0
        pts.append(((x0 + x1) // 2, round(zero + abs(r) / _TRACE_RANGE * span)))
        if i > 0 and system != f.history[i - 1][0]:  # a switch: a mark, and its label if room
            cv2.rectangle(img, (x0, top + 1), (min(x0 + thick - 1, box.x + box.w - 2), bottom - 1),
                          cols[system], -1)  # fmt: skip
            w, h, _ = text_size(SHORT_NAMES[system], scale)
            if x0 + 2 >= label_end and x0 + 2 + w < box.x + box.w and h + 2 < sy - top:
                cv2.putText(img, SHORT_NAMES[system], (x0 + 2, top + 1 + h), FONT, scale,
                            cols[system], 1, cv2.LINE_AA)  # fmt: skip
                label_end = x0 + 2 + w + 3
    if len(pts) >= 2:
        cv2.polylines(img, [np.array(pts, np.int32)], False, style.text, thick, cv2.LINE_AA)
    elif pts:
        cv2.circle(img, pts[0], 1, style.text, -1)


def _badge(img: np.ndarray, lay: Layout, text: str, style: RenderStyle) -> None:
    """The video's speed in the map's top right corner, on a dark box."""
    scale = lay.font * 0.9
    pad = max(2, round(4 * lay.font / 0.5))
    w, h, base = text_size(text, scale)
    w = min(w, lay.map_size - 4 * pad)
    x1, y0 = lay.map_x + lay.map_size - pad, lay.map_y + pad
    x0 = x1 - w - 2 * pad
    cv2.rectangle(img, (x0, y0), (x1, y0 + h + base + 2 * pad), style.background, -1)
    _, tw = text, text_size(text, scale)[0]
    k = scale * min(1.0, w / max(tw, 1))
    cv2.putText(img, text, (x0 + pad, y0 + pad + h), FONT, k, style.text, 1, cv2.LINE_AA)


def _clip(v: float, limit: float = 999.99, digits: int = 2) -> float:
    """``v`` within +-``limit``, rounded to the digits shown (+0.0 for a tiny negative, so
    the HUD never shows "-0.0"); 0 for NaN."""
    return round(max(-limit, min(limit, v)), digits) + 0.0 if math.isfinite(v) else 0.0


@dataclass(frozen=True)
class Card:
    """Where an outcome card goes on the map (:func:`card_layout`): its box ``x0..x1`` x
    ``y0..y1`` (pixels, ends excluded) and its lines, each with its font scale and size
    (width, height above the baseline), centred on ``cx``, ``gap`` px apart."""

    x0: int
    y0: int
    x1: int
    y1: int
    cx: int
    gap: int
    lines: tuple[str, ...]
    scales: tuple[float, ...]
    sizes: tuple[tuple[int, int], ...]


def hud_font(lay: Layout, style: RenderStyle) -> float:
    """The HUD's font scale (:attr:`robotsim.layout.Layout.font`: set smaller where the HUD
    would not fit), or in a frame drawn without a HUD the one its HUD would have;
    :func:`robotsim.layout.text_scale`'s where no HUD fits. Text on the map is set
    relative to it (an outcome card's first line at twice this, its others at 1.3
    times, before fitting them to the map; the scale bar's label at 0.9 times), so a
    large ``font_scale`` grows them only as far as it grows the HUD."""
    if not lay.boxes and not style.hud:
        lay = layout(dataclasses.replace(style, hud=True))
    return lay.font if lay.boxes else text_scale(style)


def card_layout(lay: Layout, lines: tuple[str, ...], style: RenderStyle,
                avoid: tuple[tuple[int, int, int], ...] = ()) -> Card:  # fmt: skip
    """An outcome card's place and text (:class:`Card`): the lines at 1.3 times
    :func:`hud_font`, the first at twice it; set smaller where the widest would pass 90% of the map's width (or
    the first line broken after its colon, where it would shrink below 80%); the box is
    sized to the text, kept inside the map and placed where it covers none of the
    ``avoid`` circles (the robots: x, y, radius in px) if it can: the map's centre, else
    higher or lower."""
    font = cv2.FONT_HERSHEY_SIMPLEX
    base = hud_font(lay, style)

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
    return Card(x0, y0, x1, y0 + height, cx, gap, tuple(lines), tuple(scales), tuple(sizes))


def _card(img: np.ndarray, lay: Layout, lines: tuple[str, ...], style: RenderStyle,
          avoid: tuple[tuple[int, int, int], ...] = ()) -> None:  # fmt: skip
    """An outcome card (:func:`card_layout`): the lines centred on a dark box over the map."""
    c = card_layout(lay, lines, style, avoid)
    roi = img[c.y0 : c.y1, c.x0 : c.x1]
    roi[:] = (roi * 0.25 + np.array(style.colour("card_box")) * 0.75).astype(np.uint8)
    cv2.rectangle(img, (c.x0, c.y0), (c.x1 - 1, c.y1 - 1), style.colour("card_edge"), 2)
    y, ink = c.y0 + c.gap, style.colour("card_text")
    for text, sc, (w, h) in zip(c.lines, c.scales, c.sizes, strict=True):
        y += h
        cv2.putText(img, text, (c.cx - w // 2, y), FONT, sc, ink, 2, cv2.LINE_AA)
        y += c.gap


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
    warn_undrawable(title, "the title")
    for line in lines:
        warn_undrawable(line, "the title card's line")
    img = np.full((h, w, 3), style.background, dtype=np.uint8)
    base = text_scale(style)
    title_rows, title_scale = _title_lines(title, base * 3.0, 0.9 * w)
    texts = [(t, title_scale, 2, style.colour("title")) for t in title_rows]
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
        if getattr(world, "pose_faults", False) and world.prey is not None:
            gx, gy, gh = world.fix_of(world.prey)
            if math.hypot(gx - prey.x, gy - prey.y) > 1e-3 or abs(gh - world.prey.pose()[2]) > 1e-3:
                hud.setdefault("ghost", Robot(gx, gy, gh, None, ph.prey.radius, ph.prey.max_wheel_speed))
        if getattr(world, "physics", None) is not None and world.physics.faults and world.prey is not None:
            hud.setdefault("faults", tuple(f"{kind.replace('_', ' ')} since {t:g} s"
                                           for kind, t in world.active_faults()))  # fmt: skip
            hud.setdefault("clock", float(world.state.clock[0]) * world.physics.ctrl_dt)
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


def render_rgb(world: Any, size: int = 480, **fields: Any) -> np.ndarray:
    """RGB image of a world without HUD (Gymnasium's ``rgb_array``); ``fields``: frame
    fields beside the world's (e.g. ``others``, the other predators)."""
    style = _env_style(size)
    return cv2.cvtColor(render(frame_of(world, **fields), style), cv2.COLOR_BGR2RGB)


@functools.lru_cache(maxsize=4)
def _env_style(size: int) -> RenderStyle:
    return RenderStyle(width=size, height=size, hud=False, trail=0)


def map_picture(grid: HexGrid, size: int = 640, style: RenderStyle | None = None) -> np.ndarray:
    """A map with its 7x7 areas, each labelled with its category (O obstacle, E empty) and fraction."""

    style = style or RenderStyle()
    warn_undrawable(grid.map.name, "the map's name")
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
            style.map_label,
            1,
            cv2.LINE_AA,
        )
    cv2.putText(img, f"{grid.map.name}: O = obstacle area (>= 20% obstacle tiles), E = empty", (6, 14),
                FONT, 0.4 * size / 480, style.map_label, 1, cv2.LINE_AA)  # fmt: skip
    return img
