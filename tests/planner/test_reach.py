"""A circle's reach — how far a free tangent can run from it, by direction — is an upper bound
(no free tangent runs farther), and the search that drops tangents by it answers exactly as the
search that tests them all.

The reach is what keeps a search among thousands of obstacles near its path: most tangents a
circle has there are blocked, and the reach proves it without testing them (docs/visibility.md).
It is only ever allowed to be loose, never short, so these scenes are dense and mixed: concave
and convex polygons, discs, overlaps, point robots, with and without a workspace."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from planner import NoPath, Obstacle, Robot, Workspace
from planner.geometry import Array, polyline_length
from planner.shortest.visibility import StaticMap, path_plan, prepare, shortest_path
from planner.verify import assert_valid
from tests.planner.strategies import shapes
from tests.scenarios import load_environment

SIDE = 30.0
NEVER = 2**31 - 1  # reach_from: no band is ever pruned


@st.composite
def dense_maps(draw: st.DrawFn) -> tuple[tuple[Obstacle, ...], Robot, Workspace | None]:
    count = draw(st.integers(20, 70))
    anywhere = st.floats(0.0, SIDE)
    obstacles = tuple(Obstacle(f"o{i}", draw(shapes(anywhere, anywhere))) for i in range(count))
    radius = draw(st.sampled_from([0.3, 0.05, 0.0]))
    workspace = draw(st.sampled_from([Workspace(0.0, 0.0, SIDE, SIDE), None]))
    return obstacles, Robot(radius, 0.1 if radius else 0.0, 1.0), workspace


def _tangents(c: Array, k: Array, v: int, sigma: int) -> tuple[Array, Array, Array, Array]:
    """Every tangent from circle v (wrapped sigma) to every other circle, either way round:
    departure and arrival points, unit directions, lengths (as kernel/geometry.hpp's tangent)."""
    others = np.delete(np.arange(len(c)), v)
    cw = np.concatenate((c[others], c[others]))
    kw = np.concatenate((k[others], -k[others]))
    kv = sigma * k[v]
    d_c = cw - c[v]
    l2 = np.einsum("ij,ij->i", d_c, d_c)
    q = kw - kv
    ok = l2 - q * q > 0
    d_c, l2, q, cw, kw = d_c[ok], l2[ok], q[ok], cw[ok], kw[ok]
    lam = np.sqrt(l2 - q * q)
    left = np.column_stack((-d_c[:, 1], d_c[:, 0]))
    d = (lam[:, None] * d_c - q[:, None] * left) / l2[:, None]
    ld = np.column_stack((-d[:, 1], d[:, 0]))
    return c[v] - kv * ld, cw - kw[:, None] * ld, d, lam


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scene=dense_maps(), seed=st.integers(0, 2**32 - 1))
def test_no_free_tangent_runs_farther_than_its_circles_reach(
    scene: tuple[tuple[Obstacle, ...], Robot, Workspace | None], seed: int
) -> None:
    obstacles, robot, workspace = scene
    kernel = prepare(obstacles, robot, workspace=workspace).kernel
    c, rho, ein, eout, _, full = kernel.nodes()
    rng = np.random.default_rng(seed)
    for v in rng.choice(len(c), size=min(len(c), 12), replace=False):
        for sigma in (1, -1):
            bound = kernel.reach(int(v), sigma)
            dep, arr, d, length = _tangents(c, rho, int(v), sigma)
            # The tangents a path may take: a corner's leave within its cone (as the search's
            # in_cone, to its angle tolerance).
            u = sigma * d
            in_cone = bool(full[v]) | (
                (ein[v, 0] * u[:, 1] - ein[v, 1] * u[:, 0] >= -1e-9)
                & (u[:, 0] * eout[v, 1] - u[:, 1] * eout[v, 0] >= -1e-9)
            )
            free = kernel.segments_free(dep, arr, kernel.need).astype(bool) & in_cone
            sector = np.floor((np.arctan2(d[:, 1], d[:, 0]) + math.pi) * len(bound) / (2 * math.pi))
            sector = np.clip(sector.astype(int), 0, len(bound) - 1)
            limit = bound[sector] * (1 + 1e-9) + 1e-9
            over = free & (length > limit)
            assert not over.any(), (int(v), sigma, length[over][:3], limit[over][:3])


def _lengths(m: StaticMap, pairs: list[tuple[Array, Array]]) -> list[float | None]:
    out: list[float | None] = []
    for a, b in pairs:
        try:
            out.append(polyline_length(shortest_path(m, a, b)[0]))
        except NoPath:
            out.append(None)
    return out


def _free_points(m: StaticMap, count: int, seed: int) -> list[Array]:
    rng = np.random.default_rng(seed)
    points: list[Array] = []
    for _ in range(200 * count):
        p = rng.uniform(0.0, SIDE, size=2)
        if m.point_free(p):
            points.append(p)
            if len(points) == count:
                break
    return points


def _same_answers(ours: list[float | None], theirs: list[float | None]) -> bool:
    return all(
        (x is None and y is None)
        or (x is not None and y is not None and x == pytest.approx(y, rel=1e-9, abs=1e-9))
        for x, y in zip(ours, theirs, strict=True)
    )


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scene=dense_maps(), seed=st.integers(0, 2**32 - 1))
def test_pruning_by_reach_never_changes_an_answer(
    scene: tuple[tuple[Obstacle, ...], Robot, Workspace | None], seed: int
) -> None:
    obstacles, robot, workspace = scene
    pruned = prepare(obstacles, robot, workspace=workspace, reach_from=0)
    whole = prepare(obstacles, robot, workspace=workspace, reach_from=NEVER)
    points = _free_points(pruned, 8, seed)
    pairs = list(zip(points[::2], points[1::2], strict=False))
    assert _same_answers(_lengths(pruned, pairs), _lengths(whole, pairs))


@pytest.mark.parametrize("name", ["scale-100", "scale-1000"])
def test_a_scale_scene_plans_the_same_path_pruned_or_not_with_fewer_candidates(name: str) -> None:
    env = load_environment(name)
    lengths, pushes = [], []
    for reach_from in (0, None, NEVER):
        m = prepare(env.obstacles, env.robot, workspace=env.workspace, reach_from=reach_from)
        path, stats = shortest_path(m, env.start, env.goal)
        assert_valid(env, path_plan(path, env.robot.speed, envelope="exact"))
        lengths.append(polyline_length(path))
        pushes.append(stats["pushes"])
    assert lengths[0] == pytest.approx(lengths[2], rel=1e-9)
    assert lengths[1] == pytest.approx(lengths[2], rel=1e-9)
    assert pushes[0] < pushes[2] / 2


def test_among_many_obstacles_most_directions_are_bounded_near_the_circle() -> None:
    env = load_environment("scale-1000")  # 1,000 obstacles in 200 m by 200 m
    kernel = prepare(env.obstacles, env.robot, workspace=env.workspace).kernel
    rng = np.random.default_rng(7)
    medians = [
        np.median(kernel.reach(int(v), 1)) for v in rng.choice(kernel.node_count, size=20, replace=False)
    ]
    assert np.median(medians) < 30.0
