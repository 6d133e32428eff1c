"""Envelopes: the region an obstacle forbids to the robot's centre.

A plan is valid when the robot's centre keeps ``s = radius + clearance`` from every obstacle, so
the forbidden region of a shape ``P`` is its *offset* ``{x : dist(x, P) < s}``, the Minkowski sum of
``P`` with a disc of radius ``s``. Two envelopes approximate it from outside (so plans that keep the
centre out of the envelope are safe):

``box`` (the paper's)
    The shape's axis-aligned bounding rectangle amplified on every side by ``s``. Simple, convex,
    and larger than needed.

``exact``
    The offset itself with its circular arcs replaced by circumscribed polygon arcs. Straight edges
    stay offset by exactly ``s`` (a gap of exactly ``2 s`` between two walls stays open) and concave
    parts stay concave (a U-trap keeps its mouth when the mouth is wider than ``2 s``). Construction
    follows the set identity, for a simple polygon ``P``::

        {x : dist(x, P) <= s} = P  ∪  ⋃_edges rect(edge, s)  ∪  ⋃_convex vertices disc(v, s)

    where ``rect(edge, s)`` is the rectangle of half-width ``s`` on both sides of the edge (discs at
    reflex vertices are already covered). Each disc is replaced by a *fan* that circumscribes the
    arc between the outward normals ``a1``, ``a2`` of the two edges at the vertex (turn
    ``phi = a2 - a1``): the arc is cut into ``k = ceil(phi / DELTA_MAX)`` equal steps
    ``delta = phi / k`` and the fan has the vertices ``v``, ``v + s u(a1)``,
    ``v + s / cos(delta / 2) u(a1 + (i + 1/2) delta)`` for ``i = 0 .. k-1``, and ``v + s u(a2)``. Its
    first and last sides lie on the outer sides of the edge rectangles, so straight parts are exact.
    A circle of radius ``r`` becomes the regular ``k``-gon circumscribing the circle ``r + s``,
    ``k = ceil(2 pi / DELTA_MAX)``.

    Building: a convex shape's envelope is one convex ring, the fans joined by the offset edges. A
    concave polygon's is the region that its raw offset curve (fans at convex vertices; ``v + s
    n_in, v, v + s n_out`` at reflex ones) winds around a positive number of times (Chen and
    McMains 2005), which one GEOS ``buffer(0)`` computes; it equals the union of the pieces above
    (the moving obstacles' exact envelopes are kept as those pieces, analytically, in the kernel).

Path-length bound
-----------------
A path that wraps around a circumscribed arc instead of the true arc is longer by the factor
``tan(delta / 2) / (delta / 2) = 1 + delta**2 / 12 + O(delta**4)`` on the wrapped part, and the
straight parts are unchanged. With ``DELTA_MAX = 0.1`` rad the factor is below ``1 + 8.4e-4``, so
shortest paths around exact envelopes are less than 0.1 % longer than around the true offsets
(:data:`PATH_LENGTH_BOUND`). The envelope stays within ``s / cos(DELTA_MAX / 2)`` of a polygon
(``0.125 %`` of ``s`` beyond the true offset) and within ``(r + s) / cos(DELTA_MAX / 2)`` of a
circle's centre.

Static envelopes of an environment are merged by :func:`envelope_polygons`: envelopes whose
bounding boxes overlap nothing are taken as they are; the others go through one GEOS
``buffer(0)`` (shapely), which merges overlaps and may leave holes (a ring of discs walls in a
pocket). Building envelopes is the only place the planner uses shapely; queries run on the
resulting numpy rings.

An envelope is given in the obstacle's time-0 placement; a moving obstacle's envelope translates
with it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import shapely

from .geometry import Array, Flags, Index, as_points, cross, ragged_neighbours
from .model import Circle, Shape

__all__ = [
    "DELTA_MAX",
    "PATH_LENGTH_BOUND",
    "ENVELOPE_KINDS",
    "EnvelopeSet",
    "box_envelope",
    "box_envelope_parts",
    "exact_envelope",
    "envelope_geometry",
    "envelope_polygons",
    "circle_steps",
]

DELTA_MAX = 0.1
"""Largest angle (radians) of one circumscribed step of an arc (see the module docstring)."""

PATH_LENGTH_BOUND = math.tan(DELTA_MAX / 2) / (DELTA_MAX / 2) - 1.0
"""Relative extra length of a path wrapping exact envelopes instead of the true offsets (< 1e-3)."""

ENVELOPE_KINDS = ("exact", "box")
"""Accepted envelope kinds."""


def box_envelope(shape: Shape, safety: float) -> Array:
    """The paper's envelope: ``(4, 2)`` counter-clockwise corners of the amplified bounding box.

    Parameters
    ----------
    shape:
        The obstacle's shape at time 0.
    safety:
        ``radius + clearance`` in metres.
    """
    x0, y0, x1, y1 = shape.bounds
    x0, y0, x1, y1 = x0 - safety, y0 - safety, x1 + safety, y1 + safety
    return as_points([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])


def box_envelope_parts(shape: Shape, safety: float) -> list[Array]:
    """The box envelope as a list of convex CCW polygons: ``[box_envelope(shape, safety)]``."""
    return [box_envelope(shape, safety)]


def circle_steps(angle: float) -> int:
    """Number of equal circumscribed steps for an arc of ``angle`` radians (at least 1)."""
    return max(1, math.ceil(angle / DELTA_MAX - 1e-12))


# --- batch construction ---------------------------------------------------------------------------
# Rings are handled "ragged": all points concatenated, with each point's ring number. Every step is
# vectorised over all shapes at once; a per-shape Python loop costs more than the geometry.


def _turns(v: Array, ring_of: Index) -> tuple[Array, Array, Array]:
    """Per vertex of CCW polygons: outward normal angle of the incoming edge, the turn angle
    (> 0 convex, < 0 reflex) and the outward normal of the outgoing edge."""
    prv, nxt = ragged_neighbours(ring_of)
    e = v[nxt] - v
    n = np.column_stack((e[:, 1], -e[:, 0])) / np.hypot(e[:, 0], e[:, 1])[:, None]
    n_in = n[prv]
    turn = np.arctan2(cross(n_in, n), np.einsum("ij,ij->i", n_in, n))
    return np.arctan2(n_in[:, 1], n_in[:, 0]), turn, n


def _steps(turn: Array) -> Array:
    return np.maximum(1, np.ceil(turn / DELTA_MAX - 1e-12)).astype(np.int64)


def _offset_curves(polygons: Sequence[Array], safety: float) -> tuple[Array, Index, Flags]:
    """Raw offset curves of CCW polygons: points, ring number of each point, concave flag per ring.

    A convex (or straight) vertex contributes its circumscribed arc points
    ``v + s / cos(delta / 2) u(a1 + (i + 1/2) delta)``; a reflex vertex ``v`` contributes
    ``v + s n_in, v, v + s n_out``. For a convex polygon the curve is the envelope ring. For a
    concave one it loops over itself near reflex vertices (and where the offset closes a
    concavity); the envelope is the region it winds around a positive number of times (Chen and
    McMains, "Polygon offsetting by computing winding numbers", 2005), which GEOS ``buffer(0)``
    computes (:func:`_resolve`).
    """
    counts = np.array([len(p) for p in polygons], dtype=np.int64)
    v = np.concatenate(polygons)
    ring_of = np.repeat(np.arange(len(polygons)), counts)
    a1, turn, n = _turns(v, ring_of)
    reflex = turn < 0.0
    concave = np.bincount(ring_of, weights=reflex, minlength=len(polygons)) > 0
    k = np.where(reflex, 3, _steps(np.maximum(turn, 0.0)))
    owner = np.repeat(np.arange(len(v)), k)
    i = np.arange(int(k.sum())) - np.repeat(np.cumsum(k) - k, k)
    step = np.where(reflex, 0.0, np.maximum(turn, 0.0) / k)[owner]
    ang = a1[owner] + (i + 0.5) * step
    rho = safety / np.cos(0.5 * step)
    pts = v[owner] + rho[:, None] * np.column_stack((np.cos(ang), np.sin(ang)))
    at = np.flatnonzero(reflex[owner])
    if len(at):
        o, which = owner[at], i[at]
        n_in = np.column_stack((np.cos(a1[o]), np.sin(a1[o])))
        pts[at] = np.where(
            (which == 0)[:, None],
            v[o] + safety * n_in,
            np.where((which == 1)[:, None], v[o], v[o] + safety * n[o]),
        )
    return pts, ring_of[owner], concave


def _circle_rings(centers: Array, radii: Array, safety: float) -> tuple[Array, Index]:
    """Regular ``k``-gons circumscribing the circles ``r + s``: points and ring number."""
    k = circle_steps(2.0 * math.pi)
    a = np.arange(k) * (2.0 * math.pi / k)
    unit = np.column_stack((np.cos(a), np.sin(a)))
    rho = (radii + safety) / math.cos(math.pi / k)
    pts = centers[:, None, :] + rho[:, None, None] * unit[None, :, :]
    return pts.reshape(-1, 2), np.repeat(np.arange(len(radii)), k)


def _shape_rings(shapes: Sequence[Shape], safety: float, kind: str) -> tuple[Array, Index, Flags]:
    """Envelope rings of ``shapes`` (ragged: points, ring number = shape index) and concave flags."""
    if kind not in ENVELOPE_KINDS:
        raise ValueError(f"unknown envelope kind {kind!r}; expected one of {', '.join(ENVELOPE_KINDS)}")
    m = len(shapes)
    concave = np.zeros(m, dtype=bool)
    if kind == "box":
        b = np.array([s.bounds for s in shapes], dtype=np.float64).reshape(-1, 4)
        x0, y0, x1, y1 = b[:, 0] - safety, b[:, 1] - safety, b[:, 2] + safety, b[:, 3] + safety
        pts = np.stack([np.column_stack(c) for c in ((x0, y0), (x1, y0), (x1, y1), (x0, y1))], axis=1)
        return pts.reshape(-1, 2), np.repeat(np.arange(m), 4), concave
    circles = [i for i, s in enumerate(shapes) if isinstance(s, Circle)]
    polys = [i for i, s in enumerate(shapes) if not isinstance(s, Circle)]
    parts_pts: list[Array] = []
    parts_ring: list[Index] = []
    if circles:
        centers = np.array([shapes[i].center for i in circles], dtype=np.float64)  # type: ignore[union-attr]
        radii = np.array([shapes[i].radius for i in circles], dtype=np.float64)  # type: ignore[union-attr]
        p, r = _circle_rings(centers, radii, safety)
        parts_pts.append(p)
        parts_ring.append(np.asarray(circles)[r])
    if polys:
        p, r, c = _offset_curves([shapes[i].vertices for i in polys], safety)  # type: ignore[union-attr]
        parts_pts.append(p)
        parts_ring.append(np.asarray(polys)[r])
        concave[np.asarray(polys)[c]] = True
    pts = np.concatenate(parts_pts)
    ring_of = np.concatenate(parts_ring)
    order = np.argsort(ring_of, kind="stable")
    return pts[order], ring_of[order], concave


def _polygons(pts: Array, ring_of: Index) -> Array:
    """Shapely polygons from ragged rings (GEOS closes each ring)."""
    if len(pts) == 0:
        return np.empty(0, dtype=object)
    return np.asarray(shapely.polygons(shapely.linearrings(pts, indices=ring_of)))


def _resolve(polygons: Array) -> Any:
    """Union of possibly self-overlapping polygons: GEOS ``buffer(0)`` keeps positive winding."""
    return shapely.buffer(shapely.multipolygons(polygons), 0.0)


# --- single shapes ----------------------------------------------------------------------------------


def exact_envelope(shape: Shape, safety: float) -> Any:
    """The exact envelope of one shape as a shapely polygon (a concave one may have holes)."""
    pts, ring_of, concave = _shape_rings([shape], safety, "exact")
    poly = _polygons(pts, ring_of)
    return _resolve(poly) if concave[0] else poly[0]


# --- the static union -------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class EnvelopeSet:
    """The union of static envelopes as oriented rings, plus the shapely geometry.

    Attributes
    ----------
    points:
        ``(N, 2)`` all ring points concatenated (rings not closed).
    ring_of:
        ``(N,)`` ring number of each point; each ring's points are contiguous.
    is_hole:
        ``(R,)`` flags. Every ring has the obstacle on its LEFT: exteriors are counter-clockwise,
        holes clockwise.
    parts:
        The union's polygons as a shapely object array; :attr:`geometry` joins them.
    """

    points: Array
    ring_of: Index
    is_hole: Flags
    parts: Any

    @property
    def geometry(self) -> Any:
        """The union as a shapely MultiPolygon, for containment tests outside the hot path."""
        return shapely.multipolygons(self.parts)

    @property
    def rings(self) -> list[Array]:
        """The rings as separate ``(m, 2)`` arrays."""
        cuts = np.flatnonzero(np.diff(self.ring_of)) + 1
        return list(np.split(self.points, cuts)) if len(self.points) else []

    @property
    def vertex_count(self) -> int:
        return len(self.points)


def envelope_geometry(shapes: Sequence[Shape], safety: float, kind: str = "exact") -> Any:
    """The union of the envelopes of ``shapes`` as a shapely MultiPolygon (empty if no shapes)."""
    return envelope_polygons(shapes, safety, kind).geometry


def envelope_polygons(
    shapes: Sequence[Shape], safety: float, kind: str = "exact", *, tol: float = 0.0
) -> EnvelopeSet:
    """Union of the envelopes of ``shapes`` (overlaps merged) as oriented, cleaned rings.

    Parameters
    ----------
    shapes:
        Static shapes (time-0 placement).
    safety:
        Offset distance in metres (``radius + clearance``; a planner may pass it less a tolerance
        so that envelopes which exactly touch stay apart, see :func:`planner.shortest.visibility.prepare`).
    kind:
        ``"exact"`` or ``"box"``.
    tol:
        Repeated points and vertices within ``tol`` of the line through their neighbours are
        removed after the union.

    Returns
    -------
    EnvelopeSet
        Exterior rings counter-clockwise, hole rings clockwise: the obstacle is on the left of
        every ring. Envelopes whose bounding boxes overlap no other one are already convex rings
        and bypass GEOS; the rest (and every concave one) go through one GEOS ``buffer(0)``.
    """
    if not shapes:
        if kind not in ENVELOPE_KINDS:
            raise ValueError(f"unknown envelope kind {kind!r}")
        empty = np.empty((0, 2))
        return EnvelopeSet(empty, np.empty(0, np.int64), np.empty(0, bool), np.empty(0, dtype=object))
    pts, ring_of, concave = _shape_rings(shapes, safety, kind)
    m = len(shapes)
    first = np.flatnonzero(np.r_[True, ring_of[1:] != ring_of[:-1]])
    lo = np.minimum.reduceat(pts, first, axis=0)
    hi = np.maximum.reduceat(pts, first, axis=0)
    boxes = shapely.box(lo[:, 0], lo[:, 1], hi[:, 0], hi[:, 1])
    a, b = shapely.STRtree(boxes).query(boxes)
    merge = concave.copy()
    merge[a[a != b]] = True
    polys = _polygons(pts, ring_of)
    alone = ~merge[ring_of]
    out_pts = [pts[alone]]
    out_ring = [ring_of[alone]]
    out_hole = [np.zeros(m, dtype=bool)]
    parts = [polys[~merge]]
    if merge.any():
        merged = shapely.get_parts(_resolve(polys[merge]))
        parts.append(merged)
        rings, poly_of = shapely.get_rings(merged, return_index=True)
        coords, idx = shapely.get_coordinates(rings, return_index=True)
        keep = np.r_[idx[1:] == idx[:-1], False]  # drop each ring's closing point
        coords, idx = coords[keep], idx[keep]
        hole = np.r_[False, poly_of[1:] == poly_of[:-1]]
        out_pts.append(coords)
        out_ring.append(idx + m)
        out_hole.append(hole)
    p = np.concatenate(out_pts)
    r = np.concatenate(out_ring)
    holes = np.concatenate(out_hole)
    p, r = _orient(p, r, holes)
    p, r = _remove_straight(p, r, tol)
    # Renumber rings 0..R-1 in order of appearance and drop rings that collapsed.
    used, r = np.unique(r, return_inverse=True)
    sizes = np.bincount(r)
    ok = sizes[r] >= 3
    p, r = p[ok], r[ok]
    kept, r = np.unique(r, return_inverse=True)
    pts_ro = as_points(p)
    r.setflags(write=False)
    hole_ro = holes[used][kept].copy()
    hole_ro.setflags(write=False)
    return EnvelopeSet(pts_ro, r, hole_ro, np.concatenate(parts))


def _orient(p: Array, r: Index, holes: Flags) -> tuple[Array, Index]:
    """Reverse the rings whose orientation is wrong (exteriors CCW, holes CW)."""
    order = np.argsort(r, kind="stable")
    p, r = p[order], r[order]
    prv, nxt = ragged_neighbours(r)
    area2 = np.bincount(r, weights=cross(p, p[nxt]), minlength=len(holes))
    flip = np.where(holes, area2 > 0, area2 < 0)
    if flip.any():
        first = np.flatnonzero(np.r_[True, r[1:] != r[:-1]])
        count = np.diff(np.r_[first, len(r)])
        start = np.repeat(first, count)
        idx = np.arange(len(r))
        rev = np.where(flip[r], start + np.repeat(count, count) - 1 - (idx - start), idx)
        p = p[rev]
    return p, r


def _remove_straight(p: Array, r: Index, tol: float) -> tuple[Array, Index]:
    """Drop repeated points and vertices within ``tol`` of their neighbours' line (a few passes)."""
    for _ in range(8):
        if len(p) < 3:
            break
        prv, nxt = ragged_neighbours(r)
        base = p[nxt] - p[prv]
        blen = np.hypot(base[:, 0], base[:, 1])
        rel = p - p[prv]
        dup = np.hypot(rel[:, 0], rel[:, 1]) <= tol
        straight = (np.abs(cross(base, rel)) <= tol * np.maximum(blen, tol)) & (
            np.einsum("ij,ij->i", rel, p[nxt] - p) >= 0.0
        )
        drop = dup | straight
        # Never drop two neighbours in one pass: each test assumed the other stays.
        drop &= ~drop[prv] | (np.arange(len(p)) < prv)
        if not drop.any():
            break
        p, r = p[~drop], r[~drop]
    return p, r
