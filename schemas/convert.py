"""The one conversion layer between wire models and planner types.

wire -> planner: :func:`to_environment`; planner result -> wire: :func:`plan_document`;
planner error -> wire: :func:`error_document`. Routes and adapters never touch numpy.
"""

from __future__ import annotations

from typing import Any

import numpy as np

import planner
from planner import model as pm

from .environment import CircleIn, EnvironmentIn, ObstacleIn, PathMotionIn, PolygonIn, RectangleIn

__all__ = ["to_environment", "to_obstacle", "plan_document", "error_document", "planner_error_document"]


def to_obstacle(o: ObstacleIn) -> pm.Obstacle:
    """A planner obstacle from its wire model (motion reduced to a piecewise-linear trajectory)."""
    shape: pm.Shape
    s = o.shape
    if isinstance(s, RectangleIn):
        shape = pm.rectangle(s.min, s.max)
    elif isinstance(s, CircleIn):
        shape = pm.Circle(np.asarray(s.center, dtype=np.float64), float(s.radius))
    else:
        assert isinstance(s, PolygonIn)
        shape = pm.polygon([list(p) for p in s.points])
    trajectory = None
    if o.motion is not None:
        m = o.motion
        if isinstance(m, PathMotionIn):
            trajectory = planner.Trajectory.from_path(
                shape.centroid, np.asarray(m.path, dtype=np.float64), float(m.speed)
            )
        else:
            trajectory = planner.Trajectory.from_velocity(m.velocity, m.until)
    return pm.Obstacle(o.id, shape, trajectory)


def to_environment(env: EnvironmentIn) -> pm.Environment:
    """A planner :class:`~planner.model.Environment` from a validated wire model."""
    ws = None
    if env.workspace is not None:
        ws = pm.Workspace(env.workspace.min[0], env.workspace.min[1], env.workspace.max[0], env.workspace.max[1])
    return pm.Environment(
        robot=pm.Robot(env.robot.radius, env.robot.clearance, env.robot.speed),
        start=(float(env.start[0]), float(env.start[1])),
        goal=(float(env.goal[0]), float(env.goal[1])),
        obstacles=tuple(to_obstacle(o) for o in env.obstacles),
        workspace=ws,
    )


def _pt(p: Any) -> list[float]:
    return [float(p[0]), float(p[1])]


def plan_document(plan: pm.Plan, *, request_id: str | None = None) -> dict[str, Any]:
    """The response document of a plan (``status: "ok"``), as plain JSON-able values."""
    doc: dict[str, Any] = {
        "status": "ok",
        "algorithm": plan.algorithm,
        "envelope": plan.envelope,
        "waypoints": [{"x": float(x), "y": float(y), "t": float(t)} for x, y, t in plan.waypoints],
        "segments": [
            {
                "start": _pt(s.start),
                "end": _pt(s.end),
                "t_start": s.t_start,
                "t_end": s.t_end,
                "length": s.length,
            }
            for s in plan.segments
        ],
        "waits": [
            {
                "position": _pt(w.position),
                "t_start": w.t_start,
                "duration": w.duration,
                "obstacle": w.obstacle_id,
            }
            for w in plan.waits
        ],
        "length": plan.length,
        "duration": plan.duration,
        "lower_bound": plan.lower_bound,
        "compute_ms": plan.compute_ms,
        "alternatives": [
            {"points": [_pt(p) for p in a.points], "length": a.length} for a in plan.alternatives
        ],
        "stats": dict(plan.stats),
    }
    if request_id is not None:
        doc["request_id"] = request_id
    return doc


def error_document(
    code: str,
    message: str,
    *,
    obstacle: str | None = None,
    field: str | None = None,
    request_id: str | None = None,
) -> dict[str, Any]:
    """The error document: ``status`` is ``"no_path"`` for code ``no_path``, else ``"error"``."""
    doc: dict[str, Any] = {
        "status": "no_path" if code == "no_path" else "error",
        "error": {"code": code, "message": message, "obstacle": obstacle, "field": field},
    }
    if request_id is not None:
        doc["request_id"] = request_id
    return doc


def planner_error_document(exc: planner.PlannerError, *, request_id: str | None = None) -> dict[str, Any]:
    """The error document of a planner error (code, message, obstacle id, field)."""
    return error_document(
        exc.code, exc.message, obstacle=exc.obstacle_id, field=exc.field, request_id=request_id
    )
