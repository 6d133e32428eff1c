"""HTTP load benchmark: plans/s and latency of ``POST /v1/plan`` at 1, 8 and 64 concurrent clients.

    python -m benchmarks.http_load                      # paper-static, 2 workers, 5 s per level
    python -m benchmarks.http_load --duration 10 --concurrency 1 8 64 128
    python -m benchmarks.http_load --url http://127.0.0.1:8000   # drive a server already running
    python -m benchmarks.http_load --bare                # and a bare FastAPI app, side by side
    python -m benchmarks.http_load --bare --concurrency 1 64 --rounds 3

Starts ``detour serve --workers 2`` on a free loopback port (unless ``--url``), waits until it is
ready, drives it with an asynchronous HTTP client (aiohttp: a light client matters, since it shares
the machine's cores with the server) for a bounded time per concurrency level, prints a table, and
always stops the server it started (by its PID). Only loopback addresses are accepted.

With ``--bare`` the bare FastAPI app (:mod:`benchmarks.bare_app`) runs beside Detour under the same
uvicorn and worker count, both started up front, and every level is measured on one, then at once
on the other (the order flipping each round): on a machine whose other load comes and goes, the
two figures of a level share its conditions, and the share of the bare app's requests/s is taken
per round. For servers it started, the benchmark also reports the server's CPU time per request
(user + system of the server's processes over the level, from ``/proc``): the figure that other
load on the machine disturbs least.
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
    cpu_seconds: float | None = None  # of the server's processes over the level, when known

    @property
    def cpu_ms_per_request(self) -> float:
        """The server's CPU time per request (ms); NaN when unknown."""
        requests = len(self.latencies_ms) + self.errors
        if self.cpu_seconds is None or not requests:
            return float("nan")
        return self.cpu_seconds * 1000.0 / requests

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


def _descendants(pid: int) -> list[int]:
    """``pid`` and every process below it (Linux ``/proc``; just ``pid`` where that is missing)."""
    found, stack = [], [pid]
    while stack:
        current = stack.pop()
        found.append(current)
        try:
            for task in os.listdir(f"/proc/{current}/task"):
                with open(f"/proc/{current}/task/{task}/children") as children:
                    stack.extend(int(c) for c in children.read().split())
        except OSError:
            pass
    return found


def cpu_seconds(pid: int | None) -> float | None:
    """User + system CPU time of process ``pid`` and its descendants (``None`` if unknown)."""
    if pid is None:
        return None
    total = 0
    try:
        for p in _descendants(pid):
            with open(f"/proc/{p}/stat") as stat:
                fields = stat.read().rpartition(")")[2].split()
            total += int(fields[11]) + int(fields[12])  # utime, stime (fields 14, 15 of stat)
    except (OSError, ValueError, IndexError):
        return None
    return total / os.sysconf("SC_CLK_TCK")


async def drive(base: str, body: bytes, clients: int, seconds: float, pid: int | None = None) -> Level:
    """``clients`` concurrent loops posting ``body`` to ``base``/v1/plan for ``seconds``; the CPU
    time of the server process ``pid`` (and its workers) over the run, when given."""
    latencies: list[float] = []
    errors: list[int] = []
    connector = aiohttp.TCPConnector(limit=clients, force_close=False)
    timeout = aiohttp.ClientTimeout(total=30)
    async with aiohttp.ClientSession(connector=connector, timeout=timeout) as session:
        cpu_before = cpu_seconds(pid)
        started = time.perf_counter()
        deadline = started + seconds
        await asyncio.gather(
            *(_client(session, f"{base}/v1/plan", body, deadline, latencies, errors) for _ in range(clients))
        )
        elapsed = time.perf_counter() - started
        cpu_after = cpu_seconds(pid)
    cpu = cpu_after - cpu_before if cpu_before is not None and cpu_after is not None else None
    return Level(clients, elapsed, tuple(sorted(latencies)), len(errors), cpu)


def _wait_ready(base: str, timeout: float) -> None:
    port = urlsplit(base).port
    if port is None:
        raise SystemExit(f"{base}: give the port explicitly")
    try:
        wait_until_ready(port, None, timeout)
    except RuntimeError as exc:
        raise SystemExit(str(exc)) from None


@contextmanager
def _bare_server(workers: int) -> Iterator[tuple[str, int]]:
    """The bare FastAPI app (:mod:`benchmarks.bare_app`) under the same uvicorn, stopped by its PID."""
    port = free_port()
    command = [
        sys.executable, "-m", "uvicorn", "benchmarks.bare_app:app", "--host", "127.0.0.1",
        "--port", str(port), "--workers", str(workers), "--log-level", "warning", "--no-access-log",
    ]  # fmt: skip
    process = subprocess.Popen(command, cwd=ROOT, start_new_session=True)
    try:
        wait_until_ready(port, process, 60.0)
        yield f"http://127.0.0.1:{port}", process.pid
    finally:
        stop(process)


@contextmanager
def _server(workers: int, log_level: str) -> Iterator[tuple[str, int]]:
    """``detour serve`` on a free loopback port, stopped by its PID however the benchmark ends."""
    # HTTP only (Zenoh would listen on its fixed default port; benchmarks/zenoh_rtt.py covers it)
    args = ["--workers", str(workers), "--log-level", log_level, "--no-zenoh"]
    with detour_serve(args) as (process, port):
        yield f"http://127.0.0.1:{port}", process.pid


def format_levels(levels: Sequence[Level]) -> str:
    lines = [
        f"{'clients':>7}  {'plans':>7}  {'plans/s':>8}  {'p50 ms':>7}  {'p99 ms':>7}  {'errors':>6}"
        f"  {'server CPU ms/req':>17}"
    ]
    for r in levels:
        lines.append(
            f"{r.clients:>7}  {len(r.latencies_ms):>7}  {r.plans_per_second:>8.0f}  "
            f"{r.percentile(50):>7.2f}  {r.percentile(99):>7.2f}  {r.errors:>6}  "
            f"{r.cpu_ms_per_request:>17.2f}"
        )
    return "\n".join(lines)


def merge(levels: Sequence[Level]) -> Level:
    """One level of several runs at the same concurrency: their plans, time, errors and CPU."""
    cpu = [r.cpu_seconds for r in levels]
    return Level(
        levels[0].clients,
        sum(r.seconds for r in levels),
        tuple(sorted(x for r in levels for x in r.latencies_ms)),
        sum(r.errors for r in levels),
        None if any(c is None for c in cpu) else sum(c for c in cpu if c is not None),
    )


def _run(base: str, body: bytes, args: argparse.Namespace, pid: int | None = None) -> list[Level]:
    asyncio.run(drive(base, body, max(args.concurrency), args.warmup))  # warm both workers up
    levels = []
    for clients in args.concurrency:
        levels.append(asyncio.run(drive(base, body, clients, args.duration, pid)))
        print(format_levels(levels[-1:]).splitlines()[-1], file=sys.stderr, flush=True)
    return levels


def _side_by_side(
    servers: Sequence[tuple[str, int]], body: bytes, args: argparse.Namespace
) -> tuple[list[list[Level]], list[list[float]]]:
    """Each level on every server in turn, ``args.rounds`` times (the order flipping each round).

    Returns the levels per server (merged over the rounds) and, per concurrency, the first server's
    share of the second's requests/s in each round.
    """
    for base, _ in servers:
        asyncio.run(drive(base, body, max(args.concurrency), args.warmup))
    runs: list[list[list[Level]]] = [[[] for _ in args.concurrency] for _ in servers]
    shares: list[list[float]] = [[] for _ in args.concurrency]
    for round_ in range(args.rounds):
        for i, clients in enumerate(args.concurrency):
            order = list(range(len(servers)))
            if (round_ + i) % 2:
                order.reverse()
            rates = {}
            for s in order:
                base, pid = servers[s]
                level = asyncio.run(drive(base, body, clients, args.duration, pid))
                runs[s][i].append(level)
                rates[s] = level.plans_per_second
                print(f"round {round_ + 1}, server {s}: " + format_levels([level]).splitlines()[-1],
                      file=sys.stderr, flush=True)  # fmt: skip
            shares[i].append(rates[0] / rates[1] if rates[1] else 0.0)
    return [[merge(r) for r in per_server] for per_server in runs], shares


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
        help="also measure a bare FastAPI app (benchmarks/bare_app.py) under the same uvicorn, "
        "each level on both, side by side",
    )
    parser.add_argument(
        "--rounds", type=int, default=1, help="with --bare: measure every level this many times (default 1)"
    )
    args = parser.parse_args(argv)
    if not 0 < args.duration <= 120:
        parser.error("--duration must be in (0, 120] seconds")
    if not 1 <= args.rounds <= 20:
        parser.error("--rounds must be in [1, 20]")
    if args.bare and args.url:
        parser.error("--bare measures servers it starts itself; drop --url")
    body = args.scenario.read_bytes()
    if args.algorithm:
        document = json.loads(body)
        document["planner"] = {**document.get("planner", {}), "algorithm": args.algorithm}
        body = json.dumps(document).encode()
    load_before = os.getloadavg()
    bare: list[Level] = []
    shares: list[list[float]] = []
    if args.url:
        if urlsplit(args.url).hostname not in LOOPBACK:
            parser.error("--url must be a loopback address")
        base = args.url.rstrip("/")
        _wait_ready(base, timeout=5.0)
        levels = _run(base, body, args)
        where = base
    elif args.bare:
        with _server(args.workers, args.log_level) as mine, _bare_server(args.workers) as theirs:
            (levels, bare), shares = _side_by_side([mine, theirs], body, args)
        where = f"detour serve --workers {args.workers} (log level {args.log_level})"
    else:
        with _server(args.workers, args.log_level) as (base, pid):
            levels = _run(base, body, args, pid)
        where = f"detour serve --workers {args.workers} (log level {args.log_level})"
    planner = args.algorithm or "the scenario's planner"
    rounds = f", {args.rounds} rounds" if args.bare else ""
    print(
        f"{args.scenario.name} ({planner}), {args.duration:g} s per level{rounds}, {where}, "
        f"{os.cpu_count()} CPUs"
    )
    print(format_levels(levels))
    if args.bare:
        print(f"bare FastAPI app (benchmarks/bare_app.py), uvicorn --workers {args.workers}, same body")
        print(format_levels(bare))
        for detour, floor, per_round in zip(levels, bare, shares, strict=True):
            share = detour.plans_per_second / floor.plans_per_second if floor.plans_per_second else 0.0
            each = ", ".join(f"{s:.0%}" for s in per_round)
            print(
                f"{detour.clients:>7} clients: Detour {share:.0%} of the bare app's requests/s "
                f"(rounds: {each})"
            )
    print(
        f"load average before the run: {load_before[0]:.2f} {load_before[1]:.2f} {load_before[2]:.2f}; "
        "after: {:.2f} {:.2f} {:.2f}".format(*os.getloadavg())
    )
    return 1 if any(r.errors for r in [*levels, *bare]) else 0


if __name__ == "__main__":
    raise SystemExit(main())
