"""Progress bars in a log file: one line per update, never glued together."""

from __future__ import annotations

import io

from robotsim.progress import bar


def test_a_bar_in_a_file_writes_one_line_per_update() -> None:
    log = io.StringIO()
    b = bar(total=3, desc="runs", unit="run", file=log, mininterval=0, miniters=1, delay=0)
    for _ in range(3):
        b.update(1)
    b.close()
    lines = log.getvalue().splitlines()
    assert "\r" not in log.getvalue()
    assert lines[0].startswith("runs:   0%") and lines[-1].startswith("runs: 100%")
    assert all(line.startswith("runs:") for line in lines) and len(lines) >= 4


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_a_bar_in_a_terminal_redraws_in_place() -> None:
    term = _Terminal()
    b = bar(total=2, desc="runs", file=term, mininterval=0, miniters=1)
    b.update(2)
    b.close()
    assert "\r" in term.getvalue()


def test_in_a_log_quick_or_failing_work_prints_no_bar_and_finished_work_its_last_line() -> None:
    log = io.StringIO()
    b = bar(total=5, desc="train", file=log, leave=False)
    b.update(1)
    b.close()  # failed after 1 of 5, well inside the first interval: nothing printed
    assert log.getvalue() == ""
    b = bar(total=2, desc="train", file=log, leave=False, mininterval=0, miniters=1, delay=0)
    b.update(2)
    b.close()
    assert log.getvalue().splitlines()[-1].startswith("train: 100%")
