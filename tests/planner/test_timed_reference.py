"""Earliest arrival among moving obstacles, checked against a brute-force reference (issue 11).

:mod:`tests.planner.timed_reference` is a slow, simple, *sound* time-expanded lattice search that
shares no code with the planners: whatever it finds is a valid plan (it says so only after
:func:`planner.verify` agrees). So on random small dynamic scenes — a 10 x 10 m workspace, up to
three static obstacles, one to three movers among them movers that never stop, movers that park on
the straight path for a while (or for good), movers that sit on the goal for a while and movers on
timed trajectories — these must hold:

(a) :func:`planner.plan` raises nothing but the planner's typed errors (never a 500);
(b) every plan it returns passes :func:`planner.verify`;
(c) where the reference reaches the goal, the visibility planner does not answer ``no_path`` (nor a
    blocked start or goal): a typed ``timeout`` is allowed, since it does not claim there is none;
(d) where both plan, the visibility planner arrives no later than the reference: the reference's
    plan is one valid plan, and the planner claims the earliest it can prove;
(e) no plan arrives before the lower bound it reports;
(f) where the paper's ``direction`` planner plans too, visibility arrives no later than it.

:func:`check_scene` records which of them a scene breaks. Two random tests share their scenes (a
seed, no shrinking, each scene planned once): (a), (b), (c), (e) must hold; (d) and (f) are broken
on some scenes today, so that test reports (an expected failure, not strict); the planner findings
are pinned below as strict expected failures, each a minimal scene file, so that a fix shows (the
marks must then go). ``python -m
tests.planner.timed_reference_soak`` runs the same check on many more scenes than a test run can
afford.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, Phase, event, given, seed, settings
from hypothesis import strategies as st

import planner
from planner import (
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

from .timed_reference import Resolution, earliest_arrival

SIZE = 10.0
WORKSPACE = Workspace(0.0, 0.0, SIZE, SIZE)
HORIZON_CAP = 60.0
"""Seconds the reference looks ahead at most."""
SLACK = 1e-6
"""Relative slack of the arrival comparisons (float rounding of the plans' times only)."""
BUDGET: float | None = None
"""The planners' time budget: none, so that an answer is never the budget's."""
GAVE_UP = planner.BudgetExceeded
"""A typed "stopped before done" (:class:`planner.SearchCapReached` is one): not a claim of none."""

Shape = Circle | Polygon
coord = st.floats(0.5, SIZE - 0.5, allow_nan=False)


# --- scenes --------------------------------------------------------------------------------------


@st.composite
def star(draw: st.DrawFn, cx: float, cy: float, r_lo: float, r_hi: float) -> Polygon:
    """A star-shaped polygon around ``(cx, cy)``, convex or not; every angular gap is below pi, so
    it is simple."""
    n = draw(st.integers(3, 7))
    gaps = np.array(draw(st.lists(st.floats(0.6, 1.0), min_size=n, max_size=n)))
    angles = np.cumsum(gaps) / gaps.sum() * 2 * math.pi
    radii = draw(st.lists(st.floats(r_lo, r_hi), min_size=n, max_size=n))
    pts = [[cx + r * math.cos(a), cy + r * math.sin(a)] for r, a in zip(radii, angles, strict=True)]
    if not shapely.Polygon(pts).is_valid:  # rounding at a near-collinear vertex; rare
        return rectangle((cx - r_lo, cy - r_lo), (cx + r_lo, cy + r_lo))
    return polygon(pts)


@st.composite
def static_shapes(draw: st.DrawFn) -> Shape:
    cx, cy = draw(coord), draw(coord)
    kind = draw(st.sampled_from(["rectangle", "circle", "polygon"]))
    if kind == "rectangle":
        w, h = draw(st.floats(0.3, 2.5)), draw(st.floats(0.3, 2.5))
        return rectangle((cx - w / 2, cy - h / 2), (cx + w / 2, cy + h / 2))
    if kind == "circle":
        return Circle(np.array([cx, cy]), draw(st.floats(0.2, 1.2)))
    return draw(star(cx, cy, 0.3, 1.3))


@st.composite
def mover_shapes(draw: st.DrawFn, cx: float, cy: float) -> Shape:
    kind = draw(st.sampled_from(["disc", "box", "polygon"]))
    if kind == "disc":
        return Circle(np.array([cx, cy]), draw(st.floats(0.2, 0.7)))
    if kind == "box":
        w, h = draw(st.floats(0.4, 1.4)), draw(st.floats(0.4, 1.4))
        return rectangle((cx - w / 2, cy - h / 2), (cx + w / 2, cy + h / 2))
    return draw(star(cx, cy, 0.3, 0.8))


def _sits_at(
    shape: Shape, target: np.ndarray, speed: float, stay: float | None, away: np.ndarray
) -> Trajectory:
    """The shape's centroid drives to ``target`` at ``speed``, stays ``stay`` seconds (``None``: for
    good), then drives to ``away``."""
    c = np.asarray(shape.centroid, dtype=np.float64)
    t1 = max(float(np.hypot(*(target - c))) / speed, 0.1)
    rows = [[c[0], c[1], 0.0], [target[0], target[1], t1]]
    if stay is not None:
        t2 = t1 + stay
        rows += [
            [target[0], target[1], t2],
            [away[0], away[1], t2 + max(float(np.hypot(*(away - target))) / speed, 0.1)],
        ]
    return Trajectory.from_waypoints(c, np.array(rows))


MOTIONS = ("cruises", "stops", "parks_on_path", "covers_goal", "path", "trajectory")


@st.composite
def movers(draw: st.DrawFn, index: int, start: np.ndarray, goal: np.ndarray) -> Obstacle:
    kind = draw(st.sampled_from(MOTIONS))
    centre = np.array([draw(coord), draw(coord)])
    if math.dist(centre, start) < 2.0:  # keep clear of the start at time 0: mirror, or step aside
        centre = SIZE - centre
    if math.dist(centre, start) < 2.0:
        centre[0] = start[0] + 2.5 if start[0] < SIZE / 2 else start[0] - 2.5
    shape = draw(mover_shapes(float(centre[0]), float(centre[1])))
    speed = draw(st.floats(0.3, 1.5))
    if kind in ("cruises", "stops"):  # the format's velocity motion, with or without "until"
        angle = draw(st.floats(0, 2 * math.pi))
        v = (speed * math.cos(angle), speed * math.sin(angle))
        until = None if kind == "cruises" else draw(st.floats(0.5, 15.0))
        traj = Trajectory.from_velocity(v, until)
    elif kind in ("parks_on_path", "covers_goal"):
        lam = draw(st.floats(0.25, 0.75))
        target = start + lam * (goal - start) if kind == "parks_on_path" else goal
        stay = (
            draw(st.none() | st.floats(1.0, 15.0)) if kind == "parks_on_path" else draw(st.floats(1.0, 15.0))
        )
        away = np.array([draw(coord), draw(coord)])
        traj = _sits_at(shape, target, speed, stay, away)
    elif kind == "path":
        k = draw(st.integers(1, 3))
        path = np.array([[draw(coord), draw(coord)] for _ in range(k)])
        traj = Trajectory.from_path(np.asarray(shape.centroid), path, speed)
    else:  # timed waypoints: moves and dwells at its own pace
        c = np.asarray(shape.centroid, dtype=np.float64)
        rows = [[c[0], c[1], 0.0]]
        for _ in range(draw(st.integers(1, 4))):
            t = rows[-1][2] + draw(st.floats(0.5, 8.0))
            if draw(st.booleans()):  # dwell
                rows.append([rows[-1][0], rows[-1][1], t])
            else:
                rows.append([draw(coord), draw(coord), t])
        traj = Trajectory.from_waypoints(c, np.array(rows))
    return Obstacle(f"{kind}-{index}", shape, traj)


@st.composite
def dynamic_scenes(draw: st.DrawFn, max_static: int = 3, max_moving: int = 3) -> Environment:
    """A 10 x 10 m scene: a robot, start and goal at least 3 m apart, 0-3 static obstacles and 1-3
    movers of the kinds in :data:`MOTIONS` (see :func:`movers`)."""
    robot = Robot(draw(st.floats(0.1, 0.3)), draw(st.floats(0.0, 0.1)), draw(st.floats(0.5, 1.5)))
    start = np.array([draw(coord), draw(coord)])
    goal = np.array([draw(coord), draw(coord)])
    if math.dist(goal, start) < 3.0:  # too close: mirror it through the centre, or step aside
        goal = SIZE - goal
    if math.dist(goal, start) < 3.0:
        goal[0] = start[0] + 3.5 if start[0] < SIZE / 2 else start[0] - 3.5
    # Blocked starts and goals are test_properties' business: static shapes on either are dropped,
    # movers start at least 2 m from the start (their shapes reach at most 1 m from their centres).
    keep = robot.safety + 0.05
    obstacles = []
    for i in range(draw(st.integers(0, max_static))):
        shape = draw(static_shapes())
        if float(shape.distance(start)) > keep and float(shape.distance(goal)) > keep:
            obstacles.append(Obstacle(f"static-{i}", shape))
    for i in range(draw(st.integers(1, max_moving))):
        obstacles.append(draw(movers(i, start, goal)))
    workspace = WORKSPACE if draw(st.integers(0, 4)) else None  # now and then none at all
    return Environment(
        robot,
        (float(start[0]), float(start[1])),
        (float(goal[0]), float(goal[1])),
        tuple(obstacles),
        workspace,
    )


def scene_document(env: Environment) -> dict[str, Any]:
    """``env`` as a scene file (``examples/FORMAT.md``): what a failure prints, to replay it."""
    from schemas.convert import motion_document

    def shape_doc(shape: Shape) -> dict[str, Any]:
        if isinstance(shape, Circle):
            return {"type": "circle", "center": [float(v) for v in shape.center], "radius": shape.radius}
        if shape.kind == "rectangle":
            x0, y0, x1, y1 = shape.bounds
            return {"type": "rectangle", "min": [x0, y0], "max": [x1, y1]}
        return {"type": "polygon", "points": [[float(x), float(y)] for x, y in shape.vertices]}

    doc: dict[str, Any] = {
        "robot": {"radius": env.robot.radius, "clearance": env.robot.clearance, "speed": env.robot.speed},
        "start": list(env.start),
        "goal": list(env.goal),
        "obstacles": [],
    }
    if env.workspace is not None:
        w = env.workspace
        doc["workspace"] = {"min": [w.min_x, w.min_y], "max": [w.max_x, w.max_y]}
    for o in env.obstacles:
        entry: dict[str, Any] = {"id": o.id, "shape": shape_doc(o.shape)}
        motion = motion_document(o)
        if motion is not None:
            entry["motion"] = motion
        doc["obstacles"].append(entry)
    return doc


def load_scene(doc: dict[str, Any]) -> Environment:
    """A scene file's environment (the inverse of :func:`scene_document`)."""
    from schemas.convert import to_environment
    from schemas.environment import EnvironmentIn

    return to_environment(EnvironmentIn.model_validate(doc))


# --- the check -----------------------------------------------------------------------------------


def horizon(env: Environment) -> float:
    """How far ahead the reference looks: past the movers' last knot by twice the straight drive and
    ten seconds, at most :data:`HORIZON_CAP`."""
    straight = math.dist(env.start, env.goal) / env.robot.speed
    knots = [float(o.trajectory.times[-1]) for o in env.moving_obstacles if o.trajectory is not None]
    return min(HORIZON_CAP, max(knots, default=0.0) + 2 * straight + 10.0)


@dataclass
class Outcome:
    """What one scene gave: the reference's arrival (and plan), each planner's plan or typed error,
    and every property of the module docstring it breaks, as ``(letter, message)``."""

    env: Environment
    reference: float | None
    reference_plan: np.ndarray | None = None
    plans: dict[str, planner.Plan | planner.PlannerError] = field(default_factory=dict)
    violations: list[tuple[str, str]] = field(default_factory=list)

    def arrival(self, algorithm: str) -> float | None:
        got = self.plans.get(algorithm)
        return got.duration if isinstance(got, planner.Plan) else None

    def code(self, algorithm: str) -> str:
        got = self.plans.get(algorithm)
        return "plan" if isinstance(got, planner.Plan) else getattr(got, "code", "?")

    def broken(self, letters: str) -> list[str]:
        """The messages of the broken properties among ``letters`` (e.g. ``"abce"``)."""
        return [f"({k}) {m}" for k, m in self.violations if k in letters]

    def report(self, letters: str = "abcdef") -> str:
        """The broken properties among ``letters``, with everything needed to replay the scene."""
        import json

        lines = self.broken(letters) + [f"reference arrival: {self.reference!r}"]
        for name, got in self.plans.items():
            if isinstance(got, planner.Plan):
                lines.append(
                    f"{name}: arrives {got.duration!r}, lower bound {got.lower_bound!r}, "
                    f"stats {dict(got.stats)}, waypoints {got.waypoints.tolist()}"
                )
            else:
                lines.append(f"{name}: {type(got).__name__} {got.code}: {got.message}")
        if self.reference_plan is not None:
            lines.append(f"reference waypoints: {self.reference_plan.tolist()}")
        lines.append("scene: " + json.dumps(scene_document(self.env)))
        return "\n".join(lines)


def _plan(env: Environment, algorithm: str) -> planner.Plan | planner.PlannerError:
    """(a): a plan or one of the planner's typed errors; anything else propagates."""
    try:
        return planner.plan(env, algorithm=algorithm, time_budget=BUDGET)
    except planner.PlannerError as exc:
        return exc


def _honestly_blocked(env: Environment, exc: planner.PlannerError) -> bool:
    """A blocked start or goal must really be: standing there at time 0 fails the verifier (the
    goal against the static obstacles only: a mover on it only delays arrival)."""
    if exc.code == "start_blocked":
        return not planner.verify(env, np.array([[*env.start, 0.0]])).ok
    if exc.code == "goal_blocked":
        static = Environment(env.robot, env.goal, env.goal, env.static_obstacles, env.workspace)
        return not planner.verify(static, np.array([[*env.goal, 0.0]])).ok
    return True


def check_scene(env: Environment, resolution: Resolution | None = None) -> Outcome:
    """Plan ``env`` with both planners and the reference; record which of (a)-(f) of the module
    docstring it breaks. An exception other than the planner's typed errors — (a) at its worst, or
    :class:`~tests.planner.timed_reference.ReferenceUnsound` — propagates."""
    ref = earliest_arrival(env, horizon=horizon(env), resolution=resolution)
    out = Outcome(env, ref.arrival, ref.waypoints)
    bad = out.violations.append
    for algorithm in planner.ALGORITHMS:
        got = out.plans[algorithm] = _plan(env, algorithm)
        if isinstance(got, planner.Plan):
            report = planner.verify(env, got)
            if not report.ok:
                bad(("b", f"{algorithm}'s plan fails verify: {[v.message for v in report.violations]}"))
            if got.lower_bound is not None and got.duration < got.lower_bound - 1e-9:
                bad(
                    (
                        "e",
                        f"{algorithm} arrives at {got.duration!r}, before its lower bound "
                        f"{got.lower_bound!r}",
                    )
                )
        elif isinstance(got, planner.InvalidEnvironment):
            bad(("a", f"{algorithm} refuses a valid scene: {got.message}"))
        elif not _honestly_blocked(env, got):
            bad(("a", f"{algorithm} says {got.code} of a start or goal that is free"))
    vis, paper = out.plans["visibility"], out.plans["direction"]
    if ref.arrival is not None:
        if not isinstance(vis, planner.Plan | GAVE_UP):
            bad(
                (
                    "c",
                    f"the reference reaches the goal at {ref.arrival:.9g} s, "
                    f"visibility says {out.code('visibility')}",
                )
            )
        elif isinstance(vis, planner.Plan) and vis.duration > ref.arrival * (1 + SLACK):
            bad(("d", f"visibility arrives at {vis.duration:.9g} s, the reference at {ref.arrival:.9g} s"))
    if isinstance(vis, planner.Plan) and isinstance(paper, planner.Plan):
        if vis.duration > paper.duration * (1 + SLACK):
            bad(("f", f"visibility arrives at {vis.duration:.9g} s, direction at {paper.duration:.9g} s"))
    return out


_OUTCOMES: dict[str, Outcome] = {}


def outcome(env: Environment) -> Outcome:
    """:func:`check_scene` of ``env``, once per scene per process (the tests below share scenes)."""
    import json

    key = json.dumps(scene_document(env))
    if key not in _OUTCOMES:
        _OUTCOMES[key] = check_scene(env)
    return _OUTCOMES[key]


# --- random scenes -------------------------------------------------------------------------------

RANDOM = settings(
    max_examples=20,
    deadline=None,
    database=None,
    # No shrinking in the test run (a failure prints its scene; the soak shrinks), so that a failure
    # costs what a pass does.
    phases=[Phase.explicit, Phase.generate],
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.filter_too_much],
)
SEED = 20_11
"""Both random tests draw the same scenes (and :func:`outcome` plans each once). Reproducible for one
selection of tests: Hypothesis also draws literal constants of the modules loaded, so a run of this
file alone and of the whole suite see different scenes. A failure prints its scene file."""


@RANDOM
@seed(SEED)
@given(env=dynamic_scenes())
def test_random_dynamic_scenes_get_valid_plans_and_no_false_no_path(env: Environment) -> None:
    """(a), (b), (c), (e): a typed answer, valid plans that respect their lower bounds, and no
    ``no_path`` (nor a blocked start or goal) where the reference reaches the goal."""
    out = outcome(env)
    event(f"reference {'reaches the goal' if out.reference is not None else 'finds nothing'}")
    event(f"visibility: {out.code('visibility')}")
    assert not out.broken("abce"), out.report("abce")


@pytest.mark.xfail(
    # Not strict: Hypothesis mixes literal constants of the loaded modules into what it draws, so the
    # seed gives other scenes in a run of this file than in the whole suite (which, today, happen to
    # pass). The findings below are the strict record; this one reports.
    strict=False,
    reason="planner findings 2-5 (see test_finding): visibility arrives later than the reference "
    "(by 0.42 s on one of these scenes) or than direction",
)
@RANDOM
@seed(SEED)
@given(env=dynamic_scenes())
def test_random_dynamic_scenes_arrive_no_later_than_the_reference_and_the_paper(env: Environment) -> None:
    """(d), (f): the visibility planner claims the earliest arrival, so it arrives no later than
    the reference's valid plan nor than the paper's planner."""
    out = outcome(env)
    assert not out.broken("df"), out.report("df")


# --- what the random scenes found (issue 11) -----------------------------------------------------

WORKSPACE_DOC = {"min": [0.0, 0.0], "max": [10.0, 10.0]}
FINDINGS: dict[str, tuple[str, dict[str, Any]]] = {
    # Findings 1-4 had one cause: each expansion of the safe-interval search was offered only the
    # kExtraNeighbours = 12 nearest side-step points (kernel/safe_interval.cpp). Side-step points are
    # the corners of a mover's bounds at the instants of each group of regions on the static path,
    # so a mover with many groups (a concave one: a group per convex piece and per corner disc)
    # gives many copies of the near corners at nearby instants, and they crowd out the far corners —
    # the ones a plan round the mover needs. Fixed: near-coincident side-step points are merged
    # and 32 side-step and 12 trail points are offered; they are regression tests now. 4, 5 and 6
    # remain: gaps of the graph's vertices, not false claims (the plan is the earliest over it).
    #
    # 1. A concave hexagon drives onto the straight line and parks there for good. A plan round it
    #    exists (direction and the reference find one, and planner.verify accepts the path round its
    #    bounds' corners at rest, 16.30 s), but visibility says no_path; its convex hull plans fine.
    #    Its 13 regions on the line give ~15 instants: ~13 copies of the near-side corners, all on
    #    x = 4.3, within 0.7 m of each other.
    "no-path-round-a-parked-concave-mover": (
        "c",
        {
            "robot": {"radius": 0.2, "clearance": 0.0, "speed": 0.5},
            "start": [1.0, 3.0],
            "goal": [9.0, 3.0],
            "workspace": WORKSPACE_DOC,
            "obstacles": [
                {
                    "id": "parker",
                    "shape": {
                        "type": "polygon",
                        "points": [[5.5, 6.5], [4.75, 6.3], [4.5, 5.8], [5.0, 5.5], [5.6, 5.5], [5.5, 5.9]],
                    },
                    "motion": {"velocity": [0.0, -1.0], "until": 3.0},
                }
            ],
        },
    ),
    # 2. Two never-stopping discs: visibility drives straight and waits 0.38 s for the one near the
    #    goal (8.23 s, proven_earliest = 1); the reference's lattice path bends behind it without
    #    waiting (8.10 s). With the larger cap visibility arrives at 7.76 s.
    "later-than-the-reference-behind-a-cruiser": (
        "d",
        {
            "robot": {"radius": 0.25, "clearance": 0.0, "speed": 1.0},
            "start": [4.0, 2.0],
            "goal": [9.0, 7.8],
            "workspace": WORKSPACE_DOC,
            "obstacles": [
                {
                    "id": "cruiser",
                    "shape": {"type": "circle", "center": [6.25, 8.0], "radius": 0.2},
                    "motion": {"velocity": [0.36, -0.105]},
                },
                {
                    "id": "cruiser-1",
                    "shape": {"type": "circle", "center": [1.0, 1.0], "radius": 0.5},
                    "motion": {"velocity": [0.97, 0.25]},
                },
            ],
        },
    ),
    # 3. A box drives right and parks for good beside the goal: direction drives straight to the
    #    parked box's corner (15.16 s); visibility bends at a corner of an earlier instant first
    #    (15.27 s): the corner at rest is ~21st of the side-step points by distance from the start.
    "later-than-direction-beside-a-parked-box": (
        "f",
        {
            "robot": {"radius": 0.17, "clearance": 0.0, "speed": 0.5},
            "start": [3.28, 3.65],
            "goal": [9.37, 7.83],
            "workspace": WORKSPACE_DOC,
            "obstacles": [
                {
                    "id": "cart",
                    "shape": {"type": "rectangle", "min": [5.54, 7.25], "max": [6.68, 8.58]},
                    "motion": {"trajectory": [[6.11, 7.915, 0.0], [8.41, 7.915, 6.85]]},
                }
            ],
        },
    ),
    # 3b. Finding 1's crowding where a plan survives: a concave heptagon parks for good on the
    #    path; visibility arrives at 18.19 s, direction at 8.36 s, the reference at 6.32 s, the
    #    same planner with kExtraNeighbours = 96 at 5.99 s.
    "three-times-later-round-a-parked-concave-mover": (
        "d",
        {
            "robot": {
                "radius": 0.10000000000000002,
                "clearance": 0.01655273418862331,
                "speed": 0.5722489921151648,
            },
            "start": [2.104982335749785, 5.0],
            "goal": [3.7210311804852565, 2.042018960129043],
            "obstacles": [
                {
                    "id": "post",
                    "shape": {
                        "type": "circle",
                        "center": [7.917447786995266, 5.672311298736651],
                        "radius": 0.5796589361080349,
                    },
                },
                {
                    "id": "parker",
                    "shape": {
                        "type": "polygon",
                        "points": [
                            [6.76759558116988, 6.095655739732999],
                            [6.294302415142366, 5.741614994414466],
                            [5.9440551818477, 5.652916447360071],
                            [5.9346860363923515, 5.294041752044536],
                            [6.335878934841736, 5.167286142088799],
                            [6.739838183910259, 4.797713690780128],
                            [6.884160524079438, 5.463501929976711],
                        ],
                    },
                    "motion": {
                        "trajectory": [
                            [6.4822239511524025, 5.46074916850528, 0.0],
                            [2.8205294727618893, 3.6902779137457262, 3.487055787586141],
                        ]
                    },
                },
            ],
            "workspace": {"min": [0.0, 0.0], "max": [10.0, 10.0]},
        },
    ),
    # Findings 4-5 stay with both caps raised (kExtraNeighbours = 96, kTrailNeighbours = 64): the
    # graph's vertices (bounds' corners at chosen instants) miss the better place. Earliest over
    # the graph, which is what proven_earliest = 1 claims, not earliest.
    #
    # 4. A box sits on the goal until 18.7 s and leaves: visibility waits at a corner of its bounds,
    #    0.83 m from the goal (20.51 s); the reference waits nearer (20.20 s).
    "later-than-the-reference-waiting-for-the-goal": (
        "d",
        {
            "robot": {"radius": 0.205, "clearance": 0.071, "speed": 0.5},
            "start": [6.793, 8.729],
            "goal": [0.5, 6.296],
            "workspace": WORKSPACE_DOC,
            "obstacles": [
                {
                    "id": "sitter",
                    "shape": {"type": "rectangle", "min": [5.085, 1.526], "max": [6.165, 1.926]},
                    "motion": {
                        "trajectory": [
                            [5.625, 1.726, 0.0],
                            [0.5, 6.296, 9.929],
                            [0.5, 6.296, 18.744],
                            [4.425, 3.511, 25.703],
                        ]
                    },
                }
            ],
        },
    ),
    # 5. A disc crosses the line and never stops: visibility passes behind it by a corner of its
    #    bounds (4.21 s); the reference's tighter turn arrives at 4.07 s.
    "later-than-the-reference-behind-a-disc": (
        "d",
        {
            "robot": {"radius": 0.3, "clearance": 0.1, "speed": 1.2},
            "start": [1.9, 4.4],
            "goal": [1.1, 8.6],
            "workspace": WORKSPACE_DOC,
            "obstacles": [
                {
                    "id": "cruiser",
                    "shape": {"type": "circle", "center": [0.5, 6.2], "radius": 0.7},
                    "motion": {"velocity": [0.4, 0.0]},
                }
            ],
        },
    ),
    # 6. A concave mover parks on the way at 2.75 s while another drives off: visibility arrives at
    #    8.49 s, the reference at 6.97 s (22 % later). Found by the soak of 2026-12-18; the previous
    #    stop's commit arrives at 8.49 s too: the graph has no vertex for the better way round.
    "later-than-the-reference-round-a-parked-concave-mover": (
        "d",
        {
            "robot": {"radius": 0.2555498182862701, "clearance": 0.0, "speed": 0.7019711944072187},
            "start": [6.912598318610161, 6.9781925158463824],
            "goal": [5.58951032299638, 2.901764309042948],
            "obstacles": [
                {
                    "id": "static-0",
                    "shape": {
                        "type": "polygon",
                        "points": [
                            [5.147393194141199, 5.769346942663763],
                            [4.497439619579414, 5.242250810302185],
                            [5.4950498367738065, 4.518315396543901],
                            [6.053925274146909, 5.4210921012412365],
                        ],
                    },
                },
                {
                    "id": "static-1",
                    "shape": {"type": "circle", "center": [5.912119772060558, 8.5], "radius": 1.0},
                },
                {
                    "id": "parks_on_path-0",
                    "shape": {
                        "type": "polygon",
                        "points": [
                            [4.970059135784486, 7.446401246587661],
                            [4.602838452827876, 7.463615155850347],
                            [4.013099926665053, 7.267303212507562],
                            [4.159618197507239, 6.635557768426188],
                            [4.725982899263747, 6.224886466723293],
                            [4.885892859125501, 6.751043075865945],
                            [5.178988842096396, 6.9694480604117155],
                        ],
                    },
                    "motion": {
                        "trajectory": [
                            [4.579747001172649, 6.95455733750739, 0.0],
                            [5.983575507221026, 4.115877382109822, 2.7534334550333797],
                        ]
                    },
                },
                {
                    "id": "stops-1",
                    "shape": {
                        "type": "polygon",
                        "points": [
                            [4.713900061381997, 7.604643379065161],
                            [4.620761802498905, 7.1946478391544],
                            [4.962623448575412, 6.96029953621072],
                            [5.620432141387706, 7.256388537642635],
                        ],
                    },
                    "motion": {
                        "trajectory": [
                            [5.017136270190592, 7.268722073356693, 0.0],
                            [0.5545119172417134, 15.768569057518977, 10.118900458012861],
                        ]
                    },
                },
            ],
            "workspace": WORKSPACE_DOC,
        },
    ),
}


OPEN_FINDINGS = {
    "later-than-the-reference-waiting-for-the-goal",
    "later-than-the-reference-behind-a-disc",
    "later-than-the-reference-round-a-parked-concave-mover",
}
"""Findings that still break their property (strict xfail: once fixed they pass, and must leave)."""


@pytest.mark.parametrize(
    "name",
    [
        pytest.param(name, marks=pytest.mark.xfail(strict=True, reason=f"planner finding: {name}"))
        if name in OPEN_FINDINGS
        else name
        for name in FINDINGS
    ],
)
def test_finding(name: str) -> None:
    """Each finding's property holds (the open ones are strict xfails). The reference and the
    verifier agree that the better plan is there."""
    letter, doc = FINDINGS[name]
    out = check_scene(load_scene(doc))
    assert out.reference is not None
    assert not out.broken("abe")  # whatever the planners answer is typed and valid
    assert not out.broken(letter), out.report()


def _creeper(goal: list[float], centre: list[float]) -> dict[str, Any]:
    """A disc of radius 1 on or beside the goal, creeping at 1.1e-308 m/s and never stopping."""
    return {
        "robot": {"radius": 0.25, "clearance": 0.0, "speed": 1.0},
        "start": [1.0, 1.0],
        "goal": goal,
        "obstacles": [
            {
                "id": "m0",
                "shape": {"type": "circle", "center": centre, "radius": 1.0},
                "motion": {"velocity": [0.0, 1.1125369292536007e-308]},
            }
        ],
    }


@pytest.mark.parametrize(
    "name, doc",
    [
        # 6. The disc covers the goal: direction waited until t = 1.1e308 s, where adding the last
        #    1.25 m's 1.25 s no longer changes the time, and returned a plan that moves 1.25 m in
        #    zero time (planner.verify: "teleport"). Visibility treats the creep as resting (its
        #    kStill) and says no_path. Found by test_properties' random scenes in a full run.
        #    Fixed: the waiting concept reads such a creep as standing too (waiting.STILL).
        pytest.param("teleports-after-waiting-1e308-s", _creeper([3.0, 1.0], [3.0, 1.0])),
        # 7. The disc beside the goal: waiting._line_intersection overflowed (a RuntimeWarning, an
        #    error where warnings are). Fixed likewise.
        pytest.param("overflows-in-the-waiting-concept", _creeper([1.0, 2.0], [1.0, 3.0])),
    ],
)
def test_finding_direction_among_creeping_movers(name: str, doc: dict[str, Any]) -> None:
    """(a), (b) for the paper's planner: a typed error or a valid plan, with warnings as errors
    (as the test run has them), for a mover that creeps at the smallest normal speeds."""
    import warnings

    env = load_scene(doc)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            got = planner.plan(env, algorithm="direction", time_budget=None)
        except planner.PlannerError:
            return
    report = planner.verify(env, got)
    assert report.ok, [v.message for v in report.violations]


# --- hand-made scenes ----------------------------------------------------------------------------


def _corridor() -> Environment:
    """A one-lane corridor with a disc coming the other way through it (as in test_sipp)."""
    walls = (
        Obstacle("low", rectangle((4, -5), (8, -0.6))),
        Obstacle("high", rectangle((4, 0.6), (8, 5))),
    )
    mover = Obstacle(
        "m",
        Circle(np.array([10.0, 0.0]), 0.3),
        Trajectory.from_path(np.array([10.0, 0.0]), np.array([[-3.0, 0.0]]), 1.0),
    )
    return Environment(
        Robot(0.2, 0.1, 1.0), (0.0, 0.0), (12.0, 0.0), (*walls, mover), Workspace(-4, -5, 14, 5)
    )


def _parks_on_path() -> Environment:
    """A cart stops on the straight line for good: the robot must go round it."""
    cart = Obstacle("cart", rectangle((5.5, 6.5), (6.5, 7.5)), Trajectory.from_velocity((0.0, -0.8), 5.0))
    return Environment(Robot(0.25, 0.25, 0.5), (1.0, 3.0), (11.0, 3.0), (cart,), Workspace(0, 0, 12, 8))


def _covers_goal() -> Environment:
    """A disc sits on the goal from t = 2 s to t = 12 s and then leaves: arriving means waiting."""
    disc = Circle(np.array([8.0, 2.0]), 0.5)
    rows = np.array([[8.0, 2.0, 0.0], [8.0, 5.0, 2.0], [8.0, 5.0, 12.0], [8.0, 9.0, 14.0]])
    mover = Obstacle("sitter", disc, Trajectory.from_waypoints(disc.center, rows))
    return Environment(Robot(0.2, 0.1, 1.0), (1.0, 5.0), (8.0, 5.0), (mover,), WORKSPACE)


def _never_stops() -> Environment:
    """A disc crosses the straight line at constant velocity and never stops."""
    mover = Obstacle(
        "cruiser", Circle(np.array([5.0, 9.0]), 0.6), Trajectory.from_velocity((0.0, -1.0), None)
    )
    return Environment(Robot(0.2, 0.1, 1.0), (1.0, 4.0), (9.0, 4.0), (mover,), WORKSPACE)


EXAMPLES: dict[str, Callable[[], Environment]] = {
    "corridor": _corridor,
    "parks-on-path": _parks_on_path,
    "covers-goal": _covers_goal,
    "never-stops": _never_stops,
}


@pytest.mark.parametrize("name", EXAMPLES)
def test_hand_made_dynamic_scenes_agree_with_the_reference(name: str) -> None:
    """(a)-(f) on the issue's kinds of movers, one each, where the reference must reach the goal."""
    out = outcome(EXAMPLES[name]())
    assert not out.broken("abcdef"), out.report()
    assert out.reference is not None
    assert out.code("visibility") == "plan"


def test_a_mover_on_the_goal_delays_arrival_until_it_leaves() -> None:
    """The sitter covers the goal (safety 0.3 + radius 0.5) until t = 12 s: no plan may arrive
    earlier, and the reference and the planner both wait for it."""
    out = outcome(_covers_goal())
    for arrival in (out.reference, out.arrival("visibility")):
        assert arrival is not None and arrival >= 12.0


def test_a_scene_document_replays_as_the_same_scene() -> None:
    """What a failure prints (:func:`scene_document`) loads back to an environment with the same
    answers, so a reported example can be replayed exactly."""
    env = _covers_goal()
    again = load_scene(scene_document(env))
    assert (
        planner.plan(again, time_budget=None).waypoints.tolist()
        == planner.plan(env, time_budget=None).waypoints.tolist()
    )
    assert earliest_arrival(again, horizon=30.0).arrival == earliest_arrival(env, horizon=30.0).arrival


def test_the_reference_is_sound_and_stays_close_to_the_straight_line_in_free_space() -> None:
    """No obstacles: the reference's lattice path is verified and at most a few per cent longer than
    the straight line (its moves are 16 directions), never shorter."""
    env = Environment(Robot(0.2, 0.1, 1.0), (1.0, 1.0), (9.0, 7.0), (), WORKSPACE)
    ref = earliest_arrival(env, horizon=30.0)
    assert ref.arrival is not None and ref.waypoints is not None
    assert planner.verify(env, ref.waypoints).ok
    assert 10.0 <= ref.arrival <= 10.0 * 1.06


def test_the_reference_finds_nothing_when_the_goal_is_walled_in() -> None:
    """Static walls all round the goal: nothing to find, and the sweep notices it is stuck early
    rather than running to the horizon."""
    walls = tuple(
        Obstacle(f"w{i}", rectangle(lo, hi))
        for i, (lo, hi) in enumerate(
            [((6, 6), (9, 6.3)), ((6, 8.7), (9, 9)), ((6, 6), (6.3, 9)), ((8.7, 6), (9, 9))]
        )
    )
    mover = Obstacle("m", Circle(np.array([2.0, 8.0]), 0.3), Trajectory.from_velocity((0.5, 0.0), 2.0))
    env = Environment(Robot(0.2, 0.1, 1.0), (1.0, 1.0), (7.5, 7.5), (*walls, mover), WORKSPACE)
    ref = earliest_arrival(env, horizon=60.0)
    assert ref.arrival is None and ref.resting
    with pytest.raises(planner.NoPath):
        planner.plan(env, time_budget=None)
