"""Where everything goes in a frame: the map's square and every HUD element's box.

A small text layout engine: from the frame size, the style's ``font_scale`` and what the
HUD shows, :func:`layout` places the map and the HUD's boxes (a side panel when the
frame is much wider than tall, a panel below the map for portrait frames, a band on
top otherwise), setting the text smaller where it would not fit, so that no two boxes
overlap and none leaves the frame (tested over a ladder of sizes).
"""

from __future__ import annotations

import functools
import math
import unicodedata
import warnings
from dataclasses import dataclass

import cv2
import numpy as np

from robotsim.style import RenderStyle

FONT = cv2.FONT_HERSHEY_SIMPLEX


#: The longest values the HUD's numbers take; the layout reserves their width, so the
#: layout stays put while the numbers change.
TEMPLATES = {
    "episode": "episode 99999   step 99999",
    "clock": "t 9999.9 s",
    "status": "escaped anyway: out of reach",
    "fear": "reward -99",
    "system": "model-based",
    "pct": "100%",
    "signal": "chi_MB +999.99",
    "band_head": "ep 99999  step 99999  t 9999.9 s",
    "simple_system": "planning (model-based)",
    "band_signals": "P_MB 0.00 chiMB 0.00 chiMF 0.00",
}


#: The HUD's words for an episode's end (``Frame.status`` holds the termination's
#: label, or these words themselves).
STATUS_TEXT = {"escaped_hidden": "escaped: hidden", "escaped_distance": "escaped: out of reach",
               "timeout": "time-out"}  # fmt: skip


#: The legend's entries, in order: (key, words). Those of the 7x7 areas are shown with
#: the areas (``show_areas``), the target's with it (``show_target``) and the wheel
#: speeds' in the physics world (:func:`legend_entries`).
LEGEND = (("prey", "prey"), ("predator", "predator"), ("size", "drawn enlarged, smaller when close"),
          ("target", "prey's target"),
          ("area", "predator's area"), ("hatch", "obstacle area"), ("grid", "7x7 areas"),
          ("cut", "sight cut"), ("wheels", "wheel speeds"))  # fmt: skip


#: The legend's entries of the brain's layers (``VideoConfig.show``) that need one.
LAYER_LEGEND = (("planner", "planner's imagined paths"), ("policy", "habit's odds of each move"),
                ("percept", "what the prey perceives: O P E"), ("sight", "line of sight"))  # fmt: skip


def legend_entries(style: RenderStyle, wheels: bool = False, layers: tuple[str, ...] = ()
                   ) -> tuple[tuple[str, str], ...]:  # fmt: skip
    """The :data:`LEGEND` entries a frame of this style shows, then those of the brain's
    ``layers`` drawn (:data:`LAYER_LEGEND`) (``wheels``: the robots have
    wheel-speed arrows, the physics world)."""
    hide = {"area", "hatch", "grid"} if not style.show_areas else set()
    hide |= {"target"} if not style.show_target else set()
    hide |= {"wheels"} if not wheels else set()
    return (*((k, t) for k, t in LEGEND if k not in hide),
            *((k, t) for k, t in LAYER_LEGEND if k in layers))  # fmt: skip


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


def text_size(text: str, scale: float, thickness: int = 1) -> tuple[int, int, int]:
    """Width, height above the baseline and depth below it of ``text`` (pixels); the
    depth is the font's deepest descender, whatever the text, so rows line up."""
    (w, h), _ = cv2.getTextSize(text, FONT, scale, thickness)
    _, base = cv2.getTextSize("gjpqy_", FONT, scale, thickness)
    return w, h, base


class UndrawableTextWarning(UserWarning):
    """A title, label or card holds characters the frames' font cannot draw."""


@functools.lru_cache(maxsize=4096)
def _drawable(ch: str) -> bool:
    """Whether OpenCV's font draws the character ``ch`` (not as the '?' it puts for
    characters it has no glyph for, nor as nothing for a control character)."""
    if " " <= ch <= "~":
        return True
    if unicodedata.category(ch) == "Cc":  # a newline or a tab: not a line break, nothing
        return False

    def ink(text: str) -> np.ndarray:
        img = np.zeros((40, 200), np.uint8)
        cv2.putText(img, text, (4, 30), FONT, 0.8, 255, 1, cv2.LINE_8)
        return img

    glyph = ink(ch)  # OpenCV 4 puts a '?' per byte of UTF-8, OpenCV 5 one per character
    return not any(np.array_equal(glyph, ink("?" * n)) for n in {1, len(ch.encode())})


def undrawable(text: str) -> str:
    """The characters of ``text`` that the frames' font cannot draw, each once, in order
    (``""``: all drawable). OpenCV's Hershey fonts draw ASCII 32..126 only and a '?' for
    anything else (OpenCV 5 draws accented Latin letters and more, but no CJK); the test
    is made with the OpenCV installed."""
    if text.isascii() and text.isprintable():
        return ""
    return "".join(dict.fromkeys(ch for ch in text if not _drawable(ch)))


_WARNED: set[str] = set()


def warn_undrawable(text: str, what: str = "text") -> str:
    """:func:`undrawable`'s characters of ``text`` (``what`` names it: "the title"), with
    an :class:`UndrawableTextWarning` the first time a text is checked (once per text,
    wherever it is drawn), so that a title drawn as ``???`` comes as no surprise."""
    bad = undrawable(text)
    if bad and text not in _WARNED:
        _WARNED.add(text)
        warnings.warn(
            f"{what} {text!r}: the frames' font cannot draw {bad!r}, which would show as '?' "
            "(OpenCV's Hershey font draws ASCII only; OpenCV 5's a few more, not these): "
            "write it in ASCII, a transliteration ('Tokyo' for '\u6771\u4eac')",
            UndrawableTextWarning,
            stacklevel=2,
        )
    return bad


# A HUD element before placement: (name, kind, text or "", size multiplier). Kinds:
# "text" (measured), "bar" (takes the row's free width), "plot" (the same, ``mult`` text
# lines high), "swatch" (a legend symbol).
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
            w, h, base = text_size(text, f * mult)
            sizes.append((w + 1, h + base + 3))  # 1 px above and 2 below for antialiasing
        else:
            th = text_size("Ag", f)[1]
            side = round(th * 1.5) + 2
            if kind == "plot":
                sizes.append((0, round(mult * (th + 2))))
            else:
                sizes.append((side, side) if kind == "swatch" else (0, th + 2))
    bars = sum(1 for it in items if it[1] in ("bar", "plot"))
    fixed = sum(w for w, _ in sizes) + gap * (len(items) - 1)
    free = width - fixed
    min_bar = max(8, round(60 * f))
    if (bars and free < bars * min_bar) or (not bars and free < 0):
        return None
    row_h = max(h for _, h in sizes)
    boxes, x = [], x0
    for (name, kind, _, _), (w, h) in zip(items, sizes, strict=True):
        if kind in ("bar", "plot"):
            w = free // bars
        boxes.append(Box(name, x, y0 + (row_h - h) // 2, w, h))
        x += w + gap
    return boxes, row_h


def _flow_boxes(
    groups: list[list[_Item]], x0: int, y0: int, width: int, f: float
) -> tuple[list[Box], int] | None:
    """Legend groups (a symbol and its name) placed in rows ``width`` wide: each in the
    first row with room for it (so a short one fills a gap an earlier row left), rows
    added as needed."""
    gap = max(4, round(24 * f))
    placed = []
    for group in groups:
        laid = _row_boxes(group, 0, 0, 10**6, f)
        assert laid is not None
        gb, gh = laid
        gw = gb[-1].x + gb[-1].w
        if gw > width:
            return None
        placed.append((gb, gw, gh))
    rows: list[list[int]] = []
    used: list[int] = []  # each row's width so far
    for i, (_, gw, _) in enumerate(placed):
        r = next((r for r, u in enumerate(used) if u + gap + gw <= width), None)
        if r is None:
            rows.append([i])
            used.append(gw)
        else:
            rows[r].append(i)
            used[r] += gap + gw
    boxes: list[Box] = []
    y = y0
    for k, row in enumerate(rows):
        if k:
            y += max(2, round(6 * f))
        x = x0
        for i in row:
            gb, gw, _ = placed[i]
            boxes += [Box(b.name, b.x + x, b.y + y, b.w, b.h) for b in gb]
            x += gw + gap
        y += max(placed[i][2] for i in row)
    return boxes, y - y0


def _legend_groups(style: RenderStyle, wheels: bool, layers: tuple[str, ...] = ()) -> list[list[_Item]]:
    return [[(f"legend_{k}", "swatch", "", 1.0), (f"legend_{k}_text", "text", t, 1.0)]
            for k, t in legend_entries(style, wheels, layers)]  # fmt: skip


def fit_label(label: str, f: float, width: int) -> str:
    """``label`` as it fits ``width`` pixels at font scale ``f`` (shortened with "...")."""
    if text_size(label, f)[0] <= width:
        return label
    while label and text_size(label + "...", f)[0] > width:
        label = label[:-1]
    return label + "..." if label else ""


#: The timeline's height, in text lines.
TIMELINE_LINES = 2.5


def _side_rows(label: str, reliability: bool, preset: str = "full") -> list[list[_Item] | float]:
    """The side panel's rows, top to bottom; a float is a vertical gap in line heights."""
    T = TEMPLATES
    rows: list[list[_Item] | float] = []
    if label:
        rows.append([("label", "text", label, 1.0)])
    if preset == "simple":  # for lay audiences: who is in control, fear, a clock
        return [
            *rows,
            [("clock", "text", T["clock"], 1.5)],
            [("status", "text", T["status"], 1.0)],
            0.6,
            [("control_title", "text", "in control:", 1.0)],
            [("system", "text", T["simple_system"], 1.5)],
            0.6,
            [("fear", "text", T["fear"], 1.0), ("fear_bar", "bar", "", 1.0)],
            0.6,
            [("timeline_title", "text", "who chose each move, and the fear", 1.0)],
            [("timeline", "plot", "", TIMELINE_LINES)],
        ]
    rows += [
        [("episode", "text", T["episode"], 1.0)],
        [("clock", "text", T["clock"], 1.0)],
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
    rows += [0.6, [("timeline_title", "text", "timeline: system, reward", 1.0)],
             [("timeline", "plot", "", TIMELINE_LINES)]]
    rows += [0.6, [("filters_title", "text", "surprise filters, Eq. 4", 1.0)]]
    for name in ("d_pos", "d_neg"):
        rows.append([(name, "text", T["signal"], 1.0), (f"{name}_bar", "bar", "", 1.0)])
    if reliability:
        rows += [0.6, [("reliability_title", "text", "reliability, Lee et al.", 1.0)]]
        for name in ("P_MB", "chi_MB", "chi_MF"):
            rows.append([(name, "text", T["signal"], 1.0), (f"{name}_bar", "bar", "", 1.0)])
    return rows


def _panel_boxes(
    style: RenderStyle, f: float, label: str, reliability: bool, wheels: bool,
    px: int, py: int, pw: int, ph: int, columns: int = 1, layers: tuple[str, ...] = (),
) -> tuple[list[Box], str] | None:  # fmt: skip
    """The full HUD's rows (:func:`_side_rows` and the legend) in the panel at ``(px, py)``
    of ``pw`` x ``ph`` pixels, in one or two ``columns`` (the rows split at the gap
    nearest their middle; the legend below across the panel), with the label as it fits;
    ``None`` when they do not fit."""
    pad = max(4, round(16 * f))
    vgap = max(1, round(6 * f))
    line = text_size("Ag", f)[1] + text_size("Ag", f)[2] + vgap
    col_w = (pw - (columns + 1) * pad) // columns
    label = fit_label(label, f, col_w)
    rows = _side_rows(label, reliability, style.hud_preset)
    parts = [rows] if columns == 1 else _halves(rows)
    boxes: list[Box] = []
    bottom = py + pad
    for c, part in enumerate(parts):
        x, y = px + pad + c * (col_w + pad), py + pad
        for row in part:
            if isinstance(row, float):
                y += round(row * line)
                continue
            placed = _row_boxes(row, x, y, col_w, f)
            if placed is None:
                return None
            boxes += placed[0]
            y += placed[1] + vgap
        bottom = max(bottom, y)
    y = bottom
    if style.legend:
        y += round(0.6 * line)
        flow = _flow_boxes(_legend_groups(style, wheels, layers), px + pad, y, pw - 2 * pad, f)
        if flow is None:
            return None
        boxes += flow[0]
        y += flow[1]
    if y + pad > py + ph:
        return None
    return boxes, label


def _halves(rows: list[list[_Item] | float]) -> list[list[list[_Item] | float]]:
    """The rows in two columns, split at the gap (a float row) nearest their middle."""
    gaps = [i for i, r in enumerate(rows) if isinstance(r, float)]
    if not gaps:
        return [rows]
    cut = min(gaps, key=lambda i: abs(2 * i - len(rows)))
    return [rows[:cut], rows[cut + 1 :]]


def _try_layout(
    style: RenderStyle, f: float, label: str, reliability: bool, wheels: bool,
    layers: tuple[str, ...] = (),
) -> Layout | None:
    """The layout at font scale ``f``, or ``None`` when the HUD does not fit."""
    w, h = style.width, style.height
    pad = max(4, round(16 * f))
    vgap = max(1, round(6 * f))
    if w - h >= 220:  # a side panel right of the map
        panel = _panel_boxes(style, f, label, reliability, wheels, h, 0, w - h, h, layers=layers)
        if panel is None:
            return None
        m = map_margin(style, h)
        return Layout(m, m, h - 2 * m, h, 0, w - h, h, f, tuple(panel[0]), panel[1], m)
    if h - w >= 220:  # a portrait frame: the panel below the map, else the band on top
        panel = _panel_boxes(style, f, label, reliability, wheels, 0, w, w, h - w, layers=layers)
        if panel is None:  # two columns, if the rows do not fit in one
            panel = _panel_boxes(style, f, label, reliability, wheels, 0, w, w, h - w, columns=2,
                                 layers=layers)  # fmt: skip
        if panel is not None:
            m = map_margin(style, w)
            return Layout(m, m, w - 2 * m, 0, w, w, h - w, f, tuple(panel[0]), panel[1], m)
    # a band on top of the map
    T = TEMPLATES
    inner = w - 2 * pad
    label = fit_label(label, f, max(0, inner // 3))
    simple = style.hud_preset == "simple"
    rows: list[list[_Item]] = [
        [("clock" if simple else "episode", "text", T["clock" if simple else "band_head"], 1.0)]
        + ([("label", "text", label, 1.0)] if label else [])
        + [("system", "text", T["simple_system" if simple else "system"], 1.2)],
        [("fear", "text", T["fear"], 1.0), ("fear_bar", "bar", "", 1.0)]
        + ([] if simple else [("signals", "text", T["band_signals"] if reliability
                               else "d_pos +99.9 d_neg -99.9", 1.0)]),
        [("timeline", "plot", "", 2.0)],
    ]  # fmt: skip
    boxes = []
    y = pad // 2
    for row in rows:
        placed = _row_boxes(row, pad, y, inner, f)
        if placed is None:
            return None
        boxes += placed[0]
        y += placed[1] + vgap
    if not simple:
        stack_h = max(3, round(10 * f))
        boxes.append(Box("share_stack", pad, y, inner, stack_h))
        y += stack_h + vgap
    if style.legend:
        flow = _flow_boxes(_legend_groups(style, wheels, layers), pad, y, inner, f)
        if flow is None:
            return None
        boxes += flow[0]
        y += flow[1]
    band = y + pad // 2
    if band > 0.3 * h:
        return None
    side = min(w, h - band)
    m = map_margin(style, side)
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
def layout(
    style: RenderStyle, label: str = "", reliability: bool = False, wheels: bool = False,
    layers: tuple[str, ...] = (),
) -> Layout:
    """Where the map and the HUD's elements go in a frame of this style (see :class:`Layout`).

    ``label`` is the HUD's free text, ``reliability`` whether the reliability-based
    arbitrator's rows are shown and ``wheels`` whether the legend names the wheel-speed
    arrows (the physics world's), ``layers`` the brain's layers the legend explains
    (:data:`LAYER_LEGEND`); all change what must fit. The font scale is
    :func:`text_scale`'s. Where the HUD does not fit at that scale its
    text is set at the largest scale that fits, to 1% (found on fixed ladders, so a larger
    ``font_scale`` never gives text more than 1% smaller); a frame too small for any
    legible HUD draws the map alone.
    """
    w, h = style.width, style.height
    if style.hud:
        want = text_scale(style)
        lay = _try_layout(style, want, label, reliability, wheels, layers)
        if lay is not None:
            return lay
        # The largest scale that fits, on fixed ladders (so that a larger ``want`` never
        # ends smaller): down a coarse ladder of 8% steps to the first that fits, then up
        # in 1% steps while it still fits. (The fit is not monotone in the scale, since the
        # label is shortened and the legend wraps to fit; fixed ladders keep the result
        # monotone in ``want``.)
        k = math.floor(math.log(want / _MIN_FONT) / math.log(1.08)) if want > _MIN_FONT else -1
        while k >= 0:
            lay = _try_layout(style, _MIN_FONT * 1.08**k, label, reliability, wheels, layers)
            if lay is not None:
                f = _MIN_FONT * 1.08**k
                for _ in range(8):
                    up = (_try_layout(style, f * 1.01, label, reliability, wheels, layers)
                          if f * 1.01 < want else None)  # fmt: skip
                    if up is None:
                        break
                    f, lay = f * 1.01, up
                return lay
            k -= 1
    side = min(w, h)
    m = map_margin(style, side)
    return Layout((w - side) // 2 + m, (h - side) // 2 + m, side - 2 * m, margin=m)


def map_margin(style: RenderStyle, side: int) -> int:
    """The margin around a map in a ``side`` px square: a robot at the rim, drawn at
    least 1.5% of the map's width in radius times ``robot_scale``, reaches 1.7 radii
    (the predator's tip) plus its outline beyond its centre."""
    r = 0.015 * style.robot_scale
    return math.ceil(side * 1.9 * r / (1 + 2 * 1.9 * r)) + 1
