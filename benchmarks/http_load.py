"""HTTP load benchmark: plans/s and latency of ``POST /v1/plan`` at 1, 8 and 64 concurrent clients.

    python -m benchmarks.http_load                      # paper-static, 2 workers, 5 s per level
    python -m benchmarks.http_load --duration 10 --concurrency 1 8 64 128
    python -m benchmarks.http_load --url http://127.0.0.1:8000   # drive a server already running
    python -m benchmarks.http_load --bare                # and a bare FastAPI app, in the same run

Starts ``detour serve --workers 2`` on a free loopback port (unless ``--url``), waits until it is
ready, drives it with an asynchronous HTTP client (aiohttp: a light client matters, since it shares
the machine's cores with the server) for a bounded time per concurrency level, prints a table, and
always stops the server it started (by its PID). Only loopback addresses are accepted.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import subprocess
import sys
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import urlsplit

import aiohttp

from service.process import detour_serve, free_port, stop, wait_until_ready

__all__ = ["Level", "drive", "main"]

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_SCENARIO = ROOT / "examples" / "paper-static.json"
LOOPBACK = ("127.0.0.1", "localhost", "::1")


@dataclass(frozen=True, slots=True)
class Level:
    """The result of one concurrency level."""

    clients: int
    seconds: float
    latencies_ms: tuple[float, ...]  # of successful plans, sorted
    errors: int

    @property
    def plans_per_second(self) -> float:
        return len(self.latencies_ms) / self.seconds

    def percentile(self, q: float) -> float:
        """Nearest-rank percentile ``q`` in [0, 100] of the latencies (ms); NaN without any."""
        if not self.latencies_ms:
            return float("nan")
        rank = max(1, int(round(q / 100.0 * len(self.latencies_ms))))
        return self.latencies_ms[min(rank, len(self.latencies_ms)) - 1]


async def _client(
    session: aiohttp.ClientSession,
    url: str,
    body: bytes,
    deadline: float,
    latencies: list[float],
    errors: list[int],
) -> None:
    headers = {"content-type": "application/json"}
    while time.perf_counter() < deadline:
        started = time.perf_counter()
        try:
            async with session.post(url, data=body, headers=headers) as response:
                payload = await response.read()
                ok = response.status == 200 and payload.startswith(b'{"status":"ok"')
        except aiohttp.ClientError:
            ok = False
        if ok:
            latencies.append((time.perf_counter() - started) * 1000.0)
        else:
            errors.append(1)


async def drive(base: str, body: bytes, clients: int, seconds: float) -> Level:
    """``clients`` concurrent loops posting ``body`` to ``base``/v1/plan for ``seconds``."""
    latencies: list[float] = []
    errors: list[int] = []
    connector = aiohttp.TCPConnector(limit=clients, force_close=False)
    timeout = aiohttp.ClientTimeout(total=30)
    async with aiohttp.ClientSession(connector=connector, timeout=timeout) as session:
        started = time.perf_counter()
        deadline = started + seconds
        await asyncio.gather(
            *(_client(session, f"{base}/v1/plan", body, deadline, latencies, errors) for _ in range(clients))
        )
        elapsed = time.perf_counter() - started
    return Level(clients, elapsed, tuple(sorted(latencies)), len(errors))


def _wait_ready(base: str, timeout: float) -> None:
    port = urlsplit(base).port
    if port is None:
        raise SystemExit(f"{base}: give the port explicitly")
    try:
        wait_until_ready(port, None, timeout)
    except RuntimeError as exc:
        raise SystemExit(str(exc)) from None


@contextmanager
def _bare_server(workers: int) -> Iterator[str]:
    """The bare FastAPI app (:mod:`benchmarks.bare_app`) under the same uvicorn, stopped by its PID."""
    port = free_port()
    command = [
        sys.executable, "-m", "uvicorn", "benchmarks.bare_app:app", "--host", "127.0.0.1",
        "--port", str(port), "--workers", str(workers), "--log-level", "warning", "--no-access-log",
    ]  # fmt: skip
    process = subprocess.Popen(command, cwd=ROOT, start_new_session=True)
    try:
        wait_until_ready(port, process, 60.0)
        yield f"http://127.0.0.1:{port}"
    finally:
        stop(process)


@contextmanager
def _server(workers: int, log_level: str) -> Iterator[str]:
    """``detour serve`` on a free loopback port, stopped by its PID however the benchmark ends."""
    # HTTP only (Zenoh would listen on its fixed default port; benchmarks/zenoh_rtt.py covers it)
    args = ["--workers", str(workers), "--log-level", log_level, "--no-zenoh"]
    with detour_serve(args) as (_, port):
        yield f"http://127.0.0.1:{port}"


def format_levels(levels: Sequence[Level]) -> str:
    lines = [f"{'clients':>7}  {'plans':>7}  {'plans/s':>8}  {'p50 ms':>7}  {'p99 ms':>7}  {'errors':>6}"]
    for r in levels:
        lines.append(
            f"{r.clients:>7}  {len(r.latencies_ms):>7}  {r.plans_per_second:>8.0f}  "
            f"{r.percentile(50):>7.2f}  {r.percentile(99):>7.2f}  {r.errors:>6}"
        )
    return "\n".join(lines)


def _run(base: str, body: bytes, args: argparse.Namespace) -> list[Level]:
    asyncio.run(drive(base, body, max(args.concurrency), args.warmup))  # warm both workers up
    levels = []
    for clients in args.concurrency:
        levels.append(asyncio.run(drive(base, body, clients, args.duration)))
        print(format_levels(levels[-1:]).splitlines()[-1], file=sys.stderr, flush=True)
    return levels


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m benchmarks.http_load", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--scenario", type=Path, default=DEFAULT_SCENARIO)
    parser.add_argument("--concurrency", type=int, nargs="+", default=[1, 8, 64])
    parser.add_argument("--duration", type=float, default=5.0, help="seconds per level (default 5)")
    parser.add_argument("--warmup", type=float, default=1.0, help="seconds of warm-up (default 1)")
    parser.add_argument(
        "--algorithm", choices=("visibility", "direction"), help="default: the scenario's own"
    )
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--log-level", default="warning", help="of the server started (default warning)")
    parser.add_argument("--url", help="benchmark this running server (loopback only) instead of starting one")
    parser.add_argument(
        "--bare",
        action="store_true",
        help="also measure a bare FastAPI app (benchmarks/bare_app.py) under the same uvicorn, same run",
    )
    args = parser.parse_args(argv)
    if not 0 < args.duration <= 120:
        parser.error("--duration must be in (0, 120] seconds")
    body = args.scenario.read_bytes()
    if args.algorithm:
        document = json.loads(body)
        document["planner"] = {**document.get("planner", {}), "algorithm": args.algorithm}
        body = json.dumps(document).encode()
    if args.url:
        if urlsplit(args.url).hostname not in LOOPBACK:
            parser.error("--url must be a loopback address")
        base = args.url.rstrip("/")
        _wait_ready(base, timeout=5.0)
        levels = _run(base, body, args)
        where = base
    else:
        with _server(args.workers, args.log_level) as base:
            levels = _run(base, body, args)
        where = f"detour serve --workers {args.workers} (log level {args.log_level})"
    planner = args.algorithm or "the scenario's planner"
    print(f"{args.scenario.name} ({planner}), {args.duration:g} s per level, {where}, {os.cpu_count()} CPUs")
    print(format_levels(levels))
    if args.bare:
        with _bare_server(args.workers) as bare_base:
            bare = _run(bare_base, body, args)
        print(f"bare FastAPI app (benchmarks/bare_app.py), uvicorn --workers {args.workers}, same body")
        print(format_levels(bare))
        for mine, floor in zip(levels, bare, strict=True):
            share = mine.plans_per_second / floor.plans_per_second if floor.plans_per_second else 0.0
            print(f"{mine.clients:>7} clients: Detour {share:.0%} of the bare app's requests/s")
    try:
        load = os.getloadavg()
        print(f"load average after the run: {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")
    except OSError:
        pass
    return 1 if any(r.errors for r in levels) else 0


if __name__ == "__main__":
    raise SystemExit(main())
