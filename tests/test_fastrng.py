"""The planner's inlined generator (xoshiro256**): reference outputs, ranges, uniformity."""

from __future__ import annotations

import numba
import numpy as np

from controllers.fastrng import below, next_u64, seeded_state, uniform


@numba.njit
def _words(state: np.ndarray, n: int) -> np.ndarray:
    out = np.empty(n, dtype=np.uint64)
    for i in range(n):
        out[i] = next_u64(state)
    return out


@numba.njit
def _draws(state: np.ndarray, n: int, k: int) -> tuple[np.ndarray, np.ndarray]:
    u = np.empty(n)
    b = np.empty(n, dtype=np.int64)
    for i in range(n):
        u[i] = uniform(state)
        b[i] = below(state, k)
    return u, b


def test_xoshiro256starstar_reference_outputs() -> None:
    # The reference implementation (Blackman and Vigna) from the state {1, 2, 3, 4}.
    words = _words(np.array([1, 2, 3, 4], dtype=np.uint64), 4)
    assert words.tolist() == [11520, 0, 1509978240, 1215971899390074240]


def test_draws_are_in_range_and_uniform() -> None:
    u, b = _draws(seeded_state(np.random.default_rng(0)), 90_000, 9)
    assert 0.0 <= u.min() and u.max() < 1.0
    assert abs(u.mean() - 0.5) < 0.005
    counts = np.bincount(b, minlength=9)
    assert counts.size == 9 and b.min() >= 0
    chi2 = float(((counts - 10_000) ** 2 / 10_000).sum())
    assert chi2 < 26.1, counts  # chi-square, 8 degrees of freedom, p = 0.001


def test_state_is_a_function_of_the_seed_and_advances_in_place() -> None:
    a, b = seeded_state(np.random.default_rng(5)), seeded_state(np.random.default_rng(5))
    assert np.array_equal(a, b) and a.any()
    assert not np.array_equal(a, seeded_state(np.random.default_rng(6)))
    before = a.copy()
    assert np.array_equal(_words(a, 3), _words(b, 3))
    assert not np.array_equal(a, before)
