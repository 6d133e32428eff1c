"""Checks every planner makes before planning: the environment's topology and blocked endpoints.

Structure (finite numbers, positive sizes, unique ids) is the wire schema's job; what needs
geometry is checked here and raised as a typed error naming the obstacle and the field:

- the workspace is non-empty, start and goal lie inside it;
- every polygon is simple (no self-intersection) with a non-zero area;
- the start keeps ``radius + clearance`` from every obstacle at time 0 (``StartBlocked``), the goal
  from every *static* obstacle (``GoalBlocked``); the format's 1e-6 m touching tolerance applies.
"""

from __future__ import annotations

import numpy as np
import shapely

from .errors import GoalBlocked, InvalidEnvironment, StartBlocked
from .geometry import TOUCH_TOL
from .model import Circle, Environment, Polygon

__all__ = ["check_environment"]


def check_environment(env: Environment) -> None:
    """Raise the first problem found in ``env``; return ``None`` when it can be planned in.

    Raises
    ------
    InvalidEnvironment, StartBlocked, GoalBlocked
    """
    robot = env.robot
    if not (robot.radius > 0 and robot.clearance >= 0 and robot.speed > 0):
        raise InvalidEnvironment("robot radius and speed must be > 0, clearance >= 0", field="robot")
    ws = env.workspace
    if ws is not None:
        if not (ws.min_x < ws.max_x and ws.min_y < ws.max_y):
            raise InvalidEnvironment("workspace min must be below max on both axes", field="workspace")
        for name, p in (("start", env.start), ("goal", env.goal)):
            if not ws.contains(p):
                raise InvalidEnvironment(f"{name} {p} lies outside the workspace", field=name, point=p)
    for i, obstacle in enumerate(env.obstacles):
        shape = obstacle.shape
        if isinstance(shape, Polygon):
            ring = shapely.Polygon(shape.vertices)
            if not ring.is_valid or ring.area <= 0:
                reason = shapely.is_valid_reason(ring)
                raise InvalidEnvironment(
                    f"obstacle {obstacle.id!r} is not a simple polygon ({reason})",
                    obstacle_id=obstacle.id,
                    field=f"obstacles[{i}].shape",
                )
        elif isinstance(shape, Circle) and not shape.radius > 0:
            raise InvalidEnvironment(
                f"obstacle {obstacle.id!r} has a non-positive radius",
                obstacle_id=obstacle.id,
                field=f"obstacles[{i}].shape.radius",
            )
    limit = robot.safety - TOUCH_TOL
    start = np.asarray(env.start, dtype=np.float64)
    goal = np.asarray(env.goal, dtype=np.float64)
    for obstacle in env.obstacles:
        d = float(obstacle.shape.distance(start))
        if d < limit:
            raise StartBlocked(
                f"start is {d:.6g} m from obstacle {obstacle.id!r}, closer than "
                f"radius + clearance = {robot.safety:g} m",
                obstacle_id=obstacle.id,
                point=env.start,
                field="start",
            )
    for obstacle in env.static_obstacles:
        d = float(obstacle.shape.distance(goal))
        if d < limit:
            raise GoalBlocked(
                f"goal is {d:.6g} m from obstacle {obstacle.id!r}, closer than "
                f"radius + clearance = {robot.safety:g} m",
                obstacle_id=obstacle.id,
                point=env.goal,
                field="goal",
            )
