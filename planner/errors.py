"""The planner's typed error tree.

Every failure a planner can report is one of these classes, each carrying structured context
(the offending obstacle id, the point, the field) so that transports render an error body without
parsing messages. ``code`` is the stable machine-readable name used on the wire.

    PlannerError
    ├── InvalidEnvironment   code "invalid"        the description breaks the format's rules
    ├── StartBlocked         code "start_blocked"  start closer than radius+clearance to an obstacle
    ├── GoalBlocked          code "goal_blocked"   goal closer than that to a static obstacle
    ├── NoPath               code "no_path"        valid environment, the search space exhausted
    └── BudgetExceeded       code "timeout"        the planning time budget ran out
        └── SearchCapReached code "timeout"        a search hit its work cap (expansions) first

``no_path`` is an answer: the planner looked everywhere it looks and found nothing, so asking again
with more time gives the same answer. ``timeout`` (either class) is the absence of one: the search
stopped before it was done — by the clock (:class:`BudgetExceeded`) or by a machine-independent
cap on its work (:class:`SearchCapReached`, which says in ``message`` what was tried) — and a plan
may exist. A planner with a valid plan in hand when a cap stops a refinement returns that plan
instead (its ``lower_bound`` tells how far from proven earliest it may be).
"""

from __future__ import annotations

from typing import ClassVar

__all__ = [
    "PlannerError",
    "InvalidEnvironment",
    "StartBlocked",
    "GoalBlocked",
    "NoPath",
    "BudgetExceeded",
    "SearchCapReached",
]


class PlannerError(Exception):
    """Base of all planner errors.

    Parameters
    ----------
    message:
        One human-readable sentence.
    obstacle_id:
        The obstacle at fault, where there is one.
    point:
        The point at fault (start, goal, a vertex), where there is one.
    field:
        A JSON path into the environment description (``"obstacles[3].shape.points"``), where the
        fault is in one field.
    robot_id:
        In a fleet (:mod:`planner.fleet`), the robot the error is about; ``None`` for one robot.
    """

    code: ClassVar[str] = "error"

    def __init__(
        self,
        message: str,
        *,
        obstacle_id: str | None = None,
        point: tuple[float, float] | None = None,
        field: str | None = None,
        robot_id: str | None = None,
    ) -> None:
        super().__init__(message)
        self.message = message
        self.obstacle_id = obstacle_id
        self.point = point
        self.field = field
        self.robot_id = robot_id


class InvalidEnvironment(PlannerError):
    """The environment breaks the rules of the format (e.g. a self-intersecting polygon)."""

    code = "invalid"


class StartBlocked(PlannerError):
    """The start is closer than ``radius + clearance`` to an obstacle at time 0."""

    code = "start_blocked"


class GoalBlocked(PlannerError):
    """The goal is closer than ``radius + clearance`` to a static obstacle."""

    code = "goal_blocked"


class NoPath(PlannerError):
    """The environment is valid but the planner found no collision-free plan."""

    code = "no_path"


class BudgetExceeded(PlannerError):
    """The planning time budget ran out before a plan was found."""

    code = "timeout"


class SearchCapReached(BudgetExceeded):
    """A search stopped at its work cap (e.g. safe-interval expansions) before it was exhausted.

    Not a proof that no plan exists — unlike :class:`NoPath`. ``code`` is ``"timeout"``, as for
    the time budget, since for a client both mean "stopped before done"; the class (and the
    message, which names the cap) tells them apart.
    """

    code = "timeout"
