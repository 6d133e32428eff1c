"""Zenoh query round trips beside HTTP's, against one ``detour serve``: p50/p99 at 1 and 16 in flight.

    python -m benchmarks.zenoh_rtt                         # paper-static, 1000 queries per level
    python -m benchmarks.zenoh_rtt --queries 2000 --in-flight 1 4 16 --workers 2
    python -m benchmarks.zenoh_rtt --scenario examples/edge-empty.json   # a scene that costs ~nothing
    python -m benchmarks.zenoh_rtt --in-flight 1 --bare    # and a bare Zenoh replica, the floor

Starts ``detour serve`` on free loopback ports (HTTP and Zenoh, multicast scouting and gossip off),
waits until it is ready, then sends the same request (the scenario file as it is) ``--queries``
times per level: over Zenoh with :class:`service.client.DetourClient` (each query to one replica's
own key, client mode so one endpoint reaches every worker), and over HTTP (``POST /v1/plan`` on
keep-alive connections from the standard library, one per thread). Prints a markdown table:
round trip p50/p99, plans/s, the planner's own p50 (``compute_ms`` of the answers) and the p50 of
round trip minus planner time per query — the transport and service overhead. Stops the server it
started (by its PID) however the run ends. Not part of the test suite.

With ``--bare``, a bare Zenoh replica (:mod:`benchmarks.bare_zenoh`: the same keys and liveliness
token, no validation, no planning, no queue; it answers every query on Zenoh's callback thread with
Detour's own answer to the scenario, ``compute_ms`` set to 0) runs beside it, queried by the same
client in the same run, level by level: what Zenoh and the client cost with no service at all.
"""

from __future__ import annotations

import argparse
import http.client
import os
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass
from pathlib import Path

import pydantic_core

from service.client import DetourClient
from service.process import detour_serve, free_port

__all__ = ["Level", "main", "measure"]

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_SCENARIO = ROOT / "examples" / "paper-static.json"
WARMUP = 50

Ask = Callable[[], tuple[bool, float]]
"""One request: (ok, the planner's compute_ms from the answer)."""


@dataclass(frozen=True, slots=True)
class Level:
    """The figures of one transport at one number of queries in flight."""

    transport: str
    in_flight: int
    seconds: float
    round_trips_ms: tuple[float, ...]  # sorted
    overheads_ms: tuple[float, ...]  # round trip minus compute_ms, sorted
    computes_ms: tuple[float, ...]  # sorted
    errors: int

    @staticmethod
    def percentile(values: Sequence[float], q: float) -> float:
        """Nearest-rank percentile ``q`` in [0, 100] (NaN without values)."""
        if not values:
            return float("nan")
        rank = max(1, round(q / 100.0 * len(values)))
        return values[min(rank, len(values)) - 1]

    def row(self) -> str:
        p = self.percentile
        rate = len(self.round_trips_ms) / self.seconds
        return (
            f"| {self.transport} | {self.in_flight} | {len(self.round_trips_ms)} | "
            f"{p(self.round_trips_ms, 50):.2f} | {p(self.round_trips_ms, 99):.2f} | {rate:.0f} | "
            f"{p(self.computes_ms, 50):.2f} | {p(self.overheads_ms, 50):.2f} | "
            f"{p(self.overheads_ms, 99):.2f} | {self.errors} |"
        )


HEADER = (
    "| transport | in flight | queries | p50 ms | p99 ms | plans/s | planner p50 ms "
    "| overhead p50 ms | overhead p99 ms | errors |\n"
    "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"
)


def measure(transport: str, make_ask: Callable[[], Ask], queries: int, in_flight: int) -> Level:
    """``queries`` requests from ``in_flight`` threads, each with its own ``make_ask()``."""
    turn = iter(range(queries))
    lock = threading.Lock()
    results: list[tuple[float, float]] = []
    errors = [0]

    def loop() -> None:
        ask = make_ask()
        while True:
            with lock:
                if next(turn, None) is None:
                    return
            started = time.perf_counter()
            try:
                ok, compute = ask()
            except Exception:
                ok, compute = False, 0.0
            elapsed = (time.perf_counter() - started) * 1000.0
            with lock:
                if ok:
                    results.append((elapsed, compute))
                else:
                    errors[0] += 1

    threads = [threading.Thread(target=loop) for _ in range(in_flight)]
    started = time.perf_counter()
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    seconds = time.perf_counter() - started
    return Level(
        transport,
        in_flight,
        seconds,
        tuple(sorted(r for r, _ in results)),
        tuple(sorted(r - c for r, c in results)),
        tuple(sorted(c for _, c in results)),
        errors[0],
    )


def zenoh_asker(client: DetourClient, body: bytes) -> Callable[[], Ask]:
    def make() -> Ask:
        def ask() -> tuple[bool, float]:
            answer = client.request(body)
            return answer.ok and answer.document.get("status") == "ok", float(answer.document["compute_ms"])

        return ask

    return make


def http_asker(port: int, body: bytes) -> Callable[[], Ask]:
    def make() -> Ask:
        connection = http.client.HTTPConnection("127.0.0.1", port, timeout=30)
        headers = {"content-type": "application/json"}

        def ask() -> tuple[bool, float]:
            connection.request("POST", "/v1/plan", body=body, headers=headers)
            response = connection.getresponse()
            document = pydantic_core.from_json(response.read())  # the parser the Zenoh client uses
            return response.status == 200 and document["status"] == "ok", float(document["compute_ms"])

        return ask

    return make


@contextmanager
def _server(workers: int, log_level: str) -> Iterator[tuple[int, str]]:
    """``detour serve`` on free loopback ports: (HTTP port, Zenoh endpoint); stopped by its PID."""
    zenoh_endpoint = f"tcp/127.0.0.1:{free_port()}"
    args = ["--workers", str(workers), "--log-level", log_level, "--zenoh-listen", zenoh_endpoint]
    with detour_serve(args) as (_, port):
        yield port, zenoh_endpoint


def _answer_of(client: DetourClient, body: bytes) -> bytes:
    """Detour's answer to ``body`` as it came over Zenoh, with ``compute_ms`` 0 (for the bare replica)."""
    replica = sorted(client.replicas())[0]
    for reply in client.session.get(client.keys.replica_plan(replica), payload=body, timeout=30):
        if reply.ok is not None:
            document = pydantic_core.from_json(reply.ok.payload.to_bytes())
            document["compute_ms"] = 0.0
            return pydantic_core.to_json(document)
    raise SystemExit("Detour did not answer the scenario")


@contextmanager
def _bare_replica(answer: bytes) -> Iterator[str]:
    """:mod:`benchmarks.bare_zenoh` on a free loopback port answering ``answer``; stopped by its PID."""
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    with tempfile.TemporaryDirectory(prefix="detour-bare-zenoh-") as folder:
        path = Path(folder) / "answer.json"
        path.write_bytes(answer)
        command = [sys.executable, "-m", "benchmarks.bare_zenoh", "--listen", endpoint, "--answer", str(path)]
        process = subprocess.Popen(command, cwd=ROOT, stdout=subprocess.PIPE, start_new_session=True)
        try:
            assert process.stdout is not None
            if not process.stdout.readline():  # its one line once it listens (b"" if it died)
                raise SystemExit("the bare Zenoh replica did not start")
            yield endpoint
        finally:
            process.terminate()
            try:
                process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait(timeout=5)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m benchmarks.zenoh_rtt", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--scenario", type=Path, default=DEFAULT_SCENARIO)
    parser.add_argument("--queries", type=int, default=1000, help="per transport and level (default 1000)")
    parser.add_argument("--in-flight", type=int, nargs="+", default=[1, 16])
    parser.add_argument("--workers", type=int, default=1, help="of the server (default 1)")
    parser.add_argument("--log-level", default="warning")
    parser.add_argument("--bare", action="store_true", help="also measure a bare Zenoh replica, the floor")
    args = parser.parse_args(argv)
    if not 1 <= args.queries <= 1_000_000:
        parser.error("--queries must be in [1, 1000000]")
    body = args.scenario.read_bytes()
    load_before = os.getloadavg()[0]  # of the machine before this run adds its own
    levels: list[Level] = []
    with ExitStack() as stack:
        port, zenoh_endpoint = stack.enter_context(_server(args.workers, args.log_level))
        client = stack.enter_context(
            DetourClient([zenoh_endpoint], mode="client", timeout=60.0, attempt_timeout=30.0)
        )
        if not client.wait_for_replicas(args.workers, timeout=10):
            raise SystemExit(f"only {len(client.replicas())} Zenoh replicas came up")
        transports = {"zenoh": zenoh_asker(client, body), "http": http_asker(port, body)}
        if args.bare:
            bare_endpoint = stack.enter_context(_bare_replica(_answer_of(client, body)))
            bare = stack.enter_context(
                DetourClient([bare_endpoint], mode="client", timeout=60.0, attempt_timeout=30.0)
            )
            if not bare.wait_for_replicas(1, timeout=10):
                raise SystemExit("the bare Zenoh replica did not come up")
            transports["zenoh (bare)"] = zenoh_asker(bare, body)
        for name, make_ask in transports.items():
            measure(name, make_ask, WARMUP, max(args.in_flight))
        for in_flight in args.in_flight:  # every transport at a level, one after the other
            for name, make_ask in transports.items():
                levels.append(measure(name, make_ask, args.queries, in_flight))
                print(levels[-1].row(), file=sys.stderr, flush=True)
    print(
        f"\n{args.scenario.name}, {args.queries} queries per row, detour serve --workers {args.workers}, "
        f"{os.cpu_count()} CPUs, load average {load_before:.1f} before the run, "
        f"{os.getloadavg()[0]:.1f} after\n"
    )
    print(HEADER)
    for level in levels:
        print(level.row())
    return 1 if any(level.errors for level in levels) else 0


if __name__ == "__main__":
    raise SystemExit(main())
