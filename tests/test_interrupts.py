"""Interrupts that arrive inside compiled code are raised when it returns."""

from __future__ import annotations

import pytest

from robotsim import interrupts
from robotsim.interrupts import critical, defer


def test_outside_a_critical_block_nothing_is_deferred() -> None:
    assert defer(15) is False


def test_a_signal_inside_is_raised_when_the_outermost_block_ends() -> None:
    with pytest.raises(KeyboardInterrupt, match="signal 15"):
        with critical:
            with critical:
                assert defer(15) is True
            # still inside the outer block: nothing raised yet
            assert interrupts._pending == [15]
    assert interrupts._pending == [] and interrupts._depth == 0


def test_an_exception_from_the_block_wins_and_the_depth_recovers() -> None:
    with pytest.raises(ValueError):
        with critical:
            defer(2)
            raise ValueError("kernel failed")
    assert interrupts._depth == 0
    interrupts._pending.clear()
