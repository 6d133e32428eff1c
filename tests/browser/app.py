"""The app the browser tests serve: the service's own, with the viewer's router where it lacks it.

``uvicorn tests.browser.app:create_app --factory`` builds it in the server process. Once
:func:`service.app.create_app` includes :data:`service.viewer.router` itself, :func:`with_viewer`
changes nothing.
"""

from __future__ import annotations

from fastapi import FastAPI

from service import app as service_app
from service import viewer
from service.settings import Settings

__all__ = ["create_app", "with_viewer"]


def with_viewer(app: FastAPI) -> FastAPI:
    """``app`` with the viewer's routes, unless it has them already."""
    if not any(getattr(route, "path", None) == "/v1/plan.svg" for route in app.routes):
        app.include_router(viewer.router)
    return app


def create_app(settings: Settings | None = None) -> FastAPI:
    return with_viewer(service_app.create_app(settings))
