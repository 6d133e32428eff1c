"""Brute-force reference for earliest arrival among moving obstacles: a fine time-expanded grid search.

Independent of the planners: no envelopes, no visibility graph, no kernel, no timing layer. What it
shares with them is only the format's definition of the scene — the value types of :mod:`planner`
and :meth:`planner.Trajectory.offset_at` (where an obstacle *is* at time ``t``) — and, as the final
judge of what it found, :func:`planner.verify`.

The model
---------
The robot's centre lives on a square lattice of **nodes** (``spacing`` apart, aligned with the
start, inside the workspace); time advances in **layers** of ``dt = spacing / (steps * speed)``, so
the robot drives ``spacing / steps`` in one layer. From a node at the start of a layer it may

* wait one layer, or
* drive straight at robot speed to one of 16 neighbours (the 8 around it and the 8 a knight's move
  away), which takes ``ceil(length / (speed * dt))`` layers: it drives ``length / speed`` seconds
  and stands at the neighbour for the rest of the last layer.

The goal is reached by one more straight move from any node within ``goal_reach`` of it. A
breadth-first sweep over layers (all nodes at once, in numpy) finds the earliest layer at which the
goal is reached, up to ``horizon`` seconds; the plan is read back from the layer's parent codes.

Why it is sound
---------------
Every wait and every move is accepted only on a *lower bound* of the true clearance, over the whole
layer it spans, against every obstacle:

* The distance from a point to a shape is 1-Lipschitz. The clearance is evaluated on a **fine
  lattice** (``spacing / fine`` apart) and a point ``x`` of the robot's path is charged its distance
  to the fine point ``g`` it is checked at: ``dist(x) >= dist(g) - |x - g|``.
* A static obstacle's distance at the fine points is exact (shapely for polygons, the centre
  distance for discs).
* A moving obstacle ``S + o(t)`` is at distance ``dist(g - o(t), S)`` from ``g``. Its time-0 shape's
  distance is tabulated once on a patch of a lattice ``refine`` times finer still, and read at
  ``g - o_r`` where ``o_r`` is the obstacle's offset at the layer's middle instant rounded to that
  lattice; that is charged ``|o(t_mid) - o_r|`` plus the most the obstacle moves away from
  ``o(t_mid)`` during the layer (exact for piecewise-linear motion: the largest displacement on a
  linear piece is at its ends, so the layer's ends and the knots inside it are enough). Beyond the
  patch the distance is at least how far the patch reaches past the shape's bounds.
* Each layer of a move is covered by samples along the stretch driven in it, each checked at its
  nearest fine point: ``|x - g|`` is at most half the sample spacing plus the sample's rounding.

A wait or move passes when every such bound keeps ``radius + clearance + margin``. So anything the
search accepts keeps that distance at every instant; :func:`earliest_arrival` then hands the plan
to :func:`planner.verify` and raises :class:`ReferenceUnsound` should it disagree (a bug here).

What it is not
--------------
Complete or optimal: gaps narrower than the bounds' slack (a few centimetres at the defaults), plans
that bend off the lattice, waits that do not end on a layer are all out of its reach, and its
arrival is the earliest *on the lattice*. So it answers one question soundly — "is the goal
reachable by ``horizon``, and by when at the latest?" — which is what a planner that claims earliest
arrival must never do worse than.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import shapely

import planner

__all__ = ["Resolution", "ReferenceResult", "ReferenceUnsound", "earliest_arrival", "DIRECTIONS"]

DIRECTIONS: tuple[tuple[int, int], ...] = (
    (1, 0), (0, 1), (-1, 0), (0, -1),
    (1, 1), (-1, 1), (-1, -1), (1, -1),
    (2, 1), (1, 2), (-1, 2), (-2, 1), (-2, -1), (-1, -2), (1, -2), (2, -1),
)  # fmt: skip
"""Node moves ``(dx, dy)`` in lattice units: 8-connected plus the knight's moves."""


class ReferenceUnsound(AssertionError):
    """The reference accepted a plan that :func:`planner.verify` rejects: a bug in the reference."""


@dataclass(frozen=True, slots=True)
class Resolution:
    """How fine the reference looks (see the module docstring)."""

    spacing: float = 0.2
    """Metres between nodes."""
    fine: int = 4
    """Fine points per node spacing (clearances are evaluated on the fine lattice)."""
    steps: int = 4
    """Layers per straight move of one spacing (the robot drives ``spacing / steps`` per layer)."""
    refine: int = 2
    """Moving obstacles' time-0 distances are tabulated ``refine`` times finer than the fine lattice."""
    margin: float = 1e-3
    """Metres of clearance kept beyond ``radius + clearance`` and the bounds' slack."""
    patch: float = 0.3
    """Metres beyond the largest clearance the sweep asks for that a moving shape's distance table
    reaches past the shape's bounds (further away it only bounds the distance from below)."""
    goal_reach: float = 1.5
    """The goal is reached from nodes within this many spacings of it."""


@dataclass(frozen=True, slots=True, eq=False)
class ReferenceResult:
    """What the sweep found.

    ``arrival`` and ``waypoints`` (``(n, 3)`` rows ``x, y, t``, verified) are ``None`` when the goal
    was not reached within ``horizon`` seconds — which proves nothing. ``layers`` counts the layers
    swept; ``resting`` is true when the sweep stopped early because nothing moves any more and the
    reachable nodes stopped growing (the goal is then out of the model's reach for good).
    """

    arrival: float | None
    waypoints: np.ndarray | None
    horizon: float
    layers: int
    resting: bool = False
    stats: dict[str, float] = field(default_factory=dict)

    @property
    def found(self) -> bool:
        return self.arrival is not None


def _shape_distance(shape: planner.Circle | planner.Polygon, points: np.ndarray) -> np.ndarray:
    """Exact Euclidean distance from ``points`` ``(n, 2)`` to ``shape`` (0 inside)."""
    if isinstance(shape, planner.Circle):
        d = np.hypot(points[:, 0] - shape.center[0], points[:, 1] - shape.center[1]) - shape.radius
        return np.maximum(d, 0.0)
    poly = shapely.Polygon(np.asarray(shape.vertices))
    shapely.prepare(poly)
    return np.asarray(shapely.distance(shapely.points(points), poly), dtype=np.float64)


def _cover(vector: np.ndarray, lo: float, hi: float, h_f: float) -> tuple[list[tuple[int, int]], float]:
    """Fine points covering the stretch of a straight move between arc lengths ``lo`` and ``hi``.

    ``vector`` is the whole move, from a fine point; returns the fine offsets ``(i, j)`` from that
    point (the nearest fine points of samples half a fine spacing apart) and the covering radius:
    every point of the stretch is within it of one of them (measured on 65 samples, plus half
    their spacing).
    """
    length = float(np.hypot(*vector))
    unit = vector / length
    n = max(1, math.ceil((hi - lo) / (0.5 * h_f)))
    samples = unit[None, :] * np.linspace(lo, hi, n + 1)[:, None]
    cells = np.unique(np.rint(samples / h_f).astype(np.int64), axis=0)
    dense = unit[None, :] * np.linspace(lo, hi, 65)[:, None]
    gaps = np.hypot(*(dense[:, None, :] - cells[None, :, :] * h_f).transpose(2, 0, 1)).min(axis=1)
    eps = float(gaps.max()) + 0.5 * (hi - lo) / 64 + 1e-12
    return [(int(i), int(j)) for i, j in cells], eps


class _Mover:
    """One moving obstacle: its time-0 shape's distances on a patch of the table lattice
    (``origin + h_m * (i, j)``), and where it is when."""

    def __init__(self, obstacle: planner.Obstacle, origin: np.ndarray, h_m: float, reach: float) -> None:
        assert obstacle.trajectory is not None
        self.trajectory = obstacle.trajectory
        x0, y0, x1, y1 = obstacle.shape.bounds
        self.i0 = math.floor((x0 - reach - origin[0]) / h_m)
        self.j0 = math.floor((y0 - reach - origin[1]) / h_m)
        i1 = math.ceil((x1 + reach - origin[0]) / h_m)
        j1 = math.ceil((y1 + reach - origin[1]) / h_m)
        gx, gy = np.meshgrid(
            origin[0] + h_m * np.arange(self.i0, i1 + 1), origin[1] + h_m * np.arange(self.j0, j1 + 1)
        )
        pts = np.column_stack((gx.ravel(), gy.ravel()))
        self.table = _shape_distance(obstacle.shape, pts).reshape(gy.shape)  # [j - j0, i - i0]
        self.far = reach  # outside the table, the distance is at least this
        self.knots = [float(t) for t in self.trajectory.times]
        self.end_time = self.trajectory.end_time

    def offset(self, t: float) -> np.ndarray:
        return np.asarray(self.trajectory.offset_at(t), dtype=np.float64)

    def displacement(self, t0: float, t1: float, mid: np.ndarray) -> float:
        """The most its offset gets from ``mid`` during ``[t0, t1]`` (exact: on a linear piece the
        distance to a fixed point is convex, so the ends of the pieces are enough)."""
        times = [t0, t1, *[t for t in self.knots if t0 < t < t1]]
        return max(float(np.hypot(*(self.offset(t) - mid))) for t in times)


@dataclass(frozen=True, slots=True)
class _Move:
    """A straight move from a node: its lattice step (or ``None`` for the goal), its length, and per
    layer of it the fine offsets and the clearance they must keep."""

    step: tuple[int, int] | None
    length: float
    layers: tuple[tuple[tuple[tuple[int, int], ...], float], ...]


def _move(
    vector: np.ndarray, step_len: float, h_f: float, need: float, step: tuple[int, int] | None
) -> _Move:
    length = float(np.hypot(*vector))
    n = math.ceil(length / step_len - 1e-9)
    layers = []
    for j in range(n):
        cells, eps = _cover(vector, j * step_len, min((j + 1) * step_len, length), h_f)
        layers.append((tuple(cells), need + eps))
    return _Move(step, length, tuple(layers))


class _Sweep:
    """The lattice, the clearance bounds and the layer-by-layer sweep (see the module docstring)."""

    def __init__(self, env: planner.Environment, res: Resolution) -> None:
        self.env, self.res = env, res
        self.speed = env.robot.speed
        h, q = res.spacing, res.fine
        self.h, self.q = h, q
        h_f = h / q
        self.dt = h / (res.steps * self.speed)
        self.need = env.robot.safety + res.margin
        start = self.start = np.asarray(env.start, dtype=np.float64)
        self.goal = np.asarray(env.goal, dtype=np.float64)
        box = _domain(env)
        # Fine points: start + h_f * (i, j) inside the box. Nodes: fine points whose i, j are
        # multiples of ``fine``; node (a, b) of the arrays is lattice point (n0x + b, n0y + a).
        f0x = math.ceil((box[0] - start[0]) / h_f - 1e-9)
        f1x = math.floor((box[2] - start[0]) / h_f + 1e-9)
        f0y = math.ceil((box[1] - start[1]) / h_f - 1e-9)
        f1y = math.floor((box[3] - start[1]) / h_f + 1e-9)
        self.n0x, self.n0y = -(-f0x // q), -(-f0y // q)
        self.nx = f1x // q - self.n0x + 1
        self.ny = f1y // q - self.n0y + 1
        fx, fy = f1x - f0x + 1, f1y - f0y + 1
        self.pad = pad = 2 * q  # the longest lattice move spans two spacings along an axis
        self.node_x0 = pad + q * self.n0x - f0x  # padded fine column of the first node column
        self.node_y0 = pad + q * self.n0y - f0y
        self.width = fx + 2 * pad
        rows_, cols_ = np.meshgrid(
            self.node_y0 + q * np.arange(self.ny), self.node_x0 + q * np.arange(self.nx), indexing="ij"
        )
        self.node_flat = (rows_ * self.width + cols_).ravel()
        self.n_nodes = self.nx * self.ny

        gx, gy = np.meshgrid(start[0] + h_f * (f0x + np.arange(fx)), start[1] + h_f * (f0y + np.arange(fy)))
        fine_pts = np.column_stack((gx.ravel(), gy.ravel()))
        static = np.full((fy, fx), np.inf)
        for o in env.static_obstacles:
            static = np.minimum(static, _shape_distance(o.shape, fine_pts).reshape(fy, fx))
        self.static_pad = np.full((fy + 2 * pad, fx + 2 * pad), -np.inf)  # off the box: blocked
        self.static_pad[pad:-pad, pad:-pad] = static

        # Moves: the 16 lattice moves, each a chain of rows (one per layer it spans).
        step_len = h / res.steps
        self.moves = [
            _move(np.array([dx * h, dy * h]), step_len, h_f, self.need, (dx, dy)) for dx, dy in DIRECTIONS
        ]
        offsets: list[list[int]] = []
        thresholds: list[float] = []
        self.first_rows: list[int] = []
        self.last_rows: list[int] = []
        self.next_rows: list[int] = []
        for mv in self.moves:
            for j, (cells, thr) in enumerate(mv.layers):
                r = len(offsets)
                offsets.append([cy * self.width + cx for cx, cy in cells])
                thresholds.append(thr)
                (self.first_rows if j == 0 else self.next_rows).append(r)
                if j == len(mv.layers) - 1:
                    self.last_rows.append(r)
        width_m = max(len(o) for o in offsets)
        padded = np.array([o + [o[0]] * (width_m - len(o)) for o in offsets], dtype=np.intp)
        assert self.next_rows == [r for r in range(len(offsets)) if r not in set(self.first_rows)]
        # (nodes, rows, cells): where each row's fine points are from each node.
        self.gather = (self.node_flat[:, None, None] + padded[None, :, :]).astype(np.int32)
        self.thresholds = np.asarray(thresholds)
        self.longest = max(len(mv.layers) for mv in self.moves)

        # The goal: one straight move from each node within goal_reach spacings of it.
        self.goal_moves: list[tuple[int, _Move]] = []  # (node index, move)
        gcx, gcy = (self.goal - start) / h
        for a in range(self.ny):
            for b in range(self.nx):
                lx, ly = self.n0x + b, self.n0y + a
                if math.hypot(lx - gcx, ly - gcy) <= res.goal_reach:
                    vec = self.goal - (start + h * np.array([lx, ly], dtype=np.float64))
                    if float(np.hypot(*vec)) == 0.0:
                        self.goal_moves.append((a * self.nx + b, _Move(None, 0.0, ())))
                    else:
                        self.goal_moves.append((a * self.nx + b, _move(vec, step_len, h_f, self.need, None)))
        self.top = max(
            [float(self.thresholds.max())] + [thr for _, mv in self.goal_moves for _, thr in mv.layers]
        )

        self.movers = [_Mover(o, start, h_f / res.refine, self.top + res.patch) for o in env.moving_obstacles]
        self.rest_time = max((m.end_time for m in self.movers), default=0.0)
        self.mover_i = res.refine * (f0x + np.arange(fx))  # table column of each fine column, unshifted
        self.mover_j = res.refine * (f0y + np.arange(fy))
        self.static_ok = self.rows_ok(self.static_pad.ravel(), np.arange(self.n_nodes))

    def rows_ok(self, flat: np.ndarray, nodes: np.ndarray) -> np.ndarray:
        """``(rows, len(nodes))``: does every fine point of each row keep its clearance, from each node?"""
        return np.asarray(flat[self.gather[nodes]].min(axis=2) >= self.thresholds).T

    def clearance(self, k: int) -> tuple[np.ndarray, np.ndarray | None]:
        """Lower bounds of the distance to every obstacle at every fine point throughout layer ``k``
        (padded), and the nodes whose moves they may change (``None``: none)."""
        if not self.movers:
            return self.static_pad, None
        t0, t1 = k * self.dt, (k + 1) * self.dt
        tm = 0.5 * (t0 + t1)
        c = self.static_pad.copy()
        pad, q, refine = self.pad, self.q, self.res.refine
        inner = c[pad:-pad, pad:-pad]
        near = np.zeros((self.ny, self.nx), dtype=bool)
        for m in self.movers:
            mid = m.offset(tm)
            r = np.rint(mid / (self.h / q / refine))
            delta = float(np.hypot(*(mid - r * (self.h / q / refine)))) + m.displacement(t0, t1, mid)
            if m.far - delta < self.top:  # beyond the table the bound matters: everywhere
                np.minimum(inner, m.far - delta, out=inner)
                near[:] = True
            ti = self.mover_i - int(r[0]) - m.i0
            tj = self.mover_j - int(r[1]) - m.j0
            cols = np.flatnonzero((ti >= 0) & (ti < m.table.shape[1]))
            rows = np.flatnonzero((tj >= 0) & (tj < m.table.shape[0]))
            if len(cols) == 0 or len(rows) == 0:
                continue
            r0, r1, c0, c1 = int(rows[0]), int(rows[-1]), int(cols[0]), int(cols[-1])
            sub = m.table[tj[r0] : tj[r1] + 1 : refine, ti[c0] : ti[c1] + 1 : refine]
            view = inner[r0 : r1 + 1, c0 : c1 + 1]
            np.minimum(view, sub - delta, out=view)
            # Nodes with a fine point of some move (within two spacings) in the window.
            a0 = max(0, -(-(pad + r0 - 2 * q - self.node_y0) // q))
            a1 = min(self.ny - 1, (pad + r1 + 2 * q - self.node_y0) // q)
            b0 = max(0, -(-(pad + c0 - 2 * q - self.node_x0) // q))
            b1 = min(self.nx - 1, (pad + c1 + 2 * q - self.node_x0) // q)
            near[a0 : a1 + 1, b0 : b1 + 1] = True
        return c, near.ravel()

    def node_xy(self, node: int) -> np.ndarray:
        a, b = divmod(node, self.nx)
        return self.start + self.h * np.array([self.n0x + b, self.n0y + a], dtype=np.float64)

    def neighbour(self, node: int, step: tuple[int, int]) -> int:
        return node + step[1] * self.nx + step[0]

    def run(self, horizon: float) -> tuple[tuple[float, int, int] | None, list[np.ndarray], int, bool]:
        """Sweep the layers until the goal is reached (or ``horizon``, or nothing changes any more).

        Returns the best arrival ``(time, goal move, departure layer)``, the parent codes of every
        layer (``-1`` unreached, ``0`` waited there, ``d + 1`` arrived by move ``d``), the layers
        swept, and whether it stopped because nothing changes any more.
        """
        dt, nx, ny = self.dt, self.nx, self.ny
        n_rows = len(self.thresholds)
        flights = np.zeros((n_rows, self.n_nodes), dtype=bool)  # per row, the departure nodes there
        reach = np.zeros(self.n_nodes, dtype=bool)
        start_node = (-self.n0y) * nx + (-self.n0x)
        reach[start_node] = True
        codes = [np.full(self.n_nodes, -1, dtype=np.int8)]
        gflights = [[False] * len(mv.layers) for _, mv in self.goal_moves]
        best: tuple[float, int, int] | None = None
        still = 0
        k_max = math.ceil(horizon / dt)
        if not self.clearance(0)[0].ravel()[self.node_flat[start_node]] >= self.need:
            return None, codes, 0, False  # too close to an obstacle at the start already
        k = 0
        while k < k_max:
            for i, (node, mv) in enumerate(self.goal_moves):
                if not mv.layers and reach[node] and (best is None or k * dt < best[0]):
                    best = (k * dt, i, k)
            if best is not None and best[0] <= k * dt:
                return best, codes, k, False
            c, near = self.clearance(k)
            flat = c.ravel()
            nxt = reach & (flat[self.node_flat] >= self.need)
            code = np.where(nxt, 0, -1).astype(np.int8)
            flights[self.first_rows] = reach
            passed = flights & self.static_ok
            if near is not None:
                redo = np.flatnonzero(near & flights.any(axis=0))
                if len(redo):
                    passed[:, redo] &= self.rows_ok(flat, redo)
            # Each move's rows are consecutive: what passed row r goes on to row r + 1.
            flights[1:] = passed[:-1]
            arrived = passed[self.last_rows].reshape(len(self.moves), ny, nx)
            grid_next = nxt.reshape(ny, nx)
            grid_code = code.reshape(ny, nx)
            for d, mv in enumerate(self.moves):
                got = arrived[d]
                if not got.any():
                    continue
                assert mv.step is not None
                dx, dy = mv.step
                shifted = np.zeros((ny, nx), dtype=bool)
                shifted[max(dy, 0) : ny + min(dy, 0), max(dx, 0) : nx + min(dx, 0)] = got[
                    max(-dy, 0) : ny - max(dy, 0), max(-dx, 0) : nx - max(dx, 0)
                ]
                grid_code[shifted & (grid_code < 0)] = d + 1
                grid_next |= shifted
            for i, (node, mv) in enumerate(self.goal_moves):
                n = len(mv.layers)
                if n == 0:
                    continue
                chain = gflights[i]
                chain[0] = bool(reach[node])
                ok = [
                    chain[j] and all(c[self._goal_cell(node, cell)] >= thr for cell in cells)
                    for j, (cells, thr) in enumerate(mv.layers)
                ]
                chain[1:] = ok[:-1]
                if ok[-1]:
                    k_dep = k - (n - 1)
                    t_arr = k_dep * dt + mv.length / self.speed
                    if best is None or t_arr < best[0]:
                        best = (t_arr, i, k_dep)
            codes.append(code)
            k += 1
            in_flight = bool(flights[self.next_rows].any()) or any(any(ch[1:]) for ch in gflights)
            if not nxt.any() and not in_flight:
                return best, codes, k, best is None  # nothing reachable any more
            if (k - 1) * dt >= self.rest_time and best is None:
                # Nothing moves any more: reachable nodes that stop growing for longer than any
                # move takes never grow again.
                still = still + 1 if np.array_equal(nxt, reach) else 0
                if still > self.longest + 1:
                    return None, codes, k, True
            reach = nxt
        return best, codes, k, False

    def _goal_cell(self, node: int, cell: tuple[int, int]) -> tuple[int, int]:
        a, b = divmod(node, self.nx)
        return (self.node_y0 + self.q * a + cell[1], self.node_x0 + self.q * b + cell[0])

    def plan(self, best: tuple[float, int, int], codes: list[np.ndarray]) -> np.ndarray:
        """The waypoints of the arrival ``best``, read back through the parent codes."""
        t_arr, gi, k_dep = best
        goal_node, goal_move = self.goal_moves[gi]
        legs: list[tuple[int, int, int]] = []  # (departure layer, from node, to node)
        node, layer = goal_node, k_dep
        while layer > 0:
            cd = int(codes[layer][node])
            assert cd >= 0, "reference: broken parent chain"
            if cd == 0:
                layer -= 1
                continue
            mv = self.moves[cd - 1]
            assert mv.step is not None
            prev = self.neighbour(node, (-mv.step[0], -mv.step[1]))
            layer -= len(mv.layers)
            legs.append((layer, prev, node))
            node = prev
        assert layer == 0 and node == (-self.n0y) * self.nx + (-self.n0x), "reference: chain misses the start"
        rows = [[float(self.start[0]), float(self.start[1]), 0.0]]

        def drive(a: np.ndarray, b: np.ndarray, t_dep: float) -> None:
            if t_dep > rows[-1][2]:
                rows.append([float(a[0]), float(a[1]), t_dep])  # wait until departure
            t_dep = rows[-1][2]
            rows.append([float(b[0]), float(b[1]), t_dep + float(np.hypot(*(b - a))) / self.speed])

        for layer0, a, b in reversed(legs):
            drive(self.node_xy(a), self.node_xy(b), layer0 * self.dt)
        if goal_move.layers:
            drive(self.node_xy(goal_node), self.goal, k_dep * self.dt)
        elif rows[-1][2] < t_arr:
            rows.append([float(self.goal[0]), float(self.goal[1]), t_arr])
        rows[-1][0], rows[-1][1] = float(self.goal[0]), float(self.goal[1])
        return np.array(rows, dtype=np.float64)


def _domain(env: planner.Environment) -> tuple[float, float, float, float]:
    """The box the robot's centre is searched in: the workspace, or (with none, where the robot may
    go anywhere, so any box is sound) one around the scene's start, goal and static obstacles."""
    if env.workspace is not None:
        w = env.workspace
        return (w.min_x, w.min_y, w.max_x, w.max_y)
    pts = [np.asarray(env.start), np.asarray(env.goal)]
    pts += [np.asarray(o.shape.bounds).reshape(2, 2) for o in env.static_obstacles]
    allp = np.vstack(pts)
    lo, hi = allp.min(axis=0) - 2.0, allp.max(axis=0) + 2.0
    return (float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1]))


def earliest_arrival(
    env: planner.Environment,
    *,
    horizon: float,
    resolution: Resolution | None = None,
    verify: bool = True,
) -> ReferenceResult:
    """The earliest arrival the lattice sweep finds by ``horizon`` seconds (see the module docstring).

    ``verify``: check the plan found with :func:`planner.verify` and raise :class:`ReferenceUnsound`
    when it fails (only a test of the reference itself would turn that off).
    """
    started = time.perf_counter()
    sweep = _Sweep(env, resolution or Resolution())
    best, codes, layers, resting = sweep.run(horizon)
    stats = {"layers": float(layers), "nodes": float(sweep.n_nodes), "dt": sweep.dt}
    if best is None:
        stats["seconds"] = time.perf_counter() - started
        return ReferenceResult(None, None, horizon, layers, resting, stats)
    waypoints = sweep.plan(best, codes)
    if verify:
        report = planner.verify(env, waypoints)
        if not report.ok:
            raise ReferenceUnsound(
                "the reference's plan fails planner.verify: "
                + "; ".join(v.message for v in report.violations)
                + f"\nwaypoints: {waypoints.tolist()}"
            )
    stats["seconds"] = time.perf_counter() - started
    return ReferenceResult(float(waypoints[-1, 2]), waypoints, horizon, layers, resting, stats)
