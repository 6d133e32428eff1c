"""Pictures of plans: one self-contained, animated SVG of an environment and its plan.

Why SVG with SMIL: a single text file that every browser plays without a script (also inside an
``<img>`` and a README), that diffs and compresses well, and whose elements tests can find by their
attributes. The renderer is a pure function (no I/O) of planner values; the HTTP route, the CLI and
the docs all call it.

What is drawn, bottom to top: the workspace; each static obstacle's envelope (dashed) and its true
shape (one element with ``data-obstacle-id`` per obstacle); the alternatives the planner considered
(thin, grey); each moving obstacle's motion path with an arrow and a ghost of its shape at t = 0; the
chosen path (``id="path"``); the waits (``class="wait"``, labelled with their duration); the moving
obstacles (shape and envelope, placed at t = 0); start, goal and the robot; below the map a legend
with length, arrival and compute time and a progress bar of the animation.

Coordinates
    Metres, y up: the map is one group whose transform ``matrix(s 0 0 -s tx ty)`` scales and flips
    it. Inside it, coordinates are relative to the picture's lower-left corner (``data-origin`` on
    the root), which keeps numbers short even for a scene at 1e5 m. Numbers keep 1e-5 of the
    picture's span (4 decimals for a 19 m scene): far below a pixel, and a 1,000-obstacle scene
    stays around 1 MB.

Animation
    Every animated element shares one loop of ``data-loop`` seconds of scene time (arrival plus a
    short hold at the goal), played in ``data-playback`` seconds (real time, sped up for long plans),
    repeating indefinitely. The robot and each moving obstacle have an ``animateTransform
    type="translate"`` with one value per knot of their piecewise-linear motion and ``keyTimes`` =
    knot time / loop, so SMIL's linear interpolation between key times *is* the motion, exactly; a
    wait (two waypoints at one place) is a pause. Without animation (a static viewer) everything is
    at t = 0.

Envelopes
    ``box`` is drawn as its rectangle. ``exact`` is drawn as the planner builds it
    (:func:`planner.envelopes.exact_envelope`), except that a circle's is drawn as the true offset
    circle of radius ``r + radius + clearance`` (the planner's circumscribed polygon lies within
    0.125 % of it; a 63-gon per circle would triple the size of large scenes).
"""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from html import escape
from typing import Any

import numpy as np
import shapely

from planner.envelopes import box_envelope
from planner.model import Circle, Environment, Obstacle, Plan, Shape, Workspace
from schemas.convert import plan_from_document, to_environment
from schemas.environment import PlanRequest
from schemas.plan import ErrorDocument, PlanDocument

_exact_envelope: Callable[[Shape, float], Any] | None
try:
    from planner.envelopes import exact_envelope as _exact_envelope
except ImportError:  # an older planner: box envelopes only
    _exact_envelope = None

__all__ = ["render_svg", "render_from_documents", "error_text"]

MAP_PX = 900.0
"""The map's larger side in pixels (the picture scales freely; this fixes line widths and text)."""
MIN_WIDTH_PX = 640.0
PAD_PX = 12.0
LEGEND_PX = 66.0
ERROR_PX = 22.0
MARGIN = 0.03
"""Free space around the scene, as a fraction of its larger side."""
MIN_PLAYBACK_S, MAX_PLAYBACK_S = 4.0, 30.0
"""Wall-clock length of one animation loop: real time, clamped to this range."""
HOLD = 0.1
"""The robot rests at the goal for this fraction of the arrival time (at least 1 s) before the loop
restarts, so the end can be seen."""
DEFAULT_LOOP_S = 20.0
"""Scene time shown without a plan when obstacles never stop."""

_INVALID_XML = re.compile("[\x00-\x08\x0b\x0c\x0e-\x1f\ufffe\uffff\ud800-\udfff]")


def _text(value: object) -> str:
    """``value`` escaped for XML text and attributes; characters XML cannot hold become U+FFFD."""
    return escape(_INVALID_XML.sub("\ufffd", str(value)), quote=True)


def _num(value: float, decimals: int) -> str:
    """Shortest fixed-point text of ``value``: no trailing zeros, no leading ``0`` before the point."""
    text = f"{value:.{decimals}f}"
    if "." in text:
        text = text.rstrip("0").rstrip(".")
    if text.startswith("0."):
        text = text[1:]
    elif text.startswith("-0."):
        text = "-" + text[2:]
    return "0" if text in ("-0", "", "-") else text


@dataclass(frozen=True, slots=True)
class _Frame:
    """Where the world goes in the picture, and how its numbers are written."""

    ox: float
    oy: float
    scale: float  # pixels per metre
    decimals: int
    map_x: float
    map_y: float
    map_w: float
    map_h: float
    width: float
    height: float

    def n(self, value: float) -> str:
        return _num(float(value), self.decimals)

    def px(self, pixels: float) -> str:
        """``pixels`` screen pixels as a length inside the map (CSS ``px`` is a user unit there)."""
        return _num(pixels / self.scale, self.decimals + 2)

    def xy(self, x: float, y: float) -> str:
        return f"{self.n(x - self.ox)},{self.n(y - self.oy)}"

    def points(self, xy: Any) -> str:
        a = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        return " ".join(self.xy(x, y) for x, y in a)

    def label(self, x: float, y: float, text: str, cls: str = "lb") -> str:
        """Upright text at world ``(x, y)``: the ``scale(k -k)`` undoes the map's flip and zoom."""
        k = _num(1.0 / self.scale, self.decimals + 3)
        pos = f"{self.n(x - self.ox)} {self.n(y - self.oy)}"
        return f'<text class="{cls}" transform="translate({pos}) scale({k} -{k})">{_text(text)}</text>'


@dataclass(frozen=True, slots=True)
class _Timeline:
    """Scene time: ``end`` is arrival (or when obstacles stop), ``loop`` adds the hold, ``playback``
    is the wall-clock length of one loop. ``loop == 0`` means nothing moves: no animation."""

    end: float
    loop: float
    playback: float

    def key_times(self, times: Sequence[float]) -> str:
        """``keyTimes`` of ``times`` within the loop: 0 first, 1 last, never decreasing."""
        k = np.clip(np.asarray(times, dtype=np.float64) / self.loop, 0.0, 1.0)
        k = np.maximum.accumulate(np.round(k, 6))
        k[0], k[-1] = 0.0, 1.0
        return ";".join(_num(v, 6) for v in k)

    def repeat(self) -> str:
        return f'dur="{_num(self.playback, 3)}s" repeatCount="indefinite"'


def _timeline(env: Environment, plan: Plan | None) -> _Timeline:
    end = plan.duration if plan is not None and len(plan.waypoints) else 0.0
    if end <= 0.0:
        moving = [o.trajectory for o in env.obstacles if o.trajectory is not None]
        end = max((float(t.times[-1]) for t in moving), default=0.0)
        if end <= 0.0 and any(np.any(t.tail_velocity != 0) for t in moving):
            end = DEFAULT_LOOP_S
    if end <= 0.0 or not math.isfinite(end):
        return _Timeline(0.0, 0.0, 0.0)
    loop = end + max(HOLD * end, 1.0)
    return _Timeline(end, loop, min(max(loop, MIN_PLAYBACK_S), MAX_PLAYBACK_S))


def _knots(obstacle: Obstacle, loop: float) -> tuple[list[float], Any]:
    """Knot times (0 and ``loop`` included, when it moves past them) and the offsets there."""
    traj = obstacle.trajectory
    assert traj is not None
    times = [0.0, *(float(t) for t in traj.times if 0.0 < t < loop)]
    if loop > times[-1]:
        times.append(loop)
    elif not np.any(traj.tail_velocity != 0) and float(traj.times[-1]) > times[-1]:
        times.append(float(traj.times[-1]))  # no animation: the motion path still shows where it goes
    return times, np.array([traj.offset_at(t) for t in times]).reshape(-1, 2)


def _frame(env: Environment, plan: Plan | None, timeline: _Timeline) -> _Frame:
    s = env.robot.safety
    xs: list[float] = [env.start[0] - s, env.start[0] + s, env.goal[0] - s, env.goal[0] + s]
    ys: list[float] = [env.start[1] - s, env.start[1] + s, env.goal[1] - s, env.goal[1] + s]
    if env.workspace is not None:
        w = env.workspace
        xs += [w.min_x, w.max_x]
        ys += [w.min_y, w.max_y]
    for o in env.obstacles:
        x0, y0, x1, y1 = o.shape.bounds
        if o.trajectory is None:
            xs += [x0 - s, x1 + s]
            ys += [y0 - s, y1 + s]
        else:
            _, off = _knots(o, timeline.loop)
            xs += [x0 - s + float(off[:, 0].min()), x1 + s + float(off[:, 0].max())]
            ys += [y0 - s + float(off[:, 1].min()), y1 + s + float(off[:, 1].max())]
    if plan is not None:
        for a in [plan.waypoints[:, :2], *(np.asarray(alt.points) for alt in plan.alternatives)]:
            if len(a):
                xs += [float(a[:, 0].min()), float(a[:, 0].max())]
                ys += [float(a[:, 1].min()), float(a[:, 1].max())]
    x0, x1, y0, y1 = min(xs), max(xs), min(ys), max(ys)
    span = max(x1 - x0, y1 - y0)
    # A scene of one point (a plan that starts at its goal, a robot of a micrometre far from the
    # origin) has no extent in float64: draw a small square around it rather than divide by zero.
    least = 1e-9 * max(1.0, abs(x0), abs(x1), abs(y0), abs(y1))
    if not span >= least:
        cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
        span = least
        x0, x1, y0, y1 = cx - span / 2, cx + span / 2, cy - span / 2, cy + span / 2
    x0, y0, x1, y1 = x0 - MARGIN * span, y0 - MARGIN * span, x1 + MARGIN * span, y1 + MARGIN * span
    span *= 1 + 2 * MARGIN
    scale = MAP_PX / span
    map_w, map_h = (x1 - x0) * scale, (y1 - y0) * scale
    width = max(map_w, MIN_WIDTH_PX) + 2 * PAD_PX
    decimals = max(0, min(8, 5 - math.floor(math.log10(span))))
    return _Frame(
        ox=x0,
        oy=y0,
        scale=scale,
        decimals=decimals,
        map_x=(width - map_w) / 2,
        map_y=PAD_PX,
        map_w=map_w,
        map_h=map_h,
        width=width,
        height=PAD_PX + map_h + PAD_PX + LEGEND_PX,
    )


def _style(f: _Frame) -> str:
    p = f.px
    return (
        "<style>"
        f".ws{{fill:#fbfbf7;stroke:#a0a0a0;stroke-width:{p(1)}px}}"
        f".ob{{fill:#6b7a8f;stroke:#3d4654;stroke-width:{p(0.6)}px}}"
        ".mv .ob{fill:#e0933f;stroke:#8a5220}"
        ".ob.culprit{fill:#d43c3c;stroke:#7a1010}"
        f".env{{fill:none;stroke:#7d8ea3;stroke-width:{p(0.8)}px;stroke-dasharray:{p(4)} {p(3)}}}"
        ".mv .env{stroke:#c77d33}"
        f".ghost{{fill:none;stroke:#e0933f;stroke-width:{p(0.8)}px;stroke-dasharray:{p(2)} {p(2)}}}"
        f".mp{{fill:none;stroke:#e0933f;stroke-width:{p(1.2)}px;marker-end:url(#detour-arrow)}}"
        f".alt{{fill:none;stroke:#9a9a9a;stroke-width:{p(1)}px;stroke-linejoin:round}}"
        f".path{{fill:none;stroke:#1f6fd1;stroke-width:{p(2.5)}px;stroke-linejoin:round;"
        "stroke-linecap:round}"
        ".robot .body{fill:#1f6fd1;fill-opacity:.85}"
        f".robot .safe,.robot .pin{{fill:none;stroke:#1f6fd1;stroke-width:{p(1)}px}}"
        f".robot .safe{{stroke-dasharray:{p(3)} {p(2)}}}"
        f".wait circle{{fill:#ffd84d;stroke:#8a6d00;stroke-width:{p(1)}px}}"
        f".start{{fill:#2e9e4f;stroke:#fff;stroke-width:{p(1.5)}px}}"
        f".goal{{fill:#d43c3c;stroke:#fff;stroke-width:{p(1.5)}px}}"
        ".lb{font:12px sans-serif;fill:#222;paint-order:stroke;stroke:#fff;stroke-width:3px}"
        ".lg{font:13px sans-serif;fill:#222}.lg .k{fill:#666}.err{font:bold 13px sans-serif;fill:#c01818}"
        "</style>"
    )


def _workspace_rect(f: _Frame, w: Workspace) -> str:
    """The workspace's outline in frame ``f`` (one robot's picture or a fleet's)."""
    return (
        f'<rect class="ws" x="{f.n(w.min_x - f.ox)}" y="{f.n(w.min_y - f.oy)}" '
        f'width="{f.n(w.max_x - w.min_x)}" height="{f.n(w.max_y - w.min_y)}"/>'
    )


def _defs(f: _Frame) -> str:
    arrow = (
        '<marker id="detour-arrow" viewBox="0 0 10 10" refX="9" refY="5" markerWidth="6" '
        'markerHeight="6" orient="auto-start-reverse"><path d="M0 0L10 5L0 10z" fill="#e0933f"/></marker>'
    )
    return f"<defs>{_style(f)}{arrow}</defs>"


def _shape(f: _Frame, shape: Shape, attrs: str) -> str:
    """The true shape as one element: ``circle``, ``rect`` or ``polygon``."""
    if isinstance(shape, Circle):
        cx, cy = float(shape.center[0]), float(shape.center[1])
        return f'<circle cx="{f.n(cx - f.ox)}" cy="{f.n(cy - f.oy)}" r="{f.n(shape.radius)}" {attrs}/>'
    x0, y0, x1, y1 = shape.bounds
    if shape.kind == "rectangle":
        return (
            f'<rect x="{f.n(x0 - f.ox)}" y="{f.n(y0 - f.oy)}" width="{f.n(x1 - x0)}" '
            f'height="{f.n(y1 - y0)}" {attrs}/>'
        )
    return f'<polygon points="{f.points(shape.vertices)}" {attrs}/>'


def _envelope(f: _Frame, shape: Shape, safety: float, kind: str, attrs: str) -> str:
    """The envelope as one element (see the module docstring for what ``exact`` draws)."""
    if kind != "exact" or _exact_envelope is None:
        b = box_envelope(shape, safety)
        x0, y0 = b.min(axis=0)
        x1, y1 = b.max(axis=0)
        return (
            f'<rect x="{f.n(x0 - f.ox)}" y="{f.n(y0 - f.oy)}" width="{f.n(x1 - x0)}" '
            f'height="{f.n(y1 - y0)}" {attrs}/>'
        )
    if isinstance(shape, Circle):
        cx, cy = float(shape.center[0]), float(shape.center[1])
        r = shape.radius + safety
        return f'<circle cx="{f.n(cx - f.ox)}" cy="{f.n(cy - f.oy)}" r="{f.n(r)}" {attrs}/>'
    rings = shapely.get_rings(shapely.get_parts(_exact_envelope(shape, safety)))
    d = "".join(f"M{f.points(shapely.get_coordinates(ring)[:-1])}Z" for ring in rings)
    return f'<path d="{d}" fill-rule="evenodd" {attrs}/>'


def _translate(f: _Frame, times: Sequence[float], xy: Any, tl: _Timeline) -> str:
    """``animateTransform`` through ``xy`` (local units) at ``times``: exact piecewise-linear motion."""
    values = ";".join(f"{f.n(x)} {f.n(y)}" for x, y in np.asarray(xy).reshape(-1, 2))
    return (
        f'<animateTransform attributeName="transform" type="translate" values="{values}" '
        f'keyTimes="{tl.key_times(times)}" {tl.repeat()}/>'
    )


def _obstacles(f: _Frame, env: Environment, kind: str, tl: _Timeline, culprit: str | None) -> list[str]:
    s = env.robot.safety
    static = [o for o in env.obstacles if o.trajectory is None]
    moving = [o for o in env.obstacles if o.trajectory is not None]

    def shape_attrs(o: Obstacle) -> str:
        cls = "ob culprit" if o.id == culprit else "ob"
        return f'class="{cls}" data-obstacle-id="{_text(o.id)}"'

    out = ['<g class="envelopes">']
    out += [_envelope(f, o.shape, s, kind, f'class="env" data-envelope-of="{_text(o.id)}"') for o in static]
    out.append('</g><g class="motions">')
    for o in moving:
        times, off = _knots(o, tl.loop)
        ref = np.asarray(o.shape.centroid) + off
        ghost = _shape(f, o.shape, 'class="ghost"')
        out.append(f'<g data-motion-of="{_text(o.id)}">{ghost}')
        if np.ptp(off, axis=0).max() > 0:
            out.append(f'<polyline class="mp" points="{f.points(ref)}"/>')
        out.append("</g>")
    out.append('</g><g class="obstacles">')
    out += [_shape(f, o.shape, shape_attrs(o)) for o in static]
    out.append('</g><g class="moving">')
    for o in moving:
        times, off = _knots(o, tl.loop)
        anim = _translate(f, times, off, tl) if tl.loop > 0 else ""
        env_el = _envelope(f, o.shape, s, kind, f'class="env" data-envelope-of="{_text(o.id)}"')
        out.append(f'<g class="mv">{env_el}{_shape(f, o.shape, shape_attrs(o))}{anim}</g>')
    out.append("</g>")
    return out


def _plan_layers(f: _Frame, env: Environment, plan: Plan, tl: _Timeline) -> tuple[list[str], list[str]]:
    """(below the moving obstacles: alternatives and path; above them: waits)."""
    below = ['<g class="alternatives">']
    below += [
        f'<polyline class="alt" data-length="{_num(a.length, 3)}" points="{f.points(a.points)}"/>'
        for a in plan.alternatives
        if len(a.points) >= 2
    ]
    below.append("</g>")
    if len(plan.waypoints):
        below.append(f'<polyline id="path" class="path" points="{f.points(plan.waypoints[:, :2])}"/>')
    above = ['<g class="waits">']
    for i, w in enumerate(plan.waits):
        x, y = float(w.position[0]), float(w.position[1])
        who = f" for {w.obstacle_id}" if w.obstacle_id else ""
        anim = _highlight(w.t_start, w.t_start + w.duration, tl)
        for_attr = f' data-for="{_text(w.obstacle_id)}"' if w.obstacle_id else ""
        above.append(
            f'<g class="wait" data-wait-index="{i}" data-t-start="{_num(w.t_start, 3)}" '
            f'data-duration="{_num(w.duration, 3)}"{for_attr}>'
            f'<circle cx="{f.n(x - f.ox)}" cy="{f.n(y - f.oy)}" r="{f.px(7)}"/>'
            f"{f.label(x + 9 / f.scale, y + 9 / f.scale, f'wait {w.duration:.1f} s{who}')}{anim}</g>"
        )
    above.append("</g>")
    return below, above


def _highlight(a: float, b: float, tl: _Timeline) -> str:
    """Full opacity while the robot waits (``[a, b)`` of scene time), faded otherwise."""
    if tl.loop <= 0:
        return ""
    fa, fb = (_num(min(max(t / tl.loop, 0.0), 1.0), 6) for t in (a, b))
    values, times = (".45;1;.45", f"0;{fa};{fb}") if a > 0 else ("1;.45", f"0;{fb}")
    return (
        f'<animate attributeName="opacity" calcMode="discrete" values="{values}" keyTimes="{times}" '
        f"{tl.repeat()}/>"
    )


def _robot(f: _Frame, env: Environment, plan: Plan | None, tl: _Timeline) -> list[str]:
    r, s = env.robot.radius, env.robot.safety
    out = []
    for name, (x, y) in (("start", env.start), ("goal", env.goal)):
        out.append(
            f'<g id="{name}"><circle class="{name}" cx="{f.n(x - f.ox)}" cy="{f.n(y - f.oy)}" '
            f'r="{f.px(5)}"/>{f.label(x + 8 / f.scale, y - 16 / f.scale, name)}</g>'
        )
    sx, sy = env.start
    anim = ""
    if plan is not None and len(plan.waypoints) and tl.loop > 0:
        wp = np.asarray(plan.waypoints, dtype=np.float64)
        times = list(wp[:, 2])
        xy = wp[:, :2] - (f.ox, f.oy)
        if times[0] > 0:
            times.insert(0, 0.0)
            xy = np.vstack([[sx - f.ox, sy - f.oy], xy])
        if tl.loop > times[-1]:
            times.append(tl.loop)
            xy = np.vstack([xy, xy[-1:]])
        anim = _translate(f, times, xy, tl)
    pin = f'<circle class="pin" r="{f.px(4)}"/>' if r * f.scale < 4 else ""
    out.append(
        f'<g id="robot" class="robot" transform="translate({f.n(sx - f.ox)} {f.n(sy - f.oy)})">'
        f'<circle class="safe" r="{f.n(s)}"/><circle class="body" r="{f.n(r)}"/>{pin}{anim}</g>'
    )
    return out


def _legend(f: _Frame, plan: Plan | None, tl: _Timeline, error: str | None) -> list[str]:
    y = f.map_y + f.map_h + PAD_PX
    out = [f'<g class="legend" transform="translate({_num(PAD_PX, 1)} {_num(y, 1)})">']
    line = 14.0
    if error is not None:
        out.append(f'<text class="err" y="{_num(line, 1)}">{_text(error)}</text>')
        line += ERROR_PX
    if plan is not None:
        figures = [
            ("", f"{plan.algorithm} · {plan.envelope} envelope"),
            ("length", f"{plan.length:.3f} m"),
            ("arrival", f"{plan.duration:.3f} s"),
            ("compute", f"{plan.compute_ms:.1f} ms"),
            ("waits", f"{len(plan.waits)} ({sum(w.duration for w in plan.waits):.1f} s)"),
        ]
        spans = "".join(
            (f'<tspan class="k" dx="{12 if i else 0}">{k} </tspan>' if k else "")
            + f"<tspan>{_text(v)}</tspan>"
            for i, (k, v) in enumerate(figures)
        )
        out.append(f'<text class="lg" y="{_num(line, 1)}">{spans}</text>')
    elif error is None:
        out.append(f'<text class="lg" y="{_num(line, 1)}">no plan</text>')
    if tl.loop > 0:
        bar_y, bar_w = line + 12, f.width - 2 * PAD_PX
        speed = tl.loop / tl.playback
        out.append(f'<rect y="{_num(bar_y, 1)}" width="{_num(bar_w, 1)}" height="6" fill="#e6e6e6"/>')
        if plan is not None:
            for w in plan.waits:
                x0, dx = bar_w * w.t_start / tl.loop, bar_w * w.duration / tl.loop
                out.append(
                    f'<rect x="{_num(x0, 1)}" y="{_num(bar_y, 1)}" width="{_num(dx, 1)}" '
                    'height="6" fill="#ffd84d"/>'
                )
        out.append(
            f'<rect y="{_num(bar_y + 2, 1)}" width="0" height="2" fill="#1f6fd1">'
            f'<animate attributeName="width" values="0;{_num(bar_w, 1)}" keyTimes="0;1" '
            f"{tl.repeat()}/></rect>"
        )
        note = f"animation: 0 to {tl.loop:.1f} s of scene time, looping" + (
            f", {speed:.1f}× real time" if speed > 1.01 else ", real time"
        )
        out.append(f'<text class="lg k" y="{_num(bar_y + 22, 1)}" font-size="11">{_text(note)}</text>')
    out.append("</g>")
    return out


def render_svg(
    env: Environment,
    plan: Plan | None,
    *,
    error: str | None = None,
    envelope: str | None = None,
    highlight: str | None = None,
) -> str:
    """An animated SVG picture of ``env`` and, where given, its ``plan`` (see the module docstring).

    Parameters
    ----------
    env:
        The environment (shapes at time 0, moving obstacles with their trajectories).
    plan:
        The plan to draw, or ``None`` (the scene alone, e.g. for an error).
    error:
        A line shown in red above the legend (an error's ``code: message``).
    envelope:
        ``"exact"`` or ``"box"``: which envelopes to draw; default the plan's, else ``exact``.
    highlight:
        An obstacle id to draw in red (the obstacle an error names).

    Returns
    -------
    str
        A complete SVG document (UTF-8 text, no XML declaration). Pure: no I/O.
    """
    kind = envelope or (plan.envelope if plan is not None else "exact")
    if error is not None:
        error = error.strip() or None
    tl = _timeline(env, plan)
    f = _frame(env, plan, tl)
    if error is not None:
        f = dataclasses.replace(f, height=f.height + ERROR_PX)
    matrix = " ".join(_num(v, 6) for v in (f.scale, 0.0, 0.0, -f.scale, f.map_x, f.map_y + f.map_h))
    parts = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{_num(f.width, 1)}" height="{_num(f.height, 1)}" '
        f'viewBox="0 0 {_num(f.width, 1)} {_num(f.height, 1)}" data-origin="{_num(f.ox, 6)} {_num(f.oy, 6)}" '
        f'data-scale="{_num(f.scale, 6)}" data-duration="{_num(tl.end, 6)}" data-loop="{_num(tl.loop, 6)}" '
        f'data-playback="{_num(tl.playback, 3)}">',
        "<title>Detour plan</title>",
        _defs(f),
        '<rect width="100%" height="100%" fill="#fff"/>',
        f'<g id="world" transform="matrix({matrix})">',
    ]
    if env.workspace is not None:
        parts.append(_workspace_rect(f, env.workspace))
    layers = _obstacles(f, env, kind, tl, highlight)
    moving_at = layers.index('</g><g class="moving">')
    below, above = _plan_layers(f, env, plan, tl) if plan is not None else ([], [])
    parts += layers[:moving_at] + below + layers[moving_at:] + above
    parts += _robot(f, env, plan, tl)
    parts.append("</g>")
    parts += _legend(f, plan, tl, error)
    parts.append("</svg>")
    return "\n".join(parts) + "\n"  # one element a line: two pictures diff readably


def error_text(document: ErrorDocument) -> str:
    """The red line for an error document: ``code: message`` (and the obstacle, where named)."""
    e = document.error
    obstacle = f" (obstacle {e.obstacle})" if e.obstacle else ""
    return f"{e.code}: {e.message}{obstacle}"


def render_from_documents(env_doc: dict[str, Any], plan_doc: dict[str, Any] | None) -> str:
    """:func:`render_svg` from JSON documents: a scenario (or ``/v1/plan`` body) and its answer.

    ``plan_doc`` is what ``POST /v1/plan`` or ``detour plan`` answered: a plan is drawn; an error or
    ``no_path`` document draws the scene with the error line and its obstacle in red; ``None``
    draws the scene alone.

    Raises
    ------
    pydantic.ValidationError
        ``env_doc`` is not a valid environment, or ``plan_doc`` neither a plan nor an error document.
    """
    env = to_environment(PlanRequest.model_validate(env_doc))
    if plan_doc is None:
        return render_svg(env, None)
    if plan_doc.get("status") == "ok":
        return render_svg(env, plan_from_document(PlanDocument.model_validate(plan_doc)))
    err = ErrorDocument.model_validate(plan_doc)
    return render_svg(env, None, error=error_text(err), highlight=err.error.obstacle)
