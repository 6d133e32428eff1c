"""A bounded Hypothesis fuzzer of request bodies: a soak command, not part of the default test run.

    python -m tests.service.fuzz_bodies                      # 10,000 bodies, at most 15 minutes
    python -m tests.service.fuzz_bodies --examples 500 --max-seconds 60

Bodies are valid requests changed by hostile mutations (wrong JSON types, lone surrogates, closed
rings and repeated vertices, huge or non-finite numbers, unknown keys, deep nesting, junk bytes)
or arbitrary JSON. Each goes through HTTP (FastAPI's TestClient of the real app, in process) and
the message path (``service.core.handle_plan_bytes``, what Zenoh runs). Checked for every body: no
5xx other than a ``timeout`` 503, a document that validates against the published response
models, and the same status and document on both paths (``compute_ms`` aside). Exits 1 on the
first failure, with the body that caused it (Hypothesis shrinks it first).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from typing import Any

from fastapi.testclient import TestClient
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pydantic import TypeAdapter

from schemas.plan import PlanResponse
from service import core
from service.app import create_app
from service.settings import Settings

__all__ = ["main", "bodies"]

SETTINGS = Settings(default_time_budget_ms=200, max_time_budget_ms=500, prepared_maps=4)
RESPONSE = TypeAdapter(PlanResponse)
HEADERS = {"content-type": "application/json"}

BASE: dict[str, Any] = {
    "robot": {"radius": 0.2, "clearance": 0.1, "speed": 0.5},
    "start": [0, 0],
    "goal": [4, 0],
    "obstacles": [
        {"id": "box", "shape": {"type": "rectangle", "min": [1.8, -0.5], "max": [2.2, 0.5]}},
        {"id": "tri", "shape": {"type": "polygon", "points": [[1, 2], [2, 3], [1.5, 3.5]]}},
        {
            "id": "agv",
            "shape": {"type": "circle", "center": [3, 2], "radius": 0.3},
            "motion": {"velocity": [0, -0.2]},
        },
    ],
}

hostile_scalars = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(2**70), max_value=2**70),
    st.floats(allow_nan=False, allow_infinity=False),
    st.sampled_from(["0.2", "", "\udfff", "a\ud800b", "x" * 300, "NaN", "1e999"]),
    st.text(max_size=20),
)
json_values = st.recursive(
    hostile_scalars,
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4),
    max_leaves=12,
)

PATHS = [
    ("robot", "radius"),
    ("robot", "speed"),
    ("robot", "clearance"),
    ("start",),
    ("goal",),
    ("start", 0),
    ("obstacles",),
    ("obstacles", 0, "id"),
    ("obstacles", 0, "shape", "min"),
    ("obstacles", 1, "shape", "points"),
    ("obstacles", 1, "shape", "type"),
    ("obstacles", 2, "motion"),
    ("obstacles", 2, "shape", "radius"),
    ("planner",),
    ("planner", "time_budget_ms"),
    ("planner", "algorithm"),
    ("planner", "envelope"),
    ("request_id",),
    ("workspace",),
]


def _set(document: Any, path: tuple[Any, ...], value: Any) -> None:
    for key in path[:-1]:
        document = document[key] if isinstance(key, int) else document.setdefault(key, {})
    document[path[-1]] = value


@st.composite
def mutated(draw: st.DrawFn) -> bytes:
    document = json.loads(json.dumps(BASE))
    for _ in range(draw(st.integers(1, 3))):
        try:
            _mutate(draw, document)
        except (KeyError, IndexError, TypeError, AttributeError):
            pass  # an earlier mutation took away what this one would change
    return json.dumps(document).encode()


def _mutate(draw: st.DrawFn, document: dict[str, Any]) -> None:
    kind = draw(st.sampled_from(["set", "drop", "extra", "ring", "points"]))
    if kind == "set":
        _set(document, draw(st.sampled_from(PATHS)), draw(json_values))
    elif kind == "drop":
        path = draw(st.sampled_from([p for p in PATHS if len(p) == 1 or p[0] == "robot"]))
        parent = document if len(path) == 1 else document.get(path[0], {})
        if isinstance(parent, dict):
            parent.pop(path[-1], None)
    elif kind == "extra":
        document[draw(st.sampled_from(["colour", "\udfff", "", "robot "]))] = draw(json_values)
    elif kind == "ring":
        points = document["obstacles"][1]["shape"]["points"]
        if isinstance(points, list) and points:
            i = draw(st.integers(0, len(points) - 1))
            points.insert(i, points[i])  # a repeated vertex (or, at the end, a closed ring)
    else:
        n = draw(st.integers(3, 40))
        coords = st.floats(-1e3, 1e3, allow_nan=False)
        document["obstacles"][1]["shape"]["points"] = [[draw(coords), draw(coords)] for _ in range(n)]


def _json_bytes(value: Any) -> bytes:
    return json.dumps(value).encode()


bodies = st.one_of(
    mutated(),
    json_values.map(_json_bytes),
    st.binary(max_size=200),
    st.integers(1, 3000).map(lambda n: b"[" * n + b"]" * n),
)


def _comparable(document: dict[str, Any]) -> dict[str, Any]:
    # compute time, and search statistics (a warm prepared map memoises some visibility checks)
    return {k: v for k, v in document.items() if k not in ("compute_ms", "stats")}


def check(client: TestClient, body: bytes) -> None:
    response = client.post("/v1/plan", content=body, headers=HEADERS)
    document = response.json()
    code = document.get("error", {}).get("code") if isinstance(document, dict) else None
    assert response.status_code < 500 or (response.status_code == 503 and code == "timeout"), (
        response.status_code,
        document,
    )
    RESPONSE.validate_python(document)
    status, raw = core.handle_plan_bytes(body, settings=SETTINGS)
    message = json.loads(raw)
    if code == "timeout" or message.get("error", {}).get("code") == "timeout":
        return  # a budget can run out on one path and not the other
    if body.startswith(b"[" * 500) and status == response.status_code == 422:
        # nesting near the recursion limit: whether the standard library's parser gives up depends
        # on how deep the caller's stack already is (here a Hypothesis frame stack against a fresh
        # event-loop thread), so only the status and code must agree
        assert message["error"]["code"] == document["error"]["code"] == "invalid"
        return
    assert (status, _comparable(message)) == (response.status_code, _comparable(document)), body


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m tests.service.fuzz_bodies", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--examples", type=int, default=10_000, help="bodies to generate (default 10000)")
    parser.add_argument("--max-seconds", type=float, default=900.0, help="stop after this long (default 900)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    if not 0 < args.examples <= 1_000_000 or not 0 < args.max_seconds <= 3600:
        parser.error("--examples in (0, 1e6], --max-seconds in (0, 3600]")
    deadline = time.monotonic() + args.max_seconds
    count = [0]
    with TestClient(create_app(SETTINGS)) as client:

        @settings(
            max_examples=args.examples,
            deadline=None,
            database=None,
            derandomize=False,
            suppress_health_check=list(HealthCheck),
        )
        @given(body=bodies)
        def fuzz(body: bytes) -> None:
            if time.monotonic() > deadline:
                return
            count[0] += 1
            check(client, body)

        started = time.monotonic()
        fuzz._hypothesis_internal_use_seed = args.seed  # type: ignore[attr-defined]
        fuzz()
    elapsed = time.monotonic() - started
    print(f"{count[0]} bodies, no 5xx, both transports agreed, {elapsed:.0f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
