"""Slow and oversized clients against the real ``detour serve`` (a subprocess), over raw sockets.

Read timeouts for the request head (:mod:`service.protocol`) and body (:mod:`service.middleware`),
the head size limit, and that connections still sending their body hold no planning slot. The
server runs on a free loopback port with short limits and is stopped by its PID at the end.
"""

from __future__ import annotations

import json
import socket
import time
from collections.abc import Iterator

import httpx
import pytest

from service.process import detour_serve

from .test_core import SMALL

LIMITS = {
    "DETOUR_HEADER_TIMEOUT_S": "1",
    "DETOUR_BODY_TIMEOUT_S": "1",
    "DETOUR_KEEP_ALIVE_TIMEOUT_S": "1",
    "DETOUR_MAX_HEADER_BYTES": "8192",
    "DETOUR_MAX_IN_FLIGHT": "2",
}


@pytest.fixture(scope="module")
def port(tmp_path_factory: pytest.TempPathFactory) -> Iterator[int]:
    log = tmp_path_factory.mktemp("slow") / "serve.log"
    args = ["--workers", "1", "--log-level", "warning", "--no-zenoh"]
    with log.open("wb") as sink, detour_serve(args, output=sink, environment=LIMITS) as (_, http_port):
        yield http_port


def _connect(port: int) -> socket.socket:
    sock = socket.create_connection(("127.0.0.1", port), timeout=10)
    return sock


def _read_all(sock: socket.socket, timeout: float = 5.0) -> bytes:
    """Everything until the server closes the connection (at most ``timeout`` seconds)."""
    sock.settimeout(timeout)
    chunks = []
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            chunk = sock.recv(65536)
        except (ConnectionResetError, TimeoutError):
            break
        if not chunk:
            break
        chunks.append(chunk)
    return b"".join(chunks)


def _status_and_document(raw: bytes) -> tuple[int, dict[str, object]]:
    head, _, body = raw.partition(b"\r\n\r\n")
    return int(head.split()[1]), json.loads(body)


HEAD = b"POST /v1/plan HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"


def test_a_trickled_head_is_408_and_closed(port: int) -> None:
    with _connect(port) as sock:
        started = time.monotonic()
        sock.sendall(b"POST /v1/plan HTTP/1.1\r\n")
        try:
            for _ in range(20):  # a header byte every 0.2 s: never complete, always busy
                sock.sendall(b"X")
                time.sleep(0.2)
        except (BrokenPipeError, ConnectionResetError):
            pass
        raw = _read_all(sock)
        assert time.monotonic() - started < 4.5
    status, document = _status_and_document(raw)
    assert status == 408 and document["error"]["code"] == "request_timeout"  # type: ignore[index]


def test_a_silent_connection_is_closed(port: int) -> None:
    with _connect(port) as sock:
        started = time.monotonic()
        raw = _read_all(sock)
        assert time.monotonic() - started < 3.0
    assert raw == b"" or _status_and_document(raw)[0] == 408


def test_a_huge_head_is_431_and_closed(port: int) -> None:
    with _connect(port) as sock:
        try:
            sock.sendall(HEAD + b"X-Junk: " + b"a" * 200_000 + b"\r\n\r\n")
        except (BrokenPipeError, ConnectionResetError):
            pass
        raw = _read_all(sock)
    status, document = _status_and_document(raw)
    assert status == 431 and document["error"]["code"] == "too_large"  # type: ignore[index]


def test_a_trickled_body_is_408(port: int) -> None:
    with _connect(port) as sock:
        started = time.monotonic()
        sock.sendall(HEAD + b"Content-Length: 1000\r\n\r\n{")
        raw = _read_all(sock)
        assert 0.9 < time.monotonic() - started < 3.0
    status, document = _status_and_document(raw)
    assert status == 408 and document["error"] == {  # type: ignore[comparison-overlap]
        "code": "request_timeout",
        "message": "the request's body did not arrive within 1 s",
        "obstacle": None,
        "field": None,
    }


def test_slow_bodies_hold_no_planning_slot(port: int) -> None:
    """Five connections sending their bodies (max_in_flight is 2): ordinary requests all plan."""
    slow = [_connect(port) for _ in range(5)]
    try:
        for sock in slow:
            sock.sendall(HEAD + b"Content-Length: 1000\r\n\r\n{")
        time.sleep(0.2)
        with httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=10) as http:
            statuses = [http.post("/v1/plan", json=SMALL).status_code for _ in range(10)]
        assert statuses == [200] * 10
    finally:
        for sock in slow:
            sock.close()


def test_ordinary_keep_alive_requests_still_work(port: int) -> None:
    with httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=10) as http:
        for _ in range(3):
            assert http.post("/v1/plan", json=SMALL).status_code == 200
            time.sleep(0.3)  # below the keep-alive timeout: the same connection goes on
        big = {**SMALL, "expect": {"note": "d" * 50_000}}  # a large body is no large head
        assert http.post("/v1/plan", json=big).status_code == 200
