"""Property tests (hypothesis) of the hex grid and the areas, plus table-driven checks."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from robotsim import areas as A
from robotsim import hex_grid, load_map
from robotsim.hexworld import world_tables

GRID = hex_grid(load_map("paper"))
TILES = st.integers(0, GRID.n_tiles - 1)
FREE = st.sampled_from(GRID.free_tiles.tolist())


@given(TILES)
def test_pose_of_tile_centre_is_that_tile(tile: int) -> None:
    x, y = GRID.centres[tile]
    assert GRID.pose_to_tile(float(x), float(y)) == tile


@given(TILES, st.floats(0, 0.999), st.floats(0, 2 * math.pi))
def test_pose_near_centre_maps_to_that_tile(tile: int, frac: float, angle: float) -> None:
    # Any point within the hexagon's inscribed circle belongs to the tile.
    r = frac * GRID.width / 2
    x, y = GRID.centres[tile] + r * np.array([math.cos(angle), math.sin(angle)])
    assert GRID.pose_to_tile(float(x), float(y)) == tile


@given(st.floats(0, 10.0), st.floats(0, 10.0))
def test_pose_maps_to_nearest_centre(x: float, y: float) -> None:
    tile = GRID.pose_to_tile(x, y)
    d2 = (GRID.centres[:, 0] - x) ** 2 + (GRID.centres[:, 1] - y) ** 2
    assert d2[tile] <= d2.min() + 1e-9


@given(TILES)
def test_inner_tile_has_six_equidistant_neighbours(tile: int) -> None:
    nb = GRID.neighbours[tile]
    if (nb < 0).any():
        return  # a rim tile
    d = np.linalg.norm(GRID.centres[nb] - GRID.centres[tile], axis=1)
    assert np.allclose(d, GRID.width)
    assert len(set(nb.tolist())) == 6


@given(FREE, FREE)
def test_line_of_sight_is_symmetric(a: int, b: int) -> None:
    assert GRID.line_of_sight(a, b) == GRID.line_of_sight(b, a)


@given(FREE, FREE)
def test_hex_line_is_contiguous_and_matches_sight(a: int, b: int) -> None:
    line = GRID.hex_line(a, b)
    assert line[0] == a and line[-1] == b
    assert len(line) == GRID.hex_distance(a, b) + 1
    for u, v in itertools.pairwise(line):
        assert u >= 0 and v >= 0 and GRID.hex_distance(u, v) == 1
    clear = all(not GRID.obstacle[t] for t in line)
    assert GRID.line_of_sight(a, b) == clear


@given(TILES)
def test_tile_area_satisfies_paper_inequality(tile: int) -> None:
    side = GRID.side
    area = int(GRID.tile_area[tile])
    i, j = area % 7 + 1, area // 7 + 1  # the paper's 1-based indices
    cx, cy = GRID.centres[tile]
    tol = 1e-9 * side  # centres exactly on a boundary satisfy both inequalities
    assert side * (i - 1) / 7 - tol <= cx <= side * i / 7 + tol
    assert side * (j - 1) / 7 - tol <= cy <= side * j / 7 + tol


@settings(max_examples=30)
@given(st.integers(0, A.N_AREAS - 1), st.sampled_from(["paper", "forest", "open"]), st.booleans())
def test_category_counts_match_brute_force(pred_area: int, name: str, predator_wins: bool) -> None:
    grid = hex_grid(load_map(name))
    t = world_tables(grid, 0.5, predator_wins)
    cats = A.area_categories(t.area_is_obstacle, pred_area, predator_wins)
    # brute force: count each area's tiles one by one
    expected = []
    # the paper's inequality, with boundary tiles going to the higher area
    area_of = []
    for k in range(grid.n_tiles):
        x2 = 2 * int(grid.q[k]) + int(grid.r[k]) + 1  # x in half tiles, exact
        i = min(x2 * 7 // (2 * grid.tiles_across), 6)
        j = min(int(grid.centres[k][1] * 7 // grid.side), 6)
        area_of.append(j * 7 + i)
    for area in range(A.N_AREAS):
        tiles = [k for k in range(grid.n_tiles) if area_of[k] == area]
        blocked = sum(bool(grid.obstacle[k]) for k in tiles)
        is_obstacle = blocked >= 0.2 * len(tiles)
        if area == pred_area and (predator_wins or not is_obstacle):
            expected.append(A.Category.PREDATOR)
        elif is_obstacle:
            expected.append(A.Category.OBSTACLE)
        else:
            expected.append(A.Category.EMPTY)
    assert cats.tolist() == [int(c) for c in expected]
    counts = np.bincount(cats, minlength=3)
    assert counts[A.Category.PREDATOR] == 1 or (not predator_wins and t.area_is_obstacle[pred_area])


@given(st.integers(0, A.N_AREAS - 1), st.integers(0, A.N_AREAS - 1))
def test_neighbourhood_is_one_hot_and_rims_are_obstacle(prey: int, pred: int) -> None:
    t = world_tables(GRID, 0.5, False)
    nb = t.neighbourhood[prey, pred].reshape(9, 3)
    assert (nb.sum(axis=1) == 1).all()
    px, py = prey % 7, prey // 7
    for k, (dx, dy) in enumerate(A.MOORE_OFFSETS):
        if not (0 <= px + dx < 7 and 0 <= py + dy < 7):
            assert nb[k, A.Category.OBSTACLE] == 1


def test_default_area_is_about_six_tiles_across() -> None:
    t = world_tables(GRID, 0.5, False)
    per_area = np.bincount(t.tile_area, minlength=49)
    assert per_area.min() >= 30 and per_area.max() <= 50
    assert GRID.tiles_across / 7 == 6


@pytest.mark.parametrize(
    ("ratio", "level"),
    [
        (0.0, -5),
        (0.0999, -5),
        (0.1, -4),
        (0.2499, -4),
        (0.25, -3),
        (0.2999, -3),
        (0.3, -2),
        (0.3999, -2),
        (0.4, -1),
        (0.4999, -1),
        (0.5, 0),
        (0.9, 0),
    ],
)
def test_fear_bands(ratio: float, level: float) -> None:
    assert A.fear(ratio * 10.0, 10.0) == level
    assert A.FEAR_LEVELS[int(A.fear_band(np.array([ratio * 10.0]), 10.0)[0])] == level


@pytest.mark.parametrize(
    ("ratio", "band"), [(0.0, 0), (0.0999, 0), (0.1, 1), (0.2499, 1), (0.25, 2), (0.7, 2)]
)
def test_distance_bands(ratio: float, band: int) -> None:
    assert int(A.distance_band(np.array([ratio * 10.0]), 10.0)[0]) == band


@pytest.mark.parametrize(
    ("dx", "dy", "sector"),
    [
        (1, 0, 0),
        (1, 0.3, 0),
        (1, 1, 1),
        (0, 1, 2),
        (-1, 1, 3),
        (-1, 0, 4),
        (-1, -0.01, 4),
        (-1, -1, 5),
        (0, -1, 6),
        (1, -1, 7),
        (1, -0.3, 0),
    ],
)
def test_direction_sectors(dx: float, dy: float, sector: int) -> None:
    assert int(A.direction_sector(np.array([dx]), np.array([dy]))[0]) == sector


@given(st.integers(0, 48), st.integers(0, 7), st.integers(0, 2))
def test_state_index_round_trip(area: int, sector: int, band: int) -> None:
    s = A.state_index(area, sector, band)
    assert 0 <= s < A.N_STATES == 1176
    assert A.decode_state(s) == (area, sector, band)


@pytest.mark.parametrize(
    ("action", "dx", "dy"), [(0, -1, -1), (1, 0, -1), (4, 0, 0), (5, 1, 0), (8, 1, 1)]
)
def test_action_targets_are_moore_area_centres(action: int, dx: int, dy: int) -> None:
    area = 3 * 7 + 3
    x, y = A.action_target(area, action, 7.0)
    assert (x, y) == (3.5 + dx, 3.5 + dy)
