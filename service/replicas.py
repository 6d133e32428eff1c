"""Who is alive, and who owns what: the replica set from liveliness tokens, and rendezvous hashing.

Every replica declares a liveliness token ``<prefix>/replicas/<replica_id>``; Zenoh withdraws it
when the replica's session closes or its peers lose it (a few milliseconds after ``kill -9``, the
lease — 10 s by default — for a frozen process). :class:`LiveReplicas` keeps the set of live ids
from a liveliness subscriber with ``history=True`` (so tokens declared before it are reported too).

Replicas and clients both use :func:`rendezvous_order` (highest random weight hashing): for a key
such as a robot id, every node that sees the same live set computes the same owner, without talking
to each other; when a replica dies only the keys it owned move, each to the next in its order.
Hashes are BLAKE2b, never Python's per-process randomised ``hash``, so all processes agree.

Only the standard library and Zenoh: the robot-side client imports this module too.
"""

from __future__ import annotations

import hashlib
import logging
import threading
from collections.abc import Callable, Iterable

import zenoh

from .zenoh_keys import Keys

__all__ = ["LiveReplicas", "rendezvous_order", "owner_of"]

logger = logging.getLogger(__name__)


def _weight(key: str, replica: str) -> int:
    digest = hashlib.blake2b(f"{key}\x00{replica}".encode(), digest_size=8).digest()
    return int.from_bytes(digest, "big")


def rendezvous_order(key: str, replicas: Iterable[str]) -> list[str]:
    """``replicas`` by their weight for ``key``, best first (ties, never in practice, by id)."""
    return sorted(set(replicas), key=lambda r: (-_weight(key, r), r))


def owner_of(key: str, replicas: Iterable[str]) -> str | None:
    """The replica that owns ``key`` among ``replicas`` (``None`` if there is none)."""
    order = rendezvous_order(key, replicas)
    return order[0] if order else None


class LiveReplicas:
    """The ids of the live replicas under ``prefix``, kept current by a liveliness subscriber.

    Parameters
    ----------
    session
        An open Zenoh session.
    prefix
        The service's key prefix (``detour``).
    always
        An id that is always in the set — a replica counts itself live before its own token has
        gone round the network.
    sync_timeout
        How long :meth:`sync`, called once here, may wait for the network's answer (s).
    """

    def __init__(
        self,
        session: zenoh.Session,
        prefix: str,
        *,
        always: str | None = None,
        sync_timeout: float = 1.0,
    ) -> None:
        self._keys = Keys(prefix)
        self._always = always
        self._lock = threading.Lock()
        self._changed = threading.Condition(self._lock)
        self._ids: frozenset[str] = frozenset({always} if always else ())
        self._session = session
        self._subscriber = session.liveliness().declare_subscriber(
            self._keys.replicas, self._on_sample, history=True
        )
        self.sync(sync_timeout)

    def _update(self, replica: str, alive: bool) -> None:
        with self._lock:
            if alive:
                ids = self._ids | {replica}
            elif replica == self._always:
                ids = self._ids
            else:
                ids = self._ids - {replica}
            if ids == self._ids:
                return
            self._ids = ids
            self._changed.notify_all()
        logger.info("replica %s %s; live: %d", replica, "joined" if alive else "left", len(ids))

    def _on_sample(self, sample: zenoh.Sample) -> None:
        replica = self._keys.replica_of(str(sample.key_expr))
        if replica is not None:
            self._update(replica, sample.kind == zenoh.SampleKind.PUT)

    def sync(self, timeout: float = 1.0) -> frozenset[str]:
        """Ask the network for the live tokens now (adds them; the subscriber reports departures)."""
        for reply in self._session.liveliness().get(self._keys.replicas, timeout=timeout):
            if reply.ok is not None:
                replica = self._keys.replica_of(str(reply.ok.key_expr))
                if replica is not None:
                    self._update(replica, True)
        return self.ids

    @property
    def ids(self) -> frozenset[str]:
        """The live replica ids now."""
        with self._lock:
            return self._ids

    def wait_for(self, predicate: Callable[[frozenset[str]], bool], timeout: float) -> bool:
        """Wait until ``predicate(ids)`` holds (True) or ``timeout`` seconds pass (False)."""
        with self._changed:
            return self._changed.wait_for(lambda: predicate(self._ids), timeout)

    def close(self) -> None:
        """Stop tracking (idempotent; closing the session does it too)."""
        try:
            self._subscriber.undeclare()  # type: ignore[no-untyped-call]  # zenoh stubs lack "-> None"
        except zenoh.ZError:  # the session is already closed
            pass
