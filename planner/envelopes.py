"""Envelopes: the region an obstacle forbids to the robot's centre.

``box`` (the paper's): the obstacle's axis-aligned bounding rectangle, amplified on every side by
``radius + clearance``. It contains the true forbidden region (every point within
``radius + clearance`` of the shape), so plans that keep the centre out of it are safe, but it is
larger than needed.

An envelope is given in the obstacle's time-0 placement; a moving obstacle's envelope translates
with it.
"""

from __future__ import annotations

from .geometry import Array, as_points
from .model import Shape

__all__ = ["box_envelope"]


def box_envelope(shape: Shape, safety: float) -> Array:
    """The paper's envelope: ``(4, 2)`` counter-clockwise corners of the amplified bounding box.

    Parameters
    ----------
    shape:
        The obstacle's shape at time 0.
    safety:
        ``radius + clearance`` in metres.
    """
    x0, y0, x1, y1 = shape.bounds
    x0, y0, x1, y1 = x0 - safety, y0 - safety, x1 + safety, y1 + safety
    return as_points([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])
