"""Hypothesis strategies for random environments: mixed shapes, static and moving."""

from __future__ import annotations

import math

import numpy as np
import shapely
from hypothesis import assume
from hypothesis import strategies as st

from planner import Circle, Environment, Obstacle, Robot, Trajectory, Workspace, polygon, rectangle
from planner.geometry import as_points
from planner.model import Shape

WIDTH, HEIGHT = 20.0, 12.0

coord_x = st.floats(0.5, WIDTH - 0.5, allow_nan=False)
coord_y = st.floats(0.5, HEIGHT - 0.5, allow_nan=False)


@st.composite
def shapes(
    draw: st.DrawFn, xs: st.SearchStrategy[float] = coord_x, ys: st.SearchStrategy[float] = coord_y
) -> Shape:
    """A rectangle, disc or star-shaped polygon centred at a point drawn from ``xs``, ``ys``."""
    kind = draw(st.sampled_from(["rectangle", "circle", "polygon"]))
    cx, cy = draw(xs), draw(ys)
    if kind == "rectangle":
        w, h = draw(st.floats(0.2, 3.0)), draw(st.floats(0.2, 3.0))
        return rectangle((cx - w / 2, cy - h / 2), (cx + w / 2, cy + h / 2))
    if kind == "circle":
        return Circle(as_points([[cx, cy]])[0], draw(st.floats(0.1, 1.5)))
    # A star-shaped polygon around (cx, cy): simple, convex or concave.
    n = draw(st.integers(3, 9))
    gaps = draw(st.lists(st.floats(0.2, 1.0), min_size=n, max_size=n))
    total = sum(gaps)
    angles = np.cumsum(gaps) / total * 2 * math.pi
    radii = draw(st.lists(st.floats(0.3, 2.0), min_size=n, max_size=n))
    pts = [[cx + r * math.cos(a), cy + r * math.sin(a)] for r, a in zip(radii, angles, strict=True)]
    assume(shapely.Polygon(pts).is_valid)  # a gap wider than pi between angles can cross itself
    return polygon(pts)


@st.composite
def trajectories(draw: st.DrawFn, shape: Shape) -> Trajectory:
    if draw(st.booleans()):
        v = (draw(st.floats(-1.0, 1.0)), draw(st.floats(-1.0, 1.0)))
        until = draw(st.none() | st.floats(0.0, 40.0))
        return Trajectory.from_velocity(v, until)
    k = draw(st.integers(1, 3))
    path = [[draw(coord_x), draw(coord_y)] for _ in range(k)]
    return Trajectory.from_path(shape.centroid, np.array(path), draw(st.floats(0.1, 1.0)))


@st.composite
def environments(draw: st.DrawFn, *, max_static: int = 6, max_moving: int = 3) -> Environment:
    robot = Robot(draw(st.floats(0.1, 0.4)), draw(st.floats(0.0, 0.2)), draw(st.floats(0.3, 1.5)))
    obstacles = []
    for i in range(draw(st.integers(0, max_static))):
        obstacles.append(Obstacle(f"s{i}", draw(shapes())))
    for i in range(draw(st.integers(0, max_moving))):
        shape = draw(shapes())
        obstacles.append(Obstacle(f"m{i}", shape, draw(trajectories(shape))))
    workspace = Workspace(0.0, 0.0, WIDTH, HEIGHT) if draw(st.booleans()) else None
    return Environment(
        robot,
        (draw(coord_x), draw(coord_y)),
        (draw(coord_x), draw(coord_y)),
        tuple(obstacles),
        workspace,
    )
