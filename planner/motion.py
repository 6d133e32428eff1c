"""Moving obstacles' trajectories: piecewise-linear translations in continuous time.

All three motion forms of the format (``velocity``, ``path``, ``trajectory``) reduce to one
:class:`Trajectory`: knot times ``0 = t_0 < t_1 < ... < t_k``, the translation (offset from the
time-0 placement) at each knot, and the velocity after the last knot (zero when the obstacle stops
there, non-zero for ``velocity`` without ``until``). Between knots the offset is linear in time, so
the relative motion of a robot moving straight at constant speed and an obstacle is linear on every
piece — which is what lets the planners and the verifier compute clearances exactly instead of
sampling.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from .errors import InvalidEnvironment
from .geometry import TOUCH_TOL, Array, as_points

__all__ = ["Trajectory", "Piece"]


@dataclass(frozen=True, slots=True, eq=False)
class Piece:
    """One linear piece: on ``[t_start, t_end]`` the offset is ``offset + velocity * (t - t_start)``.

    ``t_end`` may be ``inf`` for the last piece.
    """

    t_start: float
    t_end: float
    offset: Array
    velocity: Array


@dataclass(frozen=True, slots=True, eq=False)
class Trajectory:
    """A piecewise-linear translation starting at offset ``(0, 0)`` at time 0.

    Attributes
    ----------
    times:
        ``(k,)`` strictly increasing knot times in seconds, ``times[0] == 0``.
    offsets:
        ``(k, 2)`` translation at each knot in metres, ``offsets[0] == (0, 0)``.
    tail_velocity:
        ``(2,)`` velocity in m/s after the last knot.
    """

    times: Array
    offsets: Array
    tail_velocity: Array

    @staticmethod
    def from_velocity(velocity: tuple[float, float], until: float | None) -> Trajectory:
        """Constant ``velocity`` from time 0; stops at ``until`` (never, if ``None``)."""
        v = np.asarray(velocity, dtype=np.float64)
        if until is None:
            return _make([0.0], [[0.0, 0.0]], v)
        if until <= 0:
            return _make([0.0], [[0.0, 0.0]], np.zeros(2))
        return _make([0.0, float(until)], [[0.0, 0.0], list(v * until)], np.zeros(2))

    @staticmethod
    def from_path(reference: Array, path: Array, speed: float) -> Trajectory:
        """The reference point travels from ``reference`` through each point of ``path`` at ``speed``.

        Legs too short to advance the clock (zero length, or below the resolution of the time
        reached) are skipped, so knot times increase strictly; the obstacle stays at the last point.
        """
        times = [0.0]
        offsets = [np.zeros(2)]
        here = np.asarray(reference, dtype=np.float64)
        t = 0.0
        for target in np.asarray(path, dtype=np.float64).reshape(-1, 2):
            step = float(np.hypot(*(target - here)))
            if t + step / speed <= t:
                continue  # no leg at all, or one too short to advance the clock
            t += step / speed
            times.append(t)
            offsets.append(target - reference)
            here = target
        return _make(times, offsets, np.zeros(2))

    @staticmethod
    def from_waypoints(reference: Array, rows: Array) -> Trajectory:
        """Timed waypoints ``x, y, t`` of the reference point (the format's ``trajectory`` motion).

        Parameters
        ----------
        reference:
            ``(2,)`` where the reference point (the shape's area centroid) is at time 0, metres.
        rows:
            ``(k, 3)`` waypoints, ``k >= 1``: times in seconds strictly increasing from exactly 0,
            the first point at ``reference`` (within the format's 1e-6 m touching tolerance).
            Between consecutive rows the point moves straight at constant speed (equal points:
            it stands still); after the last row it stays there. A robot's plan is such a list.

        Raises
        ------
        InvalidEnvironment
            A rule above is broken; ``field`` is ``"trajectory[i]"`` (or ``"trajectory"``), relative
            to the motion, so a caller that knows the obstacle prefixes its path.
        """
        w = np.asarray(rows, dtype=np.float64)
        if w.ndim != 2 or w.shape[1] != 3 or len(w) == 0:
            raise InvalidEnvironment("a trajectory is a non-empty list of [x, y, t]", field="trajectory")
        if not np.isfinite(w).all():
            raise InvalidEnvironment("trajectory values must be finite", field="trajectory")
        if w[0, 2] != 0.0:
            raise InvalidEnvironment(f"a trajectory starts at t = 0, not {w[0, 2]:g}", field="trajectory[0]")
        back = np.nonzero(np.diff(w[:, 2]) <= 0)[0]
        if len(back):
            i = int(back[0]) + 1
            raise InvalidEnvironment(
                f"trajectory times must increase strictly: t = {w[i, 2]:g} after {w[i - 1, 2]:g}",
                field=f"trajectory[{i}]",
            )
        ref = np.asarray(reference, dtype=np.float64).reshape(2)
        off = float(np.hypot(*(w[0, :2] - ref)))
        if not off <= TOUCH_TOL:
            raise InvalidEnvironment(
                f"a trajectory's first point is where the shape's centroid is at time 0, "
                f"({ref[0]:.9g}, {ref[1]:.9g}); it is {off:.6g} m away",
                field="trajectory[0]",
            )
        offsets = w[:, :2] - ref
        offsets[0] = 0.0  # the first point *is* the time-0 placement; drop its rounding
        return _make(w[:, 2].tolist(), offsets, np.zeros(2))

    def waypoints(self, reference: Array) -> Array:
        """The reference point's knots as ``(k, 3)`` rows ``x, y, t``: :meth:`from_waypoints`'s inverse.

        Only a trajectory that stops at its last knot is a list of waypoints; one that never stops
        (``tail_velocity`` non-zero) raises ``ValueError``.
        """
        if np.any(self.tail_velocity != 0):
            raise ValueError("a trajectory that never stops has no last waypoint")
        rows = np.column_stack([self.offsets + np.asarray(reference, dtype=np.float64), self.times])
        rows.setflags(write=False)
        return rows

    @property
    def end_time(self) -> float:
        """Time after which the obstacle never moves again (``inf`` if it never stops)."""
        if np.any(self.tail_velocity != 0):
            return float("inf")
        return float(self.times[-1])

    def offset_at(self, t: float) -> Array:
        """Translation at time ``t``.

        The format describes motion from time 0 on; before it (``t < 0``, which interval arithmetic
        can reach, e.g. the start of a forbidden region that began "before" time 0) the obstacle
        stands at its time-0 placement, offset ``(0, 0)``, rather than moving backwards along its
        first piece or its tail.
        """
        times = self.times
        if t <= times[0]:
            return np.asarray(self.offsets[0]).copy()
        if t >= times[-1]:
            return np.asarray(self.offsets[-1] + self.tail_velocity * (t - times[-1]))
        i = int(np.searchsorted(times, t, side="right")) - 1
        frac = (t - times[i]) / (times[i + 1] - times[i])
        return np.asarray(self.offsets[i] + frac * (self.offsets[i + 1] - self.offsets[i]))

    def pieces(self, t0: float = 0.0, t1: float = float("inf")) -> Iterator[Piece]:
        """The linear pieces overlapping ``[t0, t1]``, each clipped to it."""
        times = self.times
        k = len(times)
        for i in range(k):
            a = float(times[i])
            b = float(times[i + 1]) if i + 1 < k else float("inf")
            lo, hi = max(a, t0), min(b, t1)
            if hi < lo or (hi == lo and t0 < t1):
                continue
            if i + 1 < k:
                vel = (self.offsets[i + 1] - self.offsets[i]) / (b - a)
            else:
                vel = self.tail_velocity
            yield Piece(lo, hi, np.asarray(self.offsets[i] + vel * (lo - a)), np.asarray(vel))
            if t0 == t1:
                return

    def breakpoints(self, t0: float, t1: float) -> list[float]:
        """Knot times strictly inside ``(t0, t1)``."""
        return [float(t) for t in self.times if t0 < t < t1]


def _make(times: list[float], offsets: list[list[float]] | list[Array] | Array, tail: Array) -> Trajectory:
    t = np.asarray(times, dtype=np.float64)
    t.setflags(write=False)
    tv = np.asarray(tail, dtype=np.float64)
    tv.setflags(write=False)
    return Trajectory(t, as_points(offsets), tv)
