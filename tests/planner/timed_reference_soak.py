"""Soak: the timed reference's check on many random dynamic scenes (issue 11), outside the test run.

    python -m tests.planner.timed_reference_soak --examples 2000             # or until --minutes
    python -m tests.planner.timed_reference_soak --minutes 10 --seed 7 --out /tmp/soak
    python -m tests.planner.timed_reference_soak --shrink c --seed 7         # a minimal failing scene

Each scene of :func:`tests.planner.test_timed_reference.dynamic_scenes` goes through
:func:`~tests.planner.test_timed_reference.check_scene` — both planners and the brute-force
reference, properties (a)-(f) of that module. Nothing stops at a failure: every scene that breaks a
property, and every exception other than the planner's typed errors (including the reference's own
:class:`~tests.planner.timed_reference.ReferenceUnsound`), is counted and, with ``--out``, written as
a scene file (``FORMAT.md``) with what went wrong. The report gives the counts per property and
answer, the slowest scenes, and every failure's first line; the exit status is 0 only when nothing
broke.

``--shrink LETTERS`` instead runs Hypothesis until a scene breaks one of those properties and lets
it shrink that scene, then prints the smallest one found (its report and scene file).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import traceback
from collections import Counter
from pathlib import Path
from typing import Any

from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import seed as hypothesis_seed

from planner import Environment

from .test_timed_reference import check_scene, dynamic_scenes, scene_document

__all__ = ["main"]


class Soak:
    """Counts and failures of one soak run."""

    def __init__(self, out: Path | None, deadline: float) -> None:
        self.out = out
        self.deadline = deadline
        self.counts: Counter[str] = Counter()
        self.failures: list[tuple[str, dict[str, Any]]] = []
        self.slowest: list[tuple[float, str]] = []
        self.started = time.monotonic()

    def run_one(self, env: Environment) -> None:
        if time.monotonic() > self.deadline:
            self.counts["skipped (time up)"] += 1
            return
        self.counts["scenes"] += 1
        for o in env.moving_obstacles:
            self.counts["mover " + o.id.rsplit("-", 1)[0]] += 1
        began = time.perf_counter()
        try:
            out = check_scene(env)
        except Exception as exc:  # (a) at its worst, or the reference itself: record, go on
            self.counts[f"exception {type(exc).__name__}"] += 1
            self._fail(f"exception {type(exc).__name__}: {exc}".split("\n")[0], env, traceback.format_exc())
            return
        seconds = time.perf_counter() - began
        self.slowest = sorted([*self.slowest, (seconds, json.dumps(scene_document(env)))], reverse=True)[:3]
        self.counts[
            "reference " + ("reaches the goal" if out.reference is not None else "finds nothing")
        ] += 1
        for name in out.plans:
            self.counts[f"{name}: {out.code(name)}"] += 1
        for letter, _ in out.violations:
            self.counts[f"broken ({letter})"] += 1
        if out.violations:
            self._fail("; ".join(out.broken("abcdef")), env, out.report())

    def _fail(self, headline: str, env: Environment, detail: str) -> None:
        doc = scene_document(env)
        self.failures.append((headline, doc))
        if self.out is not None:
            self.out.mkdir(parents=True, exist_ok=True)
            path = self.out / f"failure-{len(self.failures):04d}.json"
            path.write_text(json.dumps({**doc, "soak": {"headline": headline, "detail": detail}}, indent=1))

    def report(self) -> str:
        lines = [f"timed reference soak: {time.monotonic() - self.started:.0f} s"]
        lines += [f"  {k}: {v}" for k, v in sorted(self.counts.items())]
        lines.append("slowest scenes (s):")
        lines += [f"  {s:.2f}  {doc}" for s, doc in self.slowest]
        lines.append(f"failures: {len(self.failures)}")
        lines += [f"  {h}\n    {json.dumps(doc)}" for h, doc in self.failures]
        return "\n".join(lines)


def soak(examples: int, minutes: float | None, seed: int, out: Path | None) -> Soak:
    deadline = time.monotonic() + (minutes * 60 if minutes is not None else float("inf"))
    state = Soak(out, deadline)

    @settings(
        max_examples=examples,
        deadline=None,
        database=None,
        phases=[Phase.generate],
        suppress_health_check=list(HealthCheck),
    )
    @hypothesis_seed(seed)
    @given(env=dynamic_scenes())
    def run(env: Environment) -> None:
        state.run_one(env)

    run()
    return state


def shrink(letters: str, examples: int, seed: int) -> int:
    """Search for a scene breaking one of ``letters`` and shrink it; print the smallest found."""
    last: list[str] = []

    @settings(
        max_examples=examples,
        deadline=None,
        database=None,
        phases=[Phase.generate, Phase.shrink],
        suppress_health_check=list(HealthCheck),
    )
    @hypothesis_seed(seed)
    @given(env=dynamic_scenes())
    def run(env: Environment) -> None:
        out = check_scene(env)
        if out.broken(letters):
            last[:] = [out.report(letters)]
            raise AssertionError(out.broken(letters)[0])

    try:
        run()
    except AssertionError:
        print(last[0] if last else "failed, without a report")
        return 1
    print(f"no scene among {examples} breaks ({letters})")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--examples", type=int, default=2000, help="scenes at most (default 2000)")
    parser.add_argument("--minutes", type=float, default=None, help="stop drawing new scenes after this")
    parser.add_argument("--seed", type=int, default=0, help="Hypothesis seed (default 0)")
    parser.add_argument("--out", type=Path, default=None, help="directory for failing scene files")
    parser.add_argument("--shrink", metavar="LETTERS", default=None, help="shrink a scene breaking these")
    args = parser.parse_args(argv)
    if args.shrink:
        return shrink(args.shrink, args.examples, args.seed)
    state = soak(args.examples, args.minutes, args.seed, args.out)
    print(state.report())
    return 1 if state.failures else 0


if __name__ == "__main__":
    sys.exit(main())
