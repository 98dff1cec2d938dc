"""Randomness only through explicit generators: no global RNG in the library packages."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FORBIDDEN = re.compile(
    r"np\.random\.(rand|randn|randint|random|choice|seed|normal|uniform|shuffle|permutation|"
    r"integers|get_state|set_state)\(|^\s*import random\b|^\s*from random import|"
    r"torch\.manual_seed|"
    r"np\.random\.default_rng\(\)"
)


@pytest.mark.parametrize("package", ["robotsim", "controllers", "scenarios"])
def test_no_global_random_calls(package: str) -> None:
    offenders = []
    for path in sorted((ROOT / package).rglob("*.py")):
        for no, line in enumerate(path.read_text().splitlines(), 1):
            if FORBIDDEN.search(line):
                offenders.append(f"{path.relative_to(ROOT)}:{no}: {line.strip()}")
    assert not offenders, "global RNG use:\n" + "\n".join(offenders)
