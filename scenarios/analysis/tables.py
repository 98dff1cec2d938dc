"""Tidy tables: one row per episode, written as CSV.
"""

from __future__ import annotations

import csv
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from robotsim.files import atomic_path
from robotsim.percept import Termination


# -- loading results ----------------------------------------------------------------------------
def fear_matrix(results: list[dict[str, np.ndarray]]) -> np.ndarray:
    """(seeds, episodes) mean fear per step."""
    return np.stack([r["reward_sum"] / np.maximum(r["steps"], 1) for r in results])


def target(out: Path | None, name: str) -> Path | None:
    """The file ``name`` in the output folder ``out``; ``None`` when nothing is to be
    written (an analysis asked for its verdicts only, as the readings study does)."""
    return None if out is None else out / name


def write_rows(
    path: Path | None,
    experiment: str,
    arm: str,
    results: list[dict[str, np.ndarray]],
    seeds: Sequence[int],
) -> list[list[Any]]:
    """The tidy per-episode rows of one arm's runs, for the CSV at ``path`` (none when
    ``path`` is ``None``: nothing will be written)."""
    rows: list[list[Any]] = []
    if path is None:
        return rows
    for seed, r in zip(seeds, results, strict=True):
        shares = r["system_steps"] / np.maximum(r["steps"], 1)[:, None]
        fear = r["reward_sum"] / np.maximum(r["steps"], 1)
        for e in range(len(r["steps"])):
            rows.append([experiment, arm, seed, e, int(r["steps"][e]), repr(float(fear[e])), Termination(int(r["reason"][e])).label,
                         repr(float(shares[e, 0])), repr(float(shares[e, 1])), repr(float(shares[e, 2]))])  # fmt: skip
    return rows


#: The columns of the tidy per-episode table (``robotsim train``'s ``episodes.csv``; the
#: paper's CSVs put the experiment and the arm before them).
CSV_FIELDS = (
    "seed",
    "episode",
    "steps",
    "mean_fear",
    "reason",
    "share_pav",
    "share_mf",
    "share_mb",
)

CSV_HEADER = ["experiment", "arm", *CSV_FIELDS]


def save_csv(path: Path | None, rows: list[list[Any]]) -> None:
    """Write ``rows`` under the tidy CSV header (atomically; ``None``: write nothing)."""
    if path is None:
        return
    with atomic_path(path) as tmp, tmp.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(CSV_HEADER)
        w.writerows(rows)


def write_table_csv(path: Path | None, rows: list[dict[str, Any]]) -> None:
    """Write a list of dicts as CSV (atomically), columns in the first row's order
    (``None``: write nothing)."""
    if path is None:
        return
    with atomic_path(path) as tmp, tmp.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
