"""Replicas in their own processes: the real ``detour serve``, on free loopback ports, scouting off.

Two replicas share 200 queries through :class:`service.client.DetourClient`; then one is killed
with SIGKILL in the middle of 200 more, and every query still gets its correct answer. And
``detour serve --workers 2`` runs two replicas behind one Zenoh endpoint. Who answered is read from
the reply's attachment (the replica id; :attr:`service.client.Answer.replica`).

Every process is started in its own session and stopped by its PID in a ``finally``.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import threading
import time
from collections import Counter
from collections.abc import Iterator, Sequence
from contextlib import ExitStack, contextmanager
from pathlib import Path
from typing import Any

import httpx
import pytest

from service import core
from service.client import Answer, DetourClient
from service.process import detour_command, free_port, stop
from service.settings import Settings
from tests.scenarios import load_document, load_environment

from .helpers import assert_valid_plan
from .zenoh_support import endpoint

STARTUP_SECONDS = 30.0

QUERIES = 200
IN_FLIGHT = 4
# The paper's scene with the paper's planner: a real plan, a few milliseconds each.
SCENE = {**load_document("paper-static"), "planner": {"algorithm": "direction"}}


@contextmanager
def serve(args: Sequence[str], log: Path) -> Iterator[subprocess.Popen[bytes]]:
    """``detour serve ARGS`` in its own session; stopped (SIGTERM, then SIGKILL) however the test ends."""
    env = {
        k: v for k, v in os.environ.items() if not k.startswith("DETOUR_") and k != "PROMETHEUS_MULTIPROC_DIR"
    }
    with log.open("wb") as sink:
        process = subprocess.Popen(
            [*detour_command(), "serve", "--log-level", "warning", *args],
            stdout=sink,
            stderr=subprocess.STDOUT,
            env=env,
            start_new_session=True,
        )
        try:
            yield process
        finally:
            stop(process)


def wait_ready(port: int, process: subprocess.Popen[bytes], log: Path) -> dict[str, Any]:
    """Wait for ``/readyz`` 200 (planner and Zenoh); its document."""
    deadline = time.monotonic() + STARTUP_SECONDS
    while time.monotonic() < deadline:
        if process.poll() is not None:
            raise RuntimeError(f"detour serve exited with {process.returncode}:\n{log.read_text()}")
        try:
            response = httpx.get(f"http://127.0.0.1:{port}/readyz", timeout=1.0)
            if response.status_code == 200:
                document: dict[str, Any] = response.json()
                return document
        except httpx.TransportError:
            pass
        time.sleep(0.1)
    raise RuntimeError(f"detour serve did not become ready:\n{log.read_text()}")


@pytest.fixture(scope="module")
def expected() -> dict[str, Any]:
    """The plan document of :data:`SCENE`, from the core in this process (without compute_ms)."""
    status, body = core.handle_plan_bytes(json.dumps(SCENE).encode(), settings=Settings())
    assert status == 200
    document: dict[str, Any] = json.loads(body)
    assert_valid_plan(load_environment("paper-static"), document)
    return document


def run_queries(
    client: DetourClient,
    expected: dict[str, Any],
    *,
    tag: str,
    on_answer: Any = None,
) -> list[Answer]:
    """:data:`QUERIES` queries, :data:`IN_FLIGHT` at once; each answer checked against ``expected``."""
    answers: list[Answer | None] = [None] * QUERIES
    failures: list[BaseException] = []
    turn = iter(range(QUERIES))
    lock = threading.Lock()

    def loop() -> None:
        while True:
            with lock:
                i = next(turn, None)
            if i is None:
                return
            try:
                answer = client.request({**SCENE, "request_id": f"{tag}-{i}"})
                document = dict(answer.document)
                assert answer.ok and document.pop("request_id") == f"{tag}-{i}", answer
                assert {k: v for k, v in document.items() if k != "compute_ms"} == {
                    k: v for k, v in expected.items() if k != "compute_ms"
                }
                answers[i] = answer
                if on_answer is not None:
                    on_answer()
            except BaseException as exc:  # reported below, with the query's number
                failures.append(exc)
                return

    threads = [threading.Thread(target=loop) for _ in range(IN_FLIGHT)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(60)
    assert not failures, failures[:3]
    assert all(a is not None for a in answers)
    return [a for a in answers if a is not None]


def test_two_replicas_share_the_queries_and_survive_a_kill(tmp_path: Path, expected: dict[str, Any]) -> None:
    http = [free_port(), free_port()]
    zenoh_ports = [free_port(), free_port()]
    z1, z2 = endpoint(zenoh_ports[0]), endpoint(zenoh_ports[1])
    with ExitStack() as stack:
        first = stack.enter_context(
            serve(["--port", str(http[0]), "--zenoh-listen", z1], tmp_path / "first.log")
        )
        second = stack.enter_context(
            serve(
                ["--port", str(http[1]), "--zenoh-listen", z2, "--zenoh-connect", z1],
                tmp_path / "second.log",
            )
        )
        for port, process, name in ((http[0], first, "first"), (http[1], second, "second")):
            ready = wait_ready(port, process, tmp_path / f"{name}.log")
            assert ready["checks"] == {"planner": "ok", "zenoh": "ok"}
        client = stack.enter_context(DetourClient([z1, z2], attempt_timeout=5.0, timeout=30.0))
        assert client.wait_for_replicas(2, timeout=10), client.replicas()
        both = client.replicas()

        # 1. spread: round-robin over the live replicas
        shares = Counter(a.replica for a in run_queries(client, expected, tag="spread"))
        assert set(shares) == set(both), shares
        assert max(shares.values()) <= 0.7 * QUERIES, shares

        # 2. kill -9 one replica a third of the way through; nothing is lost
        done = Counter[str]()
        killed = threading.Event()
        lock = threading.Lock()

        def maybe_kill() -> None:
            with lock:
                done["n"] += 1
                if done["n"] == QUERIES // 3 and not killed.is_set():
                    os.kill(first.pid, signal.SIGKILL)
                    killed.set()

        answers = run_queries(client, expected, tag="kill", on_answer=maybe_kill)
        assert killed.is_set()
        first.wait(timeout=10)
        assert first.returncode == -signal.SIGKILL
        deadline = time.monotonic() + 5
        while len(client.replicas()) != 1 and time.monotonic() < deadline:
            time.sleep(0.01)
        (survivor,) = client.replicas()
        (dead,) = both - {survivor}
        served = Counter(a.replica for a in answers)
        assert served[dead] > 0 and served[survivor] > served[dead], served  # it did work, then died
        assert len(answers) == QUERIES  # every query answered, each checked in run_queries
        # the queries made after the kill went to the survivor (retried there when in flight)
        assert all(a.replica == survivor for a in answers[-QUERIES // 3 :])


def test_several_workers_are_several_replicas_behind_one_endpoint(tmp_path: Path) -> None:
    port, zenoh_port = free_port(), free_port()
    z = endpoint(zenoh_port)
    log = tmp_path / "workers.log"
    with serve(["--port", str(port), "--workers", "2", "--zenoh-listen", z], log) as process:
        wait_ready(port, process, log)
        # client mode: the worker holding the endpoint routes for its clients, so one endpoint
        # reaches both workers (a peer would reach only the worker it is connected to)
        with DetourClient([z], mode="client", timeout=20.0) as client:
            assert client.wait_for_replicas(2, timeout=10), client.replicas()
            shares = Counter(client.request({**SCENE, "request_id": str(i)}).replica for i in range(20))
            assert set(shares) == client.replicas() and len(shares) == 2, shares
        for _ in range(4):  # whichever worker answers HTTP is ready, Zenoh included
            ready = httpx.get(f"http://127.0.0.1:{port}/readyz", timeout=5).json()
            assert ready == {"status": "ready", "checks": {"planner": "ok", "zenoh": "ok"}}
        assert process.poll() is None  # neither worker stopped the server
