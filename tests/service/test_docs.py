"""``/docs`` and ``/redoc`` are served with their assets from the package: no CDN, no font service."""

from __future__ import annotations

import re

from .conftest import MakeClient


def test_docs_pages_name_no_other_origin(make_client: MakeClient) -> None:
    client = make_client()
    for page, asset in (("/docs", "swagger-ui-bundle.js"), ("/redoc", "redoc.standalone.js")):
        response = client.get(page)
        assert response.status_code == 200
        assert response.headers["content-type"].startswith("text/html")
        assert re.findall(r"https?://", response.text) == [], page
        assert f'src="/static-offline-docs/{asset}"' in response.text
        script = client.get(f"/static-offline-docs/{asset}")
        assert script.status_code == 200 and len(script.content) > 100_000
    assert client.get("/static-offline-docs/swagger-ui.css").status_code == 200


def test_docs_assets_are_not_api_operations(make_client: MakeClient) -> None:
    paths = make_client().get("/openapi.json").json()["paths"]
    assert not [p for p in paths if p.startswith(("/docs", "/redoc", "/static-offline-docs"))]
