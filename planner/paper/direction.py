"""The paper's *direction concept* for static obstacles (Table 1, Figures 2–4).

The robot heads along the straight line from the current point ``S`` to the target ``T``. An
envelope (the obstacle's bounding box amplified by ``radius + clearance``) whose vertices all lie on
one side of the line, or that the segment does not cross, is *irrelevant*. For the first
interfering envelope along the line, every vertex gets a sign: left of ``S -> T`` is ``-``, right is
``+`` (:func:`vertex_signs`). An edge whose two vertex signs multiply to ``+`` is a *pass through*
edge, one whose product is ``-`` is *no pass through* (:func:`pass_through_edges`). Joining the pass
through edges on the left, and on the right, gives the two alternatives around the obstacle; from the
last manoeuvred point of each alternative the concept recurses towards ``T`` for further obstacles
(Figure 4), and the shortest alternative by Euclidean length wins.

What the paper leaves implicit, done here robustly (each a documented departure):

- **Every leg is re-checked**, also the leg from ``S`` to the first vertex; an interfering leg is
  negotiated recursively like the main line.
- **Overlapping or touching envelopes.** Envelopes whose interiors overlap form one cluster,
  negotiated as one obstacle whose outline is the union of the boxes (a vertex of one box inside
  another can then never be used). Envelopes that only touch stay separate: a path may run between
  them along the common boundary (a gap exactly ``2 (radius + clearance)`` wide stays open).
- **Vertices on the line** (sign ``0``) belong to neither side's interior; they are kept on the
  side whose arc of the outline they bound.
- **Taut alternatives.** A vertex of an alternative is dropped when the shortcut between its
  neighbours interferes with no envelope; on a single box this never changes the paper's path, on
  a concave cluster outline it avoids walking into its pockets.
- **Workspace.** An alternative whose vertex lies outside the workspace is invalid.
- **Bounded recursion** (depth and the time budget) and an honest :class:`~planner.errors.NoPath`
  when no alternative is valid — never a path through an envelope.
- Only the ``K`` shortest alternatives are kept at each recursion level (the paper keeps all; the
  product of alternatives grows exponentially with the number of obstacles).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import shapely

from ..budget import Budget
from ..envelopes import box_envelope
from ..geometry import Array, as_points, ensure_ccw, orientation, polyline_length, tolerance
from ..model import Alternative, Environment, Obstacle, Workspace

__all__ = [
    "BoxMap",
    "prepare_boxes",
    "vertex_signs",
    "pass_through_edges",
    "negotiate",
    "prepare_direction",
]

MAX_ALTERNATIVES = 4
"""Alternatives kept per recursion level (see module docstring)."""

MAX_DEPTH = 24
"""Recursion bound: nested negotiations from one line."""


@dataclass(frozen=True, slots=True)
class BoxMap:
    """The paper's prepared static map: amplified boxes, their overlap clusters and outlines.

    ``boxes[i]`` is ``[x0, y0, x1, y1]`` of obstacle ``ids[i]``; ``cluster[i]`` the index of its
    cluster in ``outlines`` (counter-clockwise rings).
    """

    boxes: Array
    ids: tuple[str, ...]
    cluster: np.ndarray
    outlines: tuple[Array, ...]
    workspace: Workspace | None
    tol: float

    def interfering(self, a: Array, b: Array) -> tuple[np.ndarray, np.ndarray]:
        """Indices of boxes whose interior the segment ``a -> b`` crosses, ordered by entry, and
        the entry parameters (0 at ``a``, 1 at ``b``). Touching within ``tol`` does not count."""
        if len(self.boxes) == 0:
            return np.zeros(0, dtype=int), np.zeros(0)
        lo = self.boxes[:, :2] + self.tol
        hi = self.boxes[:, 2:] - self.tol
        d = b - a
        t_in = np.zeros(len(lo))
        t_out = np.ones(len(lo))
        for k in range(2):
            if d[k] == 0.0:
                inside = (lo[:, k] < a[k]) & (a[k] < hi[:, k])
                t_out = np.where(inside, t_out, -1.0)
            else:
                t1 = (lo[:, k] - a[k]) / d[k]
                t2 = (hi[:, k] - a[k]) / d[k]
                t_in = np.maximum(t_in, np.minimum(t1, t2))
                t_out = np.minimum(t_out, np.maximum(t1, t2))
        hit = np.nonzero(t_in < t_out)[0]
        order = np.argsort(t_in[hit], kind="stable")
        return hit[order], t_in[hit][order]

    def strictly_inside(self, p: Array) -> bool:
        """Is ``p`` strictly inside some box (by more than ``tol``)?"""
        if len(self.boxes) == 0:
            return False
        inside = (
            (self.boxes[:, 0] + self.tol < p[0])
            & (p[0] < self.boxes[:, 2] - self.tol)
            & (self.boxes[:, 1] + self.tol < p[1])
            & (p[1] < self.boxes[:, 3] - self.tol)
        )
        return bool(inside.any())


def prepare_boxes(
    obstacles: Sequence[Obstacle], safety: float, workspace: Workspace | None, tol: float
) -> BoxMap:
    """Amplified bounding boxes of ``obstacles`` (static placement), clustered by overlap."""
    envs = [box_envelope(o.shape, safety) for o in obstacles]
    boxes = np.array([[e[0, 0], e[0, 1], e[2, 0], e[2, 1]] for e in envs]).reshape(-1, 4)
    n = len(boxes)
    parent = list(range(n))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    if n:
        tree = shapely.STRtree(shapely.box(boxes[:, 0], boxes[:, 1], boxes[:, 2], boxes[:, 3]))
        left, right = tree.query(tree.geometries, predicate="intersects")
        for i, j in zip(left.tolist(), right.tolist(), strict=True):
            if i < j:
                overlap_x = min(boxes[i, 2], boxes[j, 2]) - max(boxes[i, 0], boxes[j, 0])
                overlap_y = min(boxes[i, 3], boxes[j, 3]) - max(boxes[i, 1], boxes[j, 1])
                if overlap_x > tol and overlap_y > tol:
                    parent[find(i)] = find(j)
    roots = sorted({find(i) for i in range(n)})
    index = {r: k for k, r in enumerate(roots)}
    cluster = np.array([index[find(i)] for i in range(n)], dtype=int)
    outlines = []
    for k in range(len(roots)):
        members = np.nonzero(cluster == k)[0]
        if len(members) == 1:
            outlines.append(envs[members[0]])
            continue
        union = shapely.union_all(shapely.box(*boxes[members].T))
        geoms = getattr(union, "geoms", [union])
        biggest = max(geoms, key=lambda g: g.area)
        ring = np.asarray(biggest.exterior.coords)[:-1]
        outlines.append(ensure_ccw(as_points(ring)))
    return BoxMap(
        boxes=as_points(boxes.reshape(-1, 2)).reshape(-1, 4),
        ids=tuple(o.id for o in obstacles),
        cluster=cluster,
        outlines=tuple(outlines),
        workspace=workspace,
        tol=tol,
    )


def vertex_signs(s: Array, t: Array, vertices: Array, tol: float = 0.0) -> np.ndarray:
    """The paper's sign of each vertex: ``-1`` left of the line ``s -> t``, ``+1`` right, ``0`` on it."""
    o = orientation(np.asarray(s), np.asarray(t), np.asarray(vertices))
    scale = float(np.hypot(*(np.asarray(t) - np.asarray(s))))
    signs = np.where(o > tol * scale, -1, np.where(o < -tol * scale, 1, 0))
    return np.asarray(signs, dtype=int)


def pass_through_edges(signs: np.ndarray) -> np.ndarray:
    """For each edge ``(i, i+1)``: True for 'pass through' (sign product ``+``)."""
    return np.asarray(signs * np.roll(signs, -1) > 0)


def _side_arcs(outline: Array, s: Array, t: Array) -> list[tuple[int, Array]]:
    """The outline's two arcs between the first and last crossing of ``s -> t``, with their side
    (the paper's sign: -1 left, +1 right)."""
    a = outline
    b = np.roll(outline, -1, axis=0)
    d = t - s
    e = b - a
    denom = d[0] * e[:, 1] - d[1] * e[:, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        ts = ((a[:, 0] - s[0]) * e[:, 1] - (a[:, 1] - s[1]) * e[:, 0]) / denom
        us = ((a[:, 0] - s[0]) * d[1] - (a[:, 1] - s[1]) * d[0]) / denom
    ok = (denom != 0) & (us >= 0) & (us <= 1) & (ts >= 0) & (ts <= 1)
    idx = np.nonzero(ok)[0]
    if len(idx) < 2:
        return []
    e_in = int(idx[np.argmin(ts[idx])])
    e_out = int(idx[np.argmax(ts[idx])])
    if e_in == e_out:
        return []
    m = len(outline)
    forward = [(e_in + 1 + k) % m for k in range((e_out - e_in) % m)]
    backward = [(e_in - k) % m for k in range((e_in - e_out) % m)]
    arcs = []
    for arc in (forward, backward):
        pts = outline[arc]
        signs = vertex_signs(s, t, pts)
        side = int(np.sign(signs.sum())) or (-1 if arc is forward else 1)
        arcs.append((side, pts))
    arcs.sort(key=lambda x: x[0])  # left (-1) first
    return arcs


Memo = dict[tuple[float, float, float, float], list[Array]]
"""Negotiations already done in one query, by (s, t); the map itself stays immutable and shared."""


def _taut(m: BoxMap, chain: list[Array], budget: Budget) -> list[Array]:
    """Drop vertices whose neighbours see each other without interference."""
    changed = True
    while changed and len(chain) > 2:
        changed = False
        i = 1
        while i < len(chain) - 1:
            budget.check()
            hit, _ = m.interfering(chain[i - 1], chain[i + 1])
            if len(hit) == 0:
                del chain[i]
                changed = True
            else:
                i += 1
    return chain


def _key(a: Array, b: Array) -> tuple[float, float, float, float]:
    return (float(a[0]), float(a[1]), float(b[0]), float(b[1]))


def _dedupe(paths: list[Array]) -> list[Array]:
    out: list[Array] = []
    for p in sorted(paths, key=polyline_length):
        if not any(len(p) == len(q) and np.allclose(p, q, rtol=0, atol=1e-12) for q in out):
            out.append(p)
    return out[:MAX_ALTERNATIVES]


def negotiate(
    m: BoxMap, s: Array, t: Array, budget: Budget, depth: int = MAX_DEPTH, memo: Memo | None = None
) -> list[Array]:
    """Valid alternatives from ``s`` to ``t`` (polylines ``(k, 2)``), shortest first.

    Empty when none is found within ``depth`` nested negotiations. ``memo`` carries the
    negotiations of one query across its recursion.
    """
    if memo is None:
        memo = {}
    s = np.asarray(s, dtype=np.float64)
    t = np.asarray(t, dtype=np.float64)
    key = _key(s, t)
    if key in memo:
        return memo[key]
    budget.check()
    hit, _ = m.interfering(s, t)
    if len(hit) == 0:
        result = [np.array([s, t])]
        memo[key] = result
        return result
    if depth <= 0:
        return []
    memo[key] = []  # a negotiation that loops back to this line finds nothing new here
    outline = m.outlines[int(m.cluster[hit[0]])]
    results: list[Array] = []
    for _side, arc in _side_arcs(outline, s, t):
        chain = _taut(m, [s, *arc, t], budget)
        inner = chain[1:-1]
        if any(m.workspace is not None and not m.workspace.contains(v, m.tol) for v in inner):
            continue
        if any(m.strictly_inside(v) for v in inner):
            continue
        # Every leg but the last is negotiated for its best alternative; from the last manoeuvred
        # point the concept branches towards the target (Figure 4).
        prefix = [s]
        ok = True
        for p, q in zip(chain[:-2], chain[1:-1], strict=True):
            sub = negotiate(m, p, q, budget, depth - 1, memo)
            if not sub:
                ok = False
                break
            prefix.extend(sub[0][1:])
        if not ok:
            continue
        for tail in negotiate(m, chain[-2], t, budget, depth - 1, memo):
            results.append(np.array([*prefix, *tail[1:]]))
    result = _dedupe(results)
    memo[key] = result
    return result


def prepare_direction(env: Environment) -> BoxMap:
    """The box map of ``env``'s static obstacles, reusable by queries with the same static part."""
    return prepare_boxes(env.static_obstacles, env.robot.safety, env.workspace, tolerance(env.extent))


def alternatives_of(paths: Sequence[Array]) -> tuple[Alternative, ...]:
    """The paper's "alternate valid paths" as plan values."""
    return tuple(Alternative(tuple((float(x), float(y)) for x, y in p), polyline_length(p)) for p in paths)
