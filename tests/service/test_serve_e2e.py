"""End to end: the real ``detour serve`` in a subprocess on a free loopback port, over real HTTP.

Two workers, as production runs it; the server is always stopped (by its PID) when the module ends.
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest

from tests.scenarios import load_document, load_environment

from .helpers import assert_error, assert_valid_plan

STARTUP_SECONDS = 30.0


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def detour_command() -> list[str]:
    """The installed console script next to this Python, else ``python -m service``."""
    script = Path(sys.executable).with_name("detour")
    if script.exists():
        return [str(script)]
    found = shutil.which("detour")
    return [found] if found else [sys.executable, "-m", "service"]


def stop(process: subprocess.Popen[bytes]) -> None:
    """SIGTERM (uvicorn stops its workers), then SIGKILL for the whole group if it lingers."""
    if process.poll() is not None:
        return
    process.send_signal(signal.SIGTERM)
    try:
        process.wait(timeout=15)
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGKILL)  # its own session: only the server and its workers
        process.wait(timeout=5)


def wait_until_up(base: str, process: subprocess.Popen[bytes]) -> None:
    deadline = time.monotonic() + STARTUP_SECONDS
    while time.monotonic() < deadline:
        if process.poll() is not None:
            raise RuntimeError(f"detour serve exited with {process.returncode}")
        try:
            if httpx.get(f"{base}/healthz", timeout=1.0).status_code == 200:
                return
        except httpx.TransportError:
            pass
        time.sleep(0.1)
    raise RuntimeError("detour serve did not come up")


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    port = free_port()
    env = {
        k: v for k, v in os.environ.items() if not k.startswith("DETOUR_") and k != "PROMETHEUS_MULTIPROC_DIR"
    }
    log = tmp_path_factory.mktemp("serve") / "serve.log"
    with log.open("wb") as sink:
        process = subprocess.Popen(
            # HTTP only: Zenoh would listen on its fixed default port (test_zenoh_replicas.py runs
            # replicas on free ports)
            [*detour_command(), "serve", "--port", str(port), "--workers", "2", "--log-level", "warning"]
            + ["--no-zenoh"],
            stdout=sink,
            stderr=subprocess.STDOUT,
            env=env,
            start_new_session=True,
        )
        try:
            base = f"http://127.0.0.1:{port}"
            wait_until_up(base, process)
            yield base
        finally:
            stop(process)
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
