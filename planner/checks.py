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

import numpy as np
import shapely

from .errors import GoalBlocked, InvalidEnvironment, StartBlocked
from .geometry import TOUCH_TOL
from .model import Circle, Environment, Obstacle, Polygon

__all__ = ["check_environment"]


def _how_far(signed: float) -> str:
    return f"{signed:.6g} m from" if signed >= 0 else f"{-signed:.6g} m deep inside"


def check_environment(env: Environment) -> None:
    """Raise the first problem found in ``env``; return ``None`` when it can be planned in.

    Raises
    ------
    InvalidEnvironment, StartBlocked, GoalBlocked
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
    polygons = [(i, o) for i, o in enumerate(env.obstacles) if isinstance(o.shape, Polygon)]
    circles = [(i, o) for i, o in enumerate(env.obstacles) if isinstance(o.shape, Circle)]
    rings = None
    if polygons:
        # One vectorised GEOS call for all polygons: per-obstacle shapely objects cost ~0.1 ms each.
        coords = np.vstack([o.shape.vertices for _, o in polygons])
        counts = np.array([len(o.shape.vertices) for _, o in polygons])
        index = np.repeat(np.arange(len(polygons)), counts)
        _check_distinct_vertices(polygons, coords, counts)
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
    for i, obstacle in circles:
        if not obstacle.shape.radius > 0:
            raise InvalidEnvironment(
                f"obstacle {obstacle.id!r} has a non-positive radius",
                obstacle_id=obstacle.id,
                field=f"obstacles[{i}].shape.radius",
            )
    limit = robot.safety - TOUCH_TOL
    distances = np.empty((len(env.obstacles), 2))
    points = shapely.points([env.start, env.goal])
    # Signed distances: outside, the distance; inside, minus the distance to the boundary.
    if polygons:
        idx = [i for i, _ in polygons]
        assert rings is not None
        depth = shapely.distance(shapely.boundary(rings)[:, None], points[None, :])
        inside = shapely.contains_xy(
            rings[:, None], np.array([[env.start[0], env.goal[0]]]), np.array([[env.start[1], env.goal[1]]])
        )
        distances[idx] = np.where(inside, -depth, depth)
    if circles:
        idx = [i for i, _ in circles]
        centres = np.array([o.shape.center for _, o in circles])
        radii = np.array([o.shape.radius for _, o in circles])
        ends = np.array([env.start, env.goal], dtype=np.float64)
        distances[idx] = (
            np.hypot(*(centres[:, None, :] - ends[None, :, :]).transpose(2, 0, 1)) - radii[:, None]
        )
    for k, obstacle in enumerate(env.obstacles):
        d = float(distances[k, 0])
        if d < limit:
            raise StartBlocked(
                f"start is {_how_far(d)} obstacle {obstacle.id!r}, closer than "
                f"radius + clearance = {robot.safety:g} m",
                obstacle_id=obstacle.id,
                point=env.start,
                field="start",
            )
    for k, obstacle in enumerate(env.obstacles):
        d = float(distances[k, 1])
        if d < limit and not obstacle.is_moving:
            raise GoalBlocked(
                f"goal is {_how_far(d)} obstacle {obstacle.id!r}, closer than "
                f"radius + clearance = {robot.safety:g} m",
                obstacle_id=obstacle.id,
                point=env.goal,
                field="goal",
            )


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
