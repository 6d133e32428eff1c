"""Soak: two replicas under mixed ordinary and hostile traffic, one killed and restarted midway.

    python -m tests.service.soak --minutes 10      # the issue's soak (issue 12)
    python -m tests.service.soak --minutes 1       # a quick look

A separate command, not part of the test run. It starts two ``detour serve`` processes on free
loopback ports (HTTP each, Zenoh peers: the second connects to the first; scouting off, explicit
``tcp/127.0.0.1`` endpoints) and, for ``--minutes``, sends:

* ordinary traffic, whose every answer must come and be the right one: Zenoh queries through
  :class:`service.client.DetourClient` (which retries elsewhere when a replica does not answer),
  the pub/sub path (:class:`service.client.RobotLink`), and HTTP to either replica (trying the
  other one when a connection fails, as a load balancer would); each answer must echo its
  ``request_id`` and be a plan the independent verifier (:func:`planner.verify.verify`) accepts
  for its scene. (How many are also the very plan this process computes is counted too: under
  load the timing layer may stop a search at its own cap and answer another valid plan.)
* hostile traffic, whose every answer must be a client error or a ``timeout``/``overloaded`` 503,
  never another 5xx, never silence from a live replica: junk and wrongly typed bodies, lone
  surrogates (twice over Zenoh, the body that once stopped a replica), closed rings, non-JSON
  content types, bodies over the limit, a 1 ms budget on a 1,000-obstacle scene, 10,000-circle maps
  with a 200 ms budget (each a new map), big batches, and trickling clients.

Halfway through, the first replica is killed with SIGKILL and started again on the same ports. The
resident memory (RSS) of each replica is sampled every few seconds. The report gives the counts,
the answer shares, and RSS first/last/max per replica; the exit status is 0 only when no ordinary
answer was lost or wrong and no hostile request got a 5xx other than ``timeout``/``overloaded``.
Every process started is stopped by its PID, however the soak ends.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import httpx
import zenoh

from planner.verify import verify
from schemas.convert import to_environment
from schemas.environment import PlanRequest
from schemas.plan import PlanDocument
from service import core
from service.client import DetourClient, NoReplicaAnswered
from service.process import detour_command, free_port, stop, wait_until_ready
from service.settings import Settings
from service.zenoh_config import client_config
from tests.scenarios import load_document
from tests.service.helpers import waypoints_of

__all__ = ["main"]

BAD_HOSTILE = frozenset(
    {
        "hostile http 5xx",
        "hostile http no answer",
        "hostile zenoh internal",
        "hostile zenoh bad document",
        "hostile zenoh silent",
        "slow client held",
        "slow client error",
    }
)
"""What a hostile request must never get: a 5xx other than timeout/overloaded, or no answer from a
live replica."""

BUDGET_MS = 5_000  # ordinary requests: generous, the box is shared; a timeout would count as wrong
SCENES: dict[str, dict[str, Any]] = {
    "paper-static": {**load_document("paper-static"), "planner": {"time_budget_ms": BUDGET_MS}},
    "paper-static/direction": {
        **load_document("paper-static"),
        "planner": {"algorithm": "direction", "time_budget_ms": BUDGET_MS},
    },
    "paper-dynamic": {**load_document("paper-dynamic"), "planner": {"time_budget_ms": BUDGET_MS}},
    "paper-partial": {**load_document("paper-partial"), "planner": {"time_budget_ms": BUDGET_MS}},
}
REPLICA_ENV = {  # short read timeouts, so trickling clients are answered within the soak
    "DETOUR_HEADER_TIMEOUT_S": "3",
    "DETOUR_BODY_TIMEOUT_S": "3",
}
SMALL: dict[str, Any] = {
    "robot": {"radius": 0.2, "clearance": 0.1, "speed": 0.5},
    "start": [0, 0],
    "goal": [4, 0],
    "obstacles": [{"id": "box", "shape": {"type": "rectangle", "min": [1.8, -0.5], "max": [2.2, 0.5]}}],
}


def _comparable(document: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in document.items() if k not in ("compute_ms", "request_id")}


def expected_answers() -> dict[str, dict[str, Any]]:
    """The document of each ordinary scene, planned in this process (as the pydantic model writes
    it, so that the pub/sub path's models compare too)."""
    out = {}
    for name, scene in SCENES.items():
        status, body = core.handle_plan_bytes(json.dumps(scene).encode(), settings=Settings())
        if status != 200:
            raise SystemExit(f"{name}: the scene itself is answered {status}: {body[:200]!r}")
        out[name] = _comparable(PlanDocument.model_validate_json(body).model_dump(mode="json"))
    return out


ENVIRONMENTS = {name: to_environment(PlanRequest.model_validate(scene)) for name, scene in SCENES.items()}


class Faults:
    """When the kill happened: a request that overlapped it may go unanswered (that replica died
    under it), any other must not. ``mark()`` before a request, ``clean_since(mark)`` after it."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._epoch = 0
        self._down = False

    def begin(self) -> None:
        with self._lock:
            self._epoch += 1
            self._down = True

    def end(self) -> None:
        with self._lock:
            self._epoch += 1
            self._down = False

    def mark(self) -> int:
        with self._lock:
            return self._epoch

    def clean_since(self, mark: int) -> bool:
        with self._lock:
            return not self._down and self._epoch == mark


def judge(
    tally: Tally, path: str, name: str, rid: str, document: dict[str, Any], expected: dict[str, Any]
) -> None:
    """Count an ordinary answer: ``ok`` (and ``exact`` when it is this process's very plan), or
    ``wrong`` when it is not a plan for its request that the verifier accepts."""
    problem = None
    if document.get("request_id") != rid:
        problem = f"request_id {document.get('request_id')!r}, not {rid!r}"
    elif document.get("status") != "ok":
        problem = json.dumps(document)[:300]
    else:
        try:
            report = verify(ENVIRONMENTS[name], waypoints_of(document))
        except Exception as exc:  # a document the verifier cannot even read
            problem = f"{type(exc).__name__}: {exc}"
        else:
            if not report.ok:
                problem = f"the verifier refuses it: {report.violations[:2]}"
    if problem is not None:
        tally.add(f"{path} wrong", f"{name}: {problem}")
        return
    tally.add(f"{path} ok")
    if _comparable(PlanDocument.model_validate(document).model_dump(mode="json")) == expected[name]:
        tally.add(f"{path} ok, the very plan of this process")


# --- replicas -------------------------------------------------------------------------------------


@dataclass
class Replica:
    """One ``detour serve`` process (its own session), restartable on the same ports."""

    name: str
    http_port: int
    listen: str
    connect: str | None
    log: Path
    process: subprocess.Popen[bytes] | None = None
    rss_kb: list[tuple[int, int]] = field(default_factory=list)  # (incarnation, RSS) samples
    incarnation: int = 0

    def start(self) -> None:
        args = [
            "serve",
            "--port",
            str(self.http_port),
            "--log-level",
            "warning",
            "--zenoh-listen",
            self.listen,
        ]
        if self.connect:
            args += ["--zenoh-connect", self.connect]
        env = {k: v for k, v in os.environ.items() if not k.startswith("DETOUR_")}
        env.pop("PROMETHEUS_MULTIPROC_DIR", None)
        env.update(REPLICA_ENV)
        with self.log.open("ab") as sink:
            self.process = subprocess.Popen(
                [*detour_command(), *args],
                stdout=sink,
                stderr=subprocess.STDOUT,
                env=env,
                start_new_session=True,
            )
        self.incarnation += 1
        wait_until_ready(self.http_port, self.process, 60.0)

    def kill(self) -> None:
        assert self.process is not None
        os.kill(self.process.pid, signal.SIGKILL)
        self.process.wait(timeout=10)

    def stop(self) -> None:
        if self.process is not None:
            stop(self.process)

    def sample_rss(self) -> None:
        process = self.process
        if process is None or process.poll() is not None:
            return
        try:
            for line in Path(f"/proc/{process.pid}/status").read_text().splitlines():
                if line.startswith("VmRSS:"):
                    self.rss_kb.append((self.incarnation, int(line.split()[1])))
        except OSError:
            pass


# --- traffic --------------------------------------------------------------------------------------


@dataclass
class Tally:
    """Counts by kind; ``problems`` keeps the first few failures, to print."""

    counts: Counter[str] = field(default_factory=Counter)
    problems: list[str] = field(default_factory=list)
    lock: threading.Lock = field(default_factory=threading.Lock)

    def add(self, what: str, problem: str | None = None) -> None:
        with self.lock:
            self.counts[what] += 1
            if problem is not None and len(self.problems) < 20:
                self.problems.append(f"{what}: {problem}")


def zenoh_ordinary(
    stop_at: float, endpoints: list[str], expected: dict[str, Any], tally: Tally, seed: int
) -> None:
    rng = random.Random(seed)
    with DetourClient(endpoints, attempt_timeout=3.0, timeout=60.0) as client:
        client.wait_for_replicas(2, timeout=10)
        n = 0
        while time.monotonic() < stop_at:
            name = rng.choice(list(SCENES))
            n += 1
            rid = f"z{seed}-{n}"
            try:
                answer = client.request({**SCENES[name], "request_id": rid})
            except NoReplicaAnswered as exc:
                tally.add("zenoh lost", str(exc))
                continue
            judge(tally, "zenoh", name, rid, answer.document, expected)
            tally.add(f"zenoh answered by replica {answer.replica}")


def pubsub_ordinary(
    stop_at: float, endpoints: list[str], expected: dict[str, Any], tally: Tally, seed: int
) -> None:
    rng = random.Random(seed)
    with DetourClient(endpoints, timeout=60.0) as client, client.robot(f"soak-{seed}") as link:
        client.wait_for_replicas(2, timeout=10)
        n = 0
        while time.monotonic() < stop_at:
            name = rng.choice(list(SCENES))
            n += 1
            rid = f"p{seed}-{n}"
            try:
                answer = link.request({**SCENES[name], "request_id": rid}, timeout=60.0, attempts=6)
            except NoReplicaAnswered as exc:
                tally.add("pubsub lost", str(exc))
                continue
            judge(tally, "pubsub", name, rid, answer.model_dump(mode="json"), expected)


def http_ordinary(
    stop_at: float, ports: list[int], expected: dict[str, Any], tally: Tally, seed: int
) -> None:
    rng = random.Random(seed)
    with httpx.Client(timeout=30.0) as http:
        n = 0
        while time.monotonic() < stop_at:
            name = rng.choice(list(SCENES))
            n += 1
            rid = f"h{seed}-{n}"
            first = n % len(ports)
            order = ports[first:] + ports[:first]
            deadline = time.monotonic() + 60.0
            answered = False
            while not answered and time.monotonic() < deadline:
                for port in order:
                    try:
                        response = http.post(
                            f"http://127.0.0.1:{port}/v1/plan", json={**SCENES[name], "request_id": rid}
                        )
                    except httpx.TransportError:
                        tally.add("http failed over")  # that replica is down: the next one
                        continue
                    if response.status_code == 200:
                        judge(tally, "http", name, rid, response.json(), expected)
                    else:
                        tally.add("http wrong", f"{name}: {response.status_code} {response.text[:300]}")
                    answered = True
                    break
                else:
                    time.sleep(0.2)
            if not answered:
                tally.add("http lost", f"{name}: no replica answered within 60 s")


def _hostile_bodies() -> list[tuple[str, bytes, str]]:
    """(name, body, content type) of hostile HTTP requests."""
    small = json.dumps(SMALL).encode()
    circles = [
        {"id": f"c{i}", "shape": {"type": "circle", "center": [i % 100 * 1.0, i // 100 * 1.0], "radius": 0.2}}
        for i in range(10_000)
    ]
    scale = load_document("scale-1000")
    closed = {
        **SMALL,
        "obstacles": [{"id": "r", "shape": {"type": "polygon", "points": [[5, 5], [6, 5], [6, 6], [5, 5]]}}],
    }
    items = [
        ("junk", b"{not json", "application/json"),
        ("empty", b"", "application/json"),
        ("deep", b"[" * 100_000, "application/json"),
        ("not an object", b"[1, 2, 3]", "application/json"),
        ("string radius", small.replace(b'"radius": 0.2', b'"radius": "0.2"'), "application/json"),
        ("boolean start", small.replace(b'"start": [0, 0]', b'"start": [true, false]'), "application/json"),
        (
            "lone surrogate",
            json.dumps({**SMALL, "request_id": "\udfff"}).encode("utf-8", "surrogatepass"),
            "application/json",
        ),
        ("surrogate escape", small[:-1] + b', "request_id": "\\udfff"}', "application/json"),
        ("unknown key", json.dumps({**SMALL, "colour": "red"}).encode(), "application/json"),
        ("closed ring", json.dumps(closed).encode(), "application/json"),
        ("text/plain", small, "text/plain"),
        ("form", b"a=1&b=2", "application/x-www-form-urlencoded"),
        ("too large", b'{"a": "' + b"x" * 2_100_000 + b'"}', "application/json"),
        (
            "huge budget",
            json.dumps({**SMALL, "planner": {"time_budget_ms": 10**7}}).encode(),
            "application/json",
        ),
        (
            "1 ms on 1,000 obstacles",
            json.dumps({**scale, "planner": {"time_budget_ms": 1}}).encode(),
            "application/json",
        ),
        ("10,000 circles, 200 ms", b"", "application/json"),  # filled per request: a new map each time
        (
            "batch of 100 slow items",
            json.dumps({"requests": [{**scale, "planner": {"time_budget_ms": 100}}] * 100}).encode(),
            "application/json",
        ),
    ]
    return [(n, b if n != "10,000 circles, 200 ms" else json.dumps(circles).encode(), c) for n, b, c in items]


def _circles_body(rng: random.Random, circles: bytes) -> bytes:
    shift = rng.uniform(0, 1000)  # a different static part, so a map nobody asked for before
    obstacles = json.loads(circles)
    for o in obstacles:
        o["shape"]["center"][0] += shift
    return json.dumps(
        {
            "robot": SMALL["robot"],
            "start": [-5, -5],
            "goal": [-5, 200],
            "obstacles": obstacles,
            "planner": {"time_budget_ms": 200},
        }
    ).encode()


def _acceptable(status: int, document: Any) -> bool:
    if status < 500:
        return True  # a plan (some hostile bodies are valid, only expensive) or a client error
    code = document.get("error", {}).get("code") if isinstance(document, dict) else None
    return status == 503 and code in ("timeout", "overloaded")


def http_hostile(stop_at: float, ports: list[int], faults: Faults, tally: Tally, seed: int) -> None:
    rng = random.Random(seed)
    bodies = _hostile_bodies()
    with httpx.Client(timeout=60.0) as http:
        while time.monotonic() < stop_at:
            name, body, content_type = rng.choice(bodies)
            if name.startswith("10,000 circles"):
                body = _circles_body(rng, body)
            port = rng.choice(ports)
            path = "/v1/plan/batch" if name.startswith("batch") else "/v1/plan"
            mark = faults.mark()
            try:
                response = http.post(
                    f"http://127.0.0.1:{port}{path}", content=body, headers={"content-type": content_type}
                )
            except httpx.TransportError as exc:
                if not faults.clean_since(mark):
                    tally.add("hostile http: replica down")
                elif name == "too large":  # refused unread ("connection: close"): the send may break
                    tally.add("hostile http refused unread")
                else:
                    tally.add("hostile http no answer", f"{name}: {exc!r}")
                continue
            try:
                document = response.json()
            except ValueError:
                document = None
            if _acceptable(response.status_code, document):
                tally.add(f"hostile http {response.status_code}")
            else:
                tally.add("hostile http 5xx", f"{name}: {response.status_code} {response.text[:200]}")
            time.sleep(0.05)


def slow_clients(stop_at: float, ports: list[int], faults: Faults, tally: Tally, seed: int) -> None:
    """Clients trickling their head or body: each must be answered 408 (or closed) in time."""
    rng = random.Random(seed)
    while time.monotonic() < stop_at:
        port = rng.choice(ports)
        body_phase = rng.random() < 0.5
        mark = faults.mark()
        try:
            with socket.create_connection(("127.0.0.1", port), timeout=10) as s:
                head = b"POST /v1/plan HTTP/1.1\r\nHost: x\r\ncontent-type: application/json\r\n"
                if body_phase:
                    s.sendall(head + b"content-length: 1000\r\n\r\n{")
                else:
                    s.sendall(head[:20])
                started = time.monotonic()
                data = b""
                while time.monotonic() - started < 10:
                    try:
                        chunk = s.recv(4096)
                    except TimeoutError:
                        break
                    if not chunk:
                        break
                    data += chunk
                    if b"\r\n\r\n" in data:
                        break
                if data.startswith(b"HTTP/1.1 408") or (not data and time.monotonic() - started < 10):
                    tally.add("slow client cut off")
                else:
                    tally.add("slow client held", f"{'body' if body_phase else 'head'}: {data[:100]!r}")
        except OSError as exc:
            clean = faults.clean_since(mark)
            tally.add(
                "slow client error" if clean else "slow client: replica down", repr(exc) if clean else None
            )
        time.sleep(rng.uniform(0.5, 2.0))


def zenoh_hostile(stop_at: float, endpoints: list[str], faults: Faults, tally: Tally, seed: int) -> None:
    rng = random.Random(seed)
    payloads = [
        b"{",
        b"",
        b"null",
        json.dumps({**SMALL, "start": [0, "x"]}).encode(),
        json.dumps({**SMALL, "request_id": "\udfff"}).encode(),  # a lone surrogate, as an escape
        b"[" * 50_000,
    ]
    session = zenoh.open(client_config(endpoints))
    try:
        time.sleep(1.0)
        while time.monotonic() < stop_at:
            payload = rng.choice(payloads)
            for _ in range(2):  # twice: the lone surrogate once stopped a replica on the second
                mark = faults.mark()
                replies = list(session.get("detour/plan", payload=payload, timeout=10.0))
                if not replies:
                    if faults.clean_since(mark):
                        tally.add("hostile zenoh silent", repr(payload[:60]))
                    else:
                        tally.add("hostile zenoh: replica down")  # killed mid-query: allowed
                    continue
                for reply in replies:
                    sample = reply.err if reply.err is not None else reply.ok
                    try:
                        document = json.loads(sample.payload.to_bytes())
                    except ValueError:
                        tally.add("hostile zenoh bad document", repr(sample.payload.to_bytes()[:100]))
                        continue
                    code = document.get("error", {}).get("code")
                    if code == "internal":
                        tally.add("hostile zenoh internal", repr(payload[:60]))
                    else:
                        tally.add(f"hostile zenoh {code}")
            time.sleep(0.1)
    finally:
        session.close()


# --- the soak -------------------------------------------------------------------------------------


def _rss_line(replica: Replica) -> str:
    parts = []
    for incarnation in sorted({i for i, _ in replica.rss_kb}):
        values = [kb for i, kb in replica.rss_kb if i == incarnation]
        parts.append(
            f"incarnation {incarnation}: first {values[0] / 1024:.0f} MB, last {values[-1] / 1024:.0f} MB, "
            f"max {max(values) / 1024:.0f} MB ({len(values)} samples)"
        )
    return f"{replica.name}: " + "; ".join(parts)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m tests.service.soak", description=__doc__.split("\n")[0])
    parser.add_argument("--minutes", type=float, default=10.0, help="how long (default 10)")
    parser.add_argument("--seed", type=int, default=12)
    parser.add_argument(
        "--rss-every", type=float, default=5.0, help="seconds between RSS samples (default 5)"
    )
    args = parser.parse_args(argv)
    if not 0 < args.minutes <= 120:
        parser.error("--minutes must be in (0, 120]")
    expected = expected_answers()
    logs = Path(tempfile.mkdtemp(prefix="detour-soak-"))
    z1, z2 = f"tcp/127.0.0.1:{free_port()}", f"tcp/127.0.0.1:{free_port()}"
    a = Replica("replica A (killed and restarted)", free_port(), z1, None, logs / "a.log")
    b = Replica("replica B", free_port(), z2, z1, logs / "b.log")
    replicas = [a, b]
    ports = [a.http_port, b.http_port]
    tally = Tally()

    faults = Faults()

    try:
        a.start()
        b.start()
        started = time.monotonic()
        stop_at = started + args.minutes * 60.0
        workers = [
            threading.Thread(target=zenoh_ordinary, args=(stop_at, [z1, z2], expected, tally, args.seed + k))
            for k in range(2)
        ]
        workers += [
            threading.Thread(
                target=pubsub_ordinary, args=(stop_at, [z1, z2], expected, tally, args.seed + 10)
            )
        ]
        workers += [
            threading.Thread(target=http_ordinary, args=(stop_at, ports, expected, tally, args.seed + 20 + k))
            for k in range(2)
        ]
        workers += [
            threading.Thread(target=http_hostile, args=(stop_at, ports, faults, tally, args.seed + 30)),
            threading.Thread(target=slow_clients, args=(stop_at, ports, faults, tally, args.seed + 40)),
            threading.Thread(target=zenoh_hostile, args=(stop_at, [z1, z2], faults, tally, args.seed + 50)),
        ]
        for w in workers:
            w.daemon = True
            w.start()
        killed_at = started + (stop_at - started) / 2
        killed = False
        last_sample = 0.0
        last_progress = started
        while time.monotonic() < stop_at:
            now = time.monotonic()
            if now - last_sample >= args.rss_every:
                for r in replicas:
                    r.sample_rss()
                last_sample = now
            if not killed and now >= killed_at:
                print(f"[{now - started:6.0f} s] SIGKILL {a.name}", file=sys.stderr, flush=True)
                faults.begin()
                a.kill()
                time.sleep(3.0)
                a.start()
                faults.end()
                print(
                    f"[{time.monotonic() - started:6.0f} s] {a.name} ready again", file=sys.stderr, flush=True
                )
                killed = True
            if now - last_progress >= 60:
                ok = sum(v for k, v in tally.counts.items() if k.endswith(" ok"))
                print(f"[{now - started:6.0f} s] {ok} ordinary answers so far", file=sys.stderr, flush=True)
                last_progress = now
            time.sleep(0.25)
        for w in workers:
            w.join(timeout=120)
        hung = [w.name for w in workers if w.is_alive()]
    finally:
        for r in replicas:
            r.stop()
    counts = tally.counts
    lost = sum(v for k, v in counts.items() if k.endswith(" lost") or k.endswith(" wrong"))
    ordinary = sum(v for k, v in counts.items() if k in ("zenoh ok", "pubsub ok", "http ok"))
    bad_hostile = sum(v for k, v in counts.items() if k in BAD_HOSTILE)
    print(f"soak: {args.minutes:g} min, two replicas; replica A SIGKILLed and restarted at half time")
    for key in sorted(counts):
        print(f"  {key:40s} {counts[key]:>8}")
    print(f"RSS (VmRSS, sampled every {args.rss_every:g} s):")
    for r in replicas:
        print("  " + _rss_line(r))
    for problem in tally.problems:
        print("  problem: " + problem)
    if hung:
        print(f"  traffic threads still running at the end: {hung}")
    print(f"logs: {logs}")
    verdict = lost == 0 and bad_hostile == 0 and not hung
    print(
        f"ordinary answers: {ordinary} right, {lost} lost or wrong; hostile requests answered badly:"
        f" {bad_hostile}"
        f" -> {'PASS' if verdict else 'FAIL'}"
    )
    try:
        load = os.getloadavg()
        print(f"load average at the end: {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")
    except OSError:
        pass
    return 0 if verdict else 1


if __name__ == "__main__":
    raise SystemExit(main())
