"""A progress line on the terminal while the CLI works: only for a person watching, never in logs.

``detour plan`` and ``detour compare`` can take up to their time budget (seconds on a big scene).
While they work, and only when stderr is a terminal, one line there says what is being done and
for how long, rewritten in place and erased at the end; piped or redirected output never sees it.
"""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import TextIO

__all__ = ["progress"]

ERASE = "\r\033[K"
"""Carriage return, then erase to the end of the line (ANSI)."""


@contextmanager
def progress(
    what: str, *, stream: TextIO | None = None, after: float = 0.3, every: float = 0.2
) -> Iterator[None]:
    """Show ``what`` and the time elapsed on ``stream`` (default stderr) while the block runs.

    Nothing is written unless ``stream`` is a terminal, nor before the block has run ``after``
    seconds (quick work shows nothing); the line is refreshed every ``every`` seconds and erased
    when the block ends, however it ends.
    """
    out = stream if stream is not None else sys.stderr
    if not out.isatty():
        yield
        return
    started = time.monotonic()
    done = threading.Event()
    shown = False

    def tick() -> None:
        nonlocal shown
        if done.wait(after):
            return
        while not done.is_set():
            out.write(f"{ERASE}detour: {what} … {time.monotonic() - started:.1f} s")
            out.flush()
            shown = True
            done.wait(every)

    ticker = threading.Thread(target=tick, name="detour-progress", daemon=True)
    ticker.start()
    try:
        yield
    finally:
        done.set()
        ticker.join()
        if shown:
            out.write(ERASE)
            out.flush()
