"""A claim tested on the data (:class:`Check`) and an experiment's results (:class:`Outcome`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any


@dataclass
class Check:
    """One claim tested on the data."""

    claim: str
    holds: bool
    numbers: str

    def __post_init__(self) -> None:
        self.holds = bool(self.holds)  # numpy booleans -> JSON-able


@dataclass
class Outcome:
    """An experiment's results: checks, the figure, tables and CSV paths."""

    name: str
    title: str
    claim: str
    checks: list[Check] = field(default_factory=list)
    figure: str = ""
    csv: str = ""
    table: list[dict[str, Any]] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    mechanism: str = ""
    """A figure of the signals behind the verdict (what the arbitrator saw)."""
    mechanism_notes: list[str] = field(default_factory=list)
    """Measured sentences about that figure."""
    keys: list[dict[str, Any]] = field(default_factory=list)
    """The verdict's key numbers: ``{"label", "mean", "low", "high"}`` (95% interval)."""

    def key(self, label: str, ci: tuple[float, float, float]) -> None:
        """Record a key number (mean and 95% interval) under ``label``."""
        self.keys.append({"label": label, "mean": ci[0], "low": ci[1], "high": ci[2]})

    @property
    def holds(self) -> bool:
        """Whether every check of the claim holds."""
        return all(c.holds for c in self.checks)
