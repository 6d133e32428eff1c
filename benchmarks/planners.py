"""Benchmark of the visibility planner: ``python -m benchmarks.planners`` (not part of the tests).

Prints a markdown table. For paper-static, paper-partial's static part, scale-100, scale-1000 and
generated scenes (``--sizes``, default 10,000 static obstacles; seeded; mixed rectangles, discs,
convex and concave polygons in a square sized for the count, start and goal in opposite corners
kept free):

- ``vertices``: the circles the kernel's search may wrap (convex corners and circle obstacles);
- ``prepare``: median time of :func:`planner.shortest.visibility.prepare` (exact geometry, in the kernel);
- ``first``: median time of the first query on a freshly prepared map, so ``prepare + first`` is
  what a single request costs;
- ``repeated``: median time of the same query again on the same map (which keeps in its memo the
  tangents between its circles and which of them are free, so little is computed again);
- ``other``: median time of queries between random free points on that map after those two (up
  to 10 of them, 3 on 5,000 obstacles or more): what a robot asking the same map for ever new
  paths sees;
- path length, and the ratio to the paper's direction planner (box envelopes) with its time;
- extremitypathfinder 2.7.2 (a third-party visibility-graph planner, benchmark dependency only) on
  the same envelope polygons, where the scene is small enough for its quadratic preparation.

``--dynamic`` adds the moving-obstacle table: paper-partial, paper-dynamic, scale-dyn-100 and
generated 100 static + 50 moving, 1,000 static + 100 moving, planned end to end by
:func:`planner.plan` (fresh and with a prepared map) beside the paper's planner; see
:func:`dynamic_rows`.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import statistics
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import shapely

import planner
from planner import (
    Budget,
    Circle,
    Environment,
    Obstacle,
    Polygon,
    Robot,
    Trajectory,
    Workspace,
    polygon,
    rectangle,
)
from planner.geometry import polyline_length
from planner.model import Shape
from planner.shortest.visibility import StaticMap, prepare, shortest_path

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
ROBOT = Robot(0.2, 0.1, 0.6)
SIZES = (10000,)


# --- scenes -----------------------------------------------------------------------------------------


def generate(count: int, seed: int, *, moving: int = 0) -> Environment:
    """A seeded scene of ``count`` static (and ``moving``) obstacles in a square of side
    ``6.3 sqrt(count)`` m; start and goal in opposite corners, 2 m clear of every envelope."""
    rng = np.random.default_rng(seed)
    side = 6.3 * math.sqrt(max(count, 1))
    start, goal = np.array([1.0, 1.0]), np.array([side - 1.0, side - 1.0])
    keep_clear = 2.0 + ROBOT.safety
    obstacles: list[Obstacle] = []
    while len(obstacles) < count:
        shape = _random_shape(rng, side)
        if isinstance(shape, Polygon) and not shapely.Polygon(shape.vertices).is_valid:
            continue  # an angular sort with a gap wider than pi can cross itself
        if min(float(shape.distance(start)), float(shape.distance(goal))) < keep_clear:
            continue
        obstacles.append(Obstacle(f"s{len(obstacles)}", shape))
    for k in range(moving):
        c = rng.uniform(0.2 * side, 0.8 * side, size=2)
        disc = Circle(c, float(rng.uniform(0.3, 0.8)))
        heading = rng.uniform(0, 2 * math.pi)
        speed = float(rng.uniform(0.1, 0.5))
        v = (speed * math.cos(heading), speed * math.sin(heading))
        obstacles.append(Obstacle(f"m{k}", disc, Trajectory.from_velocity(v, float(rng.uniform(10, 60)))))
    ws = Workspace(0.0, 0.0, side, side)
    return Environment(
        ROBOT, (float(start[0]), float(start[1])), (float(goal[0]), float(goal[1])), tuple(obstacles), ws
    )


def _random_shape(rng: np.random.Generator, side: float) -> Shape:
    cx, cy = rng.uniform(0, side, size=2)
    kind = rng.choice(["rectangle", "circle", "convex", "concave"], p=[0.3, 0.25, 0.2, 0.25])
    if kind == "rectangle":
        w, h = rng.uniform(0.4, 3.0, size=2)
        return rectangle((cx - w / 2, cy - h / 2), (cx + w / 2, cy + h / 2))
    if kind == "circle":
        return Circle(np.array([cx, cy]), float(rng.uniform(0.3, 1.5)))
    n = int(rng.integers(4, 9))
    angles = np.sort(rng.uniform(0, 2 * math.pi, size=n))
    radii = rng.uniform(0.6, 1.6, size=n) if kind == "convex" else rng.uniform(0.3, 2.0, size=n)
    pts = np.column_stack((cx + radii * np.cos(angles), cy + radii * np.sin(angles)))
    if kind == "convex":
        from planner.geometry import convex_hull

        pts = convex_hull(pts)
    return polygon(pts)


def scenario(name: str) -> Environment:
    from tests.scenarios import load_environment

    return load_environment(name)


# --- measurement ------------------------------------------------------------------------------------


def timed(fn: Callable[[], Any]) -> tuple[Any, float]:
    t0 = time.perf_counter()
    out = fn()
    return out, (time.perf_counter() - t0) * 1000.0


@dataclass
class Row:
    scene: str
    obstacles: int
    vertices: int = 0
    prepare_ms: float = math.nan
    cold_ms: float = math.nan
    warm_ms: float = math.nan
    other_ms: float = math.nan
    length: float = math.nan
    direction_length: float = math.nan
    direction_ms: float = math.nan
    note: str = ""


def measure(
    name: str, env: Environment, runs: int, *, direction: bool, direction_budget: float, budget: float
) -> Row:
    """Median prepare / cold query / warm query times of the visibility planner on ``env``."""
    statics = env.static_obstacles
    row = Row(name, len(statics))
    prep, cold, warm = [], [], []
    for _ in range(runs):
        m, dt = timed(lambda: prepare(statics, env.robot, envelope="exact", workspace=env.workspace))
        prep.append(dt)
        try:
            (path, _), dt = timed(lambda m=m: shortest_path(m, env.start, env.goal, budget=Budget(budget)))
        except planner.PlannerError as err:
            row.vertices, row.prepare_ms, row.note = (
                m.node_count,
                statistics.median(prep),
                err.code,
            )
            return row
        cold.append(dt)
        _, dt = timed(lambda m=m: shortest_path(m, env.start, env.goal, budget=Budget(budget)))
        warm.append(dt)
    row.vertices = m.node_count
    row.prepare_ms, row.cold_ms, row.warm_ms = (statistics.median(x) for x in (prep, cold, warm))
    other = []
    for a, b in free_pairs(env, m, 3 if len(statics) >= 5000 else 10, seed=len(statics)):
        try:
            other.append(timed(lambda m=m, a=a, b=b: shortest_path(m, a, b, budget=Budget(budget)))[1])
        except planner.NoPath:
            pass
    if other:
        row.other_ms = statistics.median(other)
    row.length = polyline_length(path)
    if direction:
        try:
            from planner.paper.waiting import plan_direction
        except ImportError:
            row.note = "direction n/a"
        else:
            static_env = Environment(env.robot, env.start, env.goal, statics, env.workspace)
            try:
                plan, dt = timed(
                    lambda: plan_direction(static_env, envelope="box", budget=Budget(direction_budget))
                )
                row.direction_length, row.direction_ms = plan.length, dt
            except planner.PlannerError as err:
                row.note = f"direction: {err.code}"
    return row


def free_pairs(env: Environment, m: StaticMap, count: int, seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """``count`` seeded pairs of points where the robot may stand, in the scene's bounds."""
    if env.workspace is not None:
        lo = np.array([env.workspace.min_x, env.workspace.min_y])
        hi = np.array([env.workspace.max_x, env.workspace.max_y])
    else:
        lo, hi = np.min([env.start, env.goal], axis=0) - 1.0, np.max([env.start, env.goal], axis=0) + 1.0
    rng = np.random.default_rng(seed)
    points: list[np.ndarray] = []
    for _ in range(1000 * count):
        if len(points) == 2 * count:
            break
        p = rng.uniform(lo, hi)
        if m.point_free(p):
            points.append(p)
    return list(zip(points[::2], points[1::2], strict=False))


def epf_row(name: str, m: StaticMap, env: Environment, runs: int) -> tuple[str, str]:
    """extremitypathfinder on the obstacles' envelopes as polygons (GEOS, arcs circumscribed in
    0.1 rad steps: it plans for polygons only) inside a boundary box."""
    try:
        from extremitypathfinder import PolygonEnvironment
    except ImportError:
        return name, "| extremitypathfinder n/a (pip install the `bench` extra) |"
    from planner.envelopes import envelope_polygons

    shapes = [o.shape for o in env.static_obstacles]
    envelopes = envelope_polygons(shapes, env.robot.safety - m.tol, "exact", tol=m.tol)
    rings = [r for r, hole in zip(envelopes.rings, envelopes.is_hole.tolist(), strict=True) if not hole]
    pts = np.vstack([*rings, np.array([env.start, env.goal])])
    lo, hi = pts.min(axis=0) - 1.0, pts.max(axis=0) + 1.0
    boundary = [(lo[0], lo[1]), (hi[0], lo[1]), (hi[0], hi[1]), (lo[0], hi[1])]
    holes = [[tuple(p) for p in r[::-1]] for r in rings]  # its holes are clockwise
    prep, query = [], []
    length = math.nan
    warnings.simplefilter("ignore", UserWarning)  # it warns that store() already prepared
    for _ in range(runs):
        epf = PolygonEnvironment()

        def build(e: Any = epf) -> None:
            e.store(boundary, holes, validate=False)
            e.prepare()

        _, dt = timed(build)
        prep.append(dt)
        (path, length), dt = timed(lambda e=epf: e.find_shortest_path(env.start, env.goal))
        query.append(dt)
    return name, (
        f"| {name} (extremitypathfinder 2.7.2, polygonal envelopes) | {len(envelopes.points)} "
        f"| {statistics.median(prep):.1f} | {statistics.median(query):.2f} | – | – "
        f"| {statistics.median(prep) + statistics.median(query):.1f} | {float(length):.3f} | – | – |"
    )


DYNAMIC_TARGETS = {"paper-partial": 5.0, "paper-dynamic": 5.0, "scale-dyn-100": 50.0}


def dynamic_scenes(seed: int) -> list[tuple[str, Environment, float | None]]:
    """The moving-obstacle scenes of issue 11 with their targets (ms): the shared scenarios and
    generated 100 static + 50 moving, 1,000 static + 100 moving."""
    import schemas
    from schemas.convert import to_environment

    out: list[tuple[str, Environment, float | None]] = []
    for name, target in DYNAMIC_TARGETS.items():
        out.append((name, to_environment(schemas.load_environment(EXAMPLES / f"{name}.json")), target))
    out.append(("100 static + 50 moving", generate(100, seed + 50, moving=50), 50.0))
    out.append(("1,000 static + 100 moving", generate(1000, seed + 100, moving=100), 500.0))
    return out


def dynamic_rows(runs: int, seed: int = 2100, with_direction: bool = True) -> list[str]:
    """Earliest arrival among moving obstacles, end to end by :func:`planner.plan` (median ms):
    ``plan`` prepares the static map too, ``prepared`` reuses one; beside it the paper's planner."""
    out = [
        "| scene | plan ms | prepared ms | target ms | arrival s | proven earliest | direction ms | "
        "direction arrival s |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for name, env, target in dynamic_scenes(seed):
        cells: list[str] = []
        try:
            plan_ms = statistics.median(
                timed(lambda e=env: planner.plan(e, time_budget=30.0))[1] for _ in range(runs)
            )
            prepared = planner.prepare(env)
            result, _ = timed(lambda e=env, p=prepared: planner.plan(e, time_budget=30.0, prepared=p))
            prep_ms = statistics.median(
                timed(lambda e=env, p=prepared: planner.plan(e, time_budget=30.0, prepared=p))[1]
                for _ in range(runs)
            )
            cells += [
                fmt(plan_ms, 2),
                fmt(prep_ms, 2),
                fmt(target or math.nan, 0),
                f"{result.duration:.3f}",
                str(result.stats.get("proven_earliest", "–")),
            ]
        except planner.PlannerError as err:
            cells += [err.code, "–", fmt(target or math.nan, 0), "–", "–"]
        if with_direction:
            try:
                paper, dt = timed(lambda e=env: planner.plan(e, algorithm="direction", time_budget=30.0))
                cells += [fmt(dt, 1), f"{paper.duration:.3f}"]
            except planner.PlannerError as err:
                cells += [err.code, "–"]
        else:
            cells += ["–", "–"]
        out.append(f"| {name} | " + " | ".join(cells) + " |")
    return out


# --- output -----------------------------------------------------------------------------------------


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import shapely

    return (
        f"{cpu}, {os.cpu_count()} cores; Python {platform.python_version()}, numpy {np.__version__}, "
        f"shapely {shapely.__version__} (GEOS {'.'.join(map(str, shapely.geos_version))})"
    )


def fmt(x: float, digits: int = 1) -> str:
    return "–" if math.isnan(x) else f"{x:.{digits}f}"


def table(rows: Sequence[Row]) -> list[str]:
    lines = [
        "| scene | vertices | prepare ms | query ms (first) | query ms (repeated) | query ms (other) "
        "| prepare + first ms | length m | direction m (ms) | length / direction |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        ratio = r.length / r.direction_length if r.direction_length == r.direction_length else math.nan
        d = f"{fmt(r.direction_length, 3)} ({fmt(r.direction_ms, 0)})"
        if r.note:
            d = f"{d}; {r.note}"
        lines.append(
            f"| {r.scene} ({r.obstacles} obstacles) | {r.vertices} | {fmt(r.prepare_ms)} "
            f"| {fmt(r.cold_ms, 2)} | {fmt(r.warm_ms, 2)} | {fmt(r.other_ms, 2)} "
            f"| {fmt(r.prepare_ms + r.cold_ms)} "
            f"| {fmt(r.length, 3)} | {d} | {fmt(ratio, 4)} |"
        )
    return lines


def main(argv: Sequence[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5, help="runs per measurement (median); 10,000 uses fewer")
    ap.add_argument("--sizes", type=int, nargs="*", default=list(SIZES), help="generated scene sizes")
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--no-direction", action="store_true", help="skip the paper's planner")
    ap.add_argument("--direction-budget", type=float, default=20.0, help="seconds for the paper's planner")
    ap.add_argument(
        "--epf-max-obstacles", type=int, default=100, help="largest scene for extremitypathfinder"
    )
    ap.add_argument("--budget", type=float, default=300.0, help="seconds allowed for one visibility query")
    ap.add_argument("--dynamic", action="store_true", help="add the moving-obstacle rows")
    args = ap.parse_args(argv)

    scenes: list[tuple[str, Environment]] = [
        (n, scenario(n)) for n in ("paper-static", "paper-partial", "scale-100", "scale-1000")
    ]
    scenes += [(f"generated-{k}", generate(k, args.seed + k)) for k in args.sizes]
    rows, epf = [], []
    for name, env in scenes:
        runs = args.runs if len(env.static_obstacles) < 5000 else 1
        row = measure(
            name,
            env,
            runs,
            direction=not args.no_direction,
            direction_budget=args.direction_budget,
            budget=args.budget,
        )
        rows.append(row)
        print(table([row])[-1], flush=True)  # progress; the full table follows
        if 0 < row.vertices and len(env.static_obstacles) <= args.epf_max_obstacles:
            m = prepare(env.static_obstacles, env.robot, workspace=env.workspace)
            epf.append(epf_row(name, m, env, max(1, min(runs, 3)))[1])
    print(f"Machine: {machine()}\n", flush=True)
    print("\n".join(table(rows)))
    if epf:
        print(
            "\n| same scene, other planner | vertices | prepare ms | query ms | | "
            "| prepare + query ms | length m | | |"
        )
        print("|---|---:|---:|---:|---|---|---:|---:|---|---|")
        print("\n".join(epf))
    if args.dynamic:
        print("\nAmong moving obstacles (earliest arrival):\n")
        print("\n".join(dynamic_rows(args.runs, with_direction=not args.no_direction)))


if __name__ == "__main__":
    main()
