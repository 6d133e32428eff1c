"""End to end: the real ``detour serve`` in a subprocess on a free loopback port, over real HTTP.

Two workers, as production runs it; the server is always stopped (by its PID) when the module ends.
"""

from __future__ import annotations

from collections.abc import Iterator

import httpx
import pytest

from service.process import detour_serve
from tests.scenarios import load_document, load_environment

from .helpers import assert_error, assert_valid_plan


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    log = tmp_path_factory.mktemp("serve") / "serve.log"
    # HTTP only: Zenoh would listen on its fixed default port (test_zenoh_replicas.py runs replicas
    # on free ports)
    args = ["--workers", "2", "--log-level", "warning", "--no-zenoh"]
    with log.open("wb") as sink, detour_serve(args, output=sink) as (process, port):
        yield f"http://127.0.0.1:{port}"
    assert process.returncode is not None


def _healthz_count(server: str) -> float:
    for line in httpx.get(f"{server}/metrics", timeout=10.0).text.splitlines():
        if line.startswith('detour_http_requests_total{endpoint="/healthz",status="200"}'):
            return float(line.split()[-1])
    return 0.0


def test_health_and_metrics_over_http(server: str) -> None:
    # new connections each time, so the requests spread over both workers; the multiprocess
    # collector sums what each worker counted
    before = _healthz_count(server)
    for _ in range(6):
        assert httpx.get(f"{server}/healthz", timeout=10.0).json() == {"status": "ok"}
    assert _healthz_count(server) == before + 6


def test_errors_over_http(server: str) -> None:
    with httpx.Client(base_url=server, timeout=10.0) as http:
        response = http.post("/v1/plan", json=load_document("edge-start-blocked"))
        assert response.status_code == 422
        body = response.json()
        assert_error(body, "start_blocked", obstacle=body["error"]["obstacle"], field="start")
        response = http.post("/v1/plan", content=b"{nope", headers={"content-type": "application/json"})
        assert response.status_code == 422
        assert response.headers["content-type"] == "application/json"
        assert "server" not in response.headers  # uvicorn's banner is off


def test_plans_over_http(server: str) -> None:
    with httpx.Client(base_url=server, timeout=10.0) as http:
        assert http.get("/readyz").status_code == 200
        for name in ("paper-static", "paper-dynamic"):
            response = http.post("/v1/plan", json=load_document(name))
            assert response.status_code == 200
            assert_valid_plan(load_environment(name), response.json())
