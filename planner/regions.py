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

from .envelopes import box_envelope
from .geometry import Array, clip_convex
from .model import Environment, Shape
from .motion import Trajectory

__all__ = ["MovingEnvelope", "Region", "half_planes", "moving_envelopes", "leg_regions", "time_window"]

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
    if kind == "box":
        return [box_envelope(shape, safety)]
    from .envelopes import exact_envelope_parts

    return [np.asarray(p, dtype=np.float64) for p in exact_envelope_parts(shape, safety)]


def moving_envelopes(env: Environment, kind: str) -> list[MovingEnvelope]:
    """The envelopes of ``env``'s moving obstacles, as convex parts, for envelope ``kind``."""
    out = []
    for o in env.moving_obstacles:
        assert o.trajectory is not None
        parts = tuple(_parts(o.shape, env.robot.safety, kind))
        allpts = np.vstack(parts)
        planes = tuple(half_planes(p) for p in parts)
        out.append(
            MovingEnvelope(o.id, parts, o.trajectory, allpts.min(axis=0), allpts.max(axis=0), planes)
        )
    return out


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
    for mv in movers:
        for piece in mv.trajectory.pieces(t_from, INF):
            window = time_window(
                mv.lo, mv.hi, piece.offset, piece.velocity, piece.t_start, piece.t_end, box_lo, box_hi
            )
            if window is None:
                continue
            ta, tb = window
            moving = bool(np.any(piece.velocity != 0))
            if moving and not tb > ta:
                continue
            off_a = piece.offset + piece.velocity * (ta - piece.t_start)
            for normals, c in mv.planes:
                regions.extend(
                    _part_regions(mv.obstacle_id, normals, c, a, u, length, off_a, piece.velocity, ta, tb)
                )
    return regions


def _part_regions(
    oid: str,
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
    # Moving: n . (base + s u - w (t - ta)) < c  ->  (n.u) s - (n.w) t < c - n.base - (n.w) ta
    poly = np.array([[0.0, ta], [length, ta], [length, tb], [0.0, tb]])
    nu = normals @ u
    nw = normals @ w
    rhs = c - normals @ base - nw * ta
    for k in range(len(c)):
        poly = clip_convex(poly, np.array([nu[k], -nw[k]]), rhs[k])
        if len(poly) < 3:
            return
    yield Region(oid, "poly", poly=poly)
