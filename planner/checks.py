"""Checks every planner makes before planning: the environment's topology and blocked endpoints.

Structure (finite numbers, positive sizes, unique ids) is the wire schema's job; what needs
geometry is checked here and raised as a typed error naming the obstacle and the field:

- the workspace is non-empty, start and goal lie inside it;
- every polygon is simple (no self-intersection) with a non-zero area, and not closed and without
  a repeated vertex (consecutive equal points, the last point equal to the first): the format
  calls such a ring invalid, and the envelopes' offset curves need a non-zero edge everywhere;
- the start keeps ``radius + clearance`` from every obstacle at time 0 (``StartBlocked``), the goal
  from every *static* obstacle (``GoalBlocked``); the format's 1e-6 m touching tolerance applies.

"Blocked" is measured with the *signed* distance to an obstacle (negative inside, minus the depth
to its boundary): a point is blocked when it is strictly closer than ``radius + clearance`` by more
than the touching tolerance. For a robot of size ``s >= 1e-6`` m that is the plain distance rule;
for a point robot (``s = 0``, and any ``s`` below the tolerance, which behaves like one) it means
strictly inside an obstacle's interior, deeper than the tolerance — so a start or goal on an edge or
a vertex is not blocked.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import shapely
from numpy.typing import NDArray

from .errors import GoalBlocked, InvalidEnvironment, StartBlocked
from .geometry import TOUCH_TOL
from .model import Circle, Environment, Obstacle, Polygon

__all__ = ["StaticShapes", "check_environment"]


def _how_far(signed: float) -> str:
    return f"{signed:.6g} m from" if signed >= 0 else f"{-signed:.6g} m deep inside"


@dataclass(frozen=True, eq=False)
class StaticShapes:
    """The static obstacles of an environment as :func:`check_environment` found them valid, with
    their GEOS geometries built: what it needs of them again for each query sharing the static part.

    ``kinds`` has ``"polygon"`` or ``"circle"`` for each static obstacle, in order; ``rings`` and
    ``boundaries`` are the polygons' (shapely arrays, in order). Circles need nothing built.
    """

    kinds: tuple[str, ...]
    rings: NDArray[np.object_]
    boundaries: NDArray[np.object_]

    @cached_property
    def index(self) -> shapely.STRtree:
        """A tree of the polygons, built on the first query that shares them: a query then measures
        only those near its start and goal (a thousand polygons cost 4 ms to measure, the tree's
        lookup some microseconds). Built twice at worst, by two threads at once: harmless."""
        return shapely.STRtree(self.rings)

    @property
    def nbytes(self) -> int:
        """An estimate of the memory held: each coordinate twice (ring and boundary), plus a few
        hundred bytes per GEOS geometry (and its place in the tree)."""
        vertices = int(shapely.get_num_coordinates(self.rings).sum()) if len(self.rings) else 0
        return 2 * 16 * vertices + 500 * len(self.rings) + 8 * len(self.kinds)


def check_environment(
    env: Environment, *, static: StaticShapes | None = None, ends_clear: bool = False
) -> StaticShapes:
    """Raise the first problem found in ``env``; when it can be planned in, return its static shapes.

    ``static`` is what this function returned for an environment with the same static part (kept
    with a prepared map, :class:`planner.Prepared`; the caller vouches that the static part is the
    same): those shapes are then not checked or built again. The workspace, the moving obstacles
    and the start and goal are checked always. The first problem is the same either way, since an
    environment whose static shapes have one never returns them.

    ``ends_clear`` (with ``static`` only): the caller has measured that nothing of the static part
    comes within ``radius + clearance`` of the start or the goal (:func:`planner.plan` asks its
    prepared map's kernel, in microseconds), so they are measured against the moving obstacles
    alone. Neither end can then be blocked by a static obstacle, so the outcome is the same.

    Raises
    ------
    InvalidEnvironment, StartBlocked, GoalBlocked
    ValueError
        ``static`` has another number or kind of static obstacles than ``env``.
    """
    robot = env.robot
    if not (robot.radius >= 0 and robot.clearance >= 0 and robot.speed > 0):
        raise InvalidEnvironment("robot speed must be > 0, radius and clearance >= 0", field="robot")
    ws = env.workspace
    if ws is not None:
        if not (ws.min_x < ws.max_x and ws.min_y < ws.max_y):
            raise InvalidEnvironment("workspace min must be below max on both axes", field="workspace")
        for name, p in (("start", env.start), ("goal", env.goal)):
            if not ws.contains(p):
                raise InvalidEnvironment(f"{name} {p} lies outside the workspace", field=name, point=p)
    if static is not None and ends_clear and not any(o.trajectory is not None for o in env.obstacles):
        # Nothing this query adds needs measuring: a robot's loop on a prepared static map.
        if _static_kinds(env) != static.kinds:
            raise ValueError("the static shapes given are not those of this environment's static part")
        return static
    polygons: list[tuple[int, Obstacle]] = []
    circles: list[tuple[int, Obstacle]] = []
    for i, o in enumerate(env.obstacles):
        (circles if isinstance(o.shape, Circle) else polygons).append((i, o))
    if static is None:
        rings = _check_polygons(polygons)
        _check_circles(circles)
        boundaries = shapely.boundary(rings)
        still = np.array([o.trajectory is None for _, o in polygons], dtype=bool)
        static = StaticShapes(_static_kinds(env), rings[still], boundaries[still])
    else:
        if _static_kinds(env) != static.kinds:
            raise ValueError("the static shapes given are not those of this environment's static part")
        moving = [k for k, (_, o) in enumerate(polygons) if o.trajectory is not None]
        rings = np.empty(len(polygons), dtype=object)
        boundaries = np.empty(len(polygons), dtype=object)
        still = np.ones(len(polygons), dtype=bool)
        still[moving] = False
        rings[still], boundaries[still] = static.rings, static.boundaries
        if moving:
            rings[moving], boundaries[moving] = _moving_rings([polygons[k] for k in moving])
        _check_circles([(i, o) for i, o in circles if o.trajectory is not None])
        # Only polygons within reach of the start or goal can block them: the moving ones, and
        # the static ones the tree finds within radius + clearance (touching or containing).
        near = ~still
        ends = None
        if len(static.rings) and not ends_clear:
            ends = shapely.points([env.start, env.goal])
            hits = static.index.query(ends, predicate="dwithin", distance=robot.safety)[1]
            near[np.flatnonzero(still)[hits]] = True
        if ends_clear:
            circles = [(i, o) for i, o in circles if o.trajectory is not None]
        if near.any() or circles:
            _check_ends(env, _signed_distances(env, polygons, circles, rings, boundaries, near, ends))
        return static
    if env.obstacles:
        _check_ends(env, _signed_distances(env, polygons, circles, rings, boundaries))
    return static


def _static_kinds(env: Environment) -> tuple[str, ...]:
    return tuple("circle" if isinstance(o.shape, Circle) else "polygon" for o in env.static_obstacles)


def _check_circles(circles: list[tuple[int, Obstacle]]) -> None:
    for i, obstacle in circles:
        assert isinstance(obstacle.shape, Circle)
        if not obstacle.shape.radius > 0:
            raise InvalidEnvironment(
                f"obstacle {obstacle.id!r} has a non-positive radius",
                obstacle_id=obstacle.id,
                field=f"obstacles[{i}].shape.radius",
            )


def _check_ends(env: Environment, distances: NDArray[np.float64]) -> None:
    """Raise for the first obstacle the start is too close to, then for the goal's (static ones)."""
    robot = env.robot
    limit = robot.safety - TOUCH_TOL
    blocked = np.flatnonzero(distances[:, 0] < limit)
    if len(blocked):
        k = int(blocked[0])
        obstacle, d = env.obstacles[k], float(distances[k, 0])
        raise StartBlocked(
            f"start is {_how_far(d)} obstacle {obstacle.id!r}, closer than "
            f"radius + clearance = {robot.safety:g} m",
            obstacle_id=obstacle.id,
            point=env.start,
            field="start",
        )
    for k in np.flatnonzero(distances[:, 1] < limit).tolist():
        obstacle, d = env.obstacles[k], float(distances[k, 1])
        if not obstacle.is_moving:
            raise GoalBlocked(
                f"goal is {_how_far(d)} obstacle {obstacle.id!r}, closer than "
                f"radius + clearance = {robot.safety:g} m",
                obstacle_id=obstacle.id,
                point=env.goal,
                field="goal",
            )


_RINGS: dict[bytes, tuple[shapely.Polygon, shapely.Geometry]] = {}
"""Small moving polygons found valid, by their vertices' bytes: their GEOS ring and boundary."""

_RINGS_MAX = 1024
"""Entries :data:`_RINGS` holds at most (then it starts again): a few MB."""

_RING_MAX_VERTICES = 64
"""Polygons larger than this are checked every time (a big one costs more to keep than to check)."""


def _moving_rings(polygons: list[tuple[int, Obstacle]]) -> tuple[NDArray[np.object_], NDArray[np.object_]]:
    """The moving polygons' GEOS rings and boundaries, as :func:`_check_polygons` checks them, each
    small one checked once per process: a robot's loop sends the same moving shapes with every
    request (only their motions change), and GEOS and the numpy around it cost 0.26 ms a query for
    paper-dynamic's four quadrilaterals.

    Only valid polygons are kept, so the first problem raised is the same as without the memo.
    Dictionary reads and writes are atomic under the GIL; two threads at worst check a polygon twice.
    """
    rings = np.empty(len(polygons), dtype=object)
    boundaries = np.empty(len(polygons), dtype=object)
    keys: list[bytes | None] = []
    todo: list[int] = []
    for k, (_, o) in enumerate(polygons):
        v = o.shape.vertices if isinstance(o.shape, Polygon) else None
        key = v.tobytes() if v is not None and len(v) <= _RING_MAX_VERTICES else None
        hit = _RINGS.get(key) if key is not None else None
        keys.append(key)
        if hit is None:
            todo.append(k)
        else:
            rings[k], boundaries[k] = hit
    if todo:
        checked = _check_polygons([polygons[k] for k in todo])
        edges = shapely.boundary(checked)
        rings[todo], boundaries[todo] = checked, edges
        if len(_RINGS) + len(todo) > _RINGS_MAX:
            _RINGS.clear()
        for k, ring, edge in zip(todo, checked, edges, strict=True):
            key = keys[k]
            if key is not None:
                _RINGS[key] = (ring, edge)
    return rings, boundaries


def _check_polygons(polygons: list[tuple[int, Obstacle]]) -> NDArray[np.object_]:
    """Raise for the first polygon that repeats a vertex, is not simple or has no area; else
    return them as GEOS polygons (a shapely array, in order)."""
    if not polygons:
        return np.empty(0, dtype=object)
    vertices = [o.shape.vertices for _, o in polygons if isinstance(o.shape, Polygon)]
    counts = np.fromiter((len(v) for v in vertices), dtype=np.int64, count=len(vertices))
    coords = np.concatenate(vertices)
    _check_distinct_vertices(polygons, coords, counts)
    # One vectorised GEOS call for all polygons: per-obstacle shapely objects cost ~0.1 ms each.
    index = np.repeat(np.arange(len(polygons)), counts)
    rings = shapely.polygons(shapely.linearrings(coords, indices=index))
    bad = ~shapely.is_valid(rings) | (shapely.area(rings) <= 0)
    if bad.any():
        k = int(np.argmax(bad))
        i, obstacle = polygons[k]
        raise InvalidEnvironment(
            f"obstacle {obstacle.id!r} is not a simple polygon ({shapely.is_valid_reason(rings[k])})",
            obstacle_id=obstacle.id,
            field=f"obstacles[{i}].shape.points",
        )
    return np.asarray(rings, dtype=object)


def _signed_distances(
    env: Environment,
    polygons: list[tuple[int, Obstacle]],
    circles: list[tuple[int, Obstacle]],
    rings: NDArray[np.object_],
    boundaries: NDArray[np.object_],
    near: NDArray[np.bool_] | None = None,
    ends: NDArray[np.object_] | None = None,
) -> NDArray[np.float64]:
    """``(len(env.obstacles), 2)``: the signed distance of the start and the goal to each obstacle
    (outside, the distance; inside, minus the distance to the boundary); ``rings`` and
    ``boundaries`` are the ``polygons``' GEOS geometries. ``near``: measure only these polygons
    (the others are known to be farther than radius + clearance: infinity); ``ends``: the start
    and goal as GEOS points, when the caller has them. An obstacle in neither list, or not
    ``near``, is infinitely far."""
    distances = np.full((len(env.obstacles), 2), np.inf)
    rows = np.array([i for i, _ in polygons], dtype=np.intp)
    if near is not None:
        rows, rings, boundaries = rows[near], rings[near], boundaries[near]
    if len(rows):
        points = shapely.points([env.start, env.goal]) if ends is None else ends
        # GEOS measures an edge whose squared length underflows (a rectangle 1e-172 m thin, say)
        # as the point it is, correctly, but the division leaves the floating-point flag that
        # numpy reports after the ufunc as a RuntimeWarning (an error under the test settings).
        with np.errstate(divide="ignore", invalid="ignore", over="ignore", under="ignore"):
            depth = shapely.distance(boundaries[:, None], points[None, :])
            xs, ys = np.array([[env.start[0], env.goal[0]]]), np.array([[env.start[1], env.goal[1]]])
            inside = shapely.contains_xy(rings[:, None], xs, ys)
        distances[rows] = np.where(inside, -depth, depth)
    if circles:
        discs = [o.shape for _, o in circles if isinstance(o.shape, Circle)]
        centres = np.array([c.center for c in discs])
        radii = np.array([c.radius for c in discs])
        ends = np.array([env.start, env.goal], dtype=np.float64)
        distances[[i for i, _ in circles]] = (
            np.hypot(*(centres[:, None, :] - ends[None, :, :]).transpose(2, 0, 1)) - radii[:, None]
        )
    return distances


def _check_distinct_vertices(
    polygons: list[tuple[int, Obstacle]], coords: np.ndarray, counts: np.ndarray
) -> None:
    """Raise for the first polygon with two equal consecutive vertices (cyclically: a closed ring).

    ``coords`` are all polygons' vertices stacked, ``counts`` how many each has.
    """
    ends = np.cumsum(counts)
    starts = ends - counts
    previous = np.roll(coords, 1, axis=0)
    previous[starts] = coords[ends - 1]  # each ring's first vertex follows its own last one
    repeated = np.all(coords == previous, axis=1)
    if not repeated.any():
        return
    at = int(np.argmax(repeated))
    k = int(np.searchsorted(ends, at, side="right"))
    i, obstacle = polygons[k]
    what = "is closed (its last point repeats the first)" if at == starts[k] else "repeats a vertex"
    raise InvalidEnvironment(
        f"obstacle {obstacle.id!r} {what}; polygon points must be distinct consecutive vertices "
        "of an open ring",
        obstacle_id=obstacle.id,
        field=f"obstacles[{i}].shape.points",
    )
