"""The CLI's progress line: on a terminal only, after a moment, erased at the end."""

from __future__ import annotations

import io
import time

from service.progress import ERASE, progress


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_long_work_on_a_terminal_shows_what_and_for_how_long_then_erases_it() -> None:
    out = Terminal()
    with progress("planning big.json", stream=out, after=0.0, every=0.01):
        time.sleep(0.1)
    text = out.getvalue()
    assert "detour: planning big.json … " in text and " s" in text
    assert text.endswith(ERASE)


def test_quick_work_shows_nothing() -> None:
    out = Terminal()
    with progress("planning small.json", stream=out, after=5.0):
        pass
    assert out.getvalue() == ""


def test_nothing_is_written_when_stderr_is_not_a_terminal() -> None:
    out = io.StringIO()
    with progress("planning big.json", stream=out, after=0.0, every=0.01):
        time.sleep(0.05)
    assert out.getvalue() == ""


def test_the_line_is_erased_when_the_work_fails() -> None:
    out = Terminal()
    try:
        with progress("planning", stream=out, after=0.0, every=0.01):
            time.sleep(0.05)
            raise RuntimeError("boom")
    except RuntimeError:
        pass
    assert out.getvalue().endswith(ERASE)
