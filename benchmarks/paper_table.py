"""The paper's three experiments (Table 2) beside ours: ``python -m benchmarks.paper_table``.

Prints a markdown table: for each ``examples/paper-*.json``, the paper's shortest path, shortest
time and computation time, and ours for both planners (length, arrival, waits, median compute
time over repeated runs). The paper ran MATLAB 7.0 on a 1.86 GHz Core Solo; our scenario files
are reconstructions of its figures, so lengths are comparable in kind, not to the centimetre.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

import planner
from schemas.convert import to_environment
from schemas.environment import EnvironmentIn

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"

PAPER = {  # Table 2: shortest path (m), shortest time (s), computation time (ms)
    "paper-static": (19.37, 32.28, 3.5),
    "paper-partial": (14.12, 21.76, 4.1),
    "paper-dynamic": (16.15, 29.82, 6.2),
}


def measure(env: planner.Environment, algorithm: str, runs: int) -> tuple[planner.Plan, float]:
    times = []
    result = None
    for _ in range(runs):
        started = time.perf_counter()
        result = planner.plan(env, algorithm=algorithm, time_budget=None)
        times.append((time.perf_counter() - started) * 1000)
    assert result is not None
    return result, statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=21, help="runs per planner (median reported)")
    args = parser.parse_args()
    print(
        "| scenario | paper: length m / time s / ms | direction (ours): length / arrival / waits / ms "
        "| visibility (ours): length / arrival / waits / ms |"
    )
    print("| --- | --- | --- | --- |")
    for name, (length, arrival, ms) in PAPER.items():
        doc = json.loads((EXAMPLES / f"{name}.json").read_text())
        env = to_environment(EnvironmentIn.model_validate(doc))
        cells = [name, f"{length} / {arrival} / {ms}"]
        for algorithm in ("direction", "visibility"):
            result, median_ms = measure(env, algorithm, args.runs)
            cells.append(
                f"{result.length:.2f} / {result.duration:.2f} / {len(result.waits)} / {median_ms:.1f}"
            )
        print("| " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
