"""Fleets over real Zenoh sessions (one process, free ``tcp/127.0.0.1`` ports, scouting off).

The queryable ``detour/fleet/plan`` answers HTTP's ``POST /v1/fleet/plan`` document (errors with
``reply_err``); a fleet published on ``detour/fleets/<fleet>/request`` is answered on
``detour/fleets/<fleet>/plan``, and each robot's own plan document on ``detour/robots/<id>/plan``.
"""

from __future__ import annotations

import json
import queue
import time
from collections.abc import Iterator
from typing import Any

import pytest
import zenoh
from fastapi.testclient import TestClient

from schemas.plan import PlanDocument
from service.app import create_app
from service.settings import Settings
from service.zenoh_adapter import JSON, ZenohAdapter
from service.zenoh_keys import Keys
from tests.scenarios import load_document

from .helpers import PLANNING_HEADERS
from .test_fleet_http import assert_fleet_error, assert_valid_fleet_document
from .zenoh_support import get_one, peer, replica

KEYS = Keys()
SWAP = load_document("fleet-swap")


@pytest.fixture(scope="module")
def served() -> Iterator[tuple[ZenohAdapter, zenoh.Session]]:
    with replica() as (adapter, listen), peer(listen) as session:
        yield adapter, session


def _timeless(document: dict[str, Any]) -> dict[str, Any]:
    """The document without what depends on the run (compute times, search statistics)."""
    out = {k: v for k, v in document.items() if k not in ("compute_ms", "stats")}
    if "robots" in out:
        out["robots"] = [
            {k: v for k, v in r.items() if k not in ("compute_ms", "stats")} for r in out["robots"]
        ]
    return out


def test_the_fleet_queryable_answers_the_http_document(served: tuple[ZenohAdapter, zenoh.Session]) -> None:
    adapter, session = served
    body = json.dumps({**SWAP, "request_id": "zf"}).encode()
    reply = get_one(session, KEYS.fleet_plan, body, timeout=30)
    assert reply.ok and reply.key == KEYS.fleet_plan and reply.attachment == adapter.replica_id
    assert reply.document["request_id"] == "zf"
    assert_valid_fleet_document(SWAP, reply.document)
    with TestClient(create_app(Settings())) as http:
        expected = http.post("/v1/fleet/plan", content=body, headers=PLANNING_HEADERS).json()
    assert _timeless(reply.document) == _timeless(expected)


def test_a_bad_fleet_is_reply_err_naming_the_robot(served: tuple[ZenohAdapter, zenoh.Session]) -> None:
    _, session = served
    east, west = SWAP["robots"]
    bad = {**SWAP, "robots": [east, {**west, "goal": [18.8, 1.6]}]}
    reply = get_one(session, KEYS.fleet_plan, json.dumps(bad).encode())
    assert not reply.ok
    assert_fleet_error(reply.document, "goal_blocked", field="robots[1].goal", robot="west", obstacle="east")
    empty = get_one(session, KEYS.fleet_plan, json.dumps({**SWAP, "robots": []}).encode())
    assert not empty.ok
    assert_fleet_error(empty.document, "invalid", field="robots", robot=None)


def test_a_published_fleet_is_answered_and_each_robot_gets_its_plan(
    served: tuple[ZenohAdapter, zenoh.Session],
) -> None:
    _, session = served
    got: queue.Queue[tuple[str, dict[str, Any]]] = queue.Queue()

    def on_sample(sample: zenoh.Sample) -> None:
        got.put((str(sample.key_expr), json.loads(sample.payload.to_bytes())))

    subscribers = [
        session.declare_subscriber(KEYS.fleet_answer("dock-a"), on_sample),
        session.declare_subscriber("detour/robots/*/plan", on_sample),
    ]
    try:
        time.sleep(0.3)  # subscriptions reach the replica
        session.put(KEYS.fleet_request("dock-a"), json.dumps({**SWAP, "request_id": "pub"}), encoding=JSON)
        seen: dict[str, dict[str, Any]] = {}
        deadline = time.monotonic() + 30
        while len(seen) < 3 and time.monotonic() < deadline:
            try:
                key, document = got.get(timeout=1)
            except queue.Empty:
                continue
            seen[key] = document
        fleet_doc = seen[KEYS.fleet_answer("dock-a")]
        assert fleet_doc["request_id"] == "pub"
        assert_valid_fleet_document(SWAP, fleet_doc)
        for entry in fleet_doc["robots"]:
            own = seen[KEYS.robot_plan(entry["id"])]
            PlanDocument.model_validate(own)  # exactly a single robot's plan document
            assert own == {k: v for k, v in entry.items() if k != "id"}
    finally:
        for s in subscribers:
            s.undeclare()
