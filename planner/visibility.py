"""The ``visibility`` planner: exact shortest paths around polygonal envelopes, prepared once.

:func:`prepare` turns the static obstacles of an environment into an immutable :class:`StaticMap`:
the union of their envelopes as oriented rings, the rings' convex vertices (the only points where a
shortest path can bend), a grid index over the ring edges, and a lazily filled cache of
vertex-to-vertex neighbours. :func:`shortest_path` answers a (start, goal) query on it with A*.

Search
------
Vertices are expanded lazily: a vertex's successors are computed when A* pops it, and only along
*taut* edges. At a ring vertex ``u`` with neighbours ``a`` (before) and ``b`` (after) on its ring,
a shortest path can only pass tangentially: its direction lies in the cone ``T(u)`` between
``u - a`` and ``b - u`` while wrapping ``u`` counter-clockwise (obstacle on its left, ``sigma =
+1``), or in ``-T(u)`` wrapping clockwise (``sigma = -1``), and it turns towards the obstacle. So an
edge ``u -> v`` is used only when it is tangent at both ends (bitangent), it leaves ``u`` turning
the same way it arrived, and ``u``'s ring neighbours lie on the obstacle side. Candidate ``v`` are
found through an index of the cones' directions (an edge's direction must lie in the cones of both
ends), so an expansion only looks at the vertices whose tangent points the right way. The
heuristic is the Euclidean distance to the goal (admissible and consistent), so A* returns a
shortest path.

Guarantees
----------
The path is a shortest path for the polygonal envelopes (optimal up to the geometric tolerance);
envelopes are outer approximations of the true forbidden regions (see :mod:`planner.envelopes`),
so the path is safe, and with exact envelopes it is at most :data:`~planner.envelopes.PATH_LENGTH_BOUND`
(< 0.1 %) longer than the true shortest path. Envelopes are built at ``safety - tol`` so that two
envelopes that exactly touch (a gap of exactly ``2 (radius + clearance)``) stay apart and the gap
stays passable; a path may come within ``2 tol`` (about ``1e-9`` of the scene's size, far below the
format's 1e-6 m touching tolerance) of the exact clearance.

Start or goal inside an envelope
--------------------------------
The exact envelope overshoots the true offset by up to ``s (1 / cos(delta / 2) - 1)`` at arcs, so a
valid start (at least ``s`` from every obstacle) may lie just inside it. A segment from such a point
is allowed when its part inside the envelope keeps at least ``min(s, d0) - tol`` from every true
obstacle shape (``d0``: the point's own clearance) and the rest is free as usual. The same holds
for a goal. A point truly blocked gets no segment at all and the query raises :class:`NoPath`.

Workspace
---------
The robot's centre must stay inside the workspace box: vertices outside it are dropped, and since
the box is convex a segment between two points inside stays inside. Where an envelope meets the
box the free space has a convex corner, where shortest paths never bend, so no vertex is missing.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .budget import Budget
from .envelopes import ENVELOPE_KINDS, EnvelopeSet, envelope_polygons
from .errors import InvalidEnvironment, NoPath
from .geometry import Array, as_points, cross, point_segment_distance, segment_segment_distance, tolerance
from .model import Circle, Environment, Obstacle, Plan, Robot, Shape, Workspace
from .visgraph import EdgeIndex, ragged_neighbours

__all__ = ["StaticMap", "prepare", "shortest_path", "plan_visibility"]


_UNKNOWN, _FREE, _BLOCKED = 0, 1, 2


@dataclass(frozen=True, slots=True, eq=False)
class StaticMap:
    """The prepared static part of an environment: immutable, except for internal caches.

    Attributes
    ----------
    envelope:
        ``"exact"`` or ``"box"``.
    safety:
        ``radius + clearance`` of the robot it was prepared for, in metres.
    tol:
        The geometric tolerance used throughout (:func:`planner.geometry.tolerance` of the scene's
        size).
    envelopes:
        The union of the static envelopes (rings with the obstacle on their left).
    vertices:
        ``(n, 2)`` candidate vertices: the convex ring vertices inside the workspace.
    workspace:
        The workspace, or ``None``.
    index:
        The grid index over all ring edges.
    shapes:
        The static shapes (for the overshoot rule at start and goal).
    """

    envelope: str
    safety: float
    tol: float
    envelopes: EnvelopeSet
    vertices: Array
    workspace: Workspace | None
    index: EdgeIndex
    shapes: tuple[Shape, ...]
    _ein: Array  # (n, 2) vertex minus its previous ring vertex
    _eout: Array  # (n, 2) next ring vertex minus the vertex
    _succ: Array  # (n,) candidate index of the next ring vertex, or -1
    _pred: Array  # (n,) candidate index of the previous ring vertex, or -1
    _key: Array  # (n,) direction of _ein modulo pi: where the tangent cone starts
    _phi: Array  # (n,) width of the tangent cone (the turn at the vertex)
    _sorted_keys: Array
    _order: Array
    _width: float  # the widest cone
    _cache: dict[tuple[int, int], tuple[Array, Array, Array, Array]] = field(default_factory=dict)

    # --- public queries ---------------------------------------------------------------------------

    def segment_free(self, a: Array | Sequence[float], b: Array | Sequence[float]) -> bool:
        """Is segment ``a b`` free: through no envelope's interior, and inside the workspace?

        Touching and running along envelope edges is allowed. An endpoint inside an envelope's
        overshoot follows the rule of the module docstring.
        """
        pa = np.asarray(a, dtype=np.float64)
        pb = np.asarray(b, dtype=np.float64)
        if not (self._in_workspace(pa) and self._in_workspace(pb)):
            return False
        inside = self.index.inside(np.vstack((pa, pb)))
        return bool(self._free_from(pa[None, :], pb[None, :], bool(inside[0]), bool(inside[1]))[0])

    def visible_from(self, point: Array | Sequence[float]) -> Array:
        """Indices of the vertices visible from ``point`` where a segment from it is tangent (the
        only vertices a shortest path from ``point`` can go to first)."""
        p = np.asarray(point, dtype=np.float64)
        idx, _ = self._arrivals(np.arange(len(self.vertices)), self.vertices - p)
        if len(idx) == 0:
            return idx
        inside = bool(self.index.inside(p[None, :])[0])
        free = self._free_from(np.broadcast_to(p, (len(idx), 2)), self.vertices[idx], inside, False)
        return idx[free]

    def neighbours(self, u: int, sigma: int) -> tuple[Array, Array]:
        """Visible bitangent successors of vertex ``u`` when the path wraps it with ``sigma``
        (+1 counter-clockwise, -1 clockwise), for any direction of arrival: their indices and
        the ``sigma`` they are reached with. Cached."""
        idx, sig, _, status = self._cone(u, sigma)
        unknown = np.flatnonzero(status == _UNKNOWN)
        self._test(u, idx, status, unknown)
        free = status == _FREE
        return idx[free], sig[free]

    def departs(self, u: int, sigma: int, d: Array, d_in: Array | None = None) -> bool:
        """May a shortest path that wraps ``u`` with ``sigma`` (having arrived along ``d_in``)
        leave it along direction ``d``?"""
        tl = self.tol * math.hypot(float(d[0]), float(d[1]))
        ok = sigma * _cross(self._ein[u], d) >= -tl and sigma * _cross(d, self._eout[u]) >= -tl
        if ok and d_in is not None:
            ok = sigma * _cross(d_in, d) >= -self.tol * math.hypot(float(d_in[0]), float(d_in[1]))
        return ok

    # --- internals --------------------------------------------------------------------------------

    def _in_workspace(self, p: Array) -> bool:
        return self.workspace is None or self.workspace.contains(p, self.tol)

    def _free_from(self, a: Array, b: Array, a_inside: bool, b_inside: bool) -> Array:
        """Are segments ``a[k] b[k]`` free (with the overshoot rule for inside endpoints)?"""
        if not (a_inside or b_inside):
            return ~self.index.blocked(a, b)
        return np.array([self._escape_free(a[k], b[k], a_inside, b_inside) for k in range(len(a))], dtype=bool)

    def _escape_free(self, a: Array, b: Array, a_inside: bool, b_inside: bool) -> bool:
        lo, hi = 0.0, 1.0
        d = b - a
        if a_inside:
            lo = self.index.exit_parameter(a, b)
            if not self._keeps_clearance(a, a + lo * d):
                return False
        if b_inside:
            hi = 1.0 - self.index.exit_parameter(b, a)
            if not self._keeps_clearance(b, a + hi * d):
                return False
        if hi <= lo:
            return True
        return not bool(self.index.blocked((a + lo * d)[None, :], (a + hi * d)[None, :])[0])

    def _keeps_clearance(self, p: Array, q: Array) -> bool:
        """Does segment ``p q`` keep ``min(s, clearance of p) - tol`` from every true shape?"""
        reach = 2.0 * self.safety + float(np.hypot(*(q - p)))
        near = [
            sh
            for sh in self.shapes
            if sh.bounds[0] - reach <= p[0] <= sh.bounds[2] + reach and sh.bounds[1] - reach <= p[1] <= sh.bounds[3] + reach
        ]
        need = min([self.safety] + [float(sh.distance(p)) for sh in near]) - self.tol
        for sh in near:
            if isinstance(sh, Circle):
                dist = float(point_segment_distance(sh.center, p, q)) - sh.radius
            else:
                v = sh.vertices
                dist = float(segment_segment_distance(p, q, v, np.roll(v, -1, axis=0)).min())
            if dist < need:
                return False
        return True

    def _arrivals(self, idx: Array, d: Array) -> tuple[Array, Array]:
        """Of vertices ``idx`` reached along directions ``d``: those where the line is tangent
        (both ring neighbours on one side, within tol) and the ``sigma`` they are wrapped with."""
        tl = self.tol * np.hypot(d[:, 0], d[:, 1])
        c1 = cross(self._ein[idx], d)  # > 0: the previous ring vertex is left of the line
        c2 = cross(d, self._eout[idx])  # > 0: the next ring vertex is left of the line
        plus = (c1 >= -tl) & (c2 >= -tl)
        minus = (c1 <= tl) & (c2 <= tl)
        ok = (plus | minus) & (tl > 0)
        return idx[ok], np.where(plus, 1, -1)[ok].astype(np.int8)

    def _cone(self, u: int, sigma: int) -> tuple[Array, Array, Array, Array]:
        """Bitangent successors of ``u`` wrapped with ``sigma`` (visibility not yet tested):
        indices, their sigma, distances, visibility status (filled lazily). Cached."""
        key = (u, sigma)
        hit = self._cache.get(key)
        if hit is not None:
            return hit
        lo = float(self._key[u]) - self._width - 1e-9
        hi = float(self._key[u]) + float(self._phi[u]) + 1e-9
        idx = _wrapped_slice(self._sorted_keys, self._order, lo, hi)
        d = self.vertices[idx] - self.vertices[u]
        dl = np.hypot(d[:, 0], d[:, 1])
        tl = self.tol * dl
        dep = (sigma * cross(self._ein[u], d) >= -tl) & (sigma * cross(d, self._eout[u]) >= -tl) & (dl > 0)
        idx, d, dl = idx[dep], d[dep], dl[dep]
        tl = self.tol * dl
        c1 = cross(self._ein[idx], d)
        c2 = cross(d, self._eout[idx])
        plus = (c1 >= -tl) & (c2 >= -tl)
        minus = (c1 <= tl) & (c2 <= tl)
        ok = plus | minus
        idx, dl = idx[ok], dl[ok]
        sig = np.where(plus, 1, -1)[ok].astype(np.int8)
        status = np.zeros(len(idx), dtype=np.int8)
        # The ring edge to the next (or previous) vertex runs along the boundary: free.
        ring_next = self._succ[u] if sigma > 0 else self._pred[u]
        status[idx == ring_next] = _FREE
        out = (idx, sig, dl, status)
        self._cache[key] = out
        return out

    def _test(self, u: int, idx: Array, status: Array, which: Array) -> int:
        """Test visibility of ``u -> idx[which]`` and record it in ``status``; returns the count."""
        if len(which) == 0:
            return 0
        targets = self.vertices[idx[which]]
        blocked = self.index.blocked(np.broadcast_to(self.vertices[u], targets.shape), targets)
        status[which] = np.where(blocked, _BLOCKED, _FREE)
        return len(which)


def _cross(u: Array, v: Array) -> float:
    return float(u[0]) * float(v[1]) - float(u[1]) * float(v[0])


def _wrapped_slice(keys: Array, order: Array, lo: float, hi: float) -> Array:
    """Entries of ``order`` whose sorted ``keys`` (in ``[0, pi)``) fall in ``[lo, hi]`` mod pi."""
    if hi - lo >= math.pi:
        return order
    lo_m = lo % math.pi
    hi_m = lo_m + (hi - lo)
    i0 = int(np.searchsorted(keys, lo_m, side="left"))
    if hi_m < math.pi:
        return order[i0 : int(np.searchsorted(keys, hi_m, side="right"))]
    i1 = int(np.searchsorted(keys, hi_m - math.pi, side="right"))
    return np.concatenate((order[i0:], order[:i1]))


# --- preparation ------------------------------------------------------------------------------------


def _scene_tolerance(shapes: Sequence[Shape], workspace: Workspace | None, extra: Sequence[Array] = ()) -> float:
    """:func:`planner.geometry.tolerance` of the scene's size (its bounding box's larger side).

    The size, not the largest coordinate: a small scene far from the origin (1e5 m) keeps a
    tolerance relative to its own features, and float64 still resolves ~1e-11 m there.
    """
    boxes = [sh.bounds for sh in shapes]
    if workspace is not None:
        boxes.append((workspace.min_x, workspace.min_y, workspace.max_x, workspace.max_y))
    for p in extra:
        boxes.append((float(p[0]), float(p[1]), float(p[0]), float(p[1])))
    if not boxes:
        return tolerance(1.0)
    b = np.asarray(boxes, dtype=np.float64)
    size = max(float(b[:, 2].max() - b[:, 0].min()), float(b[:, 3].max() - b[:, 1].min()))
    return tolerance(size)


def prepare(
    obstacles: Sequence[Obstacle],
    robot: Robot,
    *,
    envelope: str = "exact",
    workspace: Workspace | None = None,
    budget: Budget | None = None,
) -> StaticMap:
    """Prepare the static obstacles for many shortest-path queries.

    Parameters
    ----------
    obstacles:
        The obstacles; moving ones are ignored (only their static part matters here).
    robot:
        The robot (only ``radius + clearance`` is used).
    envelope:
        ``"exact"`` (default) or ``"box"``.
    workspace:
        The box the robot's centre must stay in, or ``None``.
    budget:
        Checked once after the envelopes are built.

    Returns
    -------
    StaticMap

    Raises
    ------
    InvalidEnvironment
        Unknown envelope kind.
    BudgetExceeded
    """
    if envelope not in ENVELOPE_KINDS:
        raise InvalidEnvironment(f"unknown envelope {envelope!r}", field="planner.envelope")
    shapes = tuple(o.shape for o in obstacles if not o.is_moving)
    tol = _scene_tolerance(shapes, workspace)
    safety = robot.safety
    env = envelope_polygons(shapes, safety - tol, envelope, tol=tol)
    if budget is not None:
        budget.check()
    index = EdgeIndex.build(env.points, env.ring_of, tol)
    pts = env.points
    prv, nxt = ragged_neighbours(env.ring_of)
    ein = pts - pts[prv]
    eout = pts[nxt] - pts
    turn_sin = cross(ein, eout)
    keep = turn_sin > tol * np.hypot(ein[:, 0], ein[:, 1]) * 0.0 + 0.0
    keep &= turn_sin > 0.0
    if workspace is not None:
        w = workspace
        keep &= (
            (pts[:, 0] >= w.min_x - tol) & (pts[:, 0] <= w.max_x + tol)
            & (pts[:, 1] >= w.min_y - tol) & (pts[:, 1] <= w.max_y + tol)
        )
    chosen = np.flatnonzero(keep)
    number = np.full(len(pts), -1, dtype=np.int64)
    number[chosen] = np.arange(len(chosen))
    succ = number[nxt[chosen]]
    pred = number[prv[chosen]]
    ein_c, eout_c = ein[chosen], eout[chosen]
    key = np.mod(np.arctan2(ein_c[:, 1], ein_c[:, 0]), math.pi)
    phi = np.arctan2(cross(ein_c, eout_c), np.einsum("ij,ij->i", ein_c, eout_c))
    order = np.argsort(key, kind="stable")
    arrays = [as_points(pts[chosen]), as_points(ein_c), as_points(eout_c), succ, pred, key, phi, key[order], order]
    for a in arrays:
        a.setflags(write=False)
    width = float(phi.max()) if len(phi) else 0.0
    return StaticMap(envelope, safety, tol, env, arrays[0], workspace, index, shapes, *arrays[1:], width)
