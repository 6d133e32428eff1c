"""Moving obstacles as the compiled kernel sees them: exact envelopes on piecewise-linear paths.

:func:`moving_envelopes` turns an environment's moving obstacles into one kernel object
(``planner._kernel.Movers``), built once per query and shared by velocity tuning, the safe-interval
search and the paper's waiting concept. The envelopes stay exact (``kernel/moving.hpp``):

- ``"exact"``: a circle grows into a disc of radius ``r + s``; a polygon into its convex pieces
  (itself when convex, else ear-clipped triangles), each grown by ``s`` into a core polygon, plus
  one disc of radius ``s`` per corner — the Minkowski sum with the safety disc, no arc
  polygonised. A point robot (``s = 0``) meets the shapes themselves.
- ``"box"``: the paper's amplified bounding box.

The kernel computes the regions a mover forbids in the (arc length, time) plane of a leg in
closed form — a polygon's are convex polygons, a disc's are ellipses — so every timing answer is
exact in continuous time.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .. import _kernel
from ..envelopes import box_envelope
from ..geometry import Array
from ..model import Circle, Environment, Obstacle, Polygon

__all__ = ["MovingSet", "moving_envelopes"]


@dataclass(frozen=True, slots=True, eq=False)
class MovingSet:
    """An environment's moving obstacles, prepared for the kernel.

    ``ids[i]`` is the obstacle id of the kernel's mover ``i``; ``kernel`` the ``_kernel.Movers``.
    """

    ids: tuple[str, ...]
    kernel: _kernel.Movers

    def __len__(self) -> int:
        return len(self.ids)

    def name(self, mover: float) -> str | None:
        """The obstacle id of kernel mover ``mover`` (``None`` for -1: no one to blame)."""
        i = int(mover)
        return self.ids[i] if i >= 0 else None


def moving_envelopes(env: Environment, kind: str) -> MovingSet:
    """The envelopes of ``env``'s moving obstacles for envelope ``kind`` (``"exact"`` or ``"box"``)."""
    return movers_of(env.moving_obstacles, env.robot.safety, kind)


def movers_of(
    obstacles: Sequence[Obstacle], safety: float, kind: str, *, origin: Array | None = None
) -> MovingSet:
    """:func:`moving_envelopes` of ``obstacles`` (each with a trajectory) for a robot of ``safety``,
    in a frame whose origin is at ``origin`` of the obstacles' (a static map's frame)."""
    o0 = np.zeros(2) if origin is None else np.asarray(origin, dtype=np.float64).reshape(2)
    knot_times: list[Array] = []
    knot_offsets: list[Array] = []
    tails: list[list[float]] = []
    polys: list[Array] = []
    owners: list[int] = []
    discs: list[tuple[float, float, float, float]] = []
    for i, o in enumerate(obstacles):
        traj = o.trajectory
        assert traj is not None
        knot_times.append(traj.times)
        knot_offsets.append(traj.offsets)
        tails.append(traj.tail_velocity.tolist())
        shape = o.shape
        if kind == "box":
            polys.append(box_envelope(shape, safety) - o0)
            owners.append(i)
        elif isinstance(shape, Circle):
            c = shape.center - o0
            discs.append((i, float(c[0]), float(c[1]), shape.radius + safety))
        else:
            assert isinstance(shape, Polygon)
            polys.append(shape.vertices - o0)
            owners.append(i)
    # knots: rows (mover, t, ox, oy), grouped by mover: one array per obstacle, not one row each
    # (a fleet's robot discs have a knot per turn of their plans)
    knots = np.zeros((0, 4))
    if knot_times:
        counts = [len(t) for t in knot_times]
        knots = np.column_stack(
            (
                np.repeat(np.arange(len(knot_times), dtype=np.float64), counts),
                np.concatenate(knot_times),
                np.concatenate(knot_offsets),
            )
        )
    offsets = np.zeros(len(polys) + 1, dtype=np.int32)
    offsets[1:] = np.cumsum([len(p) for p in polys]) if polys else []
    kernel = _kernel.Movers.build(
        len(obstacles),
        np.ascontiguousarray(knots, dtype=np.float64),
        np.asarray(tails, dtype=np.float64).reshape(-1, 2),
        np.ascontiguousarray(np.vstack(polys) if polys else np.zeros((0, 2)), dtype=np.float64),
        offsets,
        np.asarray(owners, dtype=np.int32),
        float(safety if kind != "box" else 0.0),
        np.asarray(discs, dtype=np.float64).reshape(-1, 4),
    )
    return MovingSet(tuple(o.id for o in obstacles), kernel)
