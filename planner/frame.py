"""A local frame for scenes far from the origin: plan near ``(0, 0)``, answer in the caller's frame.

A scene of ten metres at ``6e8`` m has its coordinates resolved to about ``1.2e-7`` m by float64 —
more than the tolerances the planners' geometry is built on (:func:`planner.geometry.tolerance` of
the scene's *size*, 1e-8 m for ten metres), so orientation tests there are noise and a reachable
goal came back as ``no_path``. A rigid translation changes no distance, so the facade plans in a
frame whose origin is a point of the scene: :func:`frame_origin` picks it from the *static* part
(obstacles and workspace; so every query that may share a prepared static map shares the frame),
rounded to an integer so that subtracting it is exact (Sterbenz: ``x - c`` is exact when ``c`` is
within a factor two of ``x``). The plan is translated back at the end; its waypoints then carry
only the rounding of the caller's own coordinates.

Scenes within :data:`FAR` of the origin are planned as given (origin ``(0, 0)``), bit for bit.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .errors import PlannerError
from .geometry import as_points
from .model import Alternative, Circle, Environment, Obstacle, Plan, Polygon, Shape, Workspace

__all__ = ["FAR", "frame_origin", "to_local", "plan_to_global", "error_to_global"]

FAR = 1e5
"""Metres from the origin beyond which a scene is planned in its own local frame. Float64 keeps
about 1.5e-11 m of absolute precision at 1e5 m, a hundred times below the finest tolerance."""


def frame_origin(env: Environment) -> tuple[float, float]:
    """The local frame's origin for ``env``: ``(0, 0)`` near the origin, else an integer point of the
    static part's bounding box (its centre; the start and goal when there is no static part)."""
    if env.extent <= FAR:  # the (kept) extent bounds every box below: the usual case, at no cost
        return (0.0, 0.0)
    boxes = [o.shape.bounds for o in env.static_obstacles]
    if env.workspace is not None:
        w = env.workspace
        boxes.append((w.min_x, w.min_y, w.max_x, w.max_y))
    if not boxes:
        boxes.append((*env.start, *env.start))
    b = np.asarray(boxes, dtype=np.float64)
    lo, hi = b[:, :2].min(axis=0), b[:, 2:].max(axis=0)
    if max(float(np.abs(lo).max()), float(np.abs(hi).max())) <= FAR:
        return (0.0, 0.0)
    centre = np.round(0.5 * lo + 0.5 * hi)
    return (float(centre[0]), float(centre[1]))


def _shape(shape: Shape, c: np.ndarray) -> Shape:
    if isinstance(shape, Circle):
        return Circle(shape.center - c, shape.radius)
    assert isinstance(shape, Polygon)
    return Polygon(as_points(shape.vertices - c), kind=shape.kind)


def to_local(env: Environment, origin: tuple[float, float]) -> Environment:
    """``env`` translated by ``-origin`` (trajectories are offsets: they stay as they are)."""
    if origin == (0.0, 0.0):
        return env
    c = np.asarray(origin, dtype=np.float64)
    ws = env.workspace
    return Environment(
        robot=env.robot,
        start=(env.start[0] - origin[0], env.start[1] - origin[1]),
        goal=(env.goal[0] - origin[0], env.goal[1] - origin[1]),
        obstacles=tuple(Obstacle(o.id, _shape(o.shape, c), o.trajectory) for o in env.obstacles),
        workspace=None
        if ws is None
        else Workspace(
            ws.min_x - origin[0], ws.min_y - origin[1], ws.max_x - origin[0], ws.max_y - origin[1]
        ),
    )


def _pt(p: tuple[float, float], origin: tuple[float, float]) -> tuple[float, float]:
    return (float(p[0]) + origin[0], float(p[1]) + origin[1])


def plan_to_global(plan: Plan, origin: tuple[float, float], env: Environment) -> Plan:
    """A plan made in the local frame of ``env`` (the caller's environment), back in the caller's
    frame; rows at the local start or goal get the caller's own start and goal numbers."""
    if origin == (0.0, 0.0):
        return plan
    local = to_local(Environment(env.robot, env.start, env.goal), origin)
    w = np.array(plan.waypoints, dtype=np.float64)
    at_start = (w[:, 0] == local.start[0]) & (w[:, 1] == local.start[1])
    at_goal = (w[:, 0] == local.goal[0]) & (w[:, 1] == local.goal[1])
    w[:, 0] += origin[0]
    w[:, 1] += origin[1]
    w[at_start, :2] = env.start
    w[at_goal, :2] = env.goal
    w.setflags(write=False)
    return dataclasses.replace(
        plan,
        waypoints=w,
        waits=tuple(dataclasses.replace(x, position=_pt(x.position, origin)) for x in plan.waits),
        alternatives=tuple(
            Alternative(tuple(_pt(p, origin) for p in a.points), a.length) for a in plan.alternatives
        ),
    )


def error_to_global(exc: PlannerError, origin: tuple[float, float]) -> PlannerError:
    """``exc`` with its ``point`` (if any) back in the caller's frame; the same object."""
    if origin != (0.0, 0.0) and exc.point is not None:
        exc.point = _pt(exc.point, origin)
    return exc
