"""Tangent cones of envelope vertices and the index that finds bitangent candidates.

At a convex ring vertex ``u`` (ring neighbours ``a`` before, ``b`` after; obstacle on the left) a
line is *tangent* when ``a`` and ``b`` lie on one side of it: its direction lies in the cone
``T(u)`` from ``u - a`` to ``b - u`` (the path wraps ``u`` counter-clockwise, ``sigma = +1``) or in
``-T(u)`` (clockwise, ``sigma = -1``). A shortest path only uses edges tangent at both ends, so an
edge's direction lies in both ends' cones: the far end lies in the thin wedge the near end's cone
sweeps, and the two cones overlap modulo pi. :class:`TileIndex` finds such candidates by tile and
cone direction without looking at the other vertices.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .geometry import Array
from .visgraph import spread

__all__ = ["TileIndex", "Cone", "UNKNOWN", "FREE", "BLOCKED"]

UNKNOWN, FREE, BLOCKED = 0, 1, 2
"""Visibility status of a cone edge."""


@dataclass(slots=True, eq=False)
class Cone:
    """Bitangent successors of one vertex wrapped one way (visibility filled lazily)."""

    idx: list[int]
    sig: list[int]
    dist: list[float]
    status: list[int]


_THIN = 0.2
"""Cones at most this wide (radians) form the main layer of :class:`TileIndex`; the few wider
ones (box corners, corners where envelopes meet) get a layer of their own, so that one wide cone
does not widen every lookup's key range."""


@dataclass(frozen=True, slots=True, eq=False)
class TileIndex:
    """Candidate vertices by position and tangent direction.

    A bitangent ``u -> v`` has its direction in the tangent cones of both ends, so ``v`` lies in
    the thin wedge that ``u``'s cone sweeps, and ``v``'s cone (modulo pi) overlaps ``u``'s. The
    vertices are sorted by ``tile * 4 + key`` (``key`` in ``[0, pi)``: where the cone starts); a
    query walks the tiles the wedge crosses and takes, in each, the contiguous run of keys within
    reach. Vertices are split into layers by cone width (``layers``: sorted keys, vertex order and
    the widest cone of each), so the run's length follows the cones of the layer searched.
    """

    origin: Array
    size: float
    nx: int
    ny: int
    layers: tuple[tuple[Array, Array, float], ...]
    lo: Array
    hi: Array

    @staticmethod
    def build(verts: Array, key: Array, phi: Array) -> TileIndex:
        if len(verts) == 0:
            z = np.zeros(2)
            return TileIndex(z, 1.0, 1, 1, (), z, z)
        lo, hi = verts.min(axis=0), verts.max(axis=0)
        span = np.maximum(hi - lo, 1e-9)
        size = max(float(np.sqrt(span[0] * span[1] * 32.0 / len(verts))), float(span.max()) / 256, 1e-9)
        nx, ny = int(span[0] // size) + 1, int(span[1] // size) + 1
        tx = np.clip(((verts[:, 0] - lo[0]) // size).astype(np.int64), 0, nx - 1)
        ty = np.clip(((verts[:, 1] - lo[1]) // size).astype(np.int64), 0, ny - 1)
        comp = (tx * ny + ty) * 4.0 + key
        layers = []
        for members in (np.flatnonzero(phi <= _THIN), np.flatnonzero(phi > _THIN)):
            if len(members) == 0:
                continue
            order = members[np.argsort(comp[members], kind="stable")]
            sorted_comp = comp[order]
            for a in (order, sorted_comp):
                a.setflags(write=False)
            layers.append((sorted_comp, order, float(phi[members].max())))
        return TileIndex(lo, size, nx, ny, tuple(layers), lo, hi)

    def candidates(
        self,
        vertices: Array,
        ein: Array,
        eout: Array,
        key: Array,
        phi: Array,
        us: Array,
        sigma: int,
        band: tuple[int, int] = (0, 1 << 40),
    ) -> tuple[Array, Array]:
        """(owner, vertex) pairs: for each ``us[k]``, the vertices in the wedge its cone (wrapped
        with ``sigma``) sweeps between ``band[0]`` and ``band[1]`` tile sizes from it, whose cones
        may overlap its cone. A superset; grouped by owner."""
        if not self.layers:
            return np.empty(0, np.int64), np.empty(0, np.int64)
        size = self.size
        p = vertices[us]
        r1 = sigma * ein[us]
        r2 = sigma * eout[us]
        r1 = r1 / np.hypot(r1[:, 0], r1[:, 1])[:, None]
        r2 = r2 / np.hypot(r2[:, 0], r2[:, 1])[:, None]
        # How far the wedge can reach inside the vertices' bounding box.
        far = np.maximum(np.abs(p - self.lo), np.abs(self.hi - p))
        reach = np.hypot(far[:, 0], far[:, 1])
        steps = np.clip((reach // size).astype(np.int64) + 1 - band[0], 0, band[1] - band[0])
        k, step = spread(steps)
        step = step + band[0]
        t0 = (step * size)[:, None]
        t1 = t0 + size
        # The bounding box of the piece of the cone between t0 and t1: its four corners and,
        # where the cone contains an axis direction, the arc's extreme point along that axis
        # (a wide cone's arc bulges past its corners).
        pieces = [p[k] + t0 * r1[k], p[k] + t1 * r1[k], p[k] + t0 * r2[k], p[k] + t1 * r2[k]]
        a1 = np.arctan2(r1[:, 1], r1[:, 0])
        for axis in range(4):
            theta = axis * 0.5 * math.pi
            within = (np.mod(theta - a1, 2 * math.pi) <= phi[us])[k]
            if within.any():
                tip = p[k] + t1 * np.array([math.cos(theta), math.sin(theta)])
                pieces.append(np.where(within[:, None], tip, pieces[1]))
        corners = np.stack(pieces)
        cmin = np.floor((corners.min(axis=0) - self.origin) / size).astype(np.int64)
        cmax = np.floor((corners.max(axis=0) - self.origin) / size).astype(np.int64)
        x0 = np.clip(cmin[:, 0], 0, self.nx - 1)
        x1 = np.clip(cmax[:, 0], -1, self.nx - 1)
        y0 = np.clip(cmin[:, 1], 0, self.ny - 1)
        y1 = np.clip(cmax[:, 1], -1, self.ny - 1)
        col_of, col_rank = spread(np.maximum(x1 - x0 + 1, 0))
        row_count = np.maximum(y1 - y0 + 1, 0)[col_of]
        cell_of, row_rank = spread(row_count)
        q = col_of[cell_of]
        tiles = (x0[q] + col_rank[cell_of]) * self.ny + y0[q] + row_rank
        pair = np.unique(k[q] * (self.nx * self.ny) + tiles)
        owner = pair // (self.nx * self.ny)
        tile = pair % (self.nx * self.ny)
        base = tile * 4.0
        owns, found = [], []
        for sorted_comp, order, width in self.layers:
            # Key ranges: cones overlap modulo pi when key_v in [key_u - width, key_u + phi_u].
            lo_k = np.mod(key[us] - width - 1e-9, math.pi)[owner]
            hi_k = lo_k + (width + phi[us] + 2e-9)[owner]
            i0 = np.searchsorted(sorted_comp, base + lo_k, side="left")
            i1 = np.searchsorted(sorted_comp, base + np.minimum(hi_k, math.pi), side="right")
            wrap = hi_k > math.pi
            j0 = np.searchsorted(sorted_comp, base, side="left")
            j1 = np.where(wrap, np.searchsorted(sorted_comp, base + hi_k - math.pi, side="right"), j0)
            a_of, a_rank = spread(np.maximum(i1 - i0, 0))
            b_of, b_rank = spread(np.maximum(j1 - j0, 0))
            owns += [owner[a_of], owner[b_of]]
            found.append(order[np.concatenate((i0[a_of] + a_rank, j0[b_of] + b_rank))])
        own = np.concatenate(owns)
        srt = np.argsort(own, kind="stable")
        return own[srt], np.concatenate(found)[srt]
