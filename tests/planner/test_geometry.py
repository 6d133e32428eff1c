"""Specification of the geometric primitives in :mod:`planner.geometry`.

Shapely (GEOS) serves as the oracle in the property tests; the planner itself never relies on it
for these primitives.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from planner.geometry import (
    REL_TOL,
    TOUCH_TOL,
    Array,
    as_points,
    clip_convex,
    convex_hull,
    cross,
    ensure_ccw,
    orientation,
    point_in_polygon,
    point_segment_distance,
    polygon_centroid,
    polyline_length,
    ray_crossings,
    ring_signed_areas,
    segment_hits_polygon,
    segment_segment_distance,
    signed_area,
    tolerance,
)
from planner.model import Polygon, polygons

TOL = 1e-9

# A U opening upwards: arms x in [0, 1] and [3, 4], y in [0, 4]; base y in [0, 1]; notch x in (1, 3).
U = as_points([[0, 0], [4, 0], [4, 4], [3, 4], [3, 1], [1, 1], [1, 4], [0, 4]])
SQUARE = as_points([[0, 0], [2, 0], [2, 2], [0, 2]])


def pt(x: float, y: float) -> Array:
    return np.array([x, y], dtype=np.float64)


def d_seg(
    p0: tuple[float, float], p1: tuple[float, float], q0: tuple[float, float], q1: tuple[float, float]
) -> float:
    return float(segment_segment_distance(pt(*p0), pt(*p1), pt(*q0), pt(*q1)))


def hits(a: tuple[float, float], b: tuple[float, float], poly: Array = U) -> bool:
    return segment_hits_polygon(pt(*a), pt(*b), poly, TOL)


# --- tolerance, orientation, areas -------------------------------------------------------------


def test_tolerance_scales_with_the_extent_between_the_relative_and_a_tenth_of_touching() -> None:
    assert tolerance(0.0) == REL_TOL
    assert tolerance(0.5) == REL_TOL
    assert tolerance(20.0) == pytest.approx(2e-8)
    assert tolerance(1e5) == pytest.approx(0.1 * TOUCH_TOL)  # capped: touching stays valid
    assert REL_TOL < TOUCH_TOL


def test_as_points_copies_into_a_read_only_float_array() -> None:
    source = [[1, 2], [3, 4]]
    pts = as_points(source)
    assert pts.dtype == np.float64 and pts.shape == (2, 2)
    assert not pts.flags.writeable
    source[0][0] = 99
    assert pts[0, 0] == 1.0


def test_orientation_is_positive_left_negative_right_zero_on_the_line() -> None:
    a, b = pt(0, 0), pt(1, 0)
    assert orientation(a, b, pt(0.5, 1)) > 0
    assert orientation(a, b, pt(0.5, -1)) < 0
    assert orientation(a, b, pt(7, 0)) == 0
    # twice the signed area of the triangle
    assert orientation(a, b, pt(0, 3)) == pytest.approx(3.0)


def test_orientation_and_cross_broadcast() -> None:
    c = np.array([[0.5, 1.0], [0.5, -1.0], [2.0, 0.0]])
    assert np.sign(orientation(pt(0, 0), pt(1, 0), c)).tolist() == [1.0, -1.0, 0.0]
    assert cross(pt(1, 0), pt(0, 1)) == 1.0
    assert cross(pt(0, 1), pt(1, 0)) == -1.0


def test_signed_area_is_positive_counter_clockwise_and_ensure_ccw_fixes_the_order() -> None:
    assert signed_area(SQUARE) == pytest.approx(4.0)
    clockwise = SQUARE[::-1]
    assert signed_area(clockwise) == pytest.approx(-4.0)
    fixed = ensure_ccw(clockwise)
    assert signed_area(fixed) == pytest.approx(4.0)
    assert not fixed.flags.writeable
    assert signed_area(U) == pytest.approx(16 - 2 * 3)


def test_polygon_centroid_is_the_area_centroid_in_either_orientation() -> None:
    assert polygon_centroid(SQUARE) == pytest.approx([1.0, 1.0])
    # An L of a 2x1 base and a 1x1 column on its left: areas 2 at (1, 0.5) and 1 at (0.5, 1.5).
    ell = as_points([[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]])
    expected = [(2 * 1 + 1 * 0.5) / 3, (2 * 0.5 + 1 * 1.5) / 3]
    assert polygon_centroid(ell) == pytest.approx(expected)
    assert polygon_centroid(ell[::-1]) == pytest.approx(expected)
    # The U's centroid lies in its notch, outside the polygon, and is not the vertex mean.
    assert polygon_centroid(U) == pytest.approx([2.0, (4 * 0.5 + 2 * 3 * 2.5) / 10])


def test_polygon_centroid_keeps_precision_far_from_the_origin() -> None:
    far = SQUARE + 1e5
    assert polygon_centroid(far) == pytest.approx([1e5 + 1, 1e5 + 1], abs=1e-9)


def test_polyline_length() -> None:
    assert polyline_length(as_points([[0, 0], [3, 4], [3, 5]])) == pytest.approx(6.0)
    assert polyline_length(as_points([[1, 1]])) == 0.0


# --- distances ---------------------------------------------------------------------------------


def test_point_segment_distance_to_the_foot_inside_and_to_the_ends_beyond() -> None:
    a, b = pt(0, 0), pt(4, 0)
    assert point_segment_distance(pt(2, 3), a, b) == pytest.approx(3.0)
    assert point_segment_distance(pt(-3, 4), a, b) == pytest.approx(5.0)
    assert point_segment_distance(pt(7, -4), a, b) == pytest.approx(5.0)
    assert point_segment_distance(pt(1, 0), a, b) == 0.0


def test_point_segment_distance_to_a_degenerate_segment_is_to_its_point() -> None:
    assert point_segment_distance(pt(3, 4), pt(0, 0), pt(0, 0)) == pytest.approx(5.0)


def test_point_segment_distance_broadcasts_points_against_segments() -> None:
    p = np.array([[2.0, 3.0], [-3.0, 4.0]])
    a = SQUARE
    b = np.roll(SQUARE, -1, axis=0)
    d = point_segment_distance(p[:, None, :], a, b)
    assert d.shape == (2, 4)
    assert d.min(axis=1) == pytest.approx([1.0, math.sqrt(13)])  # (0, 2) is nearest to (-3, 4)


@pytest.mark.parametrize(
    ("p0", "p1", "q0", "q1", "expected"),
    [
        pytest.param((0, 0), (2, 2), (0, 2), (2, 0), 0.0, id="crossing"),
        pytest.param((0, 0), (2, 0), (1, 0), (1, 3), 0.0, id="T-touching"),
        pytest.param((0, 0), (2, 0), (2, 0), (3, 1), 0.0, id="sharing-an-end"),
        pytest.param((0, 0), (4, 0), (1, 2), (3, 2), 2.0, id="parallel"),
        pytest.param((0, 0), (4, 0), (2, 0), (6, 0), 0.0, id="collinear-overlap"),
        pytest.param((0, 0), (1, 0), (3, 0), (6, 0), 2.0, id="collinear-apart"),
        pytest.param((0, 0), (4, 0), (5, 1), (9, 5), math.sqrt(2), id="skew-apart"),
        pytest.param((0, 0), (4, 0), (2, 1), (2, 5), 1.0, id="perpendicular-short-of"),
        pytest.param((1, 1), (1, 1), (0, 0), (2, 0), 1.0, id="degenerate-point"),
    ],
)
def test_segment_segment_distance(
    p0: tuple[float, float],
    p1: tuple[float, float],
    q0: tuple[float, float],
    q1: tuple[float, float],
    expected: float,
) -> None:
    assert d_seg(p0, p1, q0, q1) == pytest.approx(expected, abs=1e-12)
    assert d_seg(q0, q1, p0, p1) == pytest.approx(expected, abs=1e-12)  # symmetric
    assert d_seg(p1, p0, q1, q0) == pytest.approx(expected, abs=1e-12)  # direction-free


def test_segment_segment_distance_broadcasts_over_edges() -> None:
    d = segment_segment_distance(pt(-1, 1), pt(-1, 3), SQUARE, np.roll(SQUARE, -1, axis=0))
    assert d.shape == (4,)
    assert d.min() == pytest.approx(1.0)


# Coordinates to a nanometre: subnormal noise makes GEOS, the oracle, answer inf.
coord = st.floats(min_value=-100, max_value=100, allow_nan=False, allow_infinity=False).map(
    lambda v: round(v, 9)
)
point = st.tuples(coord, coord)


@settings(max_examples=200, deadline=None)
@given(point, point, point, point)
def test_segment_segment_distance_agrees_with_shapely(
    p0: tuple[float, float], p1: tuple[float, float], q0: tuple[float, float], q1: tuple[float, float]
) -> None:
    assume(p0 != p1 and q0 != q1)
    expected = shapely.LineString([p0, p1]).distance(shapely.LineString([q0, q1]))
    assert d_seg(p0, p1, q0, q1) == pytest.approx(expected, abs=1e-9)


# --- point in polygon --------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("x", "y", "inside"),
    [
        pytest.param(0.5, 3.0, True, id="left-arm"),
        pytest.param(3.5, 3.0, True, id="right-arm"),
        pytest.param(2.0, 0.5, True, id="base"),
        pytest.param(2.0, 3.0, False, id="notch"),
        pytest.param(2.0, 1.0 + 1e-6, False, id="just-above-the-notch-floor"),
        pytest.param(5.0, 1.0, False, id="right-at-a-vertex-height"),
        pytest.param(-1.0, 4.0, False, id="left-at-the-top-height"),
    ],
)
def test_point_in_polygon_on_a_concave_polygon(x: float, y: float, inside: bool) -> None:
    assert bool(point_in_polygon(pt(x, y), U)) is inside


def test_point_in_polygon_broadcasts_and_ignores_orientation() -> None:
    p = np.array([[[0.5, 3.0], [2.0, 3.0]], [[2.0, 0.5], [9.0, 9.0]]])
    expected = [[True, False], [True, False]]
    assert point_in_polygon(p, U).tolist() == expected
    assert point_in_polygon(p, U[::-1]).tolist() == expected


def test_ray_crossings_parity_is_point_in_polygon() -> None:
    rng = np.random.default_rng(7)
    p = rng.uniform(-1, 5, size=(500, 2))
    p[:50] = np.round(p[:50])  # on vertices' heights and on edges too
    crossings = ray_crossings(p[:, None, :], U, np.roll(U, -1, axis=0))
    assert crossings.shape == (500, 8)
    assert ((crossings.sum(axis=1) % 2) == 1).tolist() == point_in_polygon(p, U).tolist()


# --- segment through a polygon's interior ------------------------------------------------------


@pytest.mark.parametrize(
    ("a", "b", "expected"),
    [
        pytest.param((-1, 2), (5, 2), True, id="crossing-both-arms-through-the-notch"),
        pytest.param((-1, 0.5), (5, 0.5), True, id="through-the-base"),
        pytest.param((2, 5), (2, 1.5), False, id="down-into-the-notch"),
        pytest.param((2, 5), (2, 1), False, id="down-to-the-notch-floor"),
        pytest.param((1, 2), (3, 2), False, id="across-the-notch-wall-to-wall"),
        pytest.param((1, 4), (1, 1), False, id="along-an-inner-edge"),
        pytest.param((-1, 0), (5, 0), False, id="along-the-bottom-edge-and-beyond"),
        pytest.param((-1, -1), (0, 0), False, id="to-a-vertex-from-outside"),
        pytest.param((0, 4), (1, 5), False, id="from-a-vertex-outwards"),
        pytest.param((0, 5), (2, 3), False, id="touching-a-corner-on-the-way-into-the-notch"),
        pytest.param((-1, -1), (5, 5), True, id="through-a-vertex-and-the-interior"),
        pytest.param((0.5, 0.5), (0.5, 3.5), True, id="entirely-inside"),
        pytest.param((0.5, 2), (-2, 2), True, id="from-inside-outwards"),
        pytest.param((5, 5), (6, 6), False, id="far-away"),
        pytest.param((-1, 4.0), (5, 4.0), False, id="along-the-top-through-the-notch-mouth"),
    ],
)
def test_segment_hits_polygon(a: tuple[float, float], b: tuple[float, float], expected: bool) -> None:
    assert hits(a, b) is expected
    assert hits(b, a) is expected


def test_segment_hits_polygon_allows_grazing_within_the_tolerance() -> None:
    assert not hits((-1, 4 - 0.5 * TOL), (5, 4 - 0.5 * TOL), SQUARE * 2)
    assert hits((-1, 4 - 10 * TOL), (5, 4 - 10 * TOL), SQUARE * 2)


def test_segment_hits_polygon_for_a_degenerate_segment_is_point_strictly_inside() -> None:
    assert hits((0.5, 2), (0.5, 2))
    assert not hits((0, 2), (0, 2))  # on the boundary
    assert not hits((2, 2), (2, 2))  # in the notch


# Star-shaped polygons on an integer grid: vertices along some of the 8 compass directions at
# integer multiples; integer coordinates make touching, vertex and collinear cases frequent.
DIRECTIONS = [(1, 0), (1, 1), (0, 1), (-1, 1), (-1, 0), (-1, -1), (0, -1), (1, -1)]


@st.composite
def star_polygons(draw: st.DrawFn) -> Array:
    slots = sorted(draw(st.sets(st.integers(0, 7), min_size=3, max_size=8)))
    gaps = [(slots[(i + 1) % len(slots)] - slots[i]) % 8 for i in range(len(slots))]
    assume(max(gaps) < 4)  # every angle gap below 180 degrees keeps the origin inside
    radii = draw(st.lists(st.integers(1, 3), min_size=len(slots), max_size=len(slots)))
    return as_points(
        [[r * DIRECTIONS[s][0], r * DIRECTIONS[s][1]] for s, r in zip(slots, radii, strict=True)]
    )


grid = st.tuples(st.integers(-4, 4), st.integers(-4, 4))


@settings(max_examples=200, deadline=None)
@given(star_polygons(), grid, grid)
def test_segment_hits_polygon_agrees_with_shapely_interiors(
    poly: Array, a: tuple[int, int], b: tuple[int, int]
) -> None:
    assume(a != b)
    oracle = shapely.LineString([a, b]).relate_pattern(shapely.Polygon(poly), "T********")
    assert hits((float(a[0]), float(a[1])), (float(b[0]), float(b[1])), ensure_ccw(poly)) is oracle


@settings(max_examples=150, deadline=None)
@given(star_polygons(), grid)
def test_point_in_polygon_agrees_with_shapely_off_the_boundary(poly: Array, p: tuple[int, int]) -> None:
    ring = shapely.Polygon(poly)
    assume(ring.exterior.distance(shapely.Point(p)) > 0)
    assert bool(point_in_polygon(pt(*p), poly)) is ring.contains(shapely.Point(p))


# --- convex hull and clipping ------------------------------------------------------------------


def test_convex_hull_is_counter_clockwise_without_interior_collinear_or_repeated_points() -> None:
    pts = as_points([[0, 0], [1, 0], [2, 0], [2, 2], [0, 2], [1, 1], [0, 1], [2, 2], [0.5, 1.5]])
    hull = convex_hull(pts)
    assert signed_area(hull) == pytest.approx(4.0)
    assert sorted(map(tuple, hull.tolist())) == [(0, 0), (0, 2), (2, 0), (2, 2)]
    assert not hull.flags.writeable


def test_convex_hull_of_few_or_collinear_points() -> None:
    assert convex_hull(as_points([[1, 1], [1, 1]])).tolist() == [[1, 1]]
    line = convex_hull(as_points([[0, 0], [1, 1], [2, 2], [3, 3]]))
    assert sorted(map(tuple, line.tolist())) == [(0, 0), (3, 3)]


def test_convex_hull_of_a_concave_polygon_bridges_the_notch() -> None:
    assert signed_area(convex_hull(U)) == pytest.approx(16.0)


def test_clip_convex_to_a_half_plane() -> None:
    half = clip_convex(SQUARE, pt(1, 0), 0.5)  # x <= 0.5
    assert signed_area(half) == pytest.approx(1.0)
    assert half[:, 0].max() == pytest.approx(0.5)
    diagonal = clip_convex(SQUARE, pt(1, 1), 2.0)  # x + y <= 2: the lower-left triangle
    assert abs(signed_area(diagonal)) == pytest.approx(2.0)
    assert len(diagonal) == 3


def test_clip_convex_keeps_everything_or_nothing() -> None:
    assert clip_convex(SQUARE, pt(1, 0), 5.0).tolist() == SQUARE.tolist()
    assert clip_convex(SQUARE, pt(1, 0), -1.0).shape == (0, 2)
    assert clip_convex(np.empty((0, 2)), pt(1, 0), 0.0).shape == (0, 2)


def test_clip_convex_through_vertices_adds_no_duplicates() -> None:
    touching = clip_convex(SQUARE, pt(1, 0), 0.0)  # only the left edge survives, degenerate
    assert abs(signed_area(touching)) == 0.0
    assert len(touching) == 2


@settings(max_examples=100, deadline=None)
@given(
    st.lists(point, min_size=3, max_size=10),
    st.floats(0, 2 * math.pi),
    st.floats(-50, 50, allow_nan=False),
)
def test_clip_convex_agrees_with_shapely_intersection(
    cloud: list[tuple[float, float]], angle: float, offset: float
) -> None:
    hull = shapely.MultiPoint(cloud).convex_hull
    assume(hull.geom_type == "Polygon" and hull.area > 1e-3)
    poly = ensure_ccw(as_points(hull.exterior.coords[:-1]))
    normal = pt(math.cos(angle), math.sin(angle))
    tangent = pt(-normal[1], normal[0])
    base = normal * offset
    big = 1e3
    halfplane = shapely.Polygon(
        [
            base + big * tangent,
            base - big * tangent,
            base - big * tangent - big * normal,
            base + big * tangent - big * normal,
        ]
    )
    clipped = clip_convex(poly, normal, offset)
    area = abs(signed_area(clipped)) if len(clipped) >= 3 else 0.0
    assert area == pytest.approx(hull.intersection(halfplane).area, abs=1e-6)


def test_point_in_polygon_tolerates_an_edge_of_subnormal_height() -> None:
    # Regression: the crossing abscissa of a non-straddling edge overflowed and, with warnings as
    # errors, raised; it is never used for such an edge.
    poly = as_points([[0, 0], [1, 5e-324], [1, 1], [0, 1]])
    assert bool(point_in_polygon(pt(0.5, 0.5), poly))
    assert not bool(point_in_polygon(pt(1.5, 0.5), poly))
    assert ray_crossings(pt(0.5, 0.5), poly, np.roll(poly, -1, axis=0)).tolist() == [
        False,
        True,
        False,
        False,
    ]


def test_signed_area_keeps_precision_far_from_the_origin() -> None:
    # Regression: unshifted, the products reach 1e10 and a 1 mm square at 1e5 m came out as 0,
    # so ensure_ccw could not tell its orientation.
    tiny = SQUARE * 5e-4 + 1e5
    assert signed_area(tiny) == pytest.approx(1e-6, rel=1e-6)
    assert signed_area(tiny[::-1]) == pytest.approx(-1e-6, rel=1e-6)
    assert signed_area(ensure_ccw(tiny[::-1])) > 0
    assert signed_area(np.empty((0, 2))) == 0.0


rings = st.lists(
    st.lists(st.tuples(st.floats(-1e3, 1e3), st.floats(-1e3, 1e3)), min_size=0, max_size=12),
    min_size=0,
    max_size=8,
)


@settings(max_examples=200, deadline=None)
@given(rings)
def test_ring_signed_areas_are_signed_area_of_each_ring(values: list[list[tuple[float, float]]]) -> None:
    counts = np.array([len(r) for r in values], dtype=np.int64)
    coords = np.array([p for r in values for p in r], dtype=np.float64).reshape(-1, 2)
    areas = ring_signed_areas(coords, counts)
    assert areas.shape == (len(values),)
    for ring, area in zip(values, areas.tolist(), strict=True):
        expected = signed_area(np.array(ring, dtype=np.float64).reshape(-1, 2))
        assert area == pytest.approx(expected, rel=1e-12, abs=1e-9)


@settings(max_examples=200, deadline=None)
@given(rings.filter(lambda rs: all(len(r) >= 3 for r in rs)))
def test_polygons_builds_what_polygon_builds(values: list[list[tuple[float, float]]]) -> None:
    """Same vertices, orientation and kind, read-only, and a copy of the caller's values.

    A ring whose area is at rounding level has no orientation to speak of (the two sum the same
    terms in another order): there only the vertices must agree, in either order.
    """
    kinds = ["rectangle" if k % 2 else "polygon" for k in range(len(values))]
    built = polygons(values, kinds)
    assert len(built) == len(values)
    for shape, ring, kind in zip(built, values, kinds, strict=True):
        one = Polygon(np.array(ring, dtype=np.float64), kind=kind)
        assert shape.kind == kind
        assert not shape.vertices.flags.writeable
        if abs(signed_area(one.vertices)) > 1e-6:
            assert np.array_equal(shape.vertices, one.vertices)
        else:
            assert np.array_equal(shape.vertices, one.vertices) or np.array_equal(
                shape.vertices, one.vertices[::-1]
            )
    with pytest.raises(ValueError, match="kinds"):
        polygons(values, [*kinds, "polygon"])
