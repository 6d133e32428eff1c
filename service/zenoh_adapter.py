"""The Zenoh transport of one replica: queryables, the robots' pub/sub path and a liveliness token.

What a replica declares (keys in :mod:`service.zenoh_keys`, prefix ``detour`` by default):

* queryable ``detour/plan`` with ``complete=True`` on every replica — Zenoh sends each query to one
  of them, so it is a hot standby for plain clients rather than a way to spread load;
* queryable ``detour/replicas/<id>/plan`` — this replica only; :mod:`service.client` spreads its
  queries over these and retries on another replica when one does not answer;
* liveliness token ``detour/replicas/<id>``, declared last (when everything else is ready) and
  withdrawn first on shutdown, so the live set never names a replica that cannot answer;
* subscriber ``detour/robots/*/request`` — each replica answers only the robots it owns by
  rendezvous hashing of the robot id over the live replica set (:mod:`service.replicas`), on
  ``detour/robots/<robot>/plan``;
* fleets (:mod:`service.fleet`): queryable ``detour/fleet/plan`` (``complete``, every replica),
  and subscriber ``detour/fleets/*/request`` — the replica owning the fleet id answers on
  ``detour/fleets/<fleet>/plan`` and publishes each robot's own plan document on
  ``detour/robots/<robot>/plan``, where the robot listens anyway.

The replica id is the session's Zenoh id: unique per process, so every uvicorn worker is a replica.

Answers are the documents of HTTP, made by the same steps (:func:`answer`, i.e.
:func:`service.core.handle_plan_bytes`, or its two halves ``read_plan`` and ``handle_plan``): a plan
or ``no_path`` is a normal reply; every error is ``reply_err`` with HTTP's error document (encoding
``application/json``). Normal replies carry the replica id as their attachment (how a client, or a
test, sees who answered).

Zenoh's callbacks must not block, so a callback does bounded work only. It refuses a payload
beyond the body limit by its length (``too_large``, before copying it). A payload of at most 64 KiB
it reads, and a *small* request — what HTTP plans on its event loop (:func:`service.core.plans_inline`:
a static scene of a few dozen obstacles for the visibility planner, a few milliseconds at most) — it
plans and answers there and then: the hop to a planning thread and back costs such a request more
than its plan (p50 round trip 1.28 against 1.51 ms for paper-static, medians of 7 alternating runs).
Anything else is queued, with what was read of it, by a non-blocking put into a bounded queue that
:attr:`ZenohSettings.threads` threads drain; when the queue is full the callback answers
``overloaded`` at once. Zenoh's own ``FifoChannel`` is not used because a full one blocks the Zenoh
thread that pushes into it — the stall this design exists to avoid.
"""

from __future__ import annotations

import logging
import queue
import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import pydantic_core
import zenoh

from schemas.environment import PlanRequest

from . import core, fleet
from .errors import Overloaded, TooLarge, error_outcome, request_id_of
from .metrics import Metrics
from .replicas import LiveReplicas, owner_of
from .settings import Settings
from .zenoh_config import open_session
from .zenoh_keys import Keys

__all__ = [
    "Answer",
    "ZenohAdapter",
    "answer",
    "fleet_answer",
    "refusal",
    "too_large",
    "JSON",
    "BUSY_MESSAGE",
    "STOPPING_MESSAGE",
]

logger = logging.getLogger(__name__)

JSON = zenoh.Encoding.APPLICATION_JSON
BUSY_MESSAGE = "the server is busy; retry shortly"
STOPPING_MESSAGE = "the server is shutting down; retry on another replica"

_ECHO_LIMIT = 65_536
"""Largest payload parsed on a Zenoh thread to echo its ``request_id`` in a refusal."""

_INLINE_BYTES = 65_536
"""Largest payload read on a Zenoh thread to see whether it is small enough to plan there."""

_SETTLE_SECONDS = 1.0
"""How long start-up may wait for the network's liveliness tokens."""


@dataclass(frozen=True, slots=True)
class Answer:
    """What to send for one request: a normal reply (``ok``: a plan or ``no_path``) or an error."""

    ok: bool
    body: bytes
    status: int


def answer(payload: bytes, *, settings: Settings, metrics: Metrics | None = None) -> Answer:
    """The pure step of the Zenoh transport: request bytes in, the reply to send out.

    Exactly HTTP's ``POST /v1/plan``: the same status decides, the same document is sent.
    """
    status, body = core.handle_plan_bytes(payload, settings=settings, observer=metrics)
    return Answer(ok=status == 200, body=body, status=status)


def _answer_of(outcome: core.Outcome) -> Answer:
    """The reply to send for an outcome of the core (a document not yet written)."""
    return Answer(ok=outcome.status == 200, body=core.dump_document(outcome.document), status=outcome.status)


def fleet_answer(payload: bytes, *, settings: Settings, metrics: Metrics | None = None) -> Answer:
    """:func:`answer` for a fleet request: exactly HTTP's ``POST /v1/fleet/plan``."""
    status, body = fleet.handle_fleet_bytes(payload, settings=settings, observer=metrics)
    return Answer(ok=status == 200, body=body, status=status)


def refusal(payload: bytes, message: str = BUSY_MESSAGE) -> Answer:
    """The ``overloaded`` answer for a request that cannot be queued (cheap: runs on Zenoh's thread).

    The request's ``request_id`` is echoed when the payload is small enough to parse here.
    """
    rid = None
    if len(payload) <= _ECHO_LIMIT:
        try:
            rid = request_id_of(pydantic_core.from_json(payload))
        except ValueError:
            pass
    status, document = error_outcome(Overloaded(message), request_id=rid)
    return Answer(ok=False, body=core.dump_document(document), status=status)


def too_large(size: int, limit: int) -> Answer:
    """The ``too_large`` answer for a payload beyond the body limit (cheap: nothing is parsed)."""
    status, document = error_outcome(
        TooLarge(f"the body has {size} bytes; this server accepts at most {limit}")
    )
    return Answer(ok=False, body=core.dump_document(document), status=status)


@dataclass(slots=True)
class _Job:
    """One request waiting for a planning thread: a query to reply to, or a robot to publish to."""

    payload: bytes
    query: zenoh.Query | None = None
    reply_key: str = ""
    robot: str | None = None
    fleet: str | None = None  # a fleet published on detour/fleets/<fleet>/request
    is_fleet: bool = False  # a fleet request (query or published), planned by service.fleet
    request: PlanRequest | None = None  # the payload, already read on Zenoh's thread

    @property
    def path(self) -> str:
        return "query" if self.query is not None else "pubsub"


class ZenohAdapter:
    """One replica on a Zenoh network (see the module docstring). ``start()``, later ``close()``.

    Parameters
    ----------
    settings
        The service settings; ``settings.zenoh`` configures the session, the limits and the
        budgets are the same as HTTP's.
    metrics
        Where to count planner calls and Zenoh requests (the app's); ``None`` counts nothing.
    """

    def __init__(self, settings: Settings, *, metrics: Metrics | None = None) -> None:
        self.settings = settings
        self.keys = Keys(settings.zenoh.prefix)
        self.metrics = metrics
        self.state = "starting"
        self.network: dict[str, Any] = {}
        self.shared_listen = False
        self._session: zenoh.Session | None = None
        self._replica_id = ""
        self._live: LiveReplicas | None = None
        self._declared: list[Any] = []
        self._token: zenoh.LivelinessToken | None = None
        self._queue: queue.Queue[_Job | None] = queue.Queue(maxsize=settings.zenoh.queue_size)
        self._threads: list[threading.Thread] = []
        self._stopping = threading.Event()
        self._supervisor = threading.Lock()  # one thread at a time withdraws the replica
        self._ended = 0  # planning threads that ended unasked (under the supervisor's lock)
        self._withdrawn = False  # set when the last planning thread ended unasked

    # --- life cycle ---------------------------------------------------------------------------

    def start(self) -> None:
        """Open the session and declare everything; the liveliness token last.

        Raises whatever opening the session raises (:class:`zenoh.ZError`, ``ValueError`` for a
        configuration Detour refuses); nothing is left open then.
        """
        try:
            opened = open_session(self.settings.zenoh, share_taken_listen=self.settings.workers > 1)
            self._session, self.network, self.shared_listen = (
                opened.session,
                opened.config,
                opened.shared_listen,
            )
            self._replica_id = str(opened.session.zid())
            self._live = LiveReplicas(
                opened.session, self.keys.prefix, always=self._replica_id, sync_timeout=_SETTLE_SECONDS
            )
            for i in range(self.settings.zenoh.threads):
                thread = threading.Thread(target=self._work, name=f"detour-zenoh-{i}", daemon=True)
                thread.start()
                self._threads.append(thread)
            session = opened.session
            self._declared = [
                session.declare_queryable(self.keys.plan, self._on_query(self.keys.plan), complete=True),
                session.declare_queryable(
                    self.keys.replica_plan(self._replica_id),
                    self._on_query(self.keys.replica_plan(self._replica_id)),
                    complete=True,
                ),
                session.declare_subscriber(self.keys.robot_requests, self._on_request),
                session.declare_queryable(
                    self.keys.fleet_plan, self._on_query(self.keys.fleet_plan, is_fleet=True), complete=True
                ),
                session.declare_subscriber(self.keys.fleet_requests, self._on_fleet_request),
            ]
            self._token = session.liveliness().declare_token(self.keys.replica(self._replica_id))
        except BaseException as exc:
            self.state = f"unavailable ({type(exc).__name__})"
            self.close()  # whatever was opened or declared so far
            raise
        self.state = "ok"
        logger.info(
            "Zenoh replica %s up: %s mode, listen %s, connect %s, prefix %r",
            self._replica_id,
            self.network["mode"],
            ", ".join(self.network["listen"]) or "nothing",
            ", ".join(self.network["connect"]) or "nothing",
            self.keys.prefix,
        )

    def _undeclare_all(self) -> None:
        """Withdraw the liveliness token and undeclare every queryable and subscriber."""
        for entity in [self._token, *reversed(self._declared)]:
            if entity is not None:
                try:
                    entity.undeclare()
                except zenoh.ZError:
                    pass
        self._token, self._declared = None, []

    def close(self) -> None:
        """Withdraw the token, undeclare, answer what is queued with ``overloaded``, close.

        Idempotent. Waits for plans already running (at most their budget).
        """
        self._undeclare_all()
        self._stopping.set()
        for _ in self._threads:
            self._queue.put(None)  # workers drain (refusing) what is queued, so this never waits long
        for thread in self._threads:
            thread.join(timeout=self.settings.max_time_budget_ms / 1000.0 + 5.0)
        self._threads = []
        self._refuse_queued()  # what a callback queued while the workers were stopping
        if self._live is not None:
            self._live.close()
            self._live = None
        if self._session is not None:
            self._session.close()  # type: ignore[no-untyped-call]
            self._session = None
        if self.state == "ok":
            self.state = "closed"

    def __enter__(self) -> ZenohAdapter:
        self.start()
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    # --- what the replica is ------------------------------------------------------------------

    @property
    def replica_id(self) -> str:
        """This replica's id (its session's Zenoh id); empty before :meth:`start`."""
        return self._replica_id

    @property
    def live(self) -> frozenset[str]:
        """The live replicas this one knows of, itself included."""
        return self._live.ids if self._live is not None else frozenset()

    def owns(self, robot_id: str) -> bool:
        """Whether this replica answers ``robot_id``'s pub/sub requests (rendezvous over :attr:`live`)."""
        return owner_of(robot_id, self.live) == self._replica_id

    @property
    def pending(self) -> int:
        """Requests queued for a planning thread (approximate, for tests and metrics)."""
        return self._queue.qsize()

    # --- on Zenoh's threads: answer what is small, queue the rest -------------------------------

    def _on_query(self, reply_key: str, *, is_fleet: bool = False) -> Callable[[zenoh.Query], None]:
        def on_query(query: zenoh.Query) -> None:
            payload = query.payload
            size = len(payload) if payload is not None else 0
            if size > self.settings.max_body_bytes:  # refused before it is copied or queued
                self._send(_Job(b"", query, reply_key), too_large(size, self.settings.max_body_bytes))
                return
            data = payload.to_bytes() if payload is not None else b""
            job = _Job(data, query, reply_key, is_fleet=is_fleet)
            if is_fleet:
                self._submit(job)
            else:
                self._plan_or_submit(job)

        return on_query

    def _on_fleet_request(self, sample: zenoh.Sample) -> None:
        if sample.kind != zenoh.SampleKind.PUT:
            return
        fleet_id = self.keys.fleet_of(str(sample.key_expr))
        if fleet_id is not None and self.owns(fleet_id):
            size = len(sample.payload)
            job = _Job(b"", fleet=fleet_id, is_fleet=True)
            if size > self.settings.max_body_bytes:
                self._send(job, too_large(size, self.settings.max_body_bytes))
                return
            job.payload = sample.payload.to_bytes()
            self._submit(job)

    def _on_request(self, sample: zenoh.Sample) -> None:
        if sample.kind != zenoh.SampleKind.PUT:  # a delete on a request key asks nothing
            return
        robot = self.keys.robot_of(str(sample.key_expr))
        if robot is not None and self.owns(robot):
            size = len(sample.payload)  # ZBytes' length: no copy
            if size > self.settings.max_body_bytes:
                self._send(_Job(b"", robot=robot), too_large(size, self.settings.max_body_bytes))
                return
            self._plan_or_submit(_Job(sample.payload.to_bytes(), robot=robot))

    def _plan_or_submit(self, job: _Job) -> None:
        """Answer a small request here, on Zenoh's thread; queue anything else.

        Small is what HTTP plans on its event loop (:func:`service.core.plans_inline`): its work
        is bounded by its size, a few milliseconds at most, and less than the hop to a planning
        thread and back costs it. A payload is read here only when it is at most
        ``_INLINE_BYTES`` long (validation is bounded by it); a request read here and found not
        small is queued with what was read, never read again.
        """
        if len(job.payload) > _INLINE_BYTES or self._stopping.is_set() or self._withdrawn:
            self._submit(job)
            return
        try:
            got = core.plan_here_or_read(job.payload, settings=self.settings, observer=self.metrics)
            if not isinstance(got, core.Outcome):
                job.request = got
                self._submit(job)
                return
            result = _answer_of(got)
        except Exception as exc:  # a bug: logged by error_outcome and answered, as on a planning thread
            status, document = error_outcome(exc)
            result = Answer(ok=False, body=core.dump_document(document), status=status)
        self._send(job, result)

    def _submit(self, job: _Job) -> None:
        if self._stopping.is_set() or self._withdrawn:
            self._send(job, refusal(job.payload, STOPPING_MESSAGE))
            return
        try:
            self._queue.put_nowait(job)
        except queue.Full:
            self._send(job, refusal(job.payload))

    # --- on the planning threads ----------------------------------------------------------------

    def _work(self) -> None:
        """A planning thread: answer jobs until told to stop (``None``). Supervised, see below.

        No exception ends it: a job whose handling raises is answered with ``internal`` (the
        traceback logged). Should the thread end anyway (a ``BaseException`` such as
        ``SystemExit`` or ``MemoryError`` out of a frame that could not catch it), :meth:`_lost`
        takes the replica out of service once no planning thread is left.
        """
        try:
            while (job := self._queue.get()) is not None:
                self._handle(job)
        finally:
            if not self._stopping.is_set():
                self._lost()

    def _handle(self, job: _Job) -> None:
        try:
            if self._stopping.is_set():
                result = refusal(job.payload, STOPPING_MESSAGE)
            elif job.is_fleet:
                result = fleet_answer(job.payload, settings=self.settings, metrics=self.metrics)
            elif job.request is not None:
                result = _answer_of(
                    core.handle_plan(job.request, settings=self.settings, observer=self.metrics)
                )
            else:
                result = answer(job.payload, settings=self.settings, metrics=self.metrics)
        except Exception as exc:  # a bug: logged by error_outcome, answered, and the thread goes on
            status, document = error_outcome(exc)
            result = Answer(ok=False, body=core.dump_document(document), status=status)
        self._send(job, result)

    def _lost(self) -> None:
        """A planning thread ended unasked: without any left, stop claiming to be a replica.

        The liveliness token is withdrawn (other replicas take over this one's robots) and the
        queryables undeclared (Zenoh routes queries to the other replicas), so :attr:`state`, and
        through it ``/readyz``, say the replica cannot answer.
        """
        with self._supervisor:
            # Counted, not taken from is_alive(): a thread that has ended its loop is still alive
            # while it runs this, so two threads ending together would each see the other alive.
            self._ended += 1
            left = len(self._threads) - self._ended
            logger.error("a Zenoh planning thread ended; %d left", left)
            if left > 0 or self.state != "ok":
                return
            self.state = "unavailable (no planning thread)"
            self._withdrawn = True
            self._undeclare_all()
        self._refuse_queued()  # nobody is left to plan what is queued

    def _refuse_queued(self) -> None:
        """Answer every job still queued with the stopping refusal."""
        while True:
            try:
                job = self._queue.get_nowait()
            except queue.Empty:
                return
            if job is not None:
                self._send(job, refusal(job.payload, STOPPING_MESSAGE))

    def _publish_fleet(self, fleet_id: str, result: Answer) -> None:
        """The fleet's document on its answer key and, for a plan, each robot's plan document on
        the robot's own key (what a robot asking alone would have received)."""
        assert self._session is not None
        attachment = self._replica_id
        self._session.put(self.keys.fleet_answer(fleet_id), result.body, encoding=JSON, attachment=attachment)
        if result.ok:
            for robot, document in fleet.robot_plans(pydantic_core.from_json(result.body)):
                body = core.dump_document(document)
                self._session.put(self.keys.robot_plan(robot), body, encoding=JSON, attachment=attachment)

    def _send(self, job: _Job, result: Answer) -> None:
        """Reply to the query or publish to the robot; a failure to send is logged, never raised."""
        try:
            if job.query is not None:
                with job.query as query:  # drops it: the querier's get completes at once
                    if result.ok:
                        query.reply(job.reply_key, result.body, encoding=JSON, attachment=self._replica_id)
                    else:
                        query.reply_err(result.body, encoding=JSON)
            elif job.robot is not None and self._session is not None:
                self._session.put(
                    self.keys.robot_plan(job.robot), result.body, encoding=JSON, attachment=self._replica_id
                )
            elif job.fleet is not None and self._session is not None:
                self._publish_fleet(job.fleet, result)
        except Exception:  # e.g. the session closed under us; the requester will retry elsewhere
            logger.warning("could not send a Zenoh answer", exc_info=True)
        if self.metrics is not None:
            self.metrics.zenoh_request(job.path, result.status)
