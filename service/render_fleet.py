"""Pictures of fleets: one animated SVG of the obstacles and every robot's plan, a colour per robot.

The same picture as :mod:`service.render` draws for one robot (its frame, timeline, obstacles and
SMIL motion are reused from there), with every robot instead of one: each robot's path, start and
goal, waits and moving disc (``data-robot-id``) in its own colour (:data:`PALETTE`, in the fleet's
order of robots, repeating after twelve). All robots share one loop of scene time: the makespan
plus the usual hold, so the animation shows who waits for whom. Obstacle envelopes are drawn for the
smallest robot (each robot keeps its own ``radius + clearance``; the picture shows one).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

import numpy as np

from planner import Fleet, Plan
from planner.model import Environment, Robot
from schemas.fleet import FleetErrorDocument, FleetPlanDocument, FleetRequest
from schemas.fleet_convert import fleet_plans_from_document, to_fleet

from .render import (
    ERROR_PX,
    HOLD,
    MAX_PLAYBACK_S,
    MIN_PLAYBACK_S,
    PAD_PX,
    _defs,
    _Frame,
    _frame,
    _num,
    _obstacles,
    _text,
    _Timeline,
    _translate,
    _workspace_rect,
    error_text,
)

__all__ = ["PALETTE", "render_fleet_svg", "render_fleet_from_documents"]

PALETTE = (
    "#1f6fd1",
    "#d62728",
    "#2ca02c",
    "#9467bd",
    "#ff7f0e",
    "#17becf",
    "#8c564b",
    "#e377c2",
    "#7f7f7f",
    "#bcbd22",
    "#393b79",
    "#637939",
)
"""One colour per robot, in the fleet's order (the i-th robot gets ``PALETTE[i % 12]``)."""

LEGEND_ROBOTS = 12
"""Robots named in the legend's colour key (the rest are counted)."""


def _timeline(fleet: Fleet, plans: Mapping[str, Plan] | None) -> _Timeline:
    end = max((p.duration for p in plans.values()), default=0.0) if plans else 0.0
    moving = [o.trajectory for o in fleet.obstacles if o.trajectory is not None]
    end = max(end, max((float(t.times[-1]) for t in moving), default=0.0))
    if end <= 0.0:
        return _Timeline(0.0, 0.0, 0.0)
    loop = end + max(HOLD * end, 1.0)
    return _Timeline(end, loop, min(max(loop, MIN_PLAYBACK_S), MAX_PLAYBACK_S))


def _scene(fleet: Fleet, plans: Mapping[str, Plan] | None) -> tuple[Environment, Plan | None]:
    """An environment and a plan whose extent is the whole fleet's (for the frame and envelopes)."""
    robots = fleet.robots
    small = min(robots, key=lambda r: r.robot.safety).robot
    big = max(r.robot.safety for r in robots)
    ends = np.array([p for r in robots for p in (r.start, r.goal)], dtype=np.float64)
    env = Environment(Robot(small.radius, small.clearance, small.speed), robots[0].start, robots[0].goal)
    env = dataclasses.replace(env, obstacles=fleet.obstacles, workspace=fleet.workspace)
    corners = np.vstack([ends.min(axis=0) - big, ends.max(axis=0) + big])
    rows = [np.column_stack([corners, np.zeros(2)])]
    if plans:
        rows += [np.asarray(p.waypoints, dtype=np.float64) for p in plans.values() if len(p.waypoints)]
    extent = np.vstack(rows)
    extent.setflags(write=False)
    return env, Plan(waypoints=extent, waits=(), algorithm="visibility", envelope="exact")


def _fleet_style(f: _Frame) -> str:
    """The fleet's own classes (colours come as attributes, one per robot; the single-robot
    classes ``path`` and ``robot`` would paint every robot blue)."""
    p = f.px
    return (
        "<style>"
        f".fleet-path{{fill:none;stroke-width:{p(2)}px;stroke-linejoin:round;stroke-linecap:round;"
        "stroke-opacity:.8}"
        ".fleet-disc .body{fill-opacity:.85}"
        f".fleet-disc .safe{{fill:none;stroke-width:{p(1)}px;stroke-dasharray:{p(3)} {p(2)}}}"
        f".fleet-disc.culprit .body{{stroke:#c01818;stroke-width:{p(2)}px}}"
        f".fleet-wait{{fill:#ffd84d;stroke-width:{p(1.5)}px}}"
        f".fleet-end{{stroke:#fff;stroke-width:{p(1)}px}}.fleet-end.goal{{fill-opacity:.45}}"
        "</style>"
    )


def _robot_layers(
    f: _Frame, fleet: Fleet, plans: Mapping[str, Plan] | None, tl: _Timeline, culprit: str | None
) -> tuple[list[str], list[str]]:
    """(paths, below the moving obstacles; waits, ends and robots, above them)."""
    below = ['<g class="fleet-paths">']
    above = ['<g class="fleet-robots">']
    for i, r in enumerate(fleet.robots):
        colour = PALETTE[i % len(PALETTE)]
        rid = _text(r.id)
        plan = plans.get(r.id) if plans else None
        if plan is not None and len(plan.waypoints):
            below.append(
                f'<polyline class="fleet-path" data-path-of="{rid}" stroke="{colour}" '
                f'points="{f.points(plan.waypoints[:, :2])}"/>'
            )
        group = [f'<g class="fleet-robot" data-robot-id="{rid}">']
        for w in plan.waits if plan is not None else ():
            x, y = float(w.position[0]), float(w.position[1])
            group.append(
                f'<circle class="fleet-wait" data-t-start="{_num(w.t_start, 3)}" '
                f'data-duration="{_num(w.duration, 3)}" cx="{f.n(x - f.ox)}" cy="{f.n(y - f.oy)}" '
                f'r="{f.px(6)}" stroke="{colour}"/>'
            )
        for name, (x, y) in (("start", r.start), ("goal", r.goal)):
            cls = f"{name} fleet-end"
            group.append(
                f'<circle class="{cls}" data-{name}-of="{rid}" cx="{f.n(x - f.ox)}" cy="{f.n(y - f.oy)}" '
                f'r="{f.px(4)}" fill="{colour}"/>'
            )
        gx, gy = r.goal
        group.append(f.label(gx + 6 / f.scale, gy + 6 / f.scale, r.id))
        sx, sy = r.start
        anim = ""
        if plan is not None and len(plan.waypoints) and tl.loop > 0:
            wp = np.asarray(plan.waypoints, dtype=np.float64)
            times = list(wp[:, 2])
            xy = wp[:, :2] - (f.ox, f.oy)
            if tl.loop > times[-1]:
                times.append(tl.loop)
                xy = np.vstack([xy, xy[-1:]])
            anim = _translate(f, times, xy, tl)
        body = "fleet-disc culprit" if r.id == culprit else "fleet-disc"
        at = f"{f.n(sx - f.ox)} {f.n(sy - f.oy)}"
        group.append(
            f'<g class="{body}" data-disc-of="{rid}" transform="translate({at})">'
            f'<circle class="safe" r="{f.n(r.robot.safety)}" stroke="{colour}"/>'
            f'<circle class="body" r="{f.n(max(r.robot.radius, 2 / f.scale))}" fill="{colour}"/>{anim}</g>'
        )
        group.append("</g>")
        above += group
    below.append("</g>")
    above.append("</g>")
    return below, above


def _legend(
    f: _Frame, fleet: Fleet, figures: Mapping[str, float] | None, tl: _Timeline, error: str | None
) -> list[str]:
    y = f.map_y + f.map_h + PAD_PX
    out = [f'<g class="legend" transform="translate({_num(PAD_PX, 1)} {_num(y, 1)})">']
    line = 14.0
    if error is not None:
        out.append(f'<text class="err" y="{_num(line, 1)}">{_text(error)}</text>')
        line += ERROR_PX
    if figures is not None:
        text = (
            f"{len(fleet.robots)} robots · makespan {figures['makespan']:.3f} s · sum of arrivals "
            f"{figures['sum_of_arrivals']:.3f} s · compute {figures['compute_ms']:.1f} ms"
        )
        out.append(f'<text class="lg" y="{_num(line, 1)}">{_text(text)}</text>')
    line += 18
    x = 0.0
    for i, r in enumerate(fleet.robots[:LEGEND_ROBOTS]):
        colour = PALETTE[i % len(PALETTE)]
        out.append(f'<rect x="{_num(x, 1)}" y="{_num(line - 9, 1)}" width="10" height="10" fill="{colour}"/>')
        out.append(f'<text class="lg" x="{_num(x + 14, 1)}" y="{_num(line, 1)}">{_text(r.id)}</text>')
        x += 22 + 7.5 * min(len(r.id), 16)
    more = len(fleet.robots) - LEGEND_ROBOTS
    if more > 0:
        out.append(f'<text class="lg k" x="{_num(x, 1)}" y="{_num(line, 1)}">and {more} more</text>')
    if tl.loop > 0:
        bar_y, bar_w = line + 10, f.width - 2 * PAD_PX
        out.append(f'<rect y="{_num(bar_y, 1)}" width="{_num(bar_w, 1)}" height="6" fill="#e6e6e6"/>')
        out.append(
            f'<rect y="{_num(bar_y + 2, 1)}" width="0" height="2" fill="#1f6fd1">'
            f'<animate attributeName="width" values="0;{_num(bar_w, 1)}" keyTimes="0;1" '
            f"{tl.repeat()}/></rect>"
        )
    out.append("</g>")
    return out


def render_fleet_svg(
    fleet: Fleet,
    plans: Mapping[str, Plan] | None,
    *,
    figures: Mapping[str, float] | None = None,
    error: str | None = None,
    highlight: str | None = None,
) -> str:
    """An animated SVG of ``fleet`` and, where given, its robots' ``plans`` (by robot id).

    ``figures`` (``makespan``, ``sum_of_arrivals``, ``compute_ms``) go in the legend; ``error`` is a
    red line; ``highlight`` is a robot or obstacle id to draw in red (the one an error names).
    Pure: no I/O.
    """
    error = (error or "").strip() or None
    tl = _timeline(fleet, plans)
    env, extent = _scene(fleet, plans)
    f = _frame(env, extent, tl)
    f = dataclasses.replace(f, height=f.height + 18 + (ERROR_PX if error else 0))
    matrix = " ".join(_num(v, 6) for v in (f.scale, 0.0, 0.0, -f.scale, f.map_x, f.map_y + f.map_h))
    parts = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{_num(f.width, 1)}" height="{_num(f.height, 1)}" '
        f'viewBox="0 0 {_num(f.width, 1)} {_num(f.height, 1)}" data-origin="{_num(f.ox, 6)} {_num(f.oy, 6)}" '
        f'data-scale="{_num(f.scale, 6)}" data-duration="{_num(tl.end, 6)}" data-loop="{_num(tl.loop, 6)}" '
        f'data-playback="{_num(tl.playback, 3)}" data-robots="{len(fleet.robots)}">',
        "<title>Detour fleet plan</title>",
        _defs(f),
        _fleet_style(f),
        '<rect width="100%" height="100%" fill="#fff"/>',
        f'<g id="world" transform="matrix({matrix})">',
    ]
    if fleet.workspace is not None:
        parts.append(_workspace_rect(f, fleet.workspace))
    layers = _obstacles(f, env, "exact", tl, highlight)
    moving_at = layers.index('</g><g class="moving">')
    below, above = _robot_layers(f, fleet, plans, tl, highlight)
    parts += layers[:moving_at] + below + layers[moving_at:] + above
    parts.append("</g>")
    parts += _legend(f, fleet, figures, tl, error)
    parts.append("</svg>")
    return "\n".join(parts) + "\n"


def render_fleet_from_documents(fleet_doc: dict[str, Any], plan_doc: dict[str, Any] | None) -> str:
    """:func:`render_fleet_svg` from JSON documents: a fleet scenario and what ``POST
    /v1/fleet/plan`` (or ``detour plan``) answered for it — a fleet plan, or an error drawn as the
    scene with the reason and the robot (or obstacle) it names in red.

    Raises
    ------
    pydantic.ValidationError
        Not a valid fleet, or not a fleet plan or error document.
    """
    fleet = to_fleet(FleetRequest.model_validate(fleet_doc))
    if plan_doc is None:
        return render_fleet_svg(fleet, None)
    if plan_doc.get("status") == "ok":
        doc = FleetPlanDocument.model_validate(plan_doc)
        figures = {
            "makespan": doc.makespan,
            "sum_of_arrivals": doc.sum_of_arrivals,
            "compute_ms": doc.compute_ms,
        }
        return render_fleet_svg(fleet, fleet_plans_from_document(doc), figures=figures)
    err = FleetErrorDocument.model_validate(plan_doc)
    text = error_text(err)
    if err.error.robot:
        text += f" [robot {err.error.robot}]"
    return render_fleet_svg(fleet, None, error=text, highlight=err.error.robot or err.error.obstacle)
