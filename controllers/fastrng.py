"""A random-number generator inlined into numba kernels (xoshiro256**).

The planner draws two to three numbers per simulated step, about a thousand per
decision. Through ``numpy.random.Generator`` every draw is a call through the bit
generator's function pointer (about 17 ns in numba); inlined, xoshiro256** costs about
1 ns, and the planner runs about three times faster (``benchmarks/brain.py``).

The generator's state is a ``uint64[4]`` array owned by its user (the planner) and
seeded once from a numpy Generator (:func:`seeded_state`), so a run stays a function of
its seed alone. xoshiro256** (Blackman and Vigna, 2018) passes BigCrush and has a
period of 2^256 - 1; the state must not be all zero, which :func:`seeded_state` ensures.
"""

from __future__ import annotations

import numba
import numpy as np

_MIX = np.uint64(0x9E3779B97F4A7C15)


def seeded_state(rng: np.random.Generator) -> np.ndarray:
    """A fresh generator state drawn from ``rng`` (four 64-bit words, not all zero)."""
    state = rng.integers(0, 2**64, size=4, dtype=np.uint64, endpoint=False)
    if not state.any():
        state[0] = _MIX  # probability 2^-256; the all-zero state would repeat zeros forever
    return state


@numba.njit(inline="always")
def _rotl(x: np.uint64, k: int) -> np.uint64:
    return (x << np.uint64(k)) | (x >> np.uint64(64 - k))


@numba.njit(inline="always")
def next_u64(s: np.ndarray) -> np.uint64:
    """The next 64-bit word; advances the state ``s`` in place."""
    result = _rotl(s[1] * np.uint64(5), 7) * np.uint64(9)
    t = s[1] << np.uint64(17)
    s[2] ^= s[0]
    s[3] ^= s[1]
    s[1] ^= s[2]
    s[0] ^= s[3]
    s[2] ^= t
    s[3] = _rotl(s[3], 45)
    return result


@numba.njit(inline="always")
def uniform(s: np.ndarray) -> float:
    """A double uniform on [0, 1) from the top 53 bits of one word."""
    return float(next_u64(s) >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@numba.njit(inline="always")
def below(s: np.ndarray, n: int) -> int:
    """An integer uniform on 0..n-1 (n <= 2^32) from the top 32 bits of one word, by
    multiply-shift (Lemire): the bias is at most n / 2^32, 2e-9 for the 9 actions."""
    # np.int64, not int(): numba's int() of a uint64 stays unsigned, and unsigned and
    # signed indices unify to float64 in the callers
    return np.int64(((next_u64(s) >> np.uint64(32)) * np.uint64(n)) >> np.uint64(32))  # type: ignore[return-value]


@numba.njit(cache=True)
def uniform_draw(s: np.ndarray) -> float:
    """:func:`uniform` callable from Python (the arbitrator's ``sample`` rule)."""
    return uniform(s)
