"""Refuges: places beside a robot's way where it can stand aside while another robot passes.

The single-robot planner bends only at the static map's vertices and at the stopping and waiting
places it derives from the moving obstacles' envelopes (:mod:`planner.timing.sipp`). Where none of
them lets a robot stand aside — say in a passing bay whose corners are too close to the corridor,
and no waiting place reaches inside — the fleet planner (:mod:`planner.fleet.prioritised`) routes
the robot through a refuge: first to the refuge, then on to its goal, waiting there as long as it
must.

A refuge is a point off the robot's shortest path, at a few multiples of the robots' separation to
either side of it, that is

- inside the workspace and at least ``radius + clearance`` (plus a margin) from every static
  obstacle, so the robot may stand there;
- farther than the required separation (plus the margin) from every path of the robots that are
  to be avoided, their parking places included, so no such robot ever drives over it;

ranked by the detour through it, ``|start - refuge| + |refuge - goal|``, and spaced so that the few
tried are different places. Pure geometry on plain arrays: whether the robot can get there in time
is the planner's question.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..geometry import Array, Flags, point_segment_distance
from ..model import Obstacle, Workspace

__all__ = ["refuge_points", "OFFSETS", "MAX_SAMPLES"]

OFFSETS = (1.5, 2.0, 3.0, 4.0)
"""Distances of candidate refuges from the path, in multiples of the largest separation."""

MAX_SAMPLES = 200
"""At most this many places along the path are tried (the path is sampled more coarsely when
it is long)."""


def _samples(path: Array, step: float) -> tuple[Array, Array]:
    """Points every ``step`` metres along ``path`` (at most :data:`MAX_SAMPLES`) and unit normals."""
    pts, normals = [], []
    seg = np.diff(path, axis=0)
    lengths = np.hypot(seg[:, 0], seg[:, 1])
    total = float(lengths.sum())
    if total <= 0.0:
        return np.zeros((0, 2)), np.zeros((0, 2))
    step = max(step, total / MAX_SAMPLES)
    for a, d, n in zip(path[:-1], seg, lengths, strict=True):
        if n <= 0.0:
            continue
        u = d / n
        k = max(1, int(np.ceil(n / step)))
        for f in (np.arange(k) + 0.5) / k:
            pts.append(a + f * d)
            normals.append((-u[1], u[0]))
    return np.array(pts), np.array(normals)


def _clear_of_static(points: Array, obstacles: Sequence[Obstacle], keep: float) -> Flags:
    """Mask of ``points`` at least ``keep`` from every static obstacle (bounding boxes first)."""
    ok = np.ones(len(points), dtype=bool)
    still = [o for o in obstacles if not o.is_moving]
    if not still or not len(points):
        return ok
    # every point against every box at once, then the exact distance for the pairs that meet
    b = np.array([o.shape.bounds for o in still], dtype=np.float64)
    x, y = points[:, 0, None], points[:, 1, None]
    near = (x > b[:, 0] - keep) & (x < b[:, 2] + keep) & (y > b[:, 1] - keep) & (y < b[:, 3] + keep)
    for j in np.flatnonzero(near.any(axis=0)).tolist():
        idx = np.flatnonzero(near[:, j] & ok)
        if len(idx):
            ok[idx[still[j].shape.distance(points[idx]) < keep]] = False
    return ok


def _clear_of_paths(points: Array, paths: Sequence[tuple[Array, float]]) -> Flags:
    """Mask of ``points`` farther than each path's distance from that path (a polyline, or a point)."""
    ok = np.ones(len(points), dtype=bool)
    for poly, keep in paths:
        poly = np.asarray(poly, dtype=np.float64).reshape(-1, 2)
        # Only the points still clear and within the path's bounds grown by its distance can be
        # too near it (a fleet's paths each cross a small part of the map).
        lo, hi = poly.min(axis=0) - keep, poly.max(axis=0) + keep
        idx = np.flatnonzero(ok & (points >= lo).all(axis=1) & (points <= hi).all(axis=1))
        if not len(idx):
            continue
        a, b = (poly[:-1], poly[1:]) if len(poly) > 1 else (poly, poly)
        d = point_segment_distance(points[idx, None, :], a[None, :, :], b[None, :, :]).min(axis=1)
        ok[idx[d < keep]] = False
    return ok


def refuge_points(
    path: Array,
    *,
    start: Array,
    goal: Array,
    safety: float,
    separation: float,
    avoid: Sequence[tuple[Array, float]],
    obstacles: Sequence[Obstacle],
    workspace: Workspace | None,
    count: int = 3,
) -> list[tuple[float, float]]:
    """Up to ``count`` refuges beside ``path`` (see module docstring), best first.

    Parameters
    ----------
    path:
        ``(n, 2)`` the robot's shortest path, metres.
    start, goal:
        ``(2,)`` its ends (the detour through a refuge is measured from them).
    safety:
        The robot's ``radius + clearance``, metres: the distance it keeps from static obstacles.
    separation:
        The largest required separation from the robots in ``avoid``, metres: the unit of the
        offsets (:data:`OFFSETS`) and of the spacing between refuges.
    avoid:
        ``(polyline (k, 2), distance)`` per robot to keep clear of: its whole path, parking place
        included, and the separation it requires.
    obstacles:
        The environment's obstacles (the static ones count).
    workspace:
        Where the robot's centre may be, if bounded.
    """
    path = np.asarray(path, dtype=np.float64).reshape(-1, 2)
    if len(path) < 2 or separation <= 0.0 or count <= 0:
        return []
    margin = 0.05 * separation + 1e-3
    along, normals = _samples(path, 0.5 * separation)
    if not len(along):
        return []
    offsets = np.array(OFFSETS) * separation
    cand = np.concatenate(
        [along[:, None, :] + side * offsets[None, :, None] * normals[:, None, :] for side in (1.0, -1.0)]
    ).reshape(-1, 2)
    if workspace is not None:
        w = workspace
        inside = (
            (cand[:, 0] >= w.min_x)
            & (cand[:, 0] <= w.max_x)
            & (cand[:, 1] >= w.min_y)
            & (cand[:, 1] <= w.max_y)
        )
        cand = cand[inside]
    cand = cand[_clear_of_paths(cand, [(p, d + margin) for p, d in avoid])]
    cand = cand[_clear_of_static(cand, obstacles, safety + margin)]
    if not len(cand):
        return []
    s, g = np.asarray(start, dtype=np.float64), np.asarray(goal, dtype=np.float64)
    detour = np.hypot(*(cand - s).T) + np.hypot(*(cand - g).T)
    chosen: list[Array] = []
    for i in np.argsort(detour, kind="stable"):
        p = cand[i]
        if all(float(np.hypot(*(p - q))) >= 2.0 * separation for q in chosen):
            chosen.append(p)
            if len(chosen) == count:
                break
    return [(float(p[0]), float(p[1])) for p in chosen]
