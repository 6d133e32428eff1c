"""The ``visibility`` planner: exact shortest paths around rounded obstacles, in the compiled kernel.

:func:`prepare` turns the static obstacles of an environment into an immutable :class:`StaticMap`
(the kernel's, ``planner._kernel``, C++17 through nanobind; sources in ``kernel/``);
:func:`shortest_path` answers a (start, goal) query on it.

Geometry
--------
The robot's centre must keep ``s = radius + clearance`` from every obstacle, so an obstacle
forbids the points closer than ``s`` to it: its Minkowski sum with the safety disc, whose boundary
is the shape's edges offset by exactly ``s`` joined by circular arcs of radius ``s`` around the
convex corners (one circle of radius ``r + s`` for a circle obstacle). The kernel works on that set
exactly and never builds an envelope polygon: a segment is free when its distance to every
obstacle is at least ``s`` (less the tolerance, so touching is allowed and a gap of exactly
``2 s`` stays open), and a shortest path is a chain of segments tangent to two of those circles
joined by arcs along one. Overlapping obstacles, concave shapes and holes need nothing special.

With ``s`` below the format's touching tolerance (1e-6 m) the robot plans as a point: a path may
start or end on an edge, run along edges and pass through a corner two obstacles share; only the
obstacles' interiors are forbidden.

Search
------
A* over tangent points: a state is the arrival at a circle along a tangent segment, expanded
along the tangent segments that leave the same circle further on, the same way round, within the
corner's arc. The heuristic (straight distance to the goal) is consistent, so the result is the
**true shortest path** up to the tolerance. Segments and arcs are tested only when their state
reaches the top of the heap, and a circle's candidate successors are gathered from a grid in bands
of growing distance, each band only when a lower bound on what it could offer comes up.

On the wire a plan is a polyline: every wrapped arc is emitted as the polyline circumscribing it
(outside the circle, so the robot never comes closer than ``s`` to the corner it wraps), with steps
of at most ``ARC_STEP`` radians, which makes the path at most :data:`PATH_LENGTH_BOUND` (1e-4)
longer than the true shortest path. Where such a polyline would come closer than ``s`` to a
neighbouring obstacle its steps are refined until it does not.

Threads and budgets
-------------------
The map never changes once built, and the kernel releases the GIL while it works, so queries on
one map run in parallel from several threads. Budgets are deadlines checked inside the kernel,
in preparation too; on expiry :class:`~planner.errors.BudgetExceeded`, never a late answer.

Coordinates are translated to the scene's centre before they reach the kernel, so a scene far from
the origin (1e8 m) plans like the same scene at the origin.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Sequence
from typing import Any

import numpy as np

from .. import _kernel
from ..budget import Budget, seconds_left, timed_out
from ..envelopes import ENVELOPE_KINDS, box_envelope
from ..errors import InvalidEnvironment, NoPath
from ..geometry import TOUCH_TOL, Array, as_points, tolerance
from ..model import Circle, Obstacle, Plan, Point, Robot, Shape, Wait, Workspace

__all__ = [
    "ARC_STEP",
    "PATH_LENGTH_BOUND",
    "StaticMap",
    "prepare",
    "scene_tolerance",
    "shortest_path",
    "path_plan",
]

ARC_STEP: float = _kernel.ARC_STEP
"""Largest angle (radians) of one step of an emitted (circumscribed) arc."""

PATH_LENGTH_BOUND = math.tan(ARC_STEP / 2) / (ARC_STEP / 2) - 1.0
"""Relative extra length of an emitted path over the true shortest path (< 1e-4)."""

POINT_ROBOTS = True
"""The kernel plans ``radius + clearance = 0`` (interiors forbidden, edges and shared corners
allowed), so :func:`planner.plan` hands it robots below the touching tolerance as points."""

STANDING_STEP = math.pi / 4
"""Angle between the standing points :attr:`StaticMap.vertices` offers the timing layer around a
circle (the arcs are circumscribed in steps of this: a few points a corner)."""


class StaticMap:
    """The prepared static obstacles: the kernel's map and what the timing layer asks of it.

    Immutable to its users and safe to share between threads (the kernel keeps a memo of what its
    searches learn of the map, filled safely from any thread: ``docs/visibility.md``). Build it
    with :func:`prepare`. The timing layer
    (:mod:`planner.timing.sipp`) searches over it through :attr:`kernel`, :attr:`origin` and
    :meth:`standing_points`; this module knows nothing of moving obstacles.

    Attributes
    ----------
    envelope:
        ``"exact"`` (the Minkowski sums) or ``"box"`` (the paper's amplified boxes).
    safety:
        ``radius + clearance``, metres.
    tol:
        The geometric tolerance of the scene (``planner.geometry.tolerance`` of its size).
    extent:
        The largest absolute coordinate of the static shapes and the workspace, in the caller's
        frame: their part of :attr:`planner.model.Environment.extent`, which a query then takes
        from here instead of from each of them again (a fleet asks it per robot and per plan).
    workspace:
        The box the robot's centre must stay in, or ``None``.
    vertices:
        ``(n, 2)`` standing points for the timing layer: each circle's arc circumscribed in steps
        of :data:`STANDING_STEP` (its corner itself for a point robot), where free.
    origin:
        The map's frame: the kernel's coordinates are the caller's less ``origin``.
    kernel:
        The compiled map (``planner._kernel.StaticMap``), in the map's frame.
    """

    __slots__ = (
        "envelope",
        "safety",
        "tol",
        "extent",
        "workspace",
        "_kernel",
        "_origin",
        "_origin_xy",
        "_standing",
        "_lock",
    )

    def __init__(
        self,
        kernel: _kernel.StaticMap,
        *,
        envelope: str,
        safety: float,
        tol: float,
        origin: Array,
        workspace: Workspace | None,
        extent: float,
    ) -> None:
        self._kernel = kernel
        self._origin = _frozen(origin)
        self._origin_xy = (float(self._origin[0]), float(self._origin[1]))
        self.envelope = envelope
        self.safety = safety
        self.tol = tol
        self.extent = extent
        self.workspace = workspace
        self._standing: tuple[Array, Array, Array] | None = None
        self._lock = threading.Lock()

    @property
    def vertices(self) -> Array:
        """``(n, 2)`` standing points for the timing layer (see the class docstring)."""
        return self.standing_points()[0]

    @property
    def origin(self) -> Array:
        """The map's frame: the point of the caller's frame that is the kernel's ``(0, 0)``."""
        return self._origin

    @property
    def kernel(self) -> _kernel.StaticMap:
        """The compiled map, in the map's frame (:meth:`to_map`), for the kernel's timing calls."""
        return self._kernel

    def standing_points(self) -> tuple[Array, Array, Array]:
        """The standing points :attr:`vertices` (caller's frame) and, at each, the directions
        ``(n, 2)`` of the circumscribing polyline's incoming and outgoing sides; read-only."""
        # Only the timing layer needs them: computed on first use, once (under a lock; the value
        # never changes afterwards, so readers need none).
        got = self._standing
        if got is None:
            with self._lock:
                got = self._standing
                if got is None:
                    pts, ein, eout = self._kernel.standing_points(STANDING_STEP)
                    got = (as_points(pts + self._origin), _frozen(ein), _frozen(eout))
                    self._standing = got
        return got

    @property
    def nbytes(self) -> int:
        """Bytes the map holds (the kernel's, its memo counted at its budget, plus the standing
        points once computed): what a cache of prepared maps counts against its budget."""
        extra = sum(a.nbytes for a in self._standing) if self._standing is not None else 0
        return int(self._kernel.nbytes) + extra

    @property
    def node_count(self) -> int:
        """Circles a path may wrap (convex corners and circle obstacles)."""
        return int(self._kernel.node_count)

    @property
    def point_mode(self) -> bool:
        """Does the robot plan as a point (``safety`` below the touching tolerance)?"""
        return bool(self._kernel.point_mode)

    def shortest_path(
        self, start: Array | Sequence[float], goal: Array | Sequence[float], budget: Budget | None = None
    ) -> tuple[Array, dict[str, int]]:
        """See :func:`shortest_path`."""
        # Plain floats, not numpy scalars: this is on every query's path (a robot's loop asks a
        # prepared map for paths in a tenth of a millisecond, where each numpy call costs a µs).
        sx, sy = _xy(start)
        gx, gy = _xy(goal)
        stats = {"vertices": self.node_count, "expansions": 0, "visibility_checks": 0}
        if sx == gx and sy == gy:
            if not self.in_workspace((sx, sy)):
                raise NoPath("start or goal lies outside the workspace", point=(sx, sy))
            return as_points([(sx, sy)]), stats
        if math.hypot(gx - sx, gy - sy) <= self.tol:
            # Closer than the tolerance: the search's tangents have no direction there, and the
            # straight step is the answer wherever the two points may stand.
            for p in ((sx, sy), (gx, gy)):
                if not self.in_workspace(p):
                    raise NoPath("start or goal lies outside the workspace", point=p)
            return as_points([(sx, sy), (gx, gy)]), stats
        ox, oy = self._origin_xy
        try:
            status, pts, _, expansions, pushes, checks = self._kernel.shortest_path(
                sx - ox, sy - oy, gx - ox, gy - oy, seconds_left(budget)
            )
        except _kernel.KernelTimeout:
            raise timed_out(budget) from None
        stats.update(expansions=int(expansions), pushes=int(pushes), visibility_checks=int(checks))
        if status == 3:
            raise NoPath("start or goal lies outside the workspace", point=(sx, sy))
        if status != 0:
            raise NoPath("the goal cannot be reached: every way is blocked by obstacles", point=(gx, gy))
        out: Array = pts  # the kernel's own new array: moved back to the caller's frame in place
        out += self._origin
        out[0] = sx, sy  # exactly the given points, whatever the translation rounded
        out[-1] = gx, gy
        out.setflags(write=False)
        return out, stats

    def in_workspace(self, p: Array | Sequence[float]) -> bool:
        """Is ``p`` inside the workspace (within ``tol``), or is there none?"""
        return self.workspace is None or self.workspace.contains(np.asarray(p, dtype=np.float64), self.tol)

    def point_free(self, p: Array | Sequence[float]) -> bool:
        """Is ``p`` at least ``safety`` from every obstacle (touching allowed) and in the workspace?"""
        q = np.asarray(p, dtype=np.float64).reshape(1, 2) - self._origin
        return bool(self._kernel.points_free(q)[0])

    def clear_of_obstacles(self, p: Point) -> bool:
        """Is every static obstacle at least ``safety`` from ``p`` (inside one, the distance is
        0)? The kernel's exact distance to the shapes themselves, capped at ``safety``; such a
        start or goal :func:`planner.checks.check_environment` need not measure against them
        (``ends_clear``). ``False`` whenever this map cannot tell: the paper's boxes (its shapes
        are not the obstacles) or a robot planned as a point (every distance is at least 0).
        """
        s = self.safety
        if self.envelope != "exact" or not s >= TOUCH_TOL:
            return False
        ox, oy = self._origin_xy
        return bool(self._kernel.clearance(float(p[0]) - ox, float(p[1]) - oy, s) >= s)

    def segment_free(self, a: Array | Sequence[float], b: Array | Sequence[float]) -> bool:
        """Is segment ``a b`` free: at least ``safety`` from every obstacle, inside the workspace?

        An end that itself touches an obstacle (closer than ``safety`` by less than the touching
        tolerance) may leave along a segment that keeps its own clearance.
        """
        pa = np.asarray(a, dtype=np.float64).reshape(1, 2)
        pb = np.asarray(b, dtype=np.float64).reshape(1, 2)
        thr = min(self._threshold(pa[0]), self._threshold(pb[0]))
        return bool(self._kernel.segments_free(pa - self._origin, pb - self._origin, thr)[0])

    # --- the map's frame ------------------------------------------------------------------------

    def to_map(self, points: Array) -> Array:
        """``(n, 2)`` points in the map's frame (what the kernel's timing calls take)."""
        return np.ascontiguousarray(np.asarray(points, dtype=np.float64).reshape(-1, 2) - self._origin)

    def from_map_rows(self, rows: Array) -> Array:
        """Timed rows ``(m, 3)`` from the map's frame back to the caller's (read-only)."""
        out = np.array(rows, dtype=np.float64).reshape(-1, 3)
        out[:, :2] += self._origin
        out.setflags(write=False)
        return out

    def from_map_waits(self, waits: tuple[Wait, ...]) -> tuple[Wait, ...]:
        """Waits from the map's frame back to the caller's."""
        ox, oy = float(self._origin[0]), float(self._origin[1])
        return tuple(
            Wait((w.position[0] + ox, w.position[1] + oy), w.t_start, w.duration, w.obstacle_id)
            for w in waits
        )

    # --- helpers ------------------------------------------------------------------------------

    def _threshold(self, p: Array) -> float:
        need = float(self._kernel.need)
        if self.point_mode:
            return need
        q = p - self._origin
        return min(need, float(self._kernel.clearance(float(q[0]), float(q[1]), self.safety)) - self.tol)


def _xy(p: Array | Sequence[float]) -> tuple[float, float]:
    """A point as two floats (a tuple's or a 2-vector's directly, without a new array)."""
    if isinstance(p, tuple) and len(p) == 2:
        return float(p[0]), float(p[1])
    if isinstance(p, np.ndarray) and p.shape == (2,):
        x, y = p.tolist()
        return float(x), float(y)
    a = np.asarray(p, dtype=np.float64).reshape(2)
    return float(a[0]), float(a[1])


def _frozen(a: Array) -> Array:
    out = np.ascontiguousarray(a, dtype=np.float64)
    out.setflags(write=False)
    return out


def _scene_frame(shapes: Sequence[Shape], workspace: Workspace | None) -> tuple[float, Array]:
    """The scene's tolerance and centre (of the bounding box of its shapes and workspace).

    The tolerance is :func:`planner.geometry.tolerance` of the scene's *size* (the box's larger
    side), not of its largest coordinate: coordinates reach the kernel relative to the centre, so
    a small scene far from the origin keeps a tolerance relative to its own features.
    """
    _, vertices, centres, radii = _gathered(shapes)
    return _frame(vertices, centres, radii, workspace)


def _gathered(shapes: Sequence[Shape]) -> tuple[list[Array], Array | None, Array, Array]:
    """The polygons' vertex arrays, all of them in one array (``None`` without polygons), and the
    discs' centres ``(n, 2)`` and radii ``(n,)``: one array each, not one per shape."""
    rings = [sh.vertices for sh in shapes if not isinstance(sh, Circle)]
    discs = [sh for sh in shapes if isinstance(sh, Circle)]
    centres = np.array([d.center for d in discs], dtype=np.float64).reshape(-1, 2)
    radii = np.array([d.radius for d in discs], dtype=np.float64)
    return rings, (np.concatenate(rings) if rings else None), centres, radii


def _frame(
    vertices: Array | None, centres: Array, radii: Array, workspace: Workspace | None
) -> tuple[float, Array]:
    """:func:`_scene_frame` of :func:`_gathered` shapes: one reduction per kind of shape, and
    the few boxes that gives combined as floats (a fleet prepares a map per robot size)."""
    boxes: list[tuple[float, float, float, float]] = []
    if vertices is not None:
        (vx0, vy0), (vx1, vy1) = vertices.min(axis=0).tolist(), vertices.max(axis=0).tolist()
        boxes.append((vx0, vy0, vx1, vy1))
    if len(radii):
        r = radii[:, None]
        (cx0, cy0), (cx1, cy1) = (centres - r).min(axis=0).tolist(), (centres + r).max(axis=0).tolist()
        boxes.append((cx0, cy0, cx1, cy1))
    if workspace is not None:
        boxes.append((workspace.min_x, workspace.min_y, workspace.max_x, workspace.max_y))
    if not boxes:
        return tolerance(1.0), np.zeros(2)
    x0, y0 = min(b[0] for b in boxes), min(b[1] for b in boxes)
    x1, y1 = max(b[2] for b in boxes), max(b[3] for b in boxes)
    return tolerance(max(x1 - x0, y1 - y0)), np.array([0.5 * (x0 + x1), 0.5 * (y0 + y1)])


def scene_tolerance(shapes: Sequence[Shape], workspace: Workspace | None) -> float:
    """The scene's tolerance (see :func:`_scene_frame`)."""
    return _scene_frame(shapes, workspace)[0]


def prepare(
    obstacles: Sequence[Obstacle],
    robot: Robot,
    *,
    envelope: str = "exact",
    workspace: Workspace | None = None,
    budget: Budget | None = None,
    memo_bytes: int | None = None,
    reach_from: int | None = None,
) -> StaticMap:
    """Prepare the static obstacles for many shortest-path queries.

    Parameters
    ----------
    obstacles:
        The obstacles; moving ones are ignored.
    robot:
        The robot (only ``radius + clearance`` matters).
    envelope:
        ``"exact"`` (default): the obstacles grown by ``radius + clearance`` exactly; ``"box"``:
        the paper's amplified bounding boxes, on which the robot then plans as a point.
    workspace:
        The box the robot's centre must stay in, or ``None``.
    budget:
        A deadline, checked inside the kernel while it builds the map.
    memo_bytes:
        What the map may keep of its queries' work for later ones (the tangents between its
        circles and which of them are free: the map's alone, never a query's): ``None`` for 64
        times the map itself, between 1 and 32 MiB; 0 keeps nothing. Counted in
        :attr:`StaticMap.nbytes` at that most; a query's result never depends on it.
    reach_from:
        How many circles a band of the search's node grid must hold before the search bounds, by
        direction, how far a free tangent can run from a circle and drops those that cannot be
        free (docs/visibility.md): ``None`` for the kernel's default, 0 for every band. A tuning
        knob only: a query's result never depends on it.

    Raises
    ------
    InvalidEnvironment
        Unknown envelope kind.
    BudgetExceeded
    """
    if envelope not in ENVELOPE_KINDS:
        raise InvalidEnvironment(f"unknown envelope {envelope!r}", field="planner.envelope")
    shapes = tuple(o.shape for o in obstacles if not o.is_moving)
    # The shapes' coordinates gathered once: the scene's frame and the kernel's input.
    rings, vertices, centres, radii = _gathered(shapes)
    tol, origin = _frame(vertices, centres, radii, workspace)
    safety = robot.safety
    if envelope == "box":
        polygons = [box_envelope(sh, safety) for sh in shapes]
        verts = np.vstack(polygons) - origin if polygons else np.zeros((0, 2))
        discs = np.zeros((0, 3))
    else:
        polygons = rings
        verts = vertices - origin if vertices is not None else np.zeros((0, 2))
        discs = np.column_stack((centres - origin, radii))
    # Below the touching tolerance the robot plans as a point (and on boxes, which already hold
    # the safety distance, always).
    kernel_safety = 0.0 if envelope == "box" or safety < TOUCH_TOL else safety
    offsets = np.zeros(len(polygons) + 1, dtype=np.int32)
    np.cumsum(np.fromiter((len(p) for p in polygons), dtype=np.int32, count=len(polygons)), out=offsets[1:])
    ws = None
    if workspace is not None:
        ws = (
            workspace.min_x - origin[0],
            workspace.min_y - origin[1],
            workspace.max_x - origin[0],
            workspace.max_y - origin[1],
        )
    try:
        kernel = _kernel.StaticMap.build(
            np.ascontiguousarray(verts, dtype=np.float64),
            offsets,
            np.ascontiguousarray(discs, dtype=np.float64),
            kernel_safety,
            tol,
            ws,
            seconds_left(budget),
            -1 if memo_bytes is None else max(0, int(memo_bytes)),
            -1 if reach_from is None else max(0, int(reach_from)),
        )
    except _kernel.KernelTimeout:
        raise timed_out(budget) from None
    # the largest absolute coordinate: each shape's extent, from the gathered arrays
    extent = float(np.abs(vertices).max()) if vertices is not None else 0.0
    if len(radii):
        extent = max(extent, float((np.abs(centres).max(axis=1) + radii).max()))
    if workspace is not None:
        extent = max(
            extent, abs(workspace.min_x), abs(workspace.min_y), abs(workspace.max_x), abs(workspace.max_y)
        )
    return StaticMap(
        kernel,
        envelope=envelope,
        safety=safety,
        tol=tol,
        origin=origin,
        workspace=workspace,
        extent=float(extent),
    )


def shortest_path(
    m: StaticMap,
    start: Array | Sequence[float],
    goal: Array | Sequence[float],
    *,
    budget: Budget | None = None,
) -> tuple[Array, dict[str, int]]:
    """Shortest path from ``start`` to ``goal`` around the prepared obstacles.

    Returns
    -------
    points, stats
        ``(k, 2)`` path points from start to goal (``k >= 2``, or ``1`` when start equals goal),
        arcs circumscribed; stats ``vertices`` (circles), ``expansions``, ``pushes``,
        ``visibility_checks``.

    Raises
    ------
    NoPath
        The goal cannot be reached (walled in, or start or goal outside the workspace).
    BudgetExceeded
    """
    return m.shortest_path(start, goal, budget)


def path_plan(path: Array, speed: float, *, envelope: str, stats: dict[str, Any] | None = None) -> Plan:
    """A static :class:`Plan` that drives ``path`` ``(k, 2)`` at ``speed`` without waits."""
    pts = np.asarray(path, dtype=np.float64).reshape(-1, 2)
    if len(pts) == 1:
        pts = np.vstack((pts, pts))
    d = pts[1:] - pts[:-1]
    steps = np.hypot(d[:, 0], d[:, 1])
    waypoints = np.empty((len(pts), 3))
    waypoints[:, :2] = pts
    waypoints[0, 2] = 0.0
    np.cumsum(steps, out=waypoints[1:, 2])
    waypoints[:, 2] /= speed
    waypoints.setflags(write=False)
    length = float(steps.sum())
    return Plan(
        waypoints=waypoints,
        waits=(),
        algorithm="visibility",
        envelope=envelope,
        lower_bound=length / speed,
        stats=dict(stats or {}),
    )
