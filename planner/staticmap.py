"""The prepared static map of the visibility planner (see :mod:`planner.visibility`).

:func:`prepare` builds a :class:`StaticMap` once from the static obstacles: the union of their
envelopes, the convex ring vertices inside the workspace (the only places a shortest path bends),
the edge grid of :mod:`planner.visgraph` and the tangent index of :mod:`planner.tangents`. Queries
only read it, apart from caches of vertex neighbour lists (bitangent cones) filled on demand and
reused by later queries.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from .budget import Budget
from .envelopes import ENVELOPE_KINDS, EnvelopeSet, envelope_polygons
from .errors import InvalidEnvironment
from .geometry import (
    Array,
    as_points,
    cross,
    point_segment_distance,
    ragged_neighbours,
    segment_segment_distance,
    tolerance,
)
from .model import Circle, Obstacle, Robot, Shape, Workspace
from .tangents import BLOCKED, FREE, UNKNOWN, Cone, TileIndex
from .visgraph import EdgeIndex

__all__ = ["StaticMap", "prepare"]

_CHAIN = 64
"""Cones are computed for up to this many vertices of a convex chain at once."""
_BAND = 6
"""Width of the near band of a cone, in tiles of the tangent index. The far part is cut into bands
of doubling width (6-12, 12-24, ... tiles), each computed only when the search reaches a lower
bound on the ``f`` of anything in it (see :meth:`StaticMap.band_radii`)."""
_NEAR = 24.0
"""Cone successors closer than this many edge-grid cells are tested when the cone is computed
(in one batch per chain); farther ones only when the search reaches them (most never are)."""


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
    _tiles: TileIndex  # vertices by (tile, cone direction)
    _xy: list[tuple[float, float]]  # the vertices as Python floats for the scalar search loop
    _cones: dict[tuple[int, int, int], Cone] = field(default_factory=dict)
    _checks: list[int] = field(default_factory=lambda: [0])  # segment tests done for cones

    # --- public queries ---------------------------------------------------------------------------

    def segment_free(self, a: Array | Sequence[float], b: Array | Sequence[float]) -> bool:
        """Is segment ``a b`` free: through no envelope's interior, and inside the workspace?

        Touching and running along envelope edges is allowed. An endpoint inside an envelope's
        overshoot follows the rule of the module docstring.
        """
        pa = np.asarray(a, dtype=np.float64)
        pb = np.asarray(b, dtype=np.float64)
        if not (self.in_workspace(pa) and self.in_workspace(pb)):
            return False
        inside = self.index.inside(np.vstack((pa, pb)))
        return bool(self._free(pa[None, :], pb[None, :], bool(inside[0]), bool(inside[1]))[0])

    def visible_from(self, point: Array | Sequence[float]) -> Array:
        """Indices of the vertices visible from ``point`` where the segment from it is tangent
        (the only vertices a shortest path from ``point`` can go to first)."""
        return self._visible_tangent(np.asarray(point, dtype=np.float64))[0]

    def neighbours(self, u: int, sigma: int | None = None) -> Array:
        """Indices of the vertices joined to vertex ``u`` by a visible bitangent edge (tangent at
        both ends), for paths wrapping ``u`` with ``sigma`` (+1 counter-clockwise, -1 clockwise;
        ``None``: either way). Cached (computed once per vertex and direction)."""
        if sigma is None:
            return np.union1d(self.neighbours(u, 1), self.neighbours(u, -1))
        return self.bitangents(u, sigma)[0]

    def bitangents(self, u: int, sigma: int) -> tuple[Array, Array]:
        """Like :meth:`neighbours` for one wrap direction, with the ``sigma`` each neighbour is
        reached with (the direction a taut path then wraps it)."""
        idx: list[int] = []
        sig: list[int] = []
        for band in range(self.band_count):
            cone = self._cone(u, sigma, band)
            self._test(u, cone, [j for j, st in enumerate(cone.status) if st == UNKNOWN])
            free = [j for j, st in enumerate(cone.status) if st == FREE]
            idx += [cone.idx[j] for j in free]
            sig += [cone.sig[j] for j in free]
        return np.array(idx, dtype=np.int64), np.array(sig, dtype=np.int8)

    def point_free(self, p: Array | Sequence[float]) -> bool:
        """Is ``p`` outside every envelope's interior (touching allowed) and in the workspace?"""
        q = np.asarray(p, dtype=np.float64).reshape(1, 2)
        return self.in_workspace(q[0]) and not bool(self.index.inside(q)[0])

    def in_workspace(self, p: Array | Sequence[float]) -> bool:
        """Is ``p`` inside the workspace (within ``tol``), or is there none?"""
        return self.workspace is None or self.workspace.contains(p, self.tol)

    # --- segments ---------------------------------------------------------------------------------

    def _free(self, a: Array, b: Array, a_inside: bool, b_inside: bool) -> Array:
        """Are segments ``a[k] b[k]`` free (with the overshoot rule for inside endpoints)?"""
        if not (a_inside or b_inside):
            return ~self.index.blocked(a, b)
        out = [self._escape_free(a[k], b[k], a_inside, b_inside) for k in range(len(a))]
        return np.array(out, dtype=bool)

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
            if sh.bounds[0] - reach <= p[0] <= sh.bounds[2] + reach
            and sh.bounds[1] - reach <= p[1] <= sh.bounds[3] + reach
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

    # --- tangency ---------------------------------------------------------------------------------

    def _tangent(self, idx: Array, d: Array) -> tuple[Array, Array]:
        """For vertices ``idx`` reached along directions ``d`` ``(k, 2)``: is the line tangent
        there (both ring neighbours on one side, within tol), and the ``sigma`` it wraps with."""
        tl = self.tol * np.hypot(d[:, 0], d[:, 1])
        c1 = cross(self._ein[idx], d)  # > 0: the previous ring vertex is left of the line
        c2 = cross(d, self._eout[idx])  # > 0: the next ring vertex is left of the line
        plus = (c1 >= -tl) & (c2 >= -tl)
        minus = (c1 <= tl) & (c2 <= tl)
        return (plus | minus) & (tl > 0), np.where(plus, 1, -1).astype(np.int8)

    def _visible_tangent(self, p: Array) -> tuple[Array, Array]:
        """Vertices visible from ``p`` along tangent segments, and the sigma they arrive with."""
        n = len(self.vertices)
        if n == 0:
            return np.empty(0, np.int64), np.empty(0, np.int8)
        ok, sig = self._tangent(np.arange(n), self.vertices - p)
        idx = np.flatnonzero(ok)
        if len(idx) == 0:
            return idx, sig[idx]
        inside = bool(self.index.inside(p[None, :])[0])
        free = self._free(np.broadcast_to(p, (len(idx), 2)), self.vertices[idx], inside, False)
        return idx[free], sig[idx[free]]

    def departs(self, u: int, sigma: int, d: tuple[float, float], d_in: tuple[float, float]) -> bool:
        """May a taut path that arrived at ``u`` along ``d_in``, wrapping it with ``sigma``, leave
        along ``d``? (``d`` in ``sigma T(u)``, turning the way it wraps.)"""
        ex, ey = self._ein[u]
        fx, fy = self._eout[u]
        dx, dy = d
        tl = self.tol * math.hypot(dx, dy)
        return (
            sigma * (ex * dy - ey * dx) >= -tl
            and sigma * (dx * fy - dy * fx) >= -tl
            and sigma * (d_in[0] * dy - d_in[1] * dx) >= -self.tol * math.hypot(*d_in)
        )

    @property
    def near_radius(self) -> float:
        """Cones are split at this distance into a near band, computed when a vertex is expanded,
        and far bands, computed only when the search could use them (see ``_cone``)."""
        return _BAND * self._tiles.size

    @property
    def band_count(self) -> int:
        """Number of cone bands that can hold a vertex (the last one reaches past the map)."""
        lo, hi = self._tiles.lo, self._tiles.hi
        reach = math.hypot(float(hi[0] - lo[0]), float(hi[1] - lo[1])) / self._tiles.size + 2.0
        return 1 + max(0, math.ceil(math.log2(max(reach / _BAND, 1.0))))

    @staticmethod
    def band_steps(band: int) -> tuple[int, int]:
        """Band ``band`` of a cone, in tiles from its vertex: ``[0, 6)``, ``[6, 12)``, ``[12, 24)``..."""
        return (0, _BAND) if band == 0 else (_BAND << (band - 1), _BAND << band)

    def _cone(self, u: int, sigma: int, band: int = 0) -> Cone:
        """Bitangent successors of ``u`` wrapped with ``sigma`` in one band of distances
        (:meth:`band_steps`; ``band`` 0: nearer than :attr:`near_radius`); computed for the
        convex chain ahead of ``u`` at once (a path
        wrapping ``u`` will likely wrap the next ones too). Cached."""
        hit = self._cones.get((u, sigma, band))
        if hit is not None:
            return hit
        ring_next = self._succ if sigma > 0 else self._pred
        chain = [u]
        while len(chain) < _CHAIN:
            w = int(ring_next[chain[-1]])
            if w < 0 or w == u or (w, sigma, band) in self._cones:
                break
            chain.append(w)
        us = np.asarray(chain)
        steps = self.band_steps(band)
        if band == self.band_count - 1:
            steps = (steps[0], 1 << 40)
        owner, cand = self._tiles.candidates(
            self.vertices, self._ein, self._eout, self._key, self._phi, us, sigma, steps
        )
        uu = us[owner]
        d = self.vertices[cand] - self.vertices[uu]
        dl = np.hypot(d[:, 0], d[:, 1])
        tl = self.tol * dl
        r_lo, r_hi = steps[0] * self._tiles.size, steps[1] * self._tiles.size
        inband = (dl >= r_lo) & (dl < r_hi) if band else (dl < r_hi)
        dep = (sigma * cross(self._ein[uu], d) >= -tl) & (sigma * cross(d, self._eout[uu]) >= -tl) & (dl > 0)
        dep &= inband
        ok, sig = self._tangent(cand, d)
        keep = np.flatnonzero(dep & ok)
        owner, cand, sig, dl = owner[keep], cand[keep], sig[keep], dl[keep]
        # Near successors are tested for the whole chain in one batch (few, large numpy calls);
        # far ones stay unknown until A* pops them. The ring edge to the next vertex runs along
        # the boundary: free without a test.
        uu = us[owner]
        status = np.where(dl <= _NEAR * self.index.cell, FREE, UNKNOWN)
        test = np.flatnonzero((cand != ring_next[uu]) & (status == FREE))
        if len(test):
            blocked = self.index.blocked(self.vertices[uu[test]], self.vertices[cand[test]])
            status[test[blocked]] = BLOCKED
        self._checks[0] += len(test)
        cuts = np.searchsorted(owner, np.arange(len(chain) + 1))
        cand_l, sig_l, dl_l, st_l = cand.tolist(), sig.tolist(), dl.tolist(), status.tolist()
        for k, w in enumerate(chain):
            a, b = int(cuts[k]), int(cuts[k + 1])
            self._cones[(w, sigma, band)] = Cone(cand_l[a:b], sig_l[a:b], dl_l[a:b], st_l[a:b])
        return self._cones[(u, sigma, band)]

    def far_bound(self, u: int, sigma: int, goal: tuple[float, float], band: int = 1) -> float:
        """A lower bound on ``|u v| + |v goal|`` over band ``band >= 1`` of ``u``'s cone: the band
        starts at a radius ``R`` (:meth:`band_steps`) and ``t + |u + t w - goal|`` grows with
        ``t``, so the bound is ``R`` plus the distance from the goal to the cone's arc of radius
        ``R``."""
        r = self.band_steps(band)[0] * self._tiles.size
        ux, uy = self._xy[u]
        ex, ey = self._ein[u]
        a0 = math.atan2(sigma * ey, sigma * ex)
        width = float(self._phi[u])
        dx, dy = goal[0] - ux, goal[1] - uy
        off = (math.atan2(dy, dx) - a0) % (2 * math.pi)
        if off <= width:
            return r + abs(math.hypot(dx, dy) - r)
        best = math.inf
        for a in (a0, a0 + width):
            best = min(best, math.hypot(ux + r * math.cos(a) - goal[0], uy + r * math.sin(a) - goal[1]))
        return r + best

    def _test(self, u: int, cone: Cone, which: list[int]) -> int:
        """Test visibility of ``u -> cone.idx[j]`` for ``j`` in ``which``; returns the count."""
        if not which:
            return 0
        targets = self.vertices[[cone.idx[j] for j in which]]
        blocked = self.index.blocked(np.broadcast_to(self.vertices[u], targets.shape), targets)
        for j, bl in zip(which, blocked.tolist(), strict=True):
            cone.status[j] = BLOCKED if bl else FREE
        return len(which)


# --- preparation ------------------------------------------------------------------------------------


def _scene_tolerance(shapes: Sequence[Shape], workspace: Workspace | None) -> float:
    """:func:`planner.geometry.tolerance` of the scene's size (its bounding box's larger side).

    The size, not the largest coordinate: a small scene far from the origin (1e5 m) keeps a
    tolerance relative to its own features; float64 still resolves ~1e-11 m there.
    """
    boxes = [sh.bounds for sh in shapes]
    if workspace is not None:
        boxes.append((workspace.min_x, workspace.min_y, workspace.max_x, workspace.max_y))
    if not boxes:
        return tolerance(1.0)
    b = np.asarray(boxes, dtype=np.float64)
    return tolerance(max(float(b[:, 2].max() - b[:, 0].min()), float(b[:, 3].max() - b[:, 1].min())))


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
        The obstacles; moving ones are ignored.
    robot:
        The robot (only ``radius + clearance`` matters).
    envelope:
        ``"exact"`` (default) or ``"box"``.
    workspace:
        The box the robot's centre must stay in, or ``None``.
    budget:
        Checked once the envelopes are built.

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
    # Built at safety - tol: envelopes that exactly touch stay apart (see the module docstring).
    env = envelope_polygons(shapes, robot.safety - tol, envelope, tol=tol)
    if budget is not None:
        budget.check()
    index = EdgeIndex.build(env.points, env.ring_of, tol)
    pts = env.points
    prv, nxt = ragged_neighbours(env.ring_of)
    ein = pts - pts[prv]
    eout = pts[nxt] - pts
    keep = cross(ein, eout) > 0.0  # convex for the obstacle on the left: a left turn
    if workspace is not None:
        w = workspace
        keep &= (pts[:, 0] >= w.min_x - tol) & (pts[:, 0] <= w.max_x + tol)
        keep &= (pts[:, 1] >= w.min_y - tol) & (pts[:, 1] <= w.max_y + tol)
    chosen = np.flatnonzero(keep)
    number = np.full(len(pts), -1, dtype=np.int64)
    number[chosen] = np.arange(len(chosen))
    ein_c, eout_c = ein[chosen], eout[chosen]
    key = np.mod(np.arctan2(ein_c[:, 1], ein_c[:, 0]), math.pi)
    phi = np.arctan2(cross(ein_c, eout_c), np.einsum("ij,ij->i", ein_c, eout_c))
    verts = as_points(pts[chosen])
    arrays = [as_points(ein_c), as_points(eout_c), number[nxt[chosen]], number[prv[chosen]], key, phi]
    for a in arrays:
        a.setflags(write=False)
    tiles = TileIndex.build(verts, key, phi)
    xy = [(float(x), float(y)) for x, y in verts.tolist()]
    return StaticMap(envelope, robot.safety, tol, env, verts, workspace, index, shapes, *arrays, tiles, xy)
