"""Forbidden regions of moving obstacles in the (arc length, time) plane of one straight leg.

A robot on the leg ``a -> b`` at arc length ``s`` and time ``t`` collides with a moving obstacle
whose envelope part ``E`` (convex, time-0 placement) is translated by ``o(t)`` iff
``a + s*u - o(t)`` lies in the interior of ``E``. On every linear piece of the obstacle's
trajectory ``o`` is affine in ``t``, so this is an intersection of open half-planes in ``(s, t)``:
an open convex polygon, computed exactly by clipping (no time steps). The union over pieces, parts
and obstacles is the forbidden set of path–velocity decomposition (Kant & Zucker 1986).

Two representations keep the numbers well-conditioned:

- :class:`Region` ``kind="poly"``: a bounded convex polygon (the obstacle moves on that piece);
- ``kind="band"``: ``(s_lo, s_hi) x (t_lo, t_hi)`` where the obstacle stands still on the piece,
  ``t_hi`` possibly ``inf`` (an obstacle that parks for good).

From a region, two exact queries answer every timing question of the planners:
:meth:`Region.standing` (when is standing at ``s`` forbidden?) and :meth:`Region.departures`
(which departure times from ``s0`` at full speed through ``[s0, s1]`` hit it?).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
import shapely

from .envelopes import box_envelope
from .geometry import Array, clip_convex, convex_hull, ensure_ccw
from .model import Environment, Polygon, Shape
from .motion import Trajectory

__all__ = [
    "MovingEnvelope",
    "MovingSet",
    "Region",
    "as_moving_set",
    "half_planes",
    "moving_envelopes",
    "leg_regions",
    "time_window",
]

INF = math.inf


@dataclass(frozen=True, slots=True, eq=False)
class MovingEnvelope:
    """A moving obstacle's envelope as convex parts (time-0 placement) and its trajectory."""

    obstacle_id: str
    parts: tuple[Array, ...]
    trajectory: Trajectory
    lo: Array  # (2,) bounding box of the parts at time 0
    hi: Array
    planes: tuple[tuple[Array, Array], ...]  # per part: outward normals (m, 2), offsets (m,)


def half_planes(part: Array) -> tuple[Array, Array]:
    """Outward normals ``n`` and offsets ``c`` of a CCW convex polygon: interior ``n . x < c``."""
    edge = np.roll(part, -1, axis=0) - part
    normals = np.column_stack([edge[:, 1], -edge[:, 0]])
    return normals, np.einsum("ij,ij->i", normals, part)


@dataclass(frozen=True, slots=True, eq=False)
class Region:
    """An open forbidden region of one leg (see module docstring)."""

    obstacle_id: str
    kind: str  # "poly" or "band"
    poly: Array | None = None  # (m, 2) columns s, t; convex
    s_lo: float = 0.0
    s_hi: float = 0.0
    t_lo: float = 0.0
    t_hi: float = 0.0

    @property
    def s_min(self) -> float:
        return float(self.poly[:, 0].min()) if self.poly is not None else self.s_lo

    @property
    def s_max(self) -> float:
        return float(self.poly[:, 0].max()) if self.poly is not None else self.s_hi

    def standing(self, s: float) -> tuple[float, float] | None:
        """Open time interval during which standing at ``s`` is forbidden, or ``None``."""
        if self.poly is None:
            if self.s_lo < s < self.s_hi:
                return (self.t_lo, self.t_hi)
            return None
        p = self.poly
        if not (p[:, 0].min() < s < p[:, 0].max()):
            return None
        q = np.roll(p, -1, axis=0)
        ds = q[:, 0] - p[:, 0]
        crosses = (np.minimum(p[:, 0], q[:, 0]) <= s) & (np.maximum(p[:, 0], q[:, 0]) >= s) & (ds != 0)
        if not crosses.any():
            return None
        f = (s - p[crosses, 0]) / ds[crosses]
        ts = p[crosses, 1] + f * (q[crosses, 1] - p[crosses, 1])
        lo, hi = float(ts.min()), float(ts.max())
        return (lo, hi) if hi > lo else None

    def departures(self, s0: float, s1: float, speed: float) -> tuple[float, float] | None:
        """Open interval of departure times from ``s0`` that hit the region on the way to ``s1``.

        The robot moves at ``speed`` from ``s0`` to ``s1 > s0`` without stopping:
        ``t = tau + (s - s0) / speed``. It hits the open region iff ``tau`` lies strictly between
        the extremes of ``t - (s - s0)/speed`` over the region clipped to ``s0 <= s <= s1``.
        """
        if self.poly is None:
            lo, hi = max(self.s_lo, s0), min(self.s_hi, s1)
            if not hi > lo:
                return None
            # The band is a rectangle: extremes of t - (s - s0)/v at its corners.
            return (self.t_lo - (hi - s0) / speed, self.t_hi - (lo - s0) / speed)
        p = self.poly
        if p[:, 0].max() <= s0 or p[:, 0].min() >= s1:
            return None
        if p[:, 0].min() < s0:
            p = clip_convex(p, np.array([-1.0, 0.0]), -s0)
        if len(p) and p[:, 0].max() > s1:
            p = clip_convex(p, np.array([1.0, 0.0]), s1)
        if len(p) < 3:
            return None
        tau = p[:, 1] - (p[:, 0] - s0) / speed
        lo, hi = float(tau.min()), float(tau.max())
        return (lo, hi) if hi > lo else None


def _parts(shape: Shape, safety: float, kind: str) -> list[Array]:
    """Convex parts of ``shape``'s envelope. For a point robot (``safety`` 0) a polygon's exact
    envelope is the polygon itself: the polygon if convex, else its constrained Delaunay triangles
    (the offset construction would give rings of repeated points, whose edges have no normal)."""
    if kind == "box":
        return [box_envelope(shape, safety)]
    if safety == 0.0 and isinstance(shape, Polygon):
        v = shape.vertices
        if len(convex_hull(v)) == len(v):
            return [np.asarray(v, dtype=np.float64)]
        tris = shapely.get_parts(shapely.constrained_delaunay_triangles(shapely.Polygon(v)))
        return [np.asarray(ensure_ccw(shapely.get_coordinates(t)[:-1]), dtype=np.float64) for t in tris]
    from .envelopes import exact_envelope_parts

    return [np.asarray(p, dtype=np.float64) for p in exact_envelope_parts(shape, safety)]


class MovingSet(tuple[MovingEnvelope, ...]):
    """The moving envelopes of one environment, with every trajectory piece in flat arrays so that
    "which pieces can come near this box, and when?" is one vectorised test (:meth:`windows`)."""

    owner: np.ndarray
    t0: Array
    t1: Array
    offset: Array
    velocity: Array
    lo: Array
    hi: Array

    def __new__(cls, envelopes: Sequence[MovingEnvelope]) -> MovingSet:
        self = super().__new__(cls, tuple(envelopes))
        rows = [(i, p) for i, mv in enumerate(envelopes) for p in mv.trajectory.pieces(0.0, INF)]
        self.owner = np.array([i for i, _ in rows], dtype=int)
        self.t0 = np.array([p.t_start for _, p in rows], dtype=np.float64)
        self.t1 = np.array([p.t_end for _, p in rows], dtype=np.float64)
        self.offset = np.array([p.offset for _, p in rows], dtype=np.float64).reshape(-1, 2)
        self.velocity = np.array([p.velocity for _, p in rows], dtype=np.float64).reshape(-1, 2)
        self.lo = np.array([envelopes[i].lo for i, _ in rows], dtype=np.float64).reshape(-1, 2)
        self.hi = np.array([envelopes[i].hi for i, _ in rows], dtype=np.float64).reshape(-1, 2)
        return self

    def windows(
        self, box_lo: Array, box_hi: Array, t_from: float
    ) -> list[tuple[MovingEnvelope, Array, Array, float, float]]:
        """Pieces whose envelope bounding box can overlap ``[box_lo, box_hi]`` after ``t_from``:
        ``(envelope, offset at ta, velocity, ta, tb)`` with ``[ta, tb]`` the overlap window."""
        if len(self.t0) == 0:
            return []
        start = np.maximum(self.t0, t_from)
        with np.errstate(invalid="ignore", over="ignore"):
            off = self.offset + self.velocity * (start - self.t0)[:, None]
            ta, tb = start.copy(), self.t1.copy()
            ok = tb >= start
            for k in range(2):
                a = box_lo[k] - self.hi[:, k] - off[:, k]
                b = box_hi[k] - self.lo[:, k] - off[:, k]
                v = self.velocity[:, k]
                still = v == 0.0
                ok &= ~still | ((a <= 0) & (b >= 0))
                with np.errstate(divide="ignore"):
                    x = np.where(still, -INF, a / np.where(still, 1.0, v))
                    y = np.where(still, INF, b / np.where(still, 1.0, v))
                ta = np.maximum(ta, start + np.minimum(x, y))
                tb = np.minimum(tb, start + np.maximum(x, y))
            moving = np.any(self.velocity != 0, axis=1)
            ok &= np.where(moving, ta < tb, ta <= tb)
        out = []
        for j in np.nonzero(ok)[0]:
            offset_a = self.offset[j] + self.velocity[j] * (ta[j] - self.t0[j])
            out.append((self[int(self.owner[j])], offset_a, self.velocity[j], float(ta[j]), float(tb[j])))
        return out


def moving_envelopes(env: Environment, kind: str) -> MovingSet:
    """The envelopes of ``env``'s moving obstacles, as convex parts, for envelope ``kind``."""
    out = []
    for o in env.moving_obstacles:
        assert o.trajectory is not None
        parts = tuple(_parts(o.shape, env.robot.safety, kind))
        allpts = np.vstack(parts)
        planes = tuple(half_planes(p) for p in parts)
        out.append(MovingEnvelope(o.id, parts, o.trajectory, allpts.min(axis=0), allpts.max(axis=0), planes))
    return MovingSet(out)


def time_window(
    lo: Array, hi: Array, off: Array, w: Array, ta: float, tb: float, box_lo: Array, box_hi: Array
) -> tuple[float, float] | None:
    """Sub-interval of ``[ta, tb]`` when the translated bbox ``[lo, hi] + off + w (t - ta)`` can
    overlap the box ``[box_lo, box_hi]`` (a cheap, exact-enough prefilter that also bounds
    never-ending pieces)."""
    t0, t1 = ta, tb
    for k in range(2):
        a = box_lo[k] - hi[k] - off[k]  # need  w*(t-ta) >= a  and  <= b
        b = box_hi[k] - lo[k] - off[k]
        if w[k] == 0.0:
            if a > 0 or b < 0:
                return None
            continue
        with np.errstate(over="ignore"):
            x, y = a / w[k], b / w[k]
        if x > y:
            x, y = y, x
        t0, t1 = max(t0, ta + x), min(t1, ta + y)
        if t0 > t1:
            return None
    return (t0, t1)


def as_moving_set(movers: Sequence[MovingEnvelope]) -> MovingSet:
    """``movers`` as a :class:`MovingSet` (built once when given a plain sequence)."""
    return movers if isinstance(movers, MovingSet) else MovingSet(movers)


def leg_regions(a: Array, b: Array, movers: Sequence[MovingEnvelope], t_from: float = 0.0) -> list[Region]:
    """All forbidden regions of the leg ``a -> b`` (arc length ``0..|b-a|``) from ``t_from`` on."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    d = b - a
    length = float(np.hypot(*d))
    u = d / length if length > 0 else np.array([1.0, 0.0])
    box_lo = np.minimum(a, b)
    box_hi = np.maximum(a, b)
    regions: list[Region] = []
    for mv, off_a, velocity, ta, tb in as_moving_set(movers).windows(box_lo, box_hi, t_from):
        for part, (normals, c) in zip(mv.parts, mv.planes, strict=True):
            regions.extend(
                _part_regions(mv.obstacle_id, part, normals, c, a, u, length, off_a, velocity, ta, tb)
            )
    return regions


def _part_regions(
    oid: str,
    part: Array,
    normals: Array,
    c: Array,
    a: Array,
    u: Array,
    length: float,
    off: Array,
    w: Array,
    ta: float,
    tb: float,
) -> Iterable[Region]:
    base = a - off  # obstacle-frame position of the robot at s=0, t=ta
    if not np.any(w != 0):
        # Standing still on [ta, tb]: the condition does not depend on t -> an s-interval.
        s_lo, s_hi = 0.0, length
        nu = normals @ u
        rhs = c - normals @ base
        for k in range(len(c)):
            if nu[k] > 0:
                s_hi = min(s_hi, rhs[k] / nu[k])
            elif nu[k] < 0:
                s_lo = max(s_lo, rhs[k] / nu[k])
            elif rhs[k] <= 0:
                return
        if s_hi > s_lo:
            yield Region(oid, "band", s_lo=s_lo, s_hi=s_hi, t_lo=ta, t_hi=tb)
        return
    det = float(w[0] * u[1] - w[1] * u[0])  # cross(w, u): the map (s, t) -> x is invertible
    if abs(det) > 1e-6:  # m/s across the leg; slower crossings are clipped plane by plane below
        # The region is the preimage of the convex part under the affine map
        # x = base + s u - (t - ta) w: map the part's vertices back, then clip to the leg and the
        # piece (4 planes instead of one per edge of the part).
        dx = part[:, 0] - base[0]
        dy = part[:, 1] - base[1]
        s_ = (w[0] * dy - w[1] * dx) / det
        t_ = ta + (u[0] * dy - u[1] * dx) / det
        if s_.max() <= 0 or s_.min() >= length or t_.max() <= ta or t_.min() >= tb:
            return
        poly = np.column_stack([s_, t_])
        bounds = (((-1.0, 0.0), 0.0), ((1.0, 0.0), length), ((0.0, -1.0), -ta), ((0.0, 1.0), tb))
        for normal, offset in bounds:
            poly = clip_convex(poly, np.array(normal), offset)
            if len(poly) < 3:
                return
        yield Region(oid, "poly", poly=poly)
        return
    # Moving along the leg: n . (base + s u - w (t - ta)) < c  ->  (n.u) s - (n.w) t < rhs
    poly = np.array([[0.0, ta], [length, ta], [length, tb], [0.0, tb]])
    nu = normals @ u
    nw = normals @ w
    rhs = c - normals @ base - nw * ta
    for k in range(len(c)):
        poly = clip_convex(poly, np.array([nu[k], -nw[k]]), rhs[k])
        if len(poly) < 3:
            return
    yield Region(oid, "poly", poly=poly)
