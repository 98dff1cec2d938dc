"""Maps: the built-ins load, and every malformed map gets one clear error."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from robotsim import MapError, builtin_maps, hex_grid, load_map
from robotsim.maps import map_from_mapping

SQUARE = "[[1.0, 1.0], [2.0, 1.0], [2.0, 2.0], [1.0, 2.0]]"
OB = 'name = "x"\nside = 5\n[[obstacles]]\nvertices = '


def write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "m.toml"
    p.write_text(text)
    return p


def test_builtin_maps_load() -> None:
    assert {"paper", "open", "forest"} <= set(builtin_maps())
    for name in builtin_maps():
        m = load_map(name)
        assert m.name == name and m.side > 0


def test_paper_map_looks_like_fig2() -> None:
    grid = hex_grid(load_map("paper"))
    frac = grid.obstacle.mean()
    assert 0.10 <= frac <= 0.20, frac
    assert len(load_map("paper").obstacles) >= 4


def test_open_map_has_no_obstacle() -> None:
    assert hex_grid(load_map("open")).obstacle.sum() == 0


def test_map_file_round_trip(tmp_path: Path) -> None:
    p = write(tmp_path, OB + SQUARE + "\n")
    m = load_map(p)
    assert m.side == 5.0 and len(m.obstacles) == 1


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("side = 5\n", "missing required key 'name'"),
        ('name = "x"\n', "missing required key 'side'"),
        ('name = "x"\nside = 5\ncolour = "red"\n', "unknown key 'colour'"),
        ('name = "x"\nside = 5\n[[obstacles]]\nvertex = []\n', "unknown key 'vertex'"),
        ('name = "x"\nside = 5\n[[obstacles]]\nname = "a"\n', "missing required key 'vertices'"),
        ('name = "x"\nside = 0\n', "'side' must be a number of metres in"),
        ('name = "x"\nside = -3.0\n', "'side' must be a number of metres in"),
        ('name = "x"\nside = "ten"\n', "'side' must be a number, got str"),
        ('name = "x"\nside = true\n', "'side' must be a number, got bool"),
        ("name = 3\nside = 5\n", "'name' must be a non-empty string"),
        ('name = "x"\nside = 5\nobstacles = 3\n', "'obstacles' must be an array"),
        (
            OB + "[[1.0, 1.0], [2.0, 1.0]]\n",
            "at least 3 vertices, got 2",
        ),
        (
            OB + "[[1.0, 1.0], [2.0, 2.0], [2.0, 1.0], [1.0, 2.0]]\n",
            "self-intersecting",
        ),
        (
            OB + "[[1.0, 1.0], [6.0, 1.0], [2.0, 2.0]]\n",
            "obstacles[0].vertices[1] = (6.0, 1.0) lies outside the arena",
        ),
        (
            OB + '[[1.0, "a"], [2.0, 1.0], [2.0, 2.0]]\n',
            "vertices[0][1] must be a number, got str",
        ),
        (
            OB + "[[1.0, 1.0, 3.0], [2.0, 1.0], [2.0, 2.0]]\n",
            "vertices[0] must be an [x, y] pair",
        ),
        (
            OB + "[[1.0, 1.0], [2.0, 2.0], [3.0, 3.0]]\n",
            "zero area",
        ),
        (
            OB + "[[0.0, 0.0], [5.0, 0.0], [5.0, 5.0], [0.0, 5.0]]\n",
            "no free tile",
        ),
        ('name = "x"\nside = [5\n', "not valid TOML"),
    ],
)
def test_malformed_map_gets_clear_error(tmp_path: Path, text: str, needle: str) -> None:
    with pytest.raises(MapError) as err:
        load_map(write(tmp_path, text))
    assert needle in str(err.value)
    assert "m.toml" in str(err.value) or "map" in str(err.value)


def test_unknown_map_name() -> None:
    with pytest.raises(MapError, match="unknown map 'atlantis'"):
        load_map("atlantis")


def test_missing_map_file(tmp_path: Path) -> None:
    with pytest.raises(MapError, match="map file not found"):
        load_map(tmp_path / "nope.toml")


def _self_intersects_reference(poly: tuple[tuple[float, float], ...]) -> bool:
    from robotsim.maps import _segments_cross

    n = len(poly)
    edges = [(poly[i], poly[(i + 1) % n]) for i in range(n)]
    return any(
        _segments_cross(*edges[i], *edges[j])
        for i in range(n)
        for j in range(i + 2, n)
        if not (i == 0 and j == n - 1)
    )


def test_vectorised_self_intersection_matches_the_pairwise_test() -> None:
    # integer vertices on a 5x5 lattice: plenty of touching, collinear and repeated points
    from robotsim.maps import polygon_self_intersects

    rng = np.random.default_rng(0)
    for _ in range(2000):
        poly = tuple(map(tuple, rng.integers(0, 5, (int(rng.integers(3, 10)), 2)).astype(float)))
        assert polygon_self_intersects(poly) == _self_intersects_reference(poly), poly


def test_map_limits_are_named(tmp_path: Path) -> None:
    from robotsim.maps import MAX_MAP_BYTES, MAX_POLYGON_VERTICES

    ang = np.linspace(0, 2 * np.pi, MAX_POLYGON_VERTICES + 1, endpoint=False)
    ring = [[5 + 4 * np.cos(a), 5 + 4 * np.sin(a)] for a in ang]
    with pytest.raises(MapError, match="limit of 1000 per polygon"):
        map_from_mapping({"name": "m", "side": 10.0, "obstacles": [{"vertices": ring}]})
    for side in (1e9, 1e300, 5e-324, 0.5):
        with pytest.raises(MapError, match=r"'side' must be a number of metres in 1\.\.1000"):
            map_from_mapping({"name": "m", "side": side})
    big = tmp_path / "big.toml"
    big.write_text('name = "big"\nside = 10.0\n' + "#" * MAX_MAP_BYTES)
    with pytest.raises(MapError, match="more than the limit"):
        load_map(str(big))
    binary = tmp_path / "bin.toml"
    binary.write_bytes(b"\xff\xfe\x00name")
    with pytest.raises(MapError, match="not UTF-8"):
        load_map(str(binary))
