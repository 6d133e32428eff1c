"""Real Zenoh sessions in one process, on free ``tcp/127.0.0.1`` ports with scouting off.

The replica's answers are compared with HTTP's (FastAPI's TestClient of an app without Zenoh):
the same documents for every scenario, the same error bodies and codes — sent with ``reply_err``.
"""

from __future__ import annotations

import json
import threading
import time
from collections.abc import Callable, Iterator
from typing import Any

import pytest
import zenoh
from fastapi.testclient import TestClient

import planner
from schemas.convert import to_environment
from schemas.environment import PlanRequest
from schemas.plan import ErrorDocument, PlanDocument, ReadyDocument
from service.app import create_app
from service.client import DetourClient
from service.errors import INTERNAL_MESSAGE
from service.settings import Settings
from service.zenoh_adapter import BUSY_MESSAGE, JSON, ZenohAdapter
from service.zenoh_config import client_config
from service.zenoh_keys import Keys
from tests.scenarios import SCENARIO_NAMES, load_document, load_environment

from .conftest import MakeClient
from .helpers import PLANNING_HEADERS, assert_valid_plan, error_body
from .test_core import SMALL
from .zenoh_support import Reply, get_one, peer, replica, zenoh_settings

KEYS = Keys()


@pytest.fixture(scope="module")
def served() -> Iterator[tuple[ZenohAdapter, zenoh.Session]]:
    """One replica with default service settings, and a client session connected to it."""
    with replica() as (adapter, listen), peer(listen) as session:
        yield adapter, session


@pytest.fixture(scope="module")
def http() -> Iterator[TestClient]:
    with TestClient(create_app(Settings())) as client:
        yield client


def _without_timing(document: dict[str, Any]) -> dict[str, Any]:
    """The document without what depends on the run: compute time, and search statistics (a
    prepared map shared by earlier requests answers with fewer visibility checks)."""
    return {k: v for k, v in document.items() if k not in ("compute_ms", "stats")}


def _budget_bound(document: dict[str, Any]) -> bool:
    """Whether the planning budget shaped this answer (then it depends on the machine's speed)."""
    error = document.get("error") or {}
    return error.get("code") == "timeout" or bool((document.get("stats") or {}).get("sipp_timed_out"))


# --- the query path: every scenario, the same documents as HTTP ------------------------------


@pytest.mark.parametrize("name", SCENARIO_NAMES)
def test_every_scenario_gets_the_http_document(
    served: tuple[ZenohAdapter, zenoh.Session], http: TestClient, name: str
) -> None:
    adapter, session = served
    body = json.dumps(load_document(name)).encode()
    reply = get_one(session, KEYS.plan, body)
    response = http.post("/v1/plan", content=body, headers=PLANNING_HEADERS)
    assert reply.encoding == "application/json"
    expected = response.json()
    if _budget_bound(reply.document) or _budget_bound(expected):
        # out of budget on either side: the outcome depends on timing; each must still be sound
        for document in (reply.document, expected):
            if document["status"] == "ok":
                assert_valid_plan(load_environment(name), document)
            else:
                assert document["error"]["code"] == "timeout", document
    else:
        assert reply.ok == (response.status_code == 200)
        assert _without_timing(reply.document) == _without_timing(expected)
    if reply.ok:
        assert reply.key == KEYS.plan and reply.attachment == adapter.replica_id


def test_the_replicas_own_key_answers_too(served: tuple[ZenohAdapter, zenoh.Session]) -> None:
    adapter, session = served
    key = KEYS.replica_plan(adapter.replica_id)
    reply = get_one(session, key, json.dumps({**SMALL, "request_id": "own"}).encode())
    assert reply.ok and reply.key == key and reply.document["request_id"] == "own"


def test_a_glob_query_is_answered_on_the_queryables_own_key(
    served: tuple[ZenohAdapter, zenoh.Session],
) -> None:
    adapter, session = served
    reply = get_one(session, "detour/replicas/*/plan", json.dumps(SMALL).encode())
    assert reply.ok and reply.key == KEYS.replica_plan(adapter.replica_id)


# --- every error: reply_err with HTTP's body and code ------------------------------------------

ERRORS: list[tuple[str, bytes, int, str]] = [
    ("not json", b"{nope", 422, "invalid"),
    ("no payload", b"", 422, "invalid"),
    ("schema", json.dumps({**SMALL, "robot": {"radius": -1, "speed": 1}}).encode(), 422, "invalid"),
    ("unknown key", json.dumps({**SMALL, "colour": "red"}).encode(), 422, "invalid"),
    (
        "start blocked",
        json.dumps({**load_document("edge-start-blocked"), "request_id": "s"}).encode(),
        422,
        "start_blocked",
    ),
    ("goal blocked", json.dumps(load_document("edge-goal-blocked")).encode(), 422, "goal_blocked"),
    ("budget cap", json.dumps({**SMALL, "planner": {"time_budget_ms": 10**6}}).encode(), 422, "invalid"),
    ("too large", b'{"pad": "' + b"x" * 2_000_000 + b'"}', 413, "too_large"),
    (
        "timeout",
        json.dumps({**load_document("scale-1000"), "planner": {"time_budget_ms": 1}}).encode(),
        503,
        "timeout",
    ),
]


@pytest.mark.parametrize(("what", "payload", "status", "code"), ERRORS, ids=[e[0] for e in ERRORS])
def test_errors_are_reply_err_with_the_http_body(
    served: tuple[ZenohAdapter, zenoh.Session],
    http: TestClient,
    what: str,
    payload: bytes,
    status: int,
    code: str,
) -> None:
    _, session = served
    reply = get_one(session, KEYS.plan, payload)
    response = http.post("/v1/plan", content=payload, headers=PLANNING_HEADERS)
    assert response.status_code == status
    assert not reply.ok and reply.encoding == "application/json"
    assert reply.document["error"]["code"] == code
    assert reply.document == response.json()


def test_the_schema_error_names_the_field(served: tuple[ZenohAdapter, zenoh.Session]) -> None:
    _, session = served
    reply = get_one(session, KEYS.plan, json.dumps({**SMALL, "robot": {"radius": -1, "speed": 1}}).encode())
    assert reply.document == error_body(
        "invalid", "robot.radius: Input should be greater than or equal to 0", field="robot.radius"
    )


def test_an_internal_fault_leaks_nothing(
    served: tuple[ZenohAdapter, zenoh.Session], planner_raising: Callable[[BaseException], None]
) -> None:
    _, session = served
    planner_raising(ZeroDivisionError("/work/main/planner/visibility.py: line 12"))
    reply = get_one(session, KEYS.plan, json.dumps({**SMALL, "request_id": "boom"}).encode())
    assert not reply.ok
    assert reply.document == error_body("internal", INTERNAL_MESSAGE, request_id="boom")


def test_no_path_is_a_normal_reply(served: tuple[ZenohAdapter, zenoh.Session]) -> None:
    _, session = served
    reply = get_one(session, KEYS.plan, json.dumps(load_document("edge-goal-walled")).encode())
    assert reply.ok and reply.document["status"] == "no_path"
    assert reply.document["error"]["code"] == "no_path"


# --- overload: a full queue answers at once ---------------------------------------------------


class Gate:
    """A planner that waits at a gate (then plans for real), so a test can hold the threads busy;
    ``moving_only``: only environments with a moving obstacle wait."""

    def __init__(self, monkeypatch: pytest.MonkeyPatch, *, moving_only: bool = False) -> None:
        self.entered = threading.Semaphore(0)
        self.open = threading.Event()
        real = planner.plan

        def plan(env: planner.Environment, *args: Any, **kwargs: Any) -> Any:
            if not moving_only or env.moving_obstacles:
                self.entered.release()
                assert self.open.wait(30)
            return real(env, *args, **kwargs)

        monkeypatch.setattr(planner, "plan", plan)


def _wait(predicate: Callable[[], bool], timeout: float = 5.0) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        assert time.monotonic() < deadline, "timed out waiting"
        time.sleep(0.005)


def _published(session: zenoh.Session, robot: str, body: dict[str, Any]) -> dict[str, Any]:
    """Publish ``body`` as ``robot``'s request; the one document the replica publishes back."""
    plans: list[dict[str, Any]] = []
    subscriber = session.declare_subscriber(
        KEYS.robot_plan(robot), lambda s: plans.append(json.loads(s.payload.to_bytes()))
    )
    try:
        time.sleep(0.2)  # the subscription reaches the replica
        session.put(KEYS.robot_request(robot), json.dumps(body), encoding=JSON)
        _wait(lambda: len(plans) == 1)
    finally:
        subscriber.undeclare()
    return plans[0]


def test_a_full_queue_is_overloaded_at_once_on_both_paths(monkeypatch: pytest.MonkeyPatch) -> None:
    gate = Gate(monkeypatch)
    # inline_max_obstacles=0: even the small requests queue (see the next test)
    with (
        replica(threads=1, queue_size=1, inline_max_obstacles=0) as (adapter, listen),
        peer(listen) as session,
    ):
        replies: list[list[zenoh.Reply]] = []

        def query(rid: str) -> threading.Thread:
            body = json.dumps({**SMALL, "request_id": rid}).encode()
            thread = threading.Thread(
                target=lambda: replies.append(list(session.get(KEYS.plan, payload=body, timeout=30)))
            )
            thread.start()
            return thread

        first = query("first")
        assert gate.entered.acquire(timeout=10)  # the one thread is planning
        second = query("second")
        _wait(lambda: adapter.pending == 1)  # the one queue slot is taken
        started = time.monotonic()
        busy = get_one(session, KEYS.plan, json.dumps({**SMALL, "request_id": "third"}).encode())
        assert time.monotonic() - started < 2.0
        assert busy == Reply(
            False, error_body("overloaded", BUSY_MESSAGE, request_id="third"), "application/json", None, None
        )

        published = _published(session, "r1", {**SMALL, "request_id": "pub"})
        assert published == error_body("overloaded", BUSY_MESSAGE, request_id="pub")

        gate.open.set()
        first.join(30)
        second.join(30)
        documents = sorted(
            (json.loads(r[0].ok.payload.to_bytes()) for r in replies), key=lambda d: d["request_id"]
        )
        assert [(d["status"], d["request_id"]) for d in documents] == [("ok", "first"), ("ok", "second")]


def test_small_requests_are_answered_on_zenohs_thread_while_every_planning_thread_is_busy(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    gate = Gate(monkeypatch, moving_only=True)
    with replica(threads=1, queue_size=1) as (adapter, listen), peer(listen) as session:
        moving = json.dumps({**load_document("paper-dynamic"), "request_id": "moving"}).encode()
        slow: list[list[zenoh.Reply]] = []
        thread = threading.Thread(
            target=lambda: slow.append(list(session.get(KEYS.plan, payload=moving, timeout=30)))
        )
        thread.start()
        assert gate.entered.acquire(timeout=10)  # the one planning thread waits at the gate
        queued = session.get(KEYS.plan, payload=moving.replace(b'"moving"', b'"queued"'), timeout=30)
        _wait(lambda: adapter.pending == 1)  # and the one queue slot is taken

        reply = get_one(session, KEYS.plan, json.dumps({**SMALL, "request_id": "small"}).encode())
        assert reply.ok and reply.document["request_id"] == "small"
        assert_valid_plan(to_environment(PlanRequest.model_validate(SMALL)), reply.document)
        invalid = get_one(
            session, KEYS.plan, json.dumps({**SMALL, "robot": {"radius": -1, "speed": 1}}).encode()
        )
        assert not invalid.ok and invalid.document["error"]["code"] == "invalid"
        published = _published(session, "r1", {**SMALL, "request_id": "pub"})
        assert published["status"] == "ok" and published["request_id"] == "pub"
        assert gate.entered.acquire(blocking=False) is False  # none of them went near the gate

        gate.open.set()
        thread.join(30)
        for replies in (slow[0], list(queued)):
            assert len(replies) == 1 and replies[0].ok is not None
        assert adapter.pending == 0


def test_closing_refuses_what_is_queued(monkeypatch: pytest.MonkeyPatch) -> None:
    gate = Gate(monkeypatch)
    adapter_box: list[ZenohAdapter] = []
    with (
        replica(threads=1, queue_size=4, inline_max_obstacles=0) as (adapter, listen),
        peer(listen) as session,
    ):
        adapter_box.append(adapter)
        handlers = [
            session.get(KEYS.plan, payload=json.dumps({**SMALL, "request_id": str(i)}).encode(), timeout=30)
            for i in range(3)
        ]
        assert gate.entered.acquire(timeout=10)
        _wait(lambda: adapter.pending == 2)
        closer = threading.Thread(target=adapter.close)
        closer.start()
        time.sleep(0.2)
        gate.open.set()
        closer.join(30)
        results = [list(h) for h in handlers]
    codes = []
    for replies in results:
        assert len(replies) == 1
        reply = replies[0]
        if reply.ok is not None:
            codes.append("ok")
        else:
            codes.append(json.loads(reply.err.payload.to_bytes())["error"]["code"])
    assert sorted(codes) == ["ok", "overloaded", "overloaded"]
    assert adapter_box[0].state == "closed"


# --- pub/sub ------------------------------------------------------------------------------------


def test_two_robots_at_once_get_their_own_plans_with_their_request_ids(
    served: tuple[ZenohAdapter, zenoh.Session],
) -> None:
    _, session = served
    client = DetourClient(session)
    try:
        links = {robot: client.robot(robot) for robot in ("amr-1", "amr-2")}
        time.sleep(0.2)  # subscriptions reach the replica
        scenes = {"amr-1": "paper-static", "amr-2": "edge-u-trap"}
        results: dict[str, PlanDocument | ErrorDocument] = {}

        def ask(robot: str) -> None:
            results[robot] = links[robot].request(
                load_document(scenes[robot]), request_id=f"{robot}-req", timeout=20
            )

        threads = [threading.Thread(target=ask, args=(robot,)) for robot in links]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join(30)
        for robot, document in results.items():
            assert document.request_id == f"{robot}-req"
            assert_valid_plan(load_environment(scenes[robot]), document.model_dump(mode="json"))
        assert set(results) == set(links)
        # an error document comes back the same way, id echoed
        bad = links["amr-1"].request(
            {**SMALL, "robot": {"radius": -1, "speed": 1}}, request_id="bad", timeout=10
        )
        assert isinstance(bad, ErrorDocument)
        assert bad.error.code == "invalid" and bad.request_id == "bad"
        for link in links.values():
            link.close()
    finally:
        client.close()


def test_replicas_share_the_robots_and_the_survivor_takes_them_over() -> None:
    robots = [f"robot-{i}" for i in range(12)]
    with (
        replica() as (a, listen_a),
        replica(connect=(listen_a,)) as (b, listen_b),
        peer(listen_a, listen_b) as session,
    ):
        _wait(lambda: a.live == b.live == {a.replica_id, b.replica_id})
        answered: dict[str, list[str]] = {r: [] for r in robots}

        def on_plan(sample: zenoh.Sample) -> None:
            robot = str(sample.key_expr).split("/")[2]  # detour/robots/<robot>/plan
            assert sample.attachment is not None
            answered[robot].append(sample.attachment.to_string())

        subscriber = session.declare_subscriber("detour/robots/*/plan", on_plan)
        time.sleep(0.3)
        for robot in robots:
            session.put(KEYS.robot_request(robot), json.dumps(SMALL), encoding=JSON)
        _wait(lambda: all(answered.values()), timeout=10)
        time.sleep(0.3)  # would-be duplicates
        owners = {robot: who for robot, (who, *more) in answered.items() if not more}
        assert set(owners) == set(robots), answered  # every robot answered exactly once
        assert set(owners.values()) == {a.replica_id, b.replica_id}  # and both replicas work
        assert all(owners[r] == (a.replica_id if a.owns(r) else b.replica_id) for r in robots)

        b.close()
        _wait(lambda: a.live == {a.replica_id})
        for replies in answered.values():
            replies.clear()
        for robot in robots:
            session.put(KEYS.robot_request(robot), json.dumps(SMALL), encoding=JSON)
        _wait(lambda: all(answered.values()), timeout=10)
        assert {who for replies in answered.values() for who in replies} == {a.replica_id}
        subscriber.undeclare()


# --- liveliness and readiness -------------------------------------------------------------------


def test_the_liveliness_token_is_visible_and_withdrawn_on_close() -> None:
    with replica() as (adapter, listen), peer(listen) as session:
        tokens = [
            str(r.ok.key_expr) for r in session.liveliness().get("detour/replicas/*", timeout=5) if r.ok
        ]
        assert tokens == [f"detour/replicas/{adapter.replica_id}"]
        gone = threading.Event()
        subscriber = session.liveliness().declare_subscriber(
            "detour/replicas/*", lambda s: gone.set() if s.kind == zenoh.SampleKind.DELETE else None
        )
        adapter.close()
        assert gone.wait(5)
        subscriber.undeclare()


def test_readyz_reports_the_zenoh_session() -> None:
    settings, listen = zenoh_settings()
    with TestClient(create_app(settings)) as client:
        response = client.get("/readyz")
        assert (response.status_code, response.json()) == (
            200,
            {"status": "ready", "checks": {"planner": "ok", "zenoh": "ok"}},
        )
        adapter = client.app.state.detour.zenoh  # type: ignore[attr-defined]
        with peer(listen) as session:
            reply = get_one(session, KEYS.plan, json.dumps(SMALL).encode())
            assert reply.ok and reply.attachment == adapter.replica_id
    assert adapter.state == "closed"  # the lifespan closed the session


def test_readyz_says_why_zenoh_is_not_ready(make_client: MakeClient) -> None:
    client = make_client(zenoh={"enabled": True, "mode": "client"})  # client mode, nowhere to connect
    response = client.get("/readyz")
    assert response.status_code == 503
    assert response.json() == {
        "status": "not_ready",
        "checks": {"planner": "ok", "zenoh": "unavailable (ValueError)"},
    }
    ReadyDocument.model_validate(response.json())
    assert client.post("/v1/plan", json=SMALL).status_code == 200  # HTTP still serves


def test_the_effective_configuration_of_a_running_replica() -> None:
    with replica() as (adapter, listen):
        assert adapter.network == {
            "mode": "peer",
            "listen": [listen],
            "connect": [],
            "multicast_scouting": False,
            "gossip": False,
        }
        assert not adapter.shared_listen


def test_a_second_replica_on_a_taken_endpoint_joins_the_first() -> None:
    """What a second uvicorn worker does: an ephemeral port, and a connection to the taken one."""
    with replica() as (first, listen):
        alone, _ = zenoh_settings(listen=[listen])
        with pytest.raises(zenoh.ZError, match="(?i)address already in use"):
            ZenohAdapter(alone).start()  # one process: a taken endpoint is an error, not a detour
        settings, _ = zenoh_settings(listen=[listen], workers=2)
        second = ZenohAdapter(settings)
        second.start()
        try:
            assert second.shared_listen
            assert second.network["listen"] == ["tcp/127.0.0.1:0"]
            assert second.network["connect"] == [listen]
            assert second.network["multicast_scouting"] is False and second.network["gossip"] is False
            _wait(lambda: first.live == {first.replica_id, second.replica_id})
            with peer(listen, mode="client") as session:  # one endpoint: both replicas answer
                for adapter in (first, second):
                    reply = get_one(
                        session, KEYS.replica_plan(adapter.replica_id), json.dumps(SMALL).encode()
                    )
                    assert reply.ok and reply.attachment == adapter.replica_id
        finally:
            second.close()


# --- no request ends a planning thread; a replica without threads withdraws itself ----------------

SURROGATE_ID = (
    b'{"robot": {"radius": 0.2, "speed": 1}, "start": [0, 0], "goal": [4, 0], "request_id": "\\udfff"}'
)


def test_lone_surrogates_are_422_and_the_threads_go_on() -> None:
    """Twice as many such bodies as planning threads, on both paths: every later query is answered."""
    with replica(threads=2) as (adapter, listen), peer(listen) as session:
        for _ in range(4):
            reply = get_one(session, KEYS.plan, SURROGATE_ID)
            assert reply == Reply(
                False,
                error_body(
                    "invalid",
                    "request_id: must be valid Unicode text; a lone surrogate (U+DFFF) is not",
                    field="request_id",
                ),
                "application/json",
                None,
                None,
            )
        plans: list[dict[str, Any]] = []
        subscriber = session.declare_subscriber(
            KEYS.robot_plan("s1"), lambda s: plans.append(json.loads(s.payload.to_bytes()))
        )
        time.sleep(0.2)  # the subscription reaches the replica
        for _ in range(4):
            session.put(KEYS.robot_request("s1"), SURROGATE_ID, encoding=JSON)
        _wait(lambda: len(plans) == 4, timeout=10)
        assert {p["error"]["field"] for p in plans} == {"request_id"}
        subscriber.undeclare()
        assert get_one(session, KEYS.plan, json.dumps(SMALL).encode()).ok
        assert adapter.state == "ok"


@pytest.mark.parametrize("inline_max_obstacles", [0, 32], ids=["on a planning thread", "on Zenoh's thread"])
def test_a_bug_in_answering_is_internal_and_the_replica_goes_on(
    monkeypatch: pytest.MonkeyPatch, inline_max_obstacles: int
) -> None:
    from service import core

    real = core.handle_plan
    calls = []

    def flaky(*args: Any, **kwargs: Any) -> Any:
        calls.append(args)
        if len(calls) <= 2:
            raise RuntimeError("a bug outside the core's own guard")
        return real(*args, **kwargs)

    monkeypatch.setattr(core, "handle_plan", flaky)
    with (
        replica(threads=1, inline_max_obstacles=inline_max_obstacles) as (adapter, listen),
        peer(listen) as session,
    ):
        for _ in range(2):
            reply = get_one(session, KEYS.plan, json.dumps(SMALL).encode())
            assert reply.document == error_body("internal", INTERNAL_MESSAGE)
        assert get_one(session, KEYS.plan, json.dumps(SMALL).encode()).ok
        assert len(calls) == 3 and adapter.state == "ok"


class _Fatal(BaseException):
    """What no ``except Exception`` catches: the only way left for a planning thread to end."""


def test_a_replica_whose_threads_died_is_not_ready_and_withdraws_its_token(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    def fatal(self: ZenohAdapter, job: Any) -> None:
        raise _Fatal

    monkeypatch.setattr(threading, "excepthook", lambda args: None)  # the deaths are the point
    settings, listen = zenoh_settings(threads=2, inline_max_obstacles=0)  # SMALL on the threads too
    with TestClient(create_app(settings)) as client, peer(listen) as session:
        assert client.get("/readyz").status_code == 200
        adapter = client.app.state.detour.zenoh  # type: ignore[attr-defined]
        monkeypatch.setattr(ZenohAdapter, "_handle", fatal)
        for _ in range(2):  # each kills one thread; the querier gets no reply
            assert list(session.get(KEYS.plan, payload=json.dumps(SMALL).encode(), timeout=1)) == []
        _wait(lambda: adapter.state != "ok")
        response = client.get("/readyz")
        assert (response.status_code, response.json()) == (
            503,
            {"status": "not_ready", "checks": {"planner": "ok", "zenoh": "unavailable (no planning thread)"}},
        )
        # Each liveliness query may take its whole 1 s timeout: leave a loaded machine room.
        _wait(lambda: not [r for r in session.liveliness().get("detour/replicas/*", timeout=1) if r.ok], 20.0)
        assert list(session.get(KEYS.plan, payload=json.dumps(SMALL).encode(), timeout=1)) == []
        assert client.post("/v1/plan", json=SMALL).status_code == 200  # HTTP still serves


def test_an_oversized_payload_is_refused_before_it_is_queued(monkeypatch: pytest.MonkeyPatch) -> None:
    queued: list[int] = []
    real_submit = ZenohAdapter._submit

    def submit(self: ZenohAdapter, job: Any) -> None:
        queued.append(len(job.payload))
        real_submit(self, job)

    monkeypatch.setattr(ZenohAdapter, "_submit", submit)
    big = json.dumps({**SMALL, "description": "x" * 5000}).encode()
    expected = error_body("too_large", f"the body has {len(big)} bytes; this server accepts at most 2000")
    with (
        replica(threads=1, max_body_bytes=2000, inline_max_obstacles=0) as (adapter, listen),
        peer(listen) as session,
    ):
        assert get_one(session, KEYS.plan, big) == Reply(False, expected, "application/json", None, None)
        plans: list[dict[str, Any]] = []
        subscriber = session.declare_subscriber(
            KEYS.robot_plan("big"), lambda s: plans.append(json.loads(s.payload.to_bytes()))
        )
        time.sleep(0.2)  # the subscription reaches the replica
        session.put(KEYS.robot_request("big"), big, encoding=JSON)
        _wait(lambda: len(plans) == 1)
        assert plans == [expected]
        subscriber.undeclare()
        assert queued == []
        assert get_one(session, KEYS.plan, json.dumps(SMALL).encode()).ok and len(queued) == 1


# --- access control: Zenoh's own user/password authentication -----------------------------------


def test_user_password_authentication_from_the_zenoh_config_file(tmp_path: Any) -> None:
    """Only a session with the right credentials reaches a replica whose config file requires them."""
    users = tmp_path / "users.txt"
    users.write_text("robot-7:s3cret\n")
    config = tmp_path / "zenoh.json5"
    config.write_text(
        json.dumps(
            {
                "scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": False}},
                "transport": {"auth": {"usrpwd": {"dictionary_file": str(users)}}},
            }
        )
    )
    with replica(config_file=config) as (adapter, listen):
        authenticated = zenoh.open(client_config([listen], mode="client", credentials=("robot-7", "s3cret")))
        try:
            reply = get_one(authenticated, KEYS.plan, json.dumps(SMALL).encode())
            assert reply.ok and reply.attachment == adapter.replica_id
        finally:
            authenticated.close()
        for credentials in (None, ("robot-7", "wrong"), ("intruder", "s3cret")):
            with pytest.raises(zenoh.ZError):  # the replica refuses the connection
                zenoh.open(client_config([listen], mode="client", credentials=credentials)).close()
            peer_session = zenoh.open(client_config([listen], mode="peer", credentials=credentials))
            try:  # a peer opens anyway (it would listen), but nothing of the replica reaches it
                assert list(peer_session.get(KEYS.plan, payload=json.dumps(SMALL).encode(), timeout=1)) == []
            finally:
                peer_session.close()
        client = DetourClient([listen], mode="client", credentials=("robot-7", "s3cret"))
        try:
            assert client.plan(SMALL).status == "ok"
        finally:
            client.close()
