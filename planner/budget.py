"""Cooperative planning time budgets.

Searches call :meth:`Budget.check` in their loops; when the budget has run out it raises
:class:`~planner.errors.BudgetExceeded`, so a planner never hangs and never needs a thread to be
killed.
"""

from __future__ import annotations

import time

from .errors import BudgetExceeded

__all__ = ["Budget", "seconds_left", "timed_out"]


class Budget:
    """A deadline ``seconds`` from now (``None``: no limit).

    ``check`` reads the clock only every ``stride`` calls, so it is cheap in inner loops.
    """

    __slots__ = ("deadline", "seconds", "_count", "_stride")

    def __init__(self, seconds: float | None, *, stride: int = 64) -> None:
        self.seconds = seconds
        self.deadline = None if seconds is None else time.perf_counter() + seconds
        self._count = 0
        self._stride = stride

    def check(self) -> None:
        """Raise :class:`BudgetExceeded` if the deadline has passed."""
        if self.deadline is None:
            return
        self._count += 1
        if self._count % self._stride == 0 or self._stride == 1:
            if time.perf_counter() > self.deadline:
                raise BudgetExceeded(f"planning exceeded its time budget of {self.seconds:g} s")

    def share(self, fraction: float) -> Budget:
        """A budget ending after ``fraction`` of the time this one has left (for an optional
        refinement that must leave time for the rest)."""
        if self.deadline is None:
            return Budget(None, stride=self._stride)
        left = max(0.0, self.deadline - time.perf_counter())
        return Budget(left * fraction, stride=self._stride)

    def remaining(self) -> float:
        """Seconds left (``inf`` without a limit, 0 once passed): what a compiled search that
        keeps its own deadline is given."""
        if self.deadline is None:
            return float("inf")
        return max(0.0, self.deadline - time.perf_counter())

    def expired(self) -> bool:
        return self.deadline is not None and time.perf_counter() > self.deadline


def seconds_left(budget: Budget | None) -> float:
    """The compiled kernel's deadline argument: seconds left of ``budget`` (``inf`` for none)."""
    return float("inf") if budget is None else budget.remaining()


def timed_out(budget: Budget | None) -> BudgetExceeded:
    """The typed error for a kernel call that ran out of ``budget``."""
    limit = "" if budget is None or budget.seconds is None else f" of {budget.seconds:g} s"
    return BudgetExceeded(f"planning exceeded its time budget{limit}")
