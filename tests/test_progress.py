"""Progress bars in a log file: one line per update, never glued together."""

from __future__ import annotations

import io

import pytest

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


class _Clock:
    """tqdm's clock, moved by hand."""

    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def test_in_a_log_postfix_and_refresh_keep_the_interval_and_the_final_line_is_not_repeated(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import tqdm.std

    clock = _Clock()
    monkeypatch.setattr(tqdm.std, "time", clock)
    log = io.StringIO()
    b = bar(total=4, desc="record", file=log, leave=False, mininterval=10, delay=10)
    for k in range(4):
        clock.t += 4.0  # 4, 8, 12, 16 s
        b.update(1)
        b.set_postfix_str(f"episode {k}")  # refreshes: a line each time, once, in a terminal
        b.refresh()
    assert [ln.split("|")[0] for ln in log.getvalue().splitlines()] == ["record:  75%"]
    clock.t += 20.0
    b.update(0)
    b.refresh()  # 100% after 36 s: its line ...
    b.close()  # ... and not again at the close
    lines = log.getvalue().splitlines()
    assert [ln.split("|")[0] for ln in lines] == ["record:  75%", "record: 100%"], lines


def test_in_a_log_a_stopped_bar_leaves_one_line_where_it_stopped(monkeypatch: pytest.MonkeyPatch) -> None:
    import tqdm.std

    clock = _Clock()
    monkeypatch.setattr(tqdm.std, "time", clock)
    log = io.StringIO()
    b = bar(total=10, desc="runs", file=log, mininterval=30, delay=30)
    clock.t = 31.0
    b.update(3)
    clock.t = 40.0
    b.update(1)  # within the interval: no line
    b.close()  # interrupted: the last state, once
    lines = [ln.split("|")[0] for ln in log.getvalue().splitlines()]
    assert lines == ["runs:  30%", "runs:  40%"]


def test_the_log_interval_comes_from_the_environment_and_is_checked(monkeypatch: pytest.MonkeyPatch) -> None:
    from robotsim.progress import LOG_INTERVAL, log_interval

    monkeypatch.delenv("ROBOTSIM_LOG_INTERVAL", raising=False)
    assert log_interval() == LOG_INTERVAL
    monkeypatch.setenv("ROBOTSIM_LOG_INTERVAL", "2.5")
    assert log_interval() == 2.5
    for bad in ("0", "-1", "nan", "inf", "soon"):
        monkeypatch.setenv("ROBOTSIM_LOG_INTERVAL", bad)
        with pytest.raises(ValueError, match=f"ROBOTSIM_LOG_INTERVAL must be a positive number of seconds, got '{bad}'"):
            log_interval()
