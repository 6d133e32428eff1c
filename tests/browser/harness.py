"""What the browser tests and the picture script share: Chromium, its flags, a served app.

Chromium is Debian's (``apt-get install chromium``), never a Playwright download. It is launched
with exactly the flags this project allows; ``--host-resolver-rules`` is what keeps its DNS lookups
on the machine. The app runs in a real uvicorn subprocess on a free loopback port, in its own
session, and is always stopped by its PID.
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path

import httpx

__all__ = ["CHROMIUM", "CHROMIUM_FLAGS", "ROOT", "ensure_chromium", "serve", "free_port"]

ROOT = Path(__file__).resolve().parents[2]
CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-quic",
    "--host-resolver-rules=MAP * ~NOTFOUND, EXCLUDE 127.0.0.1, EXCLUDE localhost",
]
APP_FACTORY = "service.app:create_app"
STARTUP_SECONDS = 30.0
APT_SECONDS = 900


def _apt(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        ["apt-get", *args],
        capture_output=True,
        text=True,
        timeout=APT_SECONDS,
        env={**os.environ, "DEBIAN_FRONTEND": "noninteractive"},
        check=False,
    )


def ensure_chromium() -> str | None:
    """Install Debian's Chromium if it is missing and we may; ``None`` when it is there, else why not."""
    if CHROMIUM.exists():
        return None
    if not hasattr(os, "geteuid") or os.geteuid() != 0:
        return f"{CHROMIUM} is missing and, not being root, this run cannot 'apt-get install chromium'"
    if shutil.which("apt-get") is None:
        return f"{CHROMIUM} is missing and there is no apt-get to install it with"
    try:
        update = _apt("update")
        install = _apt("install", "-y", "--no-install-recommends", "chromium")
    except (OSError, subprocess.TimeoutExpired) as exc:
        return f"{CHROMIUM} is missing and 'apt-get install chromium' failed: {exc}"
    if CHROMIUM.exists():
        return None
    tail = (install.stderr or install.stdout or update.stderr).strip().splitlines()[-3:]
    return f"{CHROMIUM} is missing and 'apt-get install chromium' failed: {' / '.join(tail)}"


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _stop(process: subprocess.Popen[bytes]) -> None:
    if process.poll() is not None:
        return
    process.send_signal(signal.SIGTERM)
    try:
        process.wait(timeout=15)
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGKILL)  # its own session: only the server
        process.wait(timeout=5)


def _wait_until_up(base: str, process: subprocess.Popen[bytes], log: Path) -> None:
    deadline = time.monotonic() + STARTUP_SECONDS
    while time.monotonic() < deadline:
        if process.poll() is not None:
            raise RuntimeError(f"the server exited with {process.returncode}: {log.read_text()[-2000:]}")
        try:
            if httpx.get(f"{base}/healthz", timeout=1.0).status_code == 200:
                return
        except httpx.TransportError:
            pass
        time.sleep(0.1)
    raise RuntimeError(f"the server did not come up: {log.read_text()[-2000:]}")


@contextmanager
def serve(log: Path, environment: Mapping[str, str] | None = None) -> Iterator[str]:
    """The service with the viewer, on a free loopback port; yields its base URL, then stops it."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("DETOUR_")}
    env.update(environment or {})
    port = free_port()
    command = [
        sys.executable,
        "-m",
        "uvicorn",
        APP_FACTORY,
        "--factory",
        "--host",
        "127.0.0.1",
        "--port",
        str(port),
        "--log-level",
        "warning",
    ]
    with log.open("wb") as sink:
        process = subprocess.Popen(
            command, cwd=ROOT, stdout=sink, stderr=subprocess.STDOUT, env=env, start_new_session=True
        )
        try:
            base = f"http://127.0.0.1:{port}"
            _wait_until_up(base, process, log)
            yield base
        finally:
            _stop(process)
