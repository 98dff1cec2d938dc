"""Off-screen OpenCV rendering: a pure function of a read-only snapshot -> BGR frame.

The static map layer (tiles, obstacles) is drawn once per (grid, size) and reused;
each frame copies it and draws the agents. Colours follow the paper's Fig. 2:
blue free tiles, grey obstacles, yellow prey, black predator.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import cv2
import numpy as np

from robotsim.hexgrid import HexGrid

# BGR colours (Fig. 2 of the paper).
FREE = (200, 120, 40)
OBSTACLE = (128, 128, 128)
PREY = (0, 220, 255)
PREDATOR = (0, 0, 0)
EDGE = (150, 90, 30)


@dataclass(frozen=True)
class HexSnapshot:
    """What a frame of the hex world shows: the grid and the two agents' tiles."""

    grid: HexGrid
    prey_tile: int
    predator_tile: int


def _hex_corners(grid: HexGrid, scale: float, height: int) -> np.ndarray:
    """Pixel corners ``(n, 6, 2)`` of every tile (y flipped so +y is up)."""
    angles = np.deg2rad(30.0 + 60.0 * np.arange(6))
    cx = grid.centres[:, 0:1] + grid.size * np.cos(angles)[None, :]
    cy = grid.centres[:, 1:2] + grid.size * np.sin(angles)[None, :]
    px = cx * scale
    py = height - cy * scale
    return np.round(np.stack([px, py], axis=2) * 16).astype(np.int32)  # 4 fractional bits


@functools.lru_cache(maxsize=16)
def static_layer(grid: HexGrid, size: int) -> np.ndarray:
    """The map drawn once: free tiles blue, obstacle tiles grey (read-only BGR image)."""
    scale = size / grid.side
    img = np.full((size, size, 3), 255, dtype=np.uint8)
    corners = _hex_corners(grid, scale, size)
    for mask, colour in ((~grid.obstacle, FREE), (grid.obstacle, OBSTACLE)):
        polys = list(corners[mask])
        if polys:
            cv2.fillPoly(img, polys, colour, lineType=cv2.LINE_AA, shift=4)
    if scale * grid.size > 4:
        cv2.polylines(img, list(corners), True, EDGE, 1, lineType=cv2.LINE_AA, shift=4)
    img.setflags(write=False)
    return img


def render_hex(snapshot: HexSnapshot, size: int = 480) -> np.ndarray:
    """A BGR frame of the hex world: the static layer plus the prey and predator tiles."""
    grid = snapshot.grid
    img = static_layer(grid, size).copy()
    corners = _hex_corners(grid, size / grid.side, size)
    cv2.fillPoly(img, [corners[snapshot.predator_tile]], PREDATOR, lineType=cv2.LINE_AA, shift=4)
    cv2.fillPoly(img, [corners[snapshot.prey_tile]], PREY, lineType=cv2.LINE_AA, shift=4)
    return img


def render_hex_rgb(world: object, size: int = 480) -> np.ndarray:
    """RGB frame of a :class:`~robotsim.hexworld.HexWorld` (for Gymnasium's ``rgb_array``)."""
    snap = HexSnapshot(world.grid, world.prey, world.predator)  # type: ignore[attr-defined]
    return cv2.cvtColor(render_hex(snap, size), cv2.COLOR_BGR2RGB)


def render_rgb(world: object, size: int = 480) -> np.ndarray:
    """RGB frame of either world (hex tiles, or the physics robots drawn on the tiles)."""
    if hasattr(world, "robot_states"):
        grid = world.grid  # type: ignore[attr-defined]
        img = static_layer(grid, size).copy()
        scale = size / grid.side
        prey, pred = world.robot_states()
        phys = world.physics  # type: ignore[attr-defined]
        for state, radius, colour in (
            (pred, phys.predator.radius, PREDATOR),
            (prey, phys.prey.radius, PREY),
        ):
            c = (round(state.x * scale), round(size - state.y * scale))
            cv2.circle(img, c, max(2, int(radius * scale)), colour, -1, lineType=cv2.LINE_AA)
        return cv2.cvtColor(img, cv2.COLOR_BGR2RGB)
    return render_hex_rgb(world, size)
