from __future__ import annotations

import numpy as np
import pytest

from robotsim import HexWorld, WorldConfig, hex_grid, load_map


@pytest.fixture(scope="session")
def paper_grid():
    return hex_grid(load_map("paper"))


@pytest.fixture()
def paper_world():
    return HexWorld(WorldConfig(), np.random.default_rng(0))


from hypothesis import settings  # noqa: E402

# Tables are built lazily (and numba compiles on first use), so the first example
# of a test can be slow: no per-example deadline, and a fixed derandomised run.
settings.register_profile("robotsim", deadline=None, derandomize=True, max_examples=100)
settings.load_profile("robotsim")
