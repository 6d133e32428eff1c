"""Run ``detour serve`` as a child process: for end-to-end tests, benchmarks and embedding.

The server runs in its own session on free loopback ports, is waited for until ``/readyz``
answers 200, and is always stopped by its PID: SIGTERM first (uvicorn drains and stops its
workers), then SIGKILL for its whole process group if it lingers.
"""

from __future__ import annotations

import http.client
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import IO

__all__ = ["free_port", "detour_command", "wait_until_ready", "stop", "detour_serve"]


def free_port() -> int:
    """A TCP port free on 127.0.0.1 right now."""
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


def wait_until_ready(port: int, process: subprocess.Popen[bytes] | None, timeout: float = 60.0) -> None:
    """Return once ``GET /readyz`` on ``port`` answers 200; raise if the process exits first."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if process is not None and process.poll() is not None:
            raise RuntimeError(f"detour serve exited with status {process.returncode}")
        connection = http.client.HTTPConnection("127.0.0.1", port, timeout=2)
        try:
            connection.request("GET", "/readyz")
            if connection.getresponse().status == 200:
                return
        except OSError:
            pass
        finally:
            connection.close()
        time.sleep(0.1)
    raise RuntimeError(f"detour serve on port {port} did not become ready within {timeout:g} s")


def stop(process: subprocess.Popen[bytes]) -> None:
    """SIGTERM, then SIGKILL for the process's whole group (its own session) if it lingers."""
    if process.poll() is not None:
        return
    process.send_signal(signal.SIGTERM)
    try:
        process.wait(timeout=15)
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGKILL)
        process.wait(timeout=5)


@contextmanager
def detour_serve(
    args: Sequence[str],
    *,
    port: int | None = None,
    output: IO[bytes] | None = None,
    timeout: float = 60.0,
    environment: Mapping[str, str] | None = None,
) -> Iterator[tuple[subprocess.Popen[bytes], int]]:
    """``detour serve --port PORT ARGS...`` until the block ends: yields (process, HTTP port).

    ``DETOUR_*`` variables of this process are not passed on, so only ``args`` and
    ``environment`` (variables set for the child) configure it.
    """
    port = port or free_port()
    env = {k: v for k, v in os.environ.items() if not k.startswith("DETOUR_")}
    env.update(environment or {})
    process = subprocess.Popen(
        [*detour_command(), "serve", "--port", str(port), *args],
        env=env,
        stdout=output,
        stderr=subprocess.STDOUT if output is not None else None,
        start_new_session=True,
    )
    try:
        wait_until_ready(port, process, timeout)
        yield process, port
    finally:
        stop(process)
