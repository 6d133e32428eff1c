"""Fixtures of the service tests: a clean ``DETOUR_*`` environment and TestClients of fresh apps."""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from typing import Any

import pytest
from fastapi.testclient import TestClient

from service.app import create_app
from service.settings import Settings, get_settings

MakeClient = Callable[..., TestClient]


_SERVE_WRITES = frozenset({"PROMETHEUS_MULTIPROC_DIR", "UV_TCP_SINGLE_ACCEPT"})
"""What ``detour serve`` writes into os.environ besides its ``DETOUR_*`` variables."""


@pytest.fixture(autouse=True)
def _clean_environment(monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    """No DETOUR_* variable of the machine leaks into a test, and no cached settings outlive one."""
    for name in list(os.environ):
        if name.startswith("DETOUR_") or name in _SERVE_WRITES:
            monkeypatch.delenv(name)
    get_settings.cache_clear()
    yield
    # `detour serve` writes its flags into os.environ (uvicorn's workers read them there): drop what
    # a test's CLI call wrote, so it reaches no later test (monkeypatch then restores the machine's).
    for name in list(os.environ):
        if name.startswith("DETOUR_") or name in _SERVE_WRITES:
            del os.environ[name]
    get_settings.cache_clear()


@pytest.fixture
def make_client() -> Iterator[MakeClient]:
    """``make_client(**settings)``: a started TestClient (lifespan run) of a new app."""
    started: list[TestClient] = []

    def make(**overrides: Any) -> TestClient:
        client = TestClient(create_app(Settings(**overrides)))
        client.__enter__()
        started.append(client)
        return client

    yield make
    for client in started:
        client.__exit__(None, None, None)


@pytest.fixture
def client(make_client: MakeClient) -> TestClient:
    return make_client()


@pytest.fixture
def planner_raising(monkeypatch: pytest.MonkeyPatch) -> Callable[[BaseException], None]:
    """A test double only for failures the real planner cannot be made to produce on demand:
    ``planner_raising(exc)`` makes every ``planner.plan`` call raise ``exc``."""
    import planner

    def install(exc: BaseException) -> None:
        def plan(*args: Any, **kwargs: Any) -> Any:
            raise exc

        monkeypatch.setattr(planner, "plan", plan)

    return install
