"""``/docs`` and ``/redoc`` render in headless Chromium with nothing but the loopback reachable.

The browser resolves no host name but the loopback (``--host-resolver-rules`` in the harness), so a
page that still loaded Swagger UI or ReDoc from a CDN would stay blank; every request the page makes
is recorded and must go to the server itself.
"""

from __future__ import annotations

from typing import Any

import pytest

from .conftest import Console

pytestmark = pytest.mark.timeout(900)  # the first browser test may install Chromium (apt)


def _requests_of(page: Any) -> list[str]:
    seen: list[str] = []
    page.on("request", lambda request: seen.append(request.url))
    return seen


def _foreign(urls: list[str], server: str) -> list[str]:
    return [u for u in urls if not (u.startswith(server + "/") or u.startswith(("data:", "blob:")))]


def test_swagger_ui_renders_offline(page: Any, server: str, console: Console) -> None:
    seen = _requests_of(page)
    page.goto(f"{server}/docs")
    # Swagger UI draws one block per operation once it has fetched and parsed /openapi.json.
    page.wait_for_selector(".opblock-summary-path[data-path='/v1/plan']")
    assert "Detour" in page.inner_text(".info .title")
    page.click(".opblock-summary-path[data-path='/v1/plan']")
    page.wait_for_selector(".opblock-body select, .opblock-body .examples-select", state="attached")
    assert f"{server}/static-offline-docs/swagger-ui-bundle.js" in seen
    assert f"{server}/openapi.json" in seen
    assert _foreign(seen, server) == []
    assert console.errors == []


def test_redoc_renders_offline(page: Any, server: str, console: Console) -> None:
    seen = _requests_of(page)
    page.goto(f"{server}/redoc")
    page.wait_for_selector("h1:has-text('Detour')")
    page.wait_for_selector("h2:has-text('Plan a path for one environment')")
    assert f"{server}/static-offline-docs/redoc.standalone.js" in seen
    # The one thing ReDoc itself fetches from elsewhere: the 'API docs by Redocly' logo <img> in the
    # sidebar's footer. Offline ReDoc drops the image when it fails (its onError); Chromium still logs
    # the failed lookup. The documentation does not depend on it.
    foreign = _foreign(seen, server)
    assert set(foreign) <= {"https://cdn.redoc.ly/redoc/logo-mini.svg"}
    expected = ["Failed to load resource: net::ERR_NAME_NOT_RESOLVED"] * len(foreign)
    assert console.errors == expected
