"""A uniform-grid index over envelope edges and batched, exact segment tests against it.

The visibility planner asks one question millions of times: does the straight segment ``a b``
pass through the interior of an envelope? :class:`EdgeIndex` answers it for many segments at
once with a handful of numpy calls: each segment is rasterised onto the grid (an exact
"supercover", column by column), the edges registered in the cells it crosses are gathered into
(segment, edge) pairs, and every pair is tested with orientation predicates.

Contract of :meth:`EdgeIndex.blocked`
-------------------------------------
Every ring has the obstacle on its left (exteriors counter-clockwise, holes clockwise). A segment
whose endpoints are not strictly inside an envelope is *blocked* iff

- it properly crosses an edge (each segment's endpoints lie on opposite sides of the other's line
  by more than ``tol``), or
- it passes through (within ``tol``) a ring vertex heading strictly into the obstacle's wedge at
  that vertex, or
- one of its endpoints lies on an edge's interior and the other end is on the obstacle side of
  that edge by more than ``tol``.

Touching the boundary, running along an edge and grazing a convex vertex are allowed; a segment
never enters an interior by more than ``tol`` without being blocked. Endpoints strictly inside an
envelope are the caller's business (:meth:`EdgeIndex.inside`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .geometry import Array, cross, ragged_neighbours

__all__ = ["EdgeIndex", "spread"]


_PIECES = (8.0, 64.0, math.inf)
"""Lengths (in grid cells) of the successive pieces a long segment is tested in."""


def spread(counts: Array) -> tuple[Array, Array]:
    """For ``counts`` per item: the item of each of ``counts.sum()`` slots and the slot's rank."""
    owner = np.repeat(np.arange(len(counts)), counts)
    rank = np.arange(len(owner)) - np.repeat(np.cumsum(counts) - counts, counts)
    return owner, rank


@dataclass(frozen=True, slots=True, eq=False)
class EdgeIndex:
    """Ring edges of the envelopes binned on a uniform grid (CSR cell -> edge lists).

    Build with :meth:`build`. ``p``, ``q``: edge ends ``(E, 2)``; ``r``: the vertex before ``p``;
    ``convex``: is the wedge at ``p`` convex; ``length``: edge lengths.
    """

    p: Array
    q: Array
    r: Array
    length: Array
    convex: Array
    origin: Array
    cell: float
    nx: int
    ny: int
    cell_start: Array
    cell_edges: Array
    tol: float
    ring: Array
    packed: Array  # (E, 5): p_x, p_y, (q - p)_x, (q - p)_y, length; gathered in one go

    @staticmethod
    def build(points: Array, ring_of: Array, tol: float, *, per_cell: float = 2.0) -> EdgeIndex:
        """Index the rings ``points`` / ``ring_of`` (obstacle on the left of each ring).

        ``per_cell`` is the target mean number of edges per occupied cell.
        """
        prv, nxt = ragged_neighbours(ring_of)
        p, q, r = points, points[nxt], points[prv]
        e = q - p
        length = np.hypot(e[:, 0], e[:, 1])
        convex = cross(p - r, e) > 0.0
        if len(p):
            lo = np.minimum(p, q).min(axis=0) - 2 * tol
            hi = np.maximum(p, q).max(axis=0) + 2 * tol
        else:
            lo, hi = np.zeros(2), np.ones(2)
        span = np.maximum(hi - lo, 1e-9)
        # Cells about as long as a few edges, capped so the grid stays small.
        mean = float(length.mean()) if len(length) else 1.0
        cell = max(mean * per_cell, math.sqrt(span[0] * span[1] / 4e6), float(span.max()) / 4096)
        nx = int(span[0] // cell) + 1
        ny = int(span[1] // cell) + 1
        bx0 = np.clip(((np.minimum(p[:, 0], q[:, 0]) - tol - lo[0]) // cell).astype(np.int64), 0, nx - 1)
        bx1 = np.clip(((np.maximum(p[:, 0], q[:, 0]) + tol - lo[0]) // cell).astype(np.int64), 0, nx - 1)
        by0 = np.clip(((np.minimum(p[:, 1], q[:, 1]) - tol - lo[1]) // cell).astype(np.int64), 0, ny - 1)
        by1 = np.clip(((np.maximum(p[:, 1], q[:, 1]) + tol - lo[1]) // cell).astype(np.int64), 0, ny - 1)
        ncol = bx1 - bx0 + 1
        edge_c, rank_c = spread(ncol)
        col = bx0[edge_c] + rank_c
        nrow = (by1 - by0 + 1)[edge_c]
        slot, rank_r = spread(nrow)
        edge = edge_c[slot]
        cells = col[slot] * ny + by0[edge] + rank_r
        order = np.argsort(cells, kind="stable")
        cell_edges = edge[order]
        cell_start = np.searchsorted(cells[order], np.arange(nx * ny + 1))
        ring = np.asarray(ring_of, dtype=np.int64).copy()
        packed = np.column_stack((p, e, length)) if len(p) else np.zeros((0, 5))
        for a in (p, q, r, length, convex, cell_edges, cell_start, ring, packed):
            a.setflags(write=False)
        return EdgeIndex(p, q, r, length, convex, lo, cell, nx, ny, cell_start, cell_edges, tol, ring, packed)

    @property
    def edge_count(self) -> int:
        return len(self.p)

    # --- rasterisation ----------------------------------------------------------------------------

    def _cells(self, a: Array, b: Array) -> tuple[Array, Array]:
        """(segment, cell) pairs of the grid cells each segment ``a[k] b[k]`` crosses (supercover)."""
        h, nx, ny = self.cell, self.nx, self.ny
        m = self.tol / h
        ax, ay = (a[:, 0] - self.origin[0]) / h, (a[:, 1] - self.origin[1]) / h
        bx, by = (b[:, 0] - self.origin[0]) / h, (b[:, 1] - self.origin[1]) / h
        xl, xr = np.minimum(ax, bx), np.maximum(ax, bx)
        yl, yr = np.minimum(ay, by), np.maximum(ay, by)
        inside = (xr + m >= 0) & (xl - m < nx) & (yr + m >= 0) & (yl - m < ny)
        c0 = np.clip(np.floor(xl - m), 0, nx - 1).astype(np.int64)
        c1 = np.clip(np.floor(xr + m), 0, nx - 1).astype(np.int64)
        seg, rank = spread(np.where(inside, c1 - c0 + 1, 0))
        col = c0[seg] + rank
        dx = (bx - ax)[seg]
        lo = np.clip(col, xl[seg], xr[seg])
        hi = np.clip(col + 1.0, xl[seg], xr[seg])
        with np.errstate(divide="ignore", invalid="ignore"):
            slope = np.where(dx != 0.0, (by - ay)[seg] / np.where(dx != 0.0, dx, 1.0), 0.0)
        y_lo = np.where(dx != 0.0, ay[seg] + (lo - ax[seg]) * slope, yl[seg])
        y_hi = np.where(dx != 0.0, ay[seg] + (hi - ax[seg]) * slope, yr[seg])
        r0 = np.clip(np.floor(np.minimum(y_lo, y_hi) - m), 0, ny - 1).astype(np.int64)
        r1 = np.clip(np.floor(np.maximum(y_lo, y_hi) + m), 0, ny - 1).astype(np.int64)
        slot, rank = spread(r1 - r0 + 1)
        return seg[slot], col[slot] * ny + r0[slot] + rank

    def pairs(self, a: Array, b: Array) -> tuple[Array, Array]:
        """Candidate (segment, edge) pairs: edges registered in the cells the segments cross."""
        seg, cells = self._cells(a, b)
        start = self.cell_start[cells]
        count = self.cell_start[cells + 1] - start
        slot, rank = spread(count)
        return seg[slot], self.cell_edges[start[slot] + rank]

    # --- predicates -------------------------------------------------------------------------------

    def blocked(self, a: Array, b: Array) -> Array:
        """For segments ``a[k] -> b[k]`` ``(K, 2)``: does each pass through an envelope's interior?

        See the module docstring for the exact contract (touching is allowed). Long segments are
        tested in pieces of growing length from ``a``, and a segment blocked in one piece is not
        tested further: the cost follows the free distance, not the length. (Cutting a segment
        into pieces changes no answer: a cut point on an edge or vertex is tested from both
        sides.)
        """
        a = np.asarray(a, dtype=np.float64).reshape(-1, 2)
        b = np.asarray(b, dtype=np.float64).reshape(-1, 2)
        out = np.zeros(len(a), dtype=bool)
        if len(a) == 0 or self.edge_count == 0:
            return out
        d = b - a
        length = np.hypot(d[:, 0], d[:, 1])
        alive = np.arange(len(a))
        t0 = np.zeros(len(a))
        for cells in _PIECES:
            with np.errstate(divide="ignore"):
                t1 = np.minimum(1.0, t0 + cells * self.cell / length[alive])
            hit = self._blocked_once(a[alive] + t0[:, None] * d[alive], a[alive] + t1[:, None] * d[alive])
            out[alive[hit]] = True
            more = ~hit & (t1 < 1.0)
            alive, t0 = alive[more], t1[more]
            if len(alive) == 0:
                break
        return out

    def _blocked_once(self, a: Array, b: Array) -> Array:
        out = np.zeros(len(a), dtype=bool)
        ps, pe = self.pairs(a, b)
        if len(ps) == 0:
            return out
        tol = self.tol
        d = b - a
        seg = np.column_stack((a, d, np.hypot(d[:, 0], d[:, 1])))[ps]  # ax ay dx dy len
        edge = self.packed[pe]  # px py ex ey len
        ax, ay, dx, dy, L = seg.T
        px, py, ex, ey, le = edge.T
        rx, ry = ax - px, ay - py
        o1 = ex * ry - ey * rx  # side of a relative to the edge (> 0: obstacle side)
        ce = ex * dy - ey * dx
        o2 = o1 + ce  # side of b
        o3 = dy * rx - dx * ry  # side of p relative to the segment
        o4 = o3 - ce  # side of q
        t1 = tol * le
        t2 = tol * L
        a1, a2, a3, a4 = np.abs(o1), np.abs(o2), np.abs(o3), np.abs(o4)
        hit = (o1 * o2 < 0) & (o3 * o4 < 0) & (np.minimum(a1, a2) > t1) & (np.minimum(a3, a4) > t2)
        out[ps[hit]] = True
        touch = np.flatnonzero(~hit & ((a3 <= t2) | (np.minimum(a1, a2) <= t1)))
        if len(touch):
            t = touch
            self._touching(out, ps[t], pe[t], seg[t], edge[t], o1[t], o2[t], o3[t])
        return out

    def _touching(
        self, out: Array, ps: Array, pe: Array, seg: Array, edge: Array, o1: Array, o2: Array, o3: Array
    ) -> None:
        """The rare pairs that touch within tol: through a vertex, or an endpoint on an edge."""
        tol = self.tol
        A, D, L = seg[:, 0:2], seg[:, 2:4], seg[:, 4]
        P, E, le = edge[:, 0:2], edge[:, 2:4], edge[:, 4]
        # Vertex p on the segment (within tol): does the segment head into the obstacle's wedge?
        near = np.flatnonzero((np.abs(o3) <= tol * L) & (L > 0))
        if len(near):
            along = np.einsum("ij,ij->i", P[near] - A[near], D[near]) / (L[near] * L[near])
            slack = tol / L[near]
            on = (along >= -slack) & (along <= 1.0 + slack)
            e_out = E[near]
            e_back = self.r[pe[near]] - P[near]
            lo_, lb = le[near], np.hypot(e_back[:, 0], e_back[:, 1])
            cvx = self.convex[pe[near]]
            enter = np.zeros(len(near), dtype=bool)
            # Measured to the segment's actual ends (not along its direction from p), so a
            # segment passing within tol of p is not pushed inside by the shift.
            for end, where in ((A[near] + D[near], along < 1.0 - slack), (A[near], along > slack)):
                x = end - P[near]
                c1 = cross(e_out, x) > tol * lo_
                c2 = cross(x, e_back) > tol * lb
                enter |= where & np.where(cvx, c1 & c2, c1 | c2)
            out[ps[near[on & enter]]] = True
        # An endpoint on an edge's interior, the other end on the obstacle side.
        t1 = tol * le
        for o_here, o_there, pt in ((o1, o2, A), (o2, o1, A + D)):
            cand = np.flatnonzero((np.abs(o_here) <= t1) & (o_there > t1))
            if len(cand):
                along = np.einsum("ij,ij->i", pt[cand] - P[cand], E[cand]) / (le[cand] * le[cand])
                slack = tol / le[cand]
                out[ps[cand[(along > slack) & (along < 1.0 - slack)]]] = True

    def inside(self, points: Array) -> Array:
        """Which of ``points`` ``(K, 2)`` lie inside an envelope by more than ``tol`` (even-odd)?"""
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        out = np.zeros(len(pts), dtype=bool)
        if len(pts) == 0 or self.edge_count == 0:
            return out
        far = np.column_stack((np.full(len(pts), self.origin[0] + (self.nx + 1) * self.cell), pts[:, 1]))
        ps, pe = self.pairs(pts, far)
        if len(ps) == 0:
            return out
        key = np.unique(ps * self.edge_count + pe)
        ps, pe = key // self.edge_count, key % self.edge_count
        P, Q, X = self.p[pe], self.q[pe], pts[ps]
        straddle = (P[:, 1] > X[:, 1]) != (Q[:, 1] > X[:, 1])
        with np.errstate(divide="ignore", invalid="ignore"):
            x_at = P[:, 0] + (X[:, 1] - P[:, 1]) * (Q[:, 0] - P[:, 0]) / (Q[:, 1] - P[:, 1])
        crossings = np.bincount(ps[straddle & (X[:, 0] < x_at)], minlength=len(pts))
        odd = crossings % 2 == 1
        # Points within tol of the boundary count as outside (touching).
        E = Q - P
        t = np.clip(np.einsum("ij,ij->i", X - P, E) / np.maximum(self.length[pe] ** 2, 1e-300), 0.0, 1.0)
        dist = np.hypot(*(X - P - t[:, None] * E).T)
        close = np.zeros(len(pts), dtype=bool)
        close[ps[dist <= self.tol]] = True
        return odd & ~close

    def first_hits(self, a: Array, b: Array) -> tuple[Array, Array]:
        """For segments ``a[k] b[k]``: the parameter of the first proper crossing of an edge
        (``inf`` if none) and that edge (``-1``). Tested in growing pieces like :meth:`blocked`."""
        a = np.asarray(a, dtype=np.float64).reshape(-1, 2)
        b = np.asarray(b, dtype=np.float64).reshape(-1, 2)
        t_hit = np.full(len(a), np.inf)
        e_hit = np.full(len(a), -1, dtype=np.int64)
        if len(a) == 0 or self.edge_count == 0:
            return t_hit, e_hit
        d = b - a
        length = np.hypot(d[:, 0], d[:, 1])
        alive = np.flatnonzero(length > 0)
        t0 = np.zeros(len(alive))
        tol = self.tol
        for cells in _PIECES:
            t1 = np.minimum(1.0, t0 + cells * self.cell / length[alive])
            ps, pe = self.pairs(a[alive] + t0[:, None] * d[alive], a[alive] + t1[:, None] * d[alive])
            seg = alive[ps]
            A, D = a[seg], d[seg]
            P, E = self.p[pe], self.q[pe] - self.p[pe]
            o1 = cross(E, A - P)
            o2 = o1 + cross(E, D)
            o3 = cross(D, P - A)
            o4 = cross(D, self.q[pe] - A)
            t1e, t2e = tol * self.length[pe], tol * length[seg]
            proper = (((o1 > t1e) & (o2 < -t1e)) | ((o1 < -t1e) & (o2 > t1e))) & (
                ((o3 > t2e) & (o4 < -t2e)) | ((o3 < -t2e) & (o4 > t2e))
            )
            with np.errstate(divide="ignore", invalid="ignore"):
                tt = o1 / (o1 - o2)  # where the segment meets the edge line
            ok = proper & (tt >= t0[ps] - 1e-12) & (tt <= t1[ps] + 1e-12)
            if ok.any():
                k, tk, ek = seg[ok], tt[ok], pe[ok]
                order = np.lexsort((tk, k))
                first = np.r_[True, k[order][1:] != k[order][:-1]]
                sel = order[first]
                t_hit[k[sel]] = tk[sel]
                e_hit[k[sel]] = ek[sel]
            more = np.isinf(t_hit[alive]) & (t1 < 1.0)
            alive, t0 = alive[more], t1[more]
            if len(alive) == 0:
                break
        return t_hit, e_hit

    def exit_parameter(self, a: Array, b: Array) -> float:
        """Smallest parameter ``t`` in ``(0, 1]`` at which segment ``a b`` meets an edge (1 if none)."""
        ps, pe = self.pairs(a.reshape(1, 2), b.reshape(1, 2))
        if len(pe) == 0:
            return 1.0
        P, E = self.p[pe], self.q[pe] - self.p[pe]
        d = b - a
        den = cross(d, E)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = cross(P - a, E) / den
            u = cross(P - a, d) / den
        ok = (den != 0.0) & (t > 0.0) & (t <= 1.0) & (u >= 0.0) & (u <= 1.0)
        return float(t[ok].min()) if ok.any() else 1.0
