"""The one conversion layer between wire models and planner types.

wire -> planner: :func:`to_environment`; planner result -> wire: :func:`plan_document` (and back,
for pictures of a saved plan: :func:`plan_from_document`); planner error -> wire:
:func:`error_document`; a pydantic error location -> the JSON path a client sees: :func:`json_path`.
Routes and adapters never touch numpy.

Documents are plain ``dict``/``list``/``float``/``int``/``str`` values (numpy scalars converted here,
once), so any JSON serialiser, pydantic's included, writes them without a fallback.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

import planner
from planner import model as pm

from .environment import (
    UNION_TAGS,
    CircleIn,
    EnvironmentIn,
    ObstacleIn,
    PathMotionIn,
    PolygonIn,
    RectangleIn,
    TrajectoryMotionIn,
)
from .plan import PlanDocument

__all__ = [
    "to_environment",
    "to_obstacle",
    "motion_document",
    "plan_trajectory",
    "plan_document",
    "plan_from_document",
    "error_document",
    "planner_error_document",
    "json_path",
]


def to_obstacle(o: ObstacleIn, *, index: int | None = None) -> pm.Obstacle:
    """A planner obstacle from its wire model (motion reduced to a piecewise-linear trajectory).

    ``index`` is the obstacle's place in ``obstacles``, for the JSON path of a planner error.

    Raises
    ------
    planner.InvalidEnvironment
        A ``trajectory`` whose first point is not the shape's centroid; ``field`` is
        ``obstacles[index].motion.trajectory[0]``.
    """
    s = o.shape
    if isinstance(s, CircleIn):
        shape: pm.Shape = pm.Circle(np.asarray(s.center, dtype=np.float64), float(s.radius))
    else:
        (shape,) = pm.polygons([_ring(s)], [s.type])
    return _with_motion(o, shape, index)


def _ring(shape: RectangleIn | PolygonIn) -> Sequence[Sequence[float]]:
    """The vertices of a polygonal wire shape (a rectangle's counter-clockwise from its minimum)."""
    if isinstance(shape, RectangleIn):
        (x0, y0), (x1, y1) = shape.min, shape.max
        return ((x0, y0), (x1, y0), (x1, y1), (x0, y1))
    return shape.points


def _with_motion(o: ObstacleIn, shape: pm.Shape, index: int | None) -> pm.Obstacle:
    """The planner obstacle of ``o`` with its ``shape`` built: a trajectory from its motion."""
    if o.motion is None:
        return pm.Obstacle(o.id, shape)
    m = o.motion
    trajectory: planner.Trajectory
    if isinstance(m, PathMotionIn):
        trajectory = planner.Trajectory.from_path(
            shape.centroid, np.asarray(m.path, dtype=np.float64), float(m.speed)
        )
    elif isinstance(m, TrajectoryMotionIn):
        try:
            trajectory = planner.Trajectory.from_waypoints(
                shape.centroid, np.asarray(m.trajectory, dtype=np.float64)
            )
        except planner.InvalidEnvironment as exc:
            where = f"obstacles[{index}].motion" if index is not None else "motion"
            raise planner.InvalidEnvironment(
                f"obstacle {o.id!r}: {exc.message}",
                obstacle_id=o.id,
                field=f"{where}.{exc.field}" if exc.field else where,
            ) from None
    else:
        trajectory = planner.Trajectory.from_velocity(m.velocity, m.until)
    return pm.Obstacle(o.id, shape, trajectory)


def to_environment(env: EnvironmentIn, *, static: Sequence[pm.Obstacle] | None = None) -> pm.Environment:
    """A planner :class:`~planner.model.Environment` from a validated wire model.

    The shapes are built together (:func:`planner.model.polygons`): one array conversion for all
    polygons and rectangles, not one per obstacle. Obstacles keep their order.

    ``static`` are the planner obstacles of ``env``'s static obstacles, in order, converted before
    from the same wire values (a prepared-map cache keeps them with the map; the caller vouches
    that they are the same): they are taken as they are, and only the moving obstacles converted.

    Raises
    ------
    planner.InvalidEnvironment
        A moving obstacle's trajectory that does not start at its shape (see :func:`to_obstacle`).
    ValueError
        ``static`` has another number of obstacles than ``env`` has static ones.
    """
    ws = None
    if env.workspace is not None:
        ws = pm.Workspace(
            env.workspace.min[0], env.workspace.min[1], env.workspace.max[0], env.workspace.max[1]
        )
    given = iter(static) if static is not None else None
    shapes: list[pm.Shape | pm.Obstacle | None] = []
    rings: list[Sequence[Sequence[float]]] = []
    kinds: list[str] = []
    at: list[int] = []
    for i, o in enumerate(env.obstacles):
        s = o.shape
        if given is not None and o.motion is None:
            known = next(given, None)
            if known is None:
                raise ValueError("fewer static obstacles given than the environment has")
            shapes.append(known)
        elif isinstance(s, CircleIn):
            shapes.append(pm.Circle(np.asarray(s.center, dtype=np.float64), float(s.radius)))
        else:
            shapes.append(None)
            rings.append(_ring(s))
            kinds.append(s.type)
            at.append(i)
    if given is not None and next(given, None) is not None:
        raise ValueError("more static obstacles given than the environment has")
    if rings:
        for i, built in zip(at, pm.polygons(rings, kinds), strict=True):
            shapes[i] = built
    obstacles = []
    for i, (o, shape) in enumerate(zip(env.obstacles, shapes, strict=True)):
        if isinstance(shape, pm.Obstacle):
            obstacles.append(shape)
        else:
            assert shape is not None
            obstacles.append(pm.Obstacle(o.id, shape) if o.motion is None else _with_motion(o, shape, i))
    return pm.Environment(
        robot=pm.Robot(env.robot.radius, env.robot.clearance, env.robot.speed),
        start=(float(env.start[0]), float(env.start[1])),
        goal=(float(env.goal[0]), float(env.goal[1])),
        obstacles=tuple(obstacles),
        workspace=ws,
    )


def motion_document(obstacle: pm.Obstacle) -> dict[str, Any] | None:
    """The wire motion of a planner obstacle: ``None`` if static, ``{"velocity": ...}`` if it never
    stops (the only such form), else ``{"trajectory": [[x, y, t], ...]}`` of its centroid — the form
    every stopping trajectory has, so ``to_obstacle`` of it gives the same trajectory back.

    Raises
    ------
    ValueError
        A trajectory that moves and then never stops: the format has no form for it.
    """
    traj = obstacle.trajectory
    if traj is None:
        return None
    if np.any(traj.tail_velocity != 0):
        if len(traj.times) > 1:
            raise ValueError(f"obstacle {obstacle.id!r}: the format cannot write this motion")
        return {"velocity": [float(v) for v in traj.tail_velocity]}
    rows = traj.waypoints(obstacle.shape.centroid)
    return {"trajectory": [[float(x), float(y), float(t)] for x, y, t in rows]}


def plan_trajectory(plan: pm.Plan) -> dict[str, Any]:
    """A plan as the ``trajectory`` motion of a disc around the robot's centre (FORMAT.md): how one
    robot's plan is handed to another planner as a moving obstacle.

    A repeated waypoint (same time) is written once, since trajectory times increase strictly.
    """
    rows: list[list[float]] = []
    for x, y, t in plan.waypoints:
        row = [float(x), float(y), float(t)]
        if rows and not row[2] > rows[-1][2]:
            rows[-1] = row
        else:
            rows.append(row)
    return {"trajectory": rows}


def _pt(p: Any) -> list[float]:
    return [float(p[0]), float(p[1])]


def plan_document(plan: pm.Plan, *, request_id: str | None = None) -> dict[str, Any]:
    """The response document of a plan (``status: "ok"``), as plain JSON-able values.

    Built from the waypoints' Python floats in one pass (:meth:`planner.model.Plan.rows_moves_and_length`),
    without a :class:`~planner.model.Segment` object per move: a plan around curved envelopes has
    dozens of short moves. A move's ``end`` and the next one's ``start`` are one list (the document
    is written out, never edited in place).
    """
    rows, moves, length = plan.rows_moves_and_length()
    xy = [r[:2] for r in rows]
    doc: dict[str, Any] = {
        "status": "ok",
        "algorithm": plan.algorithm,
        "envelope": plan.envelope,
        "waypoints": [{"x": x, "y": y, "t": t} for x, y, t in rows],
        "segments": [
            {
                "start": xy[i],
                "end": xy[i + 1],
                "t_start": rows[i][2],
                "t_end": rows[i + 1][2],
                "length": d,
            }
            for i, d in moves
        ],
        "waits": [
            {
                "position": _pt(w.position),
                "t_start": float(w.t_start),
                "duration": float(w.duration),
                "obstacle": None if w.obstacle_id is None else str(w.obstacle_id),
            }
            for w in plan.waits
        ],
        "length": length,
        "duration": rows[-1][2] if rows else 0.0,
        "lower_bound": None if plan.lower_bound is None else float(plan.lower_bound),
        "compute_ms": float(plan.compute_ms),
        "alternatives": [
            {"points": [_pt(p) for p in a.points], "length": float(a.length)} for a in plan.alternatives
        ],
        "stats": {str(k): int(v) for k, v in plan.stats.items()},
    }
    if request_id is not None:
        doc["request_id"] = request_id
    return doc


def plan_from_document(document: PlanDocument) -> pm.Plan:
    """The planner :class:`~planner.model.Plan` of a validated plan document (its inverse).

    Segments, length and duration are derived from the waypoints again, so a document whose figures
    disagree with its waypoints gives the waypoints' figures.
    """
    waypoints = np.array([[w.x, w.y, w.t] for w in document.waypoints], dtype=np.float64).reshape(-1, 3)
    waypoints.setflags(write=False)
    return pm.Plan(
        waypoints=waypoints,
        waits=tuple(
            pm.Wait((w.position[0], w.position[1]), w.t_start, w.duration, w.obstacle) for w in document.waits
        ),
        algorithm=document.algorithm,
        envelope=document.envelope,
        compute_ms=document.compute_ms,
        alternatives=tuple(
            pm.Alternative(tuple((p[0], p[1]) for p in a.points), a.length) for a in document.alternatives
        ),
        lower_bound=document.lower_bound,
        stats=dict(document.stats),
    )


def error_document(
    code: str,
    message: str,
    *,
    obstacle: str | None = None,
    field: str | None = None,
    request_id: str | None = None,
    errors: list[dict[str, Any]] | None = None,
) -> dict[str, Any]:
    """The error document: ``status`` is ``"no_path"`` for code ``no_path``, else ``"error"``.

    ``errors`` (each ``{"field", "message"}``) lists every problem of an invalid body that has more
    than one; the key is absent otherwise.
    """
    error: dict[str, Any] = {"code": code, "message": message, "obstacle": obstacle, "field": field}
    if errors is not None:
        error["errors"] = errors
    doc: dict[str, Any] = {"status": "no_path" if code == "no_path" else "error", "error": error}
    if request_id is not None:
        doc["request_id"] = request_id
    return doc


def planner_error_document(exc: planner.PlannerError, *, request_id: str | None = None) -> dict[str, Any]:
    """The error document of a planner error (code, message, obstacle id, field)."""
    return error_document(
        exc.code, exc.message, obstacle=exc.obstacle_id, field=exc.field, request_id=request_id
    )


def json_path(loc: Sequence[int | str]) -> str | None:
    """The JSON path of a pydantic error location, as a client wrote the document.

    ``("obstacles", 2, "shape", "circle", "radius")`` becomes ``"obstacles[2].shape.radius"``: list
    indices in brackets, and the tag pydantic inserts after a tagged union's key dropped (the client
    never wrote it). The empty location (the document itself) is ``None``.

    >>> json_path(("obstacles", 0, "motion", "path", "path", 3))
    'obstacles[0].motion.path[3]'
    """
    out = ""
    skip: frozenset[str] = frozenset()
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
            skip = frozenset()
            continue
        if part in skip:
            skip = frozenset()
            continue
        out += f".{part}" if out else part
        skip = UNION_TAGS.get(part, frozenset())
    return out or None
