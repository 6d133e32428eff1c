"""Prepared static maps shared by requests with the same static part (prepare once, query many).

Robots of one site send the same map with every request; only start, goal and the moving
obstacles change. Preparing envelopes and the visibility structure costs as much as a query or
more, so the service keeps the last prepared maps, keyed by exactly what they were
built from: algorithm, envelope, robot radius and clearance, workspace and the static obstacles.

Each map is kept with the planner obstacles it was prepared from: they are immutable, so a request
with the same static part takes them instead of converting its own again. The cache is bounded
twice: by ``capacity`` maps and by ``max_bytes``, an estimate of the memory the maps (and those
obstacles) hold (:func:`estimate_bytes`); the least recently used go first, and a map larger than the
whole byte budget is used for its request and not kept. A map whose preparation failed, or ran past
the request's budget (a ``timeout`` answer), is never kept: one expensive hostile map must not stay
and pile up with others.

Preparation is single-flight: while one request prepares a map, the others that need the same map
wait for it (within their own budget) instead of preparing it again. Queries take no lock: a
prepared map is read-only for queries (the Python planner's only mutation is memoising
neighbour lists in a dict, which is idempotent and safe under the GIL; the native kernel's maps are
immutable), so many requests plan on one map at once and none waits behind another's query.
"""

from __future__ import annotations

import sys
import threading
import time
from collections import OrderedDict
from dataclasses import dataclass, field
from typing import Any

import numpy as np

import planner
from schemas.environment import PlanRequest, PolygonIn

__all__ = ["PreparedMaps", "StaticKey", "static_key", "estimate_bytes"]


StaticKey = tuple[object, ...]
"""A prepared map's cache key: the values it was built from (:func:`static_key`)."""


def static_key(request: PlanRequest, algorithm: str, envelope: str) -> StaticKey:
    """Everything a prepared map depends on, as the request's own validated values.

    Algorithm, envelope, robot radius and clearance, workspace, and each static obstacle's id and
    shape fields (type, then coordinates as the floats they were read as) in order. The cache's dict
    hashes and compares this tuple in C: a quarter of the cost of digesting the same values (3.9
    against 14.7 us for paper-static, on every request's path). Equal values share a map: ``-0.0`` and
    ``0.0`` do (the same geometry). The ids count because a cached map's obstacles stand in for the
    request's own (errors and waits name them). The key holds the request's immutable values (its
    points' tuples, not copies); :func:`_obstacle_bytes` counts them with the map.
    """
    ws = request.workspace
    static = tuple(
        (o.id, "polygon", tuple(o.shape.points))
        if isinstance(o.shape, PolygonIn)
        else (o.id, *o.shape.__dict__.values())
        for o in request.obstacles
        if o.motion is None
    )
    robot = request.robot
    return (
        algorithm,
        envelope,
        robot.radius,
        robot.clearance,
        None if ws is None else (ws.min, ws.max),
        static,
    )


_MAX_OBJECTS = 2_000_000
"""The estimate visits at most this many objects (a bound on its own cost)."""


def estimate_bytes(prepared: object) -> int:
    """An estimate of the memory a prepared map holds, in bytes.

    A map that states its own size (an integer ``nbytes`` attribute, as a native kernel's map can)
    is taken at its word, plus what its static shapes state (:class:`planner.checks.StaticShapes`).
    Otherwise the object graph is walked: numpy arrays count their buffers, other objects
    :func:`sys.getsizeof`, through containers, ``__dict__`` and ``__slots__``; each object once; at
    most :data:`_MAX_OBJECTS` of them (the walk stops there: a map that large is over any sensible
    budget anyway).
    """
    stated = getattr(getattr(prepared, "static_map", None), "nbytes", None)
    if isinstance(stated, int) and not isinstance(stated, bool):
        shapes = getattr(prepared, "static_shapes", None)  # the checks' GEOS geometries, beside it
        return stated + (shapes.nbytes if shapes is not None else 0)
    seen: set[int] = set()
    stack: list[Any] = [prepared]
    total = 0
    while stack and len(seen) < _MAX_OBJECTS:
        obj = stack.pop()
        if id(obj) in seen or isinstance(obj, type):
            continue
        seen.add(id(obj))
        if isinstance(obj, np.ndarray):
            total += sys.getsizeof(obj) + (obj.nbytes if obj.base is None else 0)
            if obj.base is not None:
                stack.append(obj.base)
            if obj.dtype == object:
                stack.extend(obj.ravel().tolist())
            continue
        total += sys.getsizeof(obj)
        if isinstance(obj, str | bytes | int | float | bool | complex) or obj is None:
            continue
        if isinstance(obj, dict):
            stack.extend(obj.keys())
            stack.extend(obj.values())
        elif isinstance(obj, list | tuple | set | frozenset):
            stack.extend(obj)
        else:
            attributes = getattr(obj, "__dict__", None)
            if attributes is not None:
                stack.append(attributes)
            for cls in type(obj).__mro__:
                for name in cls.__dict__.get("__slots__", ()):
                    value = getattr(obj, name, None)
                    if value is not None:
                        stack.append(value)
    return total


_KEY_POINT_BYTES = 104
"""A point of a cache key: a tuple of two floats (56 + 2 x 24 bytes)."""


def _obstacle_bytes(obstacles: tuple[planner.Obstacle, ...]) -> int:
    """An estimate of the memory of planner obstacles and of their wire values in the map's key
    (:func:`static_key`): their arrays, a few objects each, and the key's points."""
    total = 0
    for o in obstacles:
        shape = o.shape
        if isinstance(shape, planner.Circle):
            total += 500 + shape.center.nbytes + _KEY_POINT_BYTES
        else:
            total += 500 + shape.vertices.nbytes + _KEY_POINT_BYTES * len(shape.vertices)
    return total


@dataclass
class _Entry:
    prepared: planner.Prepared
    nbytes: int
    obstacles: tuple[planner.Obstacle, ...]  # the static obstacles it was prepared from


@dataclass
class _Flight:
    """A preparation under way; the requests that need the same map wait for ``done``."""

    done: threading.Event = field(default_factory=threading.Event)


class PreparedMaps:
    """A thread-safe LRU cache of :class:`planner.Prepared` maps (``capacity`` 0 disables it).

    Parameters
    ----------
    capacity
        At most this many maps.
    max_bytes
        At most this many bytes of maps, by :func:`estimate_bytes`.
    """

    def __init__(self, capacity: int, max_bytes: int = 256 * 2**20) -> None:
        self.capacity = capacity
        self.max_bytes = max_bytes
        self._entries: OrderedDict[StaticKey, _Entry] = OrderedDict()
        self._flights: dict[StaticKey, _Flight] = {}
        self._lock = threading.Lock()
        self.nbytes = 0
        self.hits = 0
        self.misses = 0

    def __len__(self) -> int:
        return len(self._entries)

    def key(self, request: PlanRequest, *, algorithm: str, envelope: str | None) -> StaticKey | None:
        """The cache key of ``request``'s map (:func:`static_key`); ``None`` when disabled."""
        if self.capacity <= 0:
            return None
        return static_key(request, algorithm, envelope or planner.DEFAULT_ENVELOPE[algorithm])

    def static_obstacles(self, key: StaticKey | None) -> tuple[planner.Obstacle, ...] | None:
        """The planner obstacles a cached map was prepared from (immutable, so a request with the
        same static part may take them rather than convert its own again); ``None`` if not cached.
        """
        if key is None:
            return None
        with self._lock:
            entry = self._entries.get(key)
            return entry.obstacles if entry is not None else None

    def get(
        self,
        request: PlanRequest,
        env: planner.Environment,
        *,
        algorithm: str,
        envelope: str | None,
        deadline: float,
        key: StaticKey | None = None,
    ) -> planner.Prepared | None:
        """The prepared map for ``request``: the cached one, or prepared now by ``deadline``.

        ``deadline`` is a :func:`time.perf_counter` instant: the request's budget; ``key`` is
        :meth:`key` of the request, when the caller has it. Returns ``None`` when the cache is
        disabled (the planner then prepares by itself).

        Raises
        ------
        planner.BudgetExceeded
            Preparing (or waiting for another request's preparation) would end past ``deadline``.
        planner.PlannerError
            Whatever :func:`planner.prepare` raises for this environment.
        """
        if self.capacity <= 0:
            return None
        envelope = envelope or planner.DEFAULT_ENVELOPE[algorithm]
        key = key or static_key(request, algorithm, envelope)
        while True:
            with self._lock:
                entry = self._entries.get(key)
                if entry is not None:
                    self._entries.move_to_end(key)
                    self.hits += 1
                    return entry.prepared
                flight = self._flights.get(key)
                leading = flight is None
                if flight is None:
                    flight = self._flights[key] = _Flight()
                    self.misses += 1
            if leading:
                return self._prepare(key, flight, env, algorithm, envelope, deadline)
            # another request prepares this map: wait for it, within this request's budget; then
            # take it from the cache, or (it failed, or was not kept) prepare it here
            if not flight.done.wait(max(deadline - time.perf_counter(), 0.0)):
                raise planner.BudgetExceeded("the time budget ran out while the map was being prepared")

    def _prepare(
        self,
        key: StaticKey,
        flight: _Flight,
        env: planner.Environment,
        algorithm: str,
        envelope: str,
        deadline: float,
    ) -> planner.Prepared:
        try:
            left = deadline - time.perf_counter()
            if left <= 0:
                raise planner.BudgetExceeded("the time budget ran out before the map was prepared")
            prepared = planner.prepare(env, algorithm=algorithm, envelope=envelope, time_budget=left)
            if time.perf_counter() > deadline:  # a preparation that ignored its budget: not kept
                raise planner.BudgetExceeded("the time budget ran out while the map was prepared")
            obstacles = env.static_obstacles
            size = estimate_bytes(prepared) + _obstacle_bytes(obstacles)
            with self._lock:
                if size <= self.max_bytes:
                    self._entries[key] = _Entry(prepared, size, obstacles)
                    self.nbytes += size
                    while len(self._entries) > self.capacity or self.nbytes > self.max_bytes:
                        _, evicted = self._entries.popitem(last=False)
                        self.nbytes -= evicted.nbytes
            return prepared
        finally:
            with self._lock:
                del self._flights[key]
            flight.done.set()
