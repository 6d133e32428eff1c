"""The planner's typed error tree.

Every failure a planner can report is one of these classes, each carrying structured context
(the offending obstacle id, the point, the field) so that transports render an error body without
parsing messages. ``code`` is the stable machine-readable name used on the wire.

    PlannerError
    ├── InvalidEnvironment   code "invalid"        the description breaks the format's rules
    ├── StartBlocked         code "start_blocked"  start closer than radius+clearance to an obstacle
    ├── GoalBlocked          code "goal_blocked"   goal closer than that to a static obstacle
    ├── NoPath               code "no_path"        valid environment, no plan found
    └── BudgetExceeded       code "timeout"        the planning time budget ran out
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
    """

    code: ClassVar[str] = "error"

    def __init__(
        self,
        message: str,
        *,
        obstacle_id: str | None = None,
        point: tuple[float, float] | None = None,
        field: str | None = None,
    ) -> None:
        super().__init__(message)
        self.message = message
        self.obstacle_id = obstacle_id
        self.point = point
        self.field = field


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
