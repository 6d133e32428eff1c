"""Prepared static maps shared by requests with the same static part (prepare once, query many).

Robots of one site send the same map with every request; only start, goal and the moving
obstacles change. Preparing envelopes and the visibility structure costs as much as a query or
more, so the service keeps the last few prepared maps, keyed by a digest of exactly what they were
built from: algorithm, envelope, robot radius and clearance, workspace and the static obstacles.

A prepared map fills internal caches as queries run, which is not safe to do from two threads at
once, so each entry carries a lock and queries on one map take turns; queries on different maps
run in parallel.
"""

from __future__ import annotations

import hashlib
import threading
from collections import OrderedDict
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field

from pydantic import TypeAdapter

import planner
from schemas.environment import ObstacleIn, PlanRequest

__all__ = ["PreparedMaps", "static_key"]

_OBSTACLES = TypeAdapter(list[ObstacleIn])


def static_key(request: PlanRequest, algorithm: str, envelope: str) -> bytes:
    """Digest of everything a prepared map depends on."""
    static = [o for o in request.obstacles if o.motion is None]
    h = hashlib.blake2b(digest_size=20)
    h.update(f"{algorithm}|{envelope}|{request.robot.radius!r}|{request.robot.clearance!r}|".encode())
    h.update(request.workspace.model_dump_json().encode() if request.workspace else b"-")
    h.update(_OBSTACLES.dump_json(static))
    return h.digest()


@dataclass
class _Entry:
    prepared: planner.Prepared
    lock: threading.Lock = field(default_factory=threading.Lock)


class PreparedMaps:
    """A thread-safe LRU cache of :class:`planner.Prepared` maps (``capacity`` 0 disables it)."""

    def __init__(self, capacity: int) -> None:
        self.capacity = capacity
        self._entries: OrderedDict[bytes, _Entry] = OrderedDict()
        self._lock = threading.Lock()
        self.hits = 0
        self.misses = 0

    @contextmanager
    def use(
        self,
        request: PlanRequest,
        env: planner.Environment,
        *,
        algorithm: str,
        envelope: str | None,
        time_budget: float,
    ) -> Iterator[planner.Prepared | None]:
        """The prepared map for ``request`` (prepared now on a miss), held for this query alone.

        Yields ``None`` when the cache is disabled: the planner then prepares by itself.
        """
        if self.capacity <= 0:
            yield None
            return
        envelope = envelope or planner.DEFAULT_ENVELOPE[algorithm]
        key = static_key(request, algorithm, envelope)
        with self._lock:
            entry = self._entries.get(key)
            if entry is not None:
                self._entries.move_to_end(key)
                self.hits += 1
        if entry is None:
            self.misses += 1
            prepared = planner.prepare(env, algorithm=algorithm, envelope=envelope, time_budget=time_budget)
            with self._lock:
                entry = self._entries.setdefault(key, _Entry(prepared))
                self._entries.move_to_end(key)
                while len(self._entries) > self.capacity:
                    self._entries.popitem(last=False)
        with entry.lock:
            yield entry.prepared
