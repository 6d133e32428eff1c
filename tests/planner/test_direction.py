"""The paper's direction concept, by its worked examples (Table 1, Figures 2–4) with hand-computed
numbers."""

from __future__ import annotations

from math import hypot

import numpy as np
import pytest

import planner
from planner import Environment, Obstacle, Robot, rectangle
from planner.paper.direction import pass_through_edges, vertex_signs
from planner.verify import assert_valid

SAFETY = 0.5
ROBOT = Robot(radius=0.3, clearance=0.2, speed=1.0)


def box_obstacle(oid: str, env_min: tuple[float, float], env_max: tuple[float, float]) -> Obstacle:
    """An obstacle whose amplified box envelope is exactly ``env_min .. env_max``."""
    lo = (env_min[0] + SAFETY, env_min[1] + SAFETY)
    hi = (env_max[0] - SAFETY, env_max[1] - SAFETY)
    return Obstacle(oid, rectangle(lo, hi))


def direction(env: Environment) -> planner.Plan:
    result = planner.plan(env, algorithm="direction", time_budget=None)
    assert_valid(env, result)
    return result


# Figure 2: S -> T along +x; the envelope's corners A, B lie left of the line, C, D right.
S, T = (0.0, 0.0), (10.0, 0.0)
A, B, C, D = (6.0, 1.0), (4.0, 1.0), (4.0, -2.0), (6.0, -2.0)
FIGURE_2 = Environment(ROBOT, S, T, (box_obstacle("box", (4.0, -2.0), (6.0, 1.0)),))


def test_table_1_signs_left_negative_right_positive() -> None:
    signs = vertex_signs(np.array(S), np.array(T), np.array([A, B, C, D]))
    assert signs.tolist() == [-1, -1, 1, 1]


def test_table_1_pass_through_edges_have_positive_sign_products() -> None:
    signs = vertex_signs(np.array(S), np.array(T), np.array([A, B, C, D]))
    # edges AB, BC, CD, DA
    assert pass_through_edges(signs).tolist() == [True, False, True, False]


def test_a_vertex_on_the_line_has_sign_zero() -> None:
    assert vertex_signs(np.array(S), np.array(T), np.array([[5.0, 0.0]])).tolist() == [0]


def test_figure_2_two_alternatives_with_their_euclidean_lengths() -> None:
    path_1 = hypot(*B) + 2.0 + hypot(T[0] - A[0], A[1])  # S-B-A-T, left
    path_2 = hypot(*C) + 2.0 + hypot(T[0] - D[0], D[1])  # S-C-D-T, right
    result = direction(FIGURE_2)
    lengths = sorted(a.length for a in result.alternatives)
    assert lengths == pytest.approx(sorted([path_1, path_2]), abs=1e-9)
    assert result.length == pytest.approx(min(path_1, path_2), abs=1e-9)
    assert [tuple(p) for p in result.waypoints[:, :2]] == [S, B, A, T]


def test_figure_3_a_concave_obstacle_is_negotiated_around_its_enclosing_rectangle() -> None:
    # An L whose bounding box is [4, 6] x [-1, 2]; amplified: [3.5, 6.5] x [-1.5, 2.5].
    ell = Obstacle("ell", planner.polygon([[4, -1], [6, -1], [6, 0], [5, 0], [5, 2], [4, 2]]))
    env = Environment(ROBOT, S, T, (ell,))
    below = hypot(3.5, 1.5) + 3.0 + hypot(3.5, 1.5)
    result = direction(env)
    assert result.length == pytest.approx(below, abs=1e-9)
    assert {round(a.length, 9) for a in result.alternatives} == {
        round(below, 9),
        round(hypot(3.5, 2.5) * 2 + 3.0, 9),
    }


def test_figure_4_recursion_from_the_last_manoeuvred_points_picks_the_shortest() -> None:
    env = Environment(
        ROBOT,
        (0.0, 0.0),
        (20.0, 0.0),
        (box_obstacle("first", (4.0, -1.0), (6.0, 2.0)), box_obstacle("second", (12.0, -3.0), (14.0, 1.0))),
    )
    under_then_over = hypot(4, 1) + 2 + hypot(6, 2) + 2 + hypot(6, 1)
    # Over the first, the line from its corner (6, 2) to T clips the second's top-right corner.
    over_first = hypot(4, 2) + 2 + hypot(8, 1) + hypot(6, 1)
    result = direction(env)
    assert result.length == pytest.approx(under_then_over, abs=1e-9)
    assert [tuple(p) for p in result.waypoints[:, :2]] == [
        (0.0, 0.0),
        (4.0, -1.0),
        (6.0, -1.0),
        (12.0, 1.0),
        (14.0, 1.0),
        (20.0, 0.0),
    ]
    assert any(a.length == pytest.approx(over_first) for a in result.alternatives)


def test_touching_envelopes_leave_the_gap_between_them_open() -> None:
    env = Environment(
        ROBOT,
        (5.0, 0.0),
        (5.0, 10.0),
        (box_obstacle("left", (0.0, 4.0), (5.0, 6.0)), box_obstacle("right", (5.0, 4.0), (10.0, 6.0))),
    )
    assert direction(env).length == pytest.approx(10.0)


def test_overlapping_envelopes_are_negotiated_as_one_cluster() -> None:
    env = Environment(
        ROBOT,
        (0.0, 0.0),
        (10.0, 0.0),
        (box_obstacle("a", (3.0, -1.0), (5.0, 3.0)), box_obstacle("b", (4.0, -3.0), (6.0, 1.0))),
    )
    result = direction(env)
    # Under the cluster: (0,0) -> (4,-3) -> (6,-3) -> (10,0)
    assert result.length == pytest.approx(hypot(4, 3) + 2 + hypot(4, 3), abs=1e-9)


def test_an_alternative_outside_the_workspace_is_invalid() -> None:
    env = Environment(
        ROBOT,
        (0.0, 0.0),
        (10.0, 0.0),
        (box_obstacle("box", (4.0, -1.0), (6.0, 2.0)),),
        workspace=planner.Workspace(-1.0, -0.5, 11.0, 5.0),
    )
    result = direction(env)
    assert result.length == pytest.approx(hypot(4, 2) * 2 + 2, abs=1e-9)  # over the top only


def test_walled_in_goal_is_an_honest_no_path() -> None:
    walls = (
        box_obstacle("n", (2.0, 3.0), (8.0, 5.0)),
        box_obstacle("s", (2.0, -5.0), (8.0, -3.0)),
        box_obstacle("w", (2.0, -5.0), (4.0, 5.0)),
        box_obstacle("e", (6.0, -5.0), (8.0, 5.0)),
    )
    env = Environment(ROBOT, (0.0, 0.0), (5.0, 0.0), walls)
    with pytest.raises(planner.NoPath):
        planner.plan(env, algorithm="direction", time_budget=None)


def test_the_direction_planner_refuses_exact_envelopes() -> None:
    with pytest.raises(planner.InvalidEnvironment) as err:
        planner.plan(FIGURE_2, algorithm="direction", envelope="exact")
    assert err.value.field == "planner.envelope"
