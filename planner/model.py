"""Immutable value types of the planner: robot, workspace, shapes, obstacles, environment, plan.

All coordinates are metres, times seconds, speeds m/s. Arrays are float64 and read-only; polygons
are stored counter-clockwise. Shapes are given where they are at time 0; a moving obstacle carries a
:class:`~planner.motion.Trajectory` of translations.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from .geometry import (
    Array,
    as_points,
    ensure_ccw,
    point_in_polygon,
    point_segment_distance,
    polygon_centroid,
    polyline_length,
    ring_signed_areas,
    signed_area,
)
from .motion import Trajectory

__all__ = [
    "Point",
    "Robot",
    "Workspace",
    "Circle",
    "Polygon",
    "Shape",
    "Obstacle",
    "Environment",
    "Segment",
    "Wait",
    "Alternative",
    "Plan",
    "rectangle",
    "polygon",
    "polygons",
]

Point = tuple[float, float]


@dataclass(frozen=True, slots=True)
class Robot:
    """A disc robot of ``radius`` that keeps ``clearance`` extra distance and moves at ``speed``."""

    radius: float
    clearance: float
    speed: float

    @property
    def safety(self) -> float:
        """The distance its centre must keep from every obstacle: ``radius + clearance``."""
        return self.radius + self.clearance


@dataclass(frozen=True, slots=True)
class Workspace:
    """Axis-aligned box that bounds the robot's centre."""

    min_x: float
    min_y: float
    max_x: float
    max_y: float

    def contains(self, p: Array | Point, tol: float = 0.0) -> bool:
        """Is ``p`` inside (within ``tol``)?"""
        x, y = float(p[0]), float(p[1])
        return self.min_x - tol <= x <= self.max_x + tol and self.min_y - tol <= y <= self.max_y + tol


@dataclass(frozen=True, slots=True, eq=False)
class Circle:
    """A disc of ``radius`` around ``center``."""

    center: Array
    radius: float
    kind: str = "circle"

    def __post_init__(self) -> None:
        center = np.array(self.center, dtype=np.float64).reshape(2)
        center.setflags(write=False)
        object.__setattr__(self, "center", center)
        object.__setattr__(self, "radius", float(self.radius))

    @property
    def centroid(self) -> Array:
        return self.center

    @property
    def extent(self) -> float:
        """Largest absolute coordinate of the disc."""
        return max(abs(float(self.center[0])), abs(float(self.center[1]))) + self.radius

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        cx, cy = float(self.center[0]), float(self.center[1])
        r = self.radius
        return (cx - r, cy - r, cx + r, cy + r)

    def distance(self, p: Array) -> Array:
        """Distance from points ``p`` ``(..., 2)`` to the disc (0 inside)."""
        return np.asarray(np.maximum(np.hypot(*(np.asarray(p) - self.center).T).T - self.radius, 0.0))


@dataclass(frozen=True, slots=True, eq=False)
class Polygon:
    """A simple polygon, counter-clockwise, not closed. ``kind`` is ``"rectangle"`` or ``"polygon"``."""

    vertices: Array
    kind: str = "polygon"
    _bounds: tuple[float, float, float, float] = field(
        default=(0.0, 0.0, 0.0, 0.0), init=False, repr=False, compare=False
    )
    _extent: float = field(default=0.0, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        # Copy, freeze and orient counter-clockwise: envelopes' outward normals rely on it.
        v = ensure_ccw(self.vertices)
        object.__setattr__(self, "vertices", v)
        if len(v):
            (x0, y0), (x1, y1) = v.min(axis=0).tolist(), v.max(axis=0).tolist()
            object.__setattr__(self, "_bounds", (x0, y0, x1, y1))
            object.__setattr__(self, "_extent", max(abs(x0), abs(y0), abs(x1), abs(y1)))

    @property
    def extent(self) -> float:
        """Largest absolute coordinate of the polygon (kept: every environment holding it asks)."""
        return self._extent

    @property
    def centroid(self) -> Array:
        return polygon_centroid(self.vertices)

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """``(min_x, min_y, max_x, max_y)`` (kept, as the extent: fleets and refuges ask often)."""
        return self._bounds

    @property
    def area(self) -> float:
        return signed_area(self.vertices)

    def distance(self, p: Array) -> Array:
        """Distance from points ``p`` ``(..., 2)`` to the polygon (0 inside)."""
        p = np.asarray(p, dtype=np.float64)
        a = self.vertices
        b = np.roll(a, -1, axis=0)
        d = point_segment_distance(p[..., None, :], a, b).min(axis=-1)
        return np.asarray(np.where(point_in_polygon(p, a), 0.0, d))


Shape = Circle | Polygon


def rectangle(min_corner: Point, max_corner: Point) -> Polygon:
    """An axis-aligned rectangle as a counter-clockwise :class:`Polygon`."""
    (x0, y0), (x1, y1) = min_corner, max_corner
    return Polygon(np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], dtype=np.float64), kind="rectangle")


def polygon(points: Array | Sequence[Sequence[float]]) -> Polygon:
    """A :class:`Polygon` from points in either orientation."""
    return Polygon(np.asarray(points, dtype=np.float64))


def polygons(rings: Sequence[Sequence[Sequence[float]]], kinds: Sequence[str]) -> list[Polygon]:
    """Many :class:`Polygon` at once, each exactly what ``Polygon(ring, kind=kind)`` would be.

    One array conversion and one orientation test for all rings together, rather than a handful of
    numpy calls per polygon: a request's polygons are mostly a few vertices each, where numpy's
    per-call overhead is the whole cost. The vertices of the polygons are read-only views of one
    new array (so, as for a single polygon, a copy of the caller's values).

    >>> [p.vertices.tolist() for p in polygons([[(0, 0), (0, 1), (1, 0)]], ["polygon"])]
    [[[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]]]
    """
    if len(kinds) != len(rings):
        raise ValueError(f"{len(rings)} rings but {len(kinds)} kinds")
    counts = np.fromiter((len(r) for r in rings), dtype=np.int64, count=len(rings))
    coords = np.array([p for r in rings for p in r], dtype=np.float64).reshape(-1, 2)
    ends = np.cumsum(counts).tolist()
    starts = [e - c for e, c in zip(ends, counts.tolist(), strict=True)]
    for k in np.flatnonzero(~(ring_signed_areas(coords, counts) > 0)).tolist():
        coords[starts[k] : ends[k]] = coords[starts[k] : ends[k]][::-1].copy()
    coords.setflags(write=False)
    nonempty = counts > 0
    box = np.zeros((len(rings), 4))  # min_x, min_y, max_x, max_y of each ring
    if len(coords):
        at = np.asarray(starts)[nonempty]
        box[nonempty, :2] = np.minimum.reduceat(coords, at, axis=0)
        box[nonempty, 2:] = np.maximum.reduceat(coords, at, axis=0)
    reach = np.abs(box).max(axis=1)
    out = []
    for s, e, kind, far, bounds in zip(starts, ends, kinds, reach.tolist(), box.tolist(), strict=True):
        shape = object.__new__(Polygon)  # already copied, oriented and frozen: skip __post_init__
        object.__setattr__(shape, "vertices", coords[s:e])
        object.__setattr__(shape, "kind", kind)
        object.__setattr__(shape, "_bounds", tuple(bounds))
        object.__setattr__(shape, "_extent", far)
        out.append(shape)
    return out


@dataclass(frozen=True, slots=True, eq=False)
class Obstacle:
    """An obstacle: its ``shape`` at time 0 and, if it moves, its ``trajectory`` of translations."""

    id: str
    shape: Shape
    trajectory: Trajectory | None = None

    @property
    def is_moving(self) -> bool:
        return self.trajectory is not None

    def shape_at(self, t: float) -> Shape:
        """The shape where it is at time ``t``."""
        if self.trajectory is None:
            return self.shape
        off = self.trajectory.offset_at(t)
        if isinstance(self.shape, Circle):
            return Circle(as_points(self.shape.center + off)[0], self.shape.radius)
        return Polygon(as_points(self.shape.vertices + off), kind=self.shape.kind)


@dataclass(frozen=True, slots=True, eq=False)
class Environment:
    """One planning problem: robot, start, goal, obstacles, optional workspace."""

    robot: Robot
    start: Point
    goal: Point
    obstacles: tuple[Obstacle, ...] = ()
    workspace: Workspace | None = None
    _extent: float | None = field(default=None, init=False, repr=False, compare=False)
    _static: tuple[Obstacle, ...] | None = field(default=None, init=False, repr=False, compare=False)
    _moving: tuple[Obstacle, ...] | None = field(default=None, init=False, repr=False, compare=False)

    # Each split is made once per environment (the planners ask on every step), and only the one
    # asked for: a fleet's environments hold a thousand static obstacles and a few dozen moving.
    @property
    def static_obstacles(self) -> tuple[Obstacle, ...]:
        got = self._static
        if got is None:
            got = tuple(o for o in self.obstacles if not o.is_moving)
            object.__setattr__(self, "_static", got)
        return got

    @property
    def moving_obstacles(self) -> tuple[Obstacle, ...]:
        got = self._moving
        if got is None:
            got = tuple(o for o in self.obstacles if o.is_moving)
            object.__setattr__(self, "_moving", got)
        return got

    @property
    def extent(self) -> float:
        """Largest absolute coordinate in the scene (for :func:`planner.geometry.tolerance`).

        Computed once per environment (every query of the planners asks for it), from each
        shape's own extent (a polygon keeps it): a fleet builds an environment per robot over the
        same thousand obstacles, and a reduction over all their vertices cost milliseconds each.
        """
        got = self._extent
        if got is not None:
            return got
        values = [abs(self.start[0]), abs(self.start[1]), abs(self.goal[0]), abs(self.goal[1])]
        if self.workspace is not None:
            w = self.workspace
            values += [abs(w.min_x), abs(w.min_y), abs(w.max_x), abs(w.max_y)]
        values.extend(o.shape.extent for o in self.obstacles)
        got = float(max(values))
        object.__setattr__(self, "_extent", got)
        return got


@dataclass(frozen=True, slots=True)
class Segment:
    """A straight move at robot speed from ``start`` to ``end`` during ``[t_start, t_end]``."""

    start: Point
    end: Point
    t_start: float
    t_end: float
    length: float


@dataclass(frozen=True, slots=True)
class Wait:
    """The robot stands at ``position`` from ``t_start`` for ``duration`` seconds.

    ``obstacle_id`` names the moving obstacle it waits for, where one is to blame.
    """

    position: Point
    t_start: float
    duration: float
    obstacle_id: str | None = None


@dataclass(frozen=True, slots=True)
class Alternative:
    """One alternative path the planner considered (the paper's "alternate valid paths")."""

    points: tuple[Point, ...]
    length: float


@dataclass(frozen=True, slots=True, eq=False)
class Plan:
    """A timed plan.

    ``waypoints`` is ``(n, 3)``: ``x, y, t``. Between consecutive waypoints the robot either moves
    straight at exactly robot speed or, when the two share a position, waits. Segments, waits,
    length and duration are derived from it; ``waits`` keeps the obstacle each wait is for.
    """

    waypoints: Array
    waits: tuple[Wait, ...]
    algorithm: str
    envelope: str
    compute_ms: float = 0.0
    alternatives: tuple[Alternative, ...] = ()
    lower_bound: float | None = None
    stats: Mapping[str, int] = field(default_factory=dict)

    @property
    def segments(self) -> tuple[Segment, ...]:
        rows, moves = self.rows_and_moves()
        return tuple(
            Segment((rows[i][0], rows[i][1]), (rows[i + 1][0], rows[i + 1][1]), rows[i][2], rows[i + 1][2], d)
            for i, d in moves
        )

    def rows_and_moves(self) -> tuple[list[list[float]], list[tuple[int, float]]]:
        """The waypoints as Python floats, and ``(i, length)`` of each move (from row ``i`` to
        ``i + 1``, of non-zero length): what :attr:`segments` and a plan document are made of, with
        one conversion from numpy for all values (a ``float()`` per value costs more)."""
        rows, moves, _ = self.rows_moves_and_length()
        return rows, moves

    def rows_moves_and_length(self) -> tuple[list[list[float]], list[tuple[int, float]], float]:
        """:meth:`rows_and_moves` and :attr:`length` from one pass over the waypoints (a plan
        document needs all three; the same values as each alone)."""
        w = np.asarray(self.waypoints, dtype=np.float64)
        rows: list[list[float]] = w.tolist()
        if len(w) < 2:
            return rows, [], 0.0
        d = w[1:, :2] - w[:-1, :2]
        lengths = np.hypot(d[:, 0], d[:, 1])
        moving = np.flatnonzero(lengths > 0)
        return rows, list(zip(moving.tolist(), lengths[moving].tolist(), strict=True)), float(lengths.sum())

    @property
    def length(self) -> float:
        return polyline_length(self.waypoints[:, :2]) if len(self.waypoints) else 0.0

    @property
    def duration(self) -> float:
        """Arrival time at the goal, in seconds from the start."""
        return float(self.waypoints[-1, 2]) if len(self.waypoints) else 0.0
