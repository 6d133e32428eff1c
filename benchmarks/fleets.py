"""Benchmark of fleet planning: ``python -m benchmarks.fleets`` (not part of the tests).

Prints a markdown table, one row per case, timing :func:`planner.plan_fleet` as users call it
(preparing the static map included) and checking every answer with :func:`planner.verify_fleet`:

- ``paper-10``: ``examples/fleet-paper-10.json``, 10 robots of mixed size and speed in the
  paper-static map (target 20 ms);
- ``scale-100-25``: ``examples/fleet-scale-100-25.json``, 25 robots among 100 obstacles (100 ms);
- ``scale-1000-50``: 50 robots among ``examples/scale-1000.json``'s 1,000 obstacles, starts and
  goals drawn with a seeded generator where the robot is free of the obstacles and of the other
  robots' starts (goals) (500 ms).

Beside the median compute time: the fleet's makespan and sum of arrival times, and their
single-robot lower bounds — each robot's shortest path alone, length / speed, as the largest and as
the sum (no fleet plan is faster) — and the priority orders tried and refuges used. A case whose
budget (``--budget``, seconds per fleet) runs out is reported as a timeout, never as a time.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import planner
from planner import Fleet, FleetRobot, Robot
from planner.fleet.prioritised import separation
from schemas.convert import to_environment
from schemas.environment import EnvironmentIn
from schemas.fleet import FleetIn
from schemas.fleet_convert import to_fleet

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def _load_fleet(name: str) -> Fleet:
    return to_fleet(FleetIn.model_validate_json((EXAMPLES / f"{name}.json").read_bytes()))


def scale_1000_fleet(robots: int = 50, seed: int = 1000) -> Fleet:
    """``robots`` robots of scale-1000's size among its obstacles, placed by a seeded generator."""
    env = to_environment(EnvironmentIn.model_validate_json((EXAMPLES / "scale-1000.json").read_bytes()))
    ws = env.workspace
    assert ws is not None
    rng = np.random.default_rng(seed)
    robot = Robot(env.robot.radius, env.robot.clearance, env.robot.speed)
    need = separation(robot, robot)
    margin = robot.safety
    lo, hi = [ws.min_x + margin, ws.min_y + margin], [ws.max_x - margin, ws.max_y - margin]

    def clear(points: np.ndarray) -> np.ndarray:
        """Mask of ``points`` at least ``radius + clearance`` from every obstacle (boxes first)."""
        ok = np.ones(len(points), dtype=bool)
        for o in env.obstacles:
            x0, y0, x1, y1 = o.shape.bounds
            near = np.flatnonzero(
                (points[:, 0] > x0 - margin)
                & (points[:, 0] < x1 + margin)
                & (points[:, 1] > y0 - margin)
                & (points[:, 1] < y1 + margin)
            )
            if len(near):
                ok[near[o.shape.distance(points[near]) < margin]] = False
        return ok

    def pick(points: np.ndarray) -> list[np.ndarray]:
        taken: list[np.ndarray] = []
        for p in points[clear(points)]:
            if all(float(np.hypot(*(p - q))) >= need for q in taken):
                taken.append(p)
                if len(taken) == robots:
                    break
        return taken

    starts = pick(rng.uniform(lo, hi, size=(4 * robots, 2)))
    goals = pick(rng.uniform(lo, hi, size=(4 * robots, 2)))
    assert len(starts) == len(goals) == robots
    fleet_robots = tuple(
        FleetRobot(f"r{i}", robot, (float(s[0]), float(s[1])), (float(g[0]), float(g[1])), i)
        for i, (s, g) in enumerate(zip(starts, goals, strict=True))
    )
    return Fleet(fleet_robots, env.obstacles, ws)


@dataclass(frozen=True)
class Case:
    name: str
    make: Callable[[], Fleet]
    target_ms: float


CASES = (
    Case("paper-10", lambda: _load_fleet("fleet-paper-10"), 20.0),
    Case("scale-100-25", lambda: _load_fleet("fleet-scale-100-25"), 100.0),
    Case("scale-1000-50", scale_1000_fleet, 500.0),
)


def run_case(case: Case, runs: int, budget: float | None) -> str:
    fleet = case.make()
    times: list[float] = []
    result = None
    failure = ""
    for _ in range(runs):
        started = time.perf_counter()
        try:
            result = planner.plan_fleet(fleet, time_budget=budget)
        except planner.PlannerError as exc:
            failure = f"{exc.code} (robot {exc.robot_id}): {exc.message[:80]}"
            break
        times.append((time.perf_counter() - started) * 1000.0)
    n = len(fleet.robots)
    if result is None or failure:
        return f"| {case.name} | {n} | {failure} | – | – | – | – | ≤ {case.target_ms:g} ms: no |"
    report = planner.verify_fleet(result.members(fleet))
    bounds = [p.lower_bound or 0.0 for p in result.plans.values()]
    median = statistics.median(times)
    met = "yes" if median <= case.target_ms else "no"
    return (
        f"| {case.name} | {n} | {median:.{1 if median < 100 else 0}f} ms ({len(times)} runs) | "
        f"{result.makespan:.2f} s / {max(bounds):.2f} s | "
        f"{result.sum_of_arrivals:.2f} s / {sum(bounds):.2f} s | "
        f"{result.stats['orders']} / {result.stats['refuges']} | {'ok' if report.ok else 'INVALID'} | "
        f"≤ {case.target_ms:g} ms: {met} |"
    )


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=3, help="runs per case (median); default 3")
    parser.add_argument(
        "--budget", type=float, default=600.0, help="seconds per fleet (a run beyond it is a timeout)"
    )
    parser.add_argument("--cases", default=",".join(c.name for c in CASES), help="comma-separated names")
    args = parser.parse_args(argv)
    wanted = set(args.cases.split(","))
    load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
    print(
        f"fleets: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"load {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}, budget {args.budget:g} s per fleet\n"
    )
    print(
        "| case | robots | compute (median) | makespan / lower bound | sum of arrivals / lower bound "
        "| orders / refuges | verify_fleet | target |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for case in CASES:
        if case.name in wanted:
            print(run_case(case, args.runs, args.budget), flush=True)


if __name__ == "__main__":
    main()
