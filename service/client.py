"""A small robot-side client of Detour over Zenoh: plan with retries, or use the pub/sub path.

    with DetourClient(["tcp/127.0.0.1:7447"]) as detour:
        result = detour.plan(load_environment("examples/paper-partial.json"))
        # a schemas.plan.PlanDocument (status "ok"), or an ErrorDocument with status "no_path"

:meth:`DetourClient.plan` picks a live replica (round-robin, or by rendezvous on ``key`` so one
robot keeps to one replica), queries its own key ``<prefix>/replicas/<id>/plan`` with a
per-attempt timeout, and on no answer tries the next live replica, then ``<prefix>/plan`` (where
Zenoh picks any replica). Measured on eclipse-zenoh 1.10: a replica killed with ``kill -9`` makes an
in-flight query end with *zero replies and no error*; a frozen one holds it until its 10 s lease
runs out — hence the per-attempt timeout, and why a replica that did not answer is tried last for
a while. An ``overloaded`` answer is retried on another replica too; every other error document is
the service's answer (:class:`PlanRejected`), identical to HTTP's.

The pub/sub path (:class:`RobotLink`) publishes on ``<prefix>/robots/<robot>/request`` and matches
answers on ``<prefix>/robots/<robot>/plan`` by ``request_id``, publishing again when none comes in
time (a request in flight to a replica that dies is otherwise lost: pub/sub has no reply).

Answers are the pydantic models of :mod:`schemas.plan`, the same as the HTTP client's
(:mod:`service.answers`). The client imports Zenoh, pydantic and the wire models — no planner, no
numpy, no web framework (tests pin it). Sessions it opens itself use explicit endpoints only:
multicast scouting and gossip off.
"""

from __future__ import annotations

import itertools
import json
import threading
import time
import uuid
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import pydantic_core
import zenoh

from schemas.environment import PlanRequest, dump_request
from schemas.plan import ErrorDocument, PlanDocument

from .answers import DetourError, PlanRejected, PlanResult, plan_result, raise_for_error
from .replicas import LiveReplicas, rendezvous_order
from .zenoh_config import client_config
from .zenoh_keys import Keys

__all__ = [
    "DetourClient",
    "RobotLink",
    "Answer",
    "DetourError",
    "PlanRejected",
    "NoReplicaAnswered",
    "PlanResult",
]

JSON = zenoh.Encoding.APPLICATION_JSON
RETRIED_CODES = frozenset({"overloaded"})
"""Error codes that say "this replica, not now" rather than "this request": tried elsewhere."""


class NoReplicaAnswered(DetourError):
    """Every attempt ended without an answer (no replica, replicas dead or frozen, or time up)."""

    def __init__(self, attempts: Sequence[str]) -> None:
        self.attempts = tuple(attempts)
        tried = "; ".join(attempts) or "no replica known and none answered"
        super().__init__(f"no Detour replica answered ({tried})")


@dataclass(frozen=True, slots=True)
class Answer:
    """An answer document and where it came from.

    ``ok`` is true for a normal reply (a plan, or ``status: "no_path"``), false for an error
    document sent with ``reply_err``. ``replica`` is the answering replica's id (normal replies
    carry it as their attachment; ``None`` for errors). ``attempts`` counts the queries sent.
    """

    document: dict[str, Any]
    ok: bool
    replica: str | None
    attempts: int
    key: str = ""

    @property
    def code(self) -> str | None:
        """The document's ``error.code`` (``no_path`` for no plan), or ``None`` for a plan."""
        error = self.document.get("error")
        return None if error is None else str(error.get("code"))


Environment = PlanRequest | Mapping[str, Any] | bytes
"""A planning request: the model (e.g. :func:`schemas.load_environment`), its JSON object, or bytes."""


def _encode(environment: Environment) -> bytes:
    if isinstance(environment, bytes | bytearray | memoryview):
        return bytes(environment)
    if isinstance(environment, PlanRequest):
        return environment.model_dump_json(exclude_none=True).encode()
    return json.dumps(environment, separators=(",", ":")).encode()


def _budget_seconds(environment: Environment) -> float:
    """The request's own planning budget, if it names one (0 otherwise)."""
    if isinstance(environment, PlanRequest):
        return environment.planner.time_budget_ms / 1000.0
    if isinstance(environment, Mapping):
        options = environment.get("planner")
        if isinstance(options, Mapping) and isinstance(options.get("time_budget_ms"), int | float):
            return float(options["time_budget_ms"]) / 1000.0
    return 0.0


def _loads(data: bytes) -> Any:
    """The JSON value of ``data``, exactly as :func:`json.loads` gives it, about four times faster.

    pydantic-core's parser reads a plan's floats to the same values (an answer is mostly floats:
    the standard library took 0.6 ms of a paper-static round trip's 3 ms to read its 17 KB); what
    it refuses (a byte-order mark, a lone surrogate escape, junk) goes to :func:`json.loads`, so
    every payload is read, or refused with :class:`ValueError`, as before.
    """
    try:
        return pydantic_core.from_json(data)
    except ValueError:
        return json.loads(data)


def _document(payload: zenoh.ZBytes) -> dict[str, Any] | None:
    try:
        value = _loads(payload.to_bytes())
    except ValueError:
        return None
    return value if isinstance(value, dict) and "status" in value else None


@dataclass
class _Attempt:
    key: str
    answer: Answer | None = None
    why: str = ""


class DetourClient:
    """Plans over Zenoh against any number of Detour replicas.

    Parameters
    ----------
    session_or_endpoints
        An open :class:`zenoh.Session` (the client neither configures nor closes it), or the
        endpoints to connect to, e.g. ``["tcp/127.0.0.1:7447"]`` — then the client opens its own
        session (``mode``; multicast scouting and gossip off) and closes it in :meth:`close`.
        In peer mode, give every replica's endpoint (or a router's): a peer reaches only the nodes
        it is connected to. In client mode one endpoint of a replica or router is enough.
    prefix
        The service's key prefix.
    timeout
        The most one :meth:`plan` may take, over all attempts (s).
    attempt_timeout
        How long one replica gets (s); raised to the request's own ``time_budget_ms`` plus
        ``budget_margin`` when that is longer, so a long plan is not abandoned and repeated.
    suspect_seconds
        How long a replica that did not answer is tried only after the others (s; Zenoh's lease).
    discovery_timeout
        How long to wait for live replicas when none is known yet (s).
    credentials
        ``(user, password)`` for replicas that require Zenoh's user/password authentication.
    """

    def __init__(
        self,
        session_or_endpoints: zenoh.Session | Sequence[str] | str,
        *,
        prefix: str = "detour",
        timeout: float = 10.0,
        attempt_timeout: float = 2.0,
        budget_margin: float = 0.5,
        suspect_seconds: float = 10.0,
        discovery_timeout: float = 1.0,
        mode: Literal["peer", "client"] = "peer",
        credentials: tuple[str, str] | None = None,
    ) -> None:
        if isinstance(session_or_endpoints, zenoh.Session):
            self.session, self._owns_session = session_or_endpoints, False
        else:
            endpoints = (
                [session_or_endpoints]
                if isinstance(session_or_endpoints, str)
                else list(session_or_endpoints)
            )
            self.session = zenoh.open(client_config(endpoints, mode=mode, credentials=credentials))
            self._owns_session = True
        self.keys = Keys(prefix)
        self.timeout = timeout
        self.attempt_timeout = attempt_timeout
        self.budget_margin = budget_margin
        self.suspect_seconds = suspect_seconds
        self.discovery_timeout = discovery_timeout
        self._live = LiveReplicas(self.session, prefix, sync_timeout=discovery_timeout)
        self._turn = itertools.count()
        self._lock = threading.Lock()
        self._suspects: dict[str, float] = {}

    # --- life cycle ---------------------------------------------------------------------------

    def close(self) -> None:
        """Stop tracking replicas; close the session if the client opened it."""
        self._live.close()
        if self._owns_session:
            self.session.close()  # type: ignore[no-untyped-call]

    def __enter__(self) -> DetourClient:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    # --- replicas -----------------------------------------------------------------------------

    def replicas(self) -> frozenset[str]:
        """The ids of the live replicas the client sees now."""
        return self._live.ids

    def wait_for_replicas(self, count: int = 1, timeout: float = 5.0) -> bool:
        """Wait until at least ``count`` replicas are live (True) or ``timeout`` passes (False)."""
        return self._live.wait_for(lambda ids: len(ids) >= count, timeout)

    def _candidates(self, key: str | None, tried: set[str]) -> list[str]:
        """Live replicas not tried yet: by rendezvous on ``key``, else round-robin; suspects last."""
        live = sorted(self._live.ids - tried)
        if not live:
            return []
        if key is not None:
            order = rendezvous_order(key, live)
        else:
            start = next(self._turn) % len(live)
            order = live[start:] + live[:start]
        now = time.monotonic()
        with self._lock:
            suspects = {r for r, until in self._suspects.items() if until > now}
        return sorted(order, key=lambda r: r in suspects)  # stable: keeps the order otherwise

    def _suspect(self, replica: str) -> None:
        with self._lock:
            self._suspects[replica] = time.monotonic() + self.suspect_seconds

    # --- the query path -----------------------------------------------------------------------

    def request(self, environment: Environment, *, key: str | None = None) -> Answer:
        """Ask for a plan; the :class:`Answer` holds the document, whether a plan or an error.

        ``environment`` is the ``POST /v1/plan`` body (a model, a dict, or its JSON bytes). Raises
        :class:`NoReplicaAnswered` when no attempt got an answer within :attr:`timeout`.
        """
        payload = _encode(environment)
        per_attempt = max(self.attempt_timeout, _budget_seconds(environment) + self.budget_margin)
        deadline = time.monotonic() + self.timeout
        if not self._live.ids:
            self._live.sync(min(self.discovery_timeout, self.timeout))
        tried: set[str] = set()
        notes: list[str] = []
        count = 0
        fallback_done = False
        while (remaining := deadline - time.monotonic()) > 0:
            candidates = self._candidates(key, tried)
            if candidates:
                replica: str | None = candidates[0]
                tried.add(candidates[0])
                target = self.keys.replica_plan(candidates[0])
            elif not fallback_done:
                replica, fallback_done = None, True
                target = self.keys.plan
            else:
                break
            count += 1
            attempt = self._attempt(target, payload, min(per_attempt, remaining), count)
            if attempt.answer is not None:
                return attempt.answer
            notes.append(f"{target}: {attempt.why}")
            if replica is not None and attempt.why != "overloaded":
                self._suspect(replica)
        raise NoReplicaAnswered(notes)

    def plan(self, environment: Environment, *, key: str | None = None) -> PlanResult:
        """The plan (a :class:`~schemas.plan.PlanDocument`), or ``no_path`` (an
        :class:`~schemas.plan.ErrorDocument`): both are answers, as over HTTP.

        Raises :class:`PlanRejected` (with ``.code`` and ``.error``) for any other error document,
        :class:`NoReplicaAnswered` when nobody answered, and :class:`~service.answers.BadAnswer`
        for an answer that is not a Detour document.
        """
        answer = self.request(environment, key=key)
        result = plan_result(answer.document)
        if not answer.ok and isinstance(result, ErrorDocument):
            raise PlanRejected(result)
        return raise_for_error(result)

    def _attempt(self, target: str, payload: bytes, timeout: float, count: int) -> _Attempt:
        """One query; an answer, or why not (``zero replies``, ``timeout``, ``overloaded``...)."""
        attempt = _Attempt(target, why="zero replies")
        for reply in self.session.get(target, payload=payload, encoding=JSON, timeout=timeout):
            if reply.ok is not None:
                document = _document(reply.ok.payload)
                if document is None:
                    attempt.why = "a reply that is not a Detour document"
                    continue
                attachment = reply.ok.attachment
                replica = attachment.to_string() if attachment is not None else None
                attempt.answer = Answer(document, True, replica, count, str(reply.ok.key_expr))
            elif reply.err is not None:
                document = _document(reply.err.payload) if reply.err.encoding == JSON else None
                if document is None:  # Zenoh's own error, e.g. "Timeout"
                    attempt.why = reply.err.payload.to_string().lower() or "an error without a body"
                    continue
                code = str((document.get("error") or {}).get("code"))
                if code in RETRIED_CODES:
                    attempt.why = code
                    continue
                attempt.answer = Answer(document, False, None, count, target)
        return attempt

    # --- the pub/sub path ---------------------------------------------------------------------

    def publish_request(
        self, robot_id: str, environment: PlanRequest | Mapping[str, Any], *, request_id: str | None = None
    ) -> str:
        """Publish a request for ``robot_id``; returns its ``request_id`` (a new one if not given).

        The owning replica publishes the answer on ``<prefix>/robots/<robot_id>/plan``
        (:meth:`subscribe_plans`, or :meth:`robot` for matching and retries).
        """
        if isinstance(environment, PlanRequest):
            environment = dump_request(environment)
        rid = request_id or str(environment.get("request_id") or uuid.uuid4().hex)
        body = {**environment, "request_id": rid}
        self.session.put(self.keys.robot_request(robot_id), _encode(body), encoding=JSON)
        return rid

    def subscribe_plans(
        self, robot_id: str, callback: Callable[[dict[str, Any]], None]
    ) -> zenoh.Subscriber[None]:
        """Call ``callback(document)`` (on a Zenoh thread) for every answer published to the robot."""

        def on_sample(sample: zenoh.Sample) -> None:
            document = _document(sample.payload)
            if document is not None:
                callback(document)

        return self.session.declare_subscriber(self.keys.robot_plan(robot_id), on_sample)

    def robot(self, robot_id: str) -> RobotLink:
        """The pub/sub path of one robot (remember to :meth:`RobotLink.close` it)."""
        return RobotLink(self, robot_id)


@dataclass
class _Waiting:
    event: threading.Event = field(default_factory=threading.Event)
    document: dict[str, Any] | None = None


class RobotLink:
    """One robot's pub/sub path: publish requests and collect answers by ``request_id``."""

    def __init__(self, client: DetourClient, robot_id: str) -> None:
        self.client = client
        self.robot_id = robot_id
        self._lock = threading.Lock()
        self._waiting: dict[str, _Waiting] = {}
        self._subscriber = client.subscribe_plans(robot_id, self._on_document)

    def _on_document(self, document: dict[str, Any]) -> None:
        with self._lock:
            waiting = self._waiting.get(str(document.get("request_id")))
        if waiting is not None and waiting.document is None:
            waiting.document = document  # the first answer wins; a duplicate is the same answer
            waiting.event.set()

    def request(
        self,
        environment: PlanRequest | Mapping[str, Any],
        *,
        request_id: str | None = None,
        timeout: float | None = None,
        attempts: int = 3,
    ) -> PlanDocument | ErrorDocument:
        """Publish, wait for the matching answer, publish again on silence; the answer as its model.

        Error documents are returned too (check ``status``), as pub/sub delivers them.
        Raises :class:`NoReplicaAnswered` after ``attempts`` silent waits of ``timeout / attempts``
        each (default: the client's timeout in all).
        """
        if isinstance(environment, PlanRequest):
            environment = dump_request(environment)
        rid = request_id or str(environment.get("request_id") or uuid.uuid4().hex)
        waiting = _Waiting()
        with self._lock:
            self._waiting[rid] = waiting
        per_attempt = (timeout if timeout is not None else self.client.timeout) / max(1, attempts)
        try:
            for _ in range(max(1, attempts)):
                self.client.publish_request(self.robot_id, environment, request_id=rid)
                if waiting.event.wait(per_attempt) and waiting.document is not None:
                    return plan_result(waiting.document)
        finally:
            with self._lock:
                self._waiting.pop(rid, None)
        key = self.client.keys.robot_request(self.robot_id)
        raise NoReplicaAnswered([f"{key}: no answer to {rid!r} after {attempts} publications"])

    def close(self) -> None:
        try:
            self._subscriber.undeclare()  # type: ignore[no-untyped-call]
        except zenoh.ZError:
            pass

    def __enter__(self) -> RobotLink:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()
