"""Fixtures of the browser tests: Debian's Chromium driven by Playwright, and served apps.

Everything here skips, with the reason in pytest's summary, only when Chromium cannot be had (not
installed and not installable) or Playwright is not installed; otherwise a failure is a failure.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

import pytest

from .harness import CHROMIUM, CHROMIUM_FLAGS, ensure_chromium, serve

TOKEN = "viewer-test-token"


@pytest.fixture(scope="package")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    """The service with the viewer, no token."""
    with serve(tmp_path_factory.mktemp("viewer") / "serve.log") as base:
        yield base


@pytest.fixture(scope="package")
def token_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    """The service with the viewer, needing the bearer token :data:`TOKEN` on ``/v1``."""
    log = tmp_path_factory.mktemp("viewer-token") / "serve.log"
    with serve(log, {"DETOUR_API_TOKEN": TOKEN}) as base:
        yield base


@pytest.fixture(scope="package")
def browser() -> Iterator[Any]:
    reason = ensure_chromium()
    if reason is not None:
        pytest.skip(f"browser tests skipped: {reason}")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        pytest.skip("browser tests skipped: Playwright is not installed (pip install -e '.[test]')")
    with sync_playwright() as playwright:
        launched = playwright.chromium.launch(
            executable_path=str(CHROMIUM), args=CHROMIUM_FLAGS, headless=True
        )
        try:
            yield launched
        finally:
            launched.close()


@dataclass
class Console:
    """What the page said: console errors and uncaught exceptions, as text."""

    errors: list[str] = field(default_factory=list)


@pytest.fixture
def console() -> Console:
    return Console()


@pytest.fixture
def page(browser: Any, console: Console) -> Iterator[Any]:
    """A fresh page (its own context: no cookies, no cache) that records its console errors."""
    context = browser.new_context(viewport={"width": 1280, "height": 900})
    page = context.new_page()
    page.set_default_timeout(15_000)
    page.on("console", lambda m: console.errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda exc: console.errors.append(f"uncaught: {exc}"))
    try:
        yield page
    finally:
        context.close()
