"""Envelopes: exact ones contain the true offset, stay within the stated bound of it, keep straight
edges offset by exactly ``radius + clearance``, keep concavities, and merge into oriented rings."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from planner.envelopes import (
    DELTA_MAX,
    PATH_LENGTH_BOUND,
    box_envelope,
    box_envelope_parts,
    envelope_geometry,
    envelope_polygons,
    exact_envelope,
)
from planner.geometry import signed_area
from planner.model import Circle, Polygon, Shape, polygon, rectangle
from tests.planner.strategies import shapes

S = st.floats(0.05, 1.0)
OVERSHOOT = 1.0 / math.cos(DELTA_MAX / 2)


def true_distance(shape: Shape, pts: np.ndarray) -> np.ndarray:
    return np.asarray(shape.distance(pts))


def points_near(shape: Shape, s: float, rng: np.random.Generator, k: int = 400) -> np.ndarray:
    """Random points at distance <= s from ``shape`` (rejection from its grown bounding box)."""
    x0, y0, x1, y1 = shape.bounds
    pts = rng.uniform((x0 - s, y0 - s), (x1 + s, y1 + s), size=(k, 2))
    return pts[true_distance(shape, pts) <= s]


def boundary_samples(geometry: shapely.Geometry, per_edge: int = 5) -> np.ndarray:
    out = []
    for ring in shapely.get_rings(shapely.get_parts(geometry)):
        c = shapely.get_coordinates(ring)
        t = np.linspace(0.0, 1.0, per_edge, endpoint=False)
        out.append((c[:-1, None, :] + t[None, :, None] * (c[1:] - c[:-1])[:, None, :]).reshape(-1, 2))
    return np.vstack(out)


def test_the_stated_path_length_bound_is_below_a_tenth_of_a_percent() -> None:
    assert PATH_LENGTH_BOUND == pytest.approx(math.tan(DELTA_MAX / 2) / (DELTA_MAX / 2) - 1)
    assert PATH_LENGTH_BOUND < 1e-3
    assert PATH_LENGTH_BOUND == pytest.approx(DELTA_MAX**2 / 12, rel=1e-2)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(shape=shapes(), s=S, seed=st.integers(0, 2**32 - 1))
def test_exact_envelope_contains_the_true_offset(shape: Shape, s: float, seed: int) -> None:
    env = exact_envelope(shape, s)
    pts = points_near(shape, s, np.random.default_rng(seed))
    grown = env.buffer(1e-9)  # points exactly on the offset's boundary may round either way
    assert shapely.covers(grown, shapely.points(pts)).all()


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(shape=shapes(), s=S)
def test_exact_envelope_boundary_lies_between_s_and_the_overshoot_bound(shape: Shape, s: float) -> None:
    env = exact_envelope(shape, s)
    d = true_distance(shape, boundary_samples(env))
    assert d.min() >= s * (1 - 1e-9)  # outside the true offset: plans stay safe
    # Hausdorff-style bound: s / cos(delta / 2) from a polygon, (r + s) / cos(delta / 2) from a
    # circle's centre.
    r = shape.radius if isinstance(shape, Circle) else 0.0
    assert d.max() <= ((r + s) * OVERSHOOT - r) * (1 + 1e-9)


def test_box_parts_are_the_box() -> None:
    shape = rectangle((1, 2), (3, 5))
    (box,) = box_envelope_parts(shape, 0.5)
    assert np.array_equal(box, box_envelope(shape, 0.5))
    assert np.allclose(box, [[0.5, 1.5], [3.5, 1.5], [3.5, 5.5], [0.5, 5.5]])


def test_straight_edges_are_offset_by_exactly_s() -> None:
    env = exact_envelope(rectangle((0, 0), (4, 2)), 0.5)
    x0, y0, x1, y1 = env.bounds
    assert (x0, y0, x1, y1) == (-0.5, -0.5, 4.5, 2.5)
    # The whole straight part of each side lies on the offset line.
    for probe in ([2.0, -0.5], [4.5, 1.0], [2.0, 2.5], [-0.5, 1.0]):
        assert env.boundary.distance(shapely.Point(probe)) < 1e-12


def test_a_circle_becomes_a_circumscribed_regular_polygon() -> None:
    circle = Circle(np.array([1.0, 2.0]), 0.7)
    ring = np.asarray(exact_envelope(circle, 0.3).exterior.coords)[:-1]
    k = len(ring)
    assert k == math.ceil(2 * math.pi / DELTA_MAX)
    r = np.hypot(*(ring - circle.center).T)
    assert np.allclose(r, 1.0 / math.cos(math.pi / k))


def u_shape(mouth: float) -> Polygon:
    """A U open to the left whose inner channel is ``mouth`` wide and 3 m deep."""
    h = mouth / 2
    return polygon([[0, -h - 1], [4, -h - 1], [4, h + 1], [0, h + 1], [0, h], [3, h], [3, -h], [0, -h]])


def test_a_concave_u_keeps_its_mouth_when_wider_than_2s() -> None:
    s = 0.3
    env = exact_envelope(u_shape(0.8), s)  # channel 0.8 > 2 s: a 0.2 m wide corridor remains
    inside = shapely.Point(1.5, 0.0)
    assert not env.covers(inside)
    assert shapely.LineString([(-1.0, 0.0), (1.5, 0.0)]).relate_pattern(env, "F********")


def test_a_concave_u_closes_when_narrower_than_2s() -> None:
    env = exact_envelope(u_shape(0.5), 0.3)  # channel 0.5 < 2 s
    assert env.covers(shapely.Point(1.5, 0.0))


def test_overlapping_envelopes_merge_and_touching_ones_stay_apart() -> None:
    s = 0.5
    left, right = rectangle((0, 0), (2, 1)), rectangle((3, 0), (5, 1))  # gap 1 m = 2 s
    env = envelope_polygons([left, right], s - 1e-9, "exact", tol=1e-9)
    assert len(np.unique(env.ring_of)) == 2  # built a hair smaller, the touching pair stays apart
    env = envelope_polygons([left, rectangle((2.5, 0), (5, 1))], s, "exact", tol=1e-9)
    assert len(np.unique(env.ring_of)) == 1  # overlapping: one ring


def test_a_ring_of_discs_leaves_a_clockwise_hole() -> None:
    discs: list[Shape] = [
        Circle(np.array([math.cos(a) * 2.0, math.sin(a) * 2.0]), 0.4)
        for a in np.linspace(0, 2 * math.pi, 10, endpoint=False)
    ]
    env = envelope_polygons(discs, 0.5, "exact", tol=1e-9)
    assert env.is_hole.sum() == 1
    for ring, hole in zip(env.rings, env.is_hole, strict=True):
        area = signed_area(ring)
        assert (area < 0) if hole else (area > 0)  # the obstacle is on the left of every ring
    assert not env.geometry.covers(shapely.Point(0.0, 0.0))


def test_rings_have_no_repeated_or_straight_vertices() -> None:
    shapes_: list[Shape] = [
        polygon([[4, 2], [5, 2], [6, 2], [6, 3], [6, 4], [5, 4], [4, 4], [4, 3]]),  # collinear vertices
        rectangle((5.5, 3.5), (8, 5)),
    ]
    env = envelope_polygons(shapes_, 0.25, "exact", tol=1e-9)
    for ring in env.rings:
        prev, nxt = np.roll(ring, 1, axis=0), np.roll(ring, -1, axis=0)
        turn = (ring - prev)[:, 0] * (nxt - ring)[:, 1] - (ring - prev)[:, 1] * (nxt - ring)[:, 0]
        assert np.all(np.abs(turn) > 1e-12)


def test_unknown_kind_is_refused() -> None:
    with pytest.raises(ValueError):
        envelope_geometry([rectangle((0, 0), (1, 1))], 0.5, "round")
