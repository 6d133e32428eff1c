"""What the browser tests and the picture script share: Chromium, its flags, a served app.

Chromium is Debian's (``apt-get install chromium``), never a Playwright download. It is launched
with exactly the flags this project allows; ``--host-resolver-rules`` is what keeps its DNS lookups
on the machine. The app runs in a real uvicorn subprocess on a free loopback port, in its own
session, and is always stopped by its PID.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path

from service.process import free_port, stop, wait_until_ready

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
            try:
                wait_until_ready(port, process, STARTUP_SECONDS)
            except RuntimeError as exc:
                raise RuntimeError(f"{exc}: {log.read_text()[-2000:]}") from None
            yield f"http://127.0.0.1:{port}"
        finally:
            stop(process)
