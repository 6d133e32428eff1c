// Detour viewer: load a scenario, plan it through the API, draw and play the plan.
//
// No build step and no dependencies: one classic script, served by the service itself, talking to
// it only (relative URLs, so it also works behind a path prefix). It draws client-side, in SVG, from
// the JSON documents: the scenario as posted and the plan POST /v1/plan answered. Motion follows the
// format (examples/FORMAT.md): an obstacle's reference point (its shape's area centroid) moves in
// straight lines at constant speed, so positions at any time are exact linear interpolations, as in
// the planner and in the server's SVG pictures (service/render.py).
//
// A fleet document (`robots` instead of `robot`, FORMAT.md "Fleets") plans through POST
// /v1/fleet/plan and draws every robot in its own colour (PALETTE, as service/render_fleet.py);
// the time slider then moves all of them.
"use strict";
(() => {
  const SVG = "http://www.w3.org/2000/svg";
  const $ = (id) => document.getElementById(id);
  const DEFAULT_ENVELOPE = { visibility: "exact", direction: "box" };
  const HOLD = 0.1; // as render.py: the loop shows arrival plus a tenth (at least 1 s)
  const PALETTE = ["#1f6fd1", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf", "#8c564b",
    "#e377c2", "#7f7f7f", "#bcbd22", "#393b79", "#637939"]; // as render_fleet.py, robot i: PALETTE[i % 12]

  const state = {
    scenario: null, // the scenario document as loaded (and edited)
    name: "",
    plan: null, // the last plan document (status ok)
    culprit: null, // the obstacle an error names
    token: "", // kept in memory only
    t: 0,
    loop: 0,
    playing: false,
    lastFrame: null,
    linking: false, // following the page's link: do not rewrite the address meanwhile
    px: 1, // world units per screen pixel
    moving: [], // [{traj, element}]
    waits: [], // [{t0, t1, element, item}]
    robot: null,
    fleetRobots: [], // [{id, plan, start, element}] of a fleet, in the document's order
    world: null,
  };

  // A fleet document: robots[] instead of robot, start and goal.
  const isFleet = (doc) => !!doc && Array.isArray(doc.robots) && doc.robot === undefined;
  const fleetRobots = (sc) => sc.robots.filter((r) => r && isPt(r.start) && isPt(r.goal));

  // ---------------------------------------------------------------- API
  function headers(json) {
    const h = {};
    if (json) h["Content-Type"] = "application/json";
    if (state.token) h.Authorization = "Bearer " + state.token;
    return h;
  }

  // The document of a response: the API answers JSON for every error, with status, code, message.
  async function call(path, options = {}) {
    let response;
    try {
      response = await fetch(path, { ...options, headers: headers(options.body !== undefined) });
    } catch (err) {
      return { ok: false, document: errorDoc("network", "the server cannot be reached: " + err.message) };
    }
    const type = response.headers.get("content-type") || "";
    if (type.includes("application/json")) {
      const document = await response.json();
      return { ok: response.ok && !document.error, status: response.status, document, response };
    }
    if (response.ok) return { ok: true, status: response.status, response };
    return { ok: false, document: errorDoc("http", `HTTP ${response.status}`) };
  }

  function errorDoc(code, message, field = null) {
    return { status: "error", error: { code, message, field, obstacle: null } };
  }

  function requestBody() {
    const planner = { ...(state.scenario.planner || {}) };
    planner.algorithm = $("algorithm").value;
    planner.envelope = $("envelope").value;
    const budget = $("budget").value.trim();
    if (budget !== "") planner.time_budget_ms = Number(budget); // the server checks the range
    return JSON.stringify({ ...state.scenario, planner });
  }

  // ---------------------------------------------------------------- deep link
  // /?example=NAME[&algorithm=A][&envelope=E][&budget=MS] opens that bundled example with those
  // settings and plans it; the page keeps its address in step with the choices, so it can be shared.
  function linkQuery() {
    const q = new URLSearchParams();
    const name = $("example").value;
    if (name) q.set("example", name);
    if ($("algorithm").value !== "visibility") q.set("algorithm", $("algorithm").value);
    if ($("envelope").value !== DEFAULT_ENVELOPE[$("algorithm").value]) q.set("envelope", $("envelope").value);
    if ($("budget").value.trim() !== "") q.set("budget", $("budget").value.trim());
    const text = q.toString();
    return text ? "?" + text : "./";
  }

  function updateLink() {
    const query = linkQuery();
    $("link").setAttribute("href", query);
    if (!state.linking) history.replaceState(null, "", query === "./" ? location.pathname : query);
  }

  function setSelect(id, value) {
    const select = $(id);
    if (value === null) return true;
    if (![...select.options].some((o) => o.value === value)) return false;
    select.value = value;
    return true;
  }

  async function followLink() {
    const q = new URLSearchParams(location.search);
    const name = q.get("example");
    if (!name) return;
    state.linking = true;
    try {
      if (!setSelect("algorithm", q.get("algorithm"))) {
        showError(errorDoc("invalid", `unknown algorithm ${JSON.stringify(q.get("algorithm"))} in the link`, "algorithm").error);
        return;
      }
      $("envelope").value = DEFAULT_ENVELOPE[$("algorithm").value];
      setSelect("envelope", q.get("envelope"));
      if (q.get("budget") !== null) $("budget").value = q.get("budget");
      if (!setSelect("example", name)) {
        showError(errorDoc("not_found", `no bundled example named ${JSON.stringify(name)}; see the list`).error);
        status("The link names no bundled example.");
        return;
      }
      if (await loadExample(name)) await plan();
    } finally {
      state.linking = false;
      updateLink();
    }
  }

  // ---------------------------------------------------------------- messages
  function status(text) {
    $("status").textContent = text;
  }

  function showError(error) {
    const box = $("error");
    if (!error) {
      box.hidden = true;
      state.culprit = null;
      return;
    }
    $("error-code").textContent = error.code || "error";
    $("error-message").textContent = error.message || "";
    for (const [id, value] of [["error-field", error.field], ["error-obstacle", error.obstacle], ["error-robot", error.robot]]) {
      $(id).hidden = !value;
      $(id).querySelector("code").textContent = value || "";
    }
    state.culprit = error.robot || error.obstacle || null;
    box.hidden = false;
  }

  // ---------------------------------------------------------------- geometry and motion
  const isNum = (v) => typeof v === "number" && Number.isFinite(v);
  const isPt = (p) => Array.isArray(p) && p.length === 2 && isNum(p[0]) && isNum(p[1]);

  function polygonCentroid(points) {
    const [ox, oy] = points[0]; // shifted, for precision with large coordinates (as the planner)
    let a = 0, cx = 0, cy = 0;
    for (let i = 0; i < points.length; i++) {
      const [x0, y0] = [points[i][0] - ox, points[i][1] - oy];
      const q = points[(i + 1) % points.length];
      const [x1, y1] = [q[0] - ox, q[1] - oy];
      const c = x0 * y1 - x1 * y0;
      a += c; cx += (x0 + x1) * c; cy += (y0 + y1) * c;
    }
    if (a === 0) return [ox, oy];
    return [ox + cx / (3 * a), oy + cy / (3 * a)];
  }

  function centroid(shape) {
    if (shape.type === "circle") return shape.center;
    if (shape.type === "rectangle") return [(shape.min[0] + shape.max[0]) / 2, (shape.min[1] + shape.max[1]) / 2];
    return polygonCentroid(shape.points);
  }

  function bounds(shape) {
    if (shape.type === "circle") {
      const [x, y] = shape.center, r = shape.radius;
      return [x - r, y - r, x + r, y + r];
    }
    if (shape.type === "rectangle") return [...shape.min, ...shape.max];
    const xs = shape.points.map((p) => p[0]), ys = shape.points.map((p) => p[1]);
    return [Math.min(...xs), Math.min(...ys), Math.max(...xs), Math.max(...ys)];
  }

  function validShape(s) {
    if (!s || typeof s !== "object") return false;
    if (s.type === "circle") return isPt(s.center) && isNum(s.radius) && s.radius > 0;
    if (s.type === "rectangle") return isPt(s.min) && isPt(s.max);
    if (s.type === "polygon") return Array.isArray(s.points) && s.points.length >= 3 && s.points.every(isPt);
    return false;
  }

  // A trajectory: knot times, offsets from the time-0 placement, velocity after the last knot.
  function trajectory(obstacle) {
    const m = obstacle.motion;
    if (!m || typeof m !== "object") return null;
    if (Array.isArray(m.path) && isNum(m.speed) && m.speed > 0) {
      const ref = centroid(obstacle.shape);
      const times = [0], offsets = [[0, 0]];
      let here = ref, t = 0;
      for (const target of m.path.filter(isPt)) {
        const step = Math.hypot(target[0] - here[0], target[1] - here[1]);
        if (step === 0) continue;
        t += step / m.speed;
        times.push(t);
        offsets.push([target[0] - ref[0], target[1] - ref[1]]);
        here = target;
      }
      return { times, offsets, tail: [0, 0] };
    }
    if (Array.isArray(m.trajectory) && m.trajectory.length > 0) {
      // Timed waypoints of the centroid, the first one at the centroid at t = 0.
      const ref = centroid(obstacle.shape);
      const rows = m.trajectory.filter((r) => Array.isArray(r) && r.length === 3 && r.every(isNum));
      if (rows.length === 0) return null;
      return { times: rows.map((r) => r[2]), offsets: rows.map((r) => [r[0] - ref[0], r[1] - ref[1]]), tail: [0, 0] };
    }
    if (isPt(m.velocity)) {
      const [vx, vy] = m.velocity;
      if (m.until === undefined || m.until === null) return { times: [0], offsets: [[0, 0]], tail: [vx, vy] };
      if (!isNum(m.until) || m.until <= 0) return { times: [0], offsets: [[0, 0]], tail: [0, 0] };
      return { times: [0, m.until], offsets: [[0, 0], [vx * m.until, vy * m.until]], tail: [0, 0] };
    }
    return null;
  }

  function offsetAt(traj, t) {
    const { times, offsets, tail } = traj;
    const k = times.length - 1;
    if (t <= times[0]) return [offsets[0][0], offsets[0][1]];
    if (t >= times[k]) return [offsets[k][0] + tail[0] * (t - times[k]), offsets[k][1] + tail[1] * (t - times[k])];
    let i = 0;
    while (times[i + 1] <= t) i++;
    const f = (t - times[i]) / (times[i + 1] - times[i]);
    return [offsets[i][0] + f * (offsets[i + 1][0] - offsets[i][0]), offsets[i][1] + f * (offsets[i + 1][1] - offsets[i][1])];
  }

  // Where the robot is at time t: between waypoints it moves straight at constant speed or waits.
  function robotAt(plan, t) {
    const w = plan.waypoints;
    if (t <= w[0].t) return [w[0].x, w[0].y];
    for (let i = 1; i < w.length; i++) {
      if (t <= w[i].t) {
        const f = (t - w[i - 1].t) / (w[i].t - w[i - 1].t || 1);
        return [w[i - 1].x + f * (w[i].x - w[i - 1].x), w[i - 1].y + f * (w[i].y - w[i - 1].y)];
      }
    }
    return [w[w.length - 1].x, w[w.length - 1].y];
  }

  function sceneEnd(obstacles) {
    if (state.plan && state.plan.duration > 0) return state.plan.duration;
    if (state.plan && state.plan.makespan > 0) return state.plan.makespan;
    let end = 0, forever = false;
    for (const o of obstacles) {
      const traj = trajectory(o);
      if (!traj) continue;
      end = Math.max(end, traj.times[traj.times.length - 1]);
      forever = forever || traj.tail[0] !== 0 || traj.tail[1] !== 0;
    }
    return end > 0 ? end : forever ? 20 : 0;
  }

  // ---------------------------------------------------------------- drawing
  function el(name, attrs = {}, parent = null, text = null) {
    const e = document.createElementNS(SVG, name);
    for (const [k, v] of Object.entries(attrs)) if (v !== null && v !== undefined) e.setAttribute(k, String(v));
    if (text !== null) e.textContent = text;
    if (parent) parent.appendChild(e);
    return e;
  }

  const pts = (list) => list.map((p) => `${p[0]},${p[1]}`).join(" ");

  function shapeElement(shape, attrs, parent) {
    if (shape.type === "circle") return el("circle", { cx: shape.center[0], cy: shape.center[1], r: shape.radius, ...attrs }, parent);
    if (shape.type === "rectangle") {
      const [x0, y0, x1, y1] = bounds(shape);
      return el("rect", { x: x0, y: y0, width: x1 - x0, height: y1 - y0, ...attrs }, parent);
    }
    return el("polygon", { points: pts(shape.points), ...attrs }, parent);
  }

  // Box: the dashed amplified bounding box. Exact: a circle's offset circle, dashed; a polygon's
  // offset drawn as a halo (the shape stroked with width 2 s and round joins is exactly its offset).
  function envelopeElement(shape, s, kind, parent, halos) {
    const dash = { "stroke-width": 0.9 * state.px, "stroke-dasharray": `${4 * state.px} ${3 * state.px}`, class: "env" };
    if (kind === "box") {
      const [x0, y0, x1, y1] = bounds(shape);
      return el("rect", { x: x0 - s, y: y0 - s, width: x1 - x0 + 2 * s, height: y1 - y0 + 2 * s, ...dash }, parent);
    }
    if (shape.type === "circle") return el("circle", { cx: shape.center[0], cy: shape.center[1], r: shape.radius + s, ...dash }, parent);
    return shapeElement(shape, { class: "halo", "stroke-width": 2 * s }, halos || parent);
  }

  function label(x, y, text, parent, attrs = {}) {
    const k = state.px;
    return el("text", { transform: `translate(${x} ${y}) scale(${k} ${-k})`, ...attrs }, parent, text);
  }

  // The largest 1, 2 or 5 times a power of ten not above `v`.
  function niceLength(v) {
    const p = Math.pow(10, Math.floor(Math.log10(v)));
    return [5, 2, 1].map((m) => m * p).find((c) => c <= v) || p;
  }

  // A bar of a round length in metres at the bottom left of the scene, about a fifth of its width.
  function scaleBar(x0, y0, x1, parent) {
    const px = state.px;
    const metres = niceLength((x1 - x0) / 5);
    const [ax, ay] = [x0 + 12 * px, y0 + 12 * px];
    const g = el("g", { id: "scale-bar", class: "scale-bar", "data-metres": metres }, parent);
    el("line", { x1: ax, y1: ay, x2: ax + metres, y2: ay, "stroke-width": 2 * px }, g);
    for (const x of [ax, ax + metres]) el("line", { x1: x, y1: ay - 3 * px, x2: x, y2: ay + 3 * px, "stroke-width": px }, g);
    const text = metres >= 1 ? `${metres} m` : `${(metres * 100).toFixed(metres >= 0.01 ? 0 : 1)} cm`;
    label(ax + metres / 2, ay + 9 * px, text, g);
    return g;
  }

  function sceneBounds(sc, obstacles, s) {
    const ends = isFleet(sc) ? fleetRobots(sc).flatMap((r) => [r.start, r.goal]) : [sc.start, sc.goal];
    const xs = ends.flatMap((p) => [p[0] - s, p[0] + s]);
    const ys = ends.flatMap((p) => [p[1] - s, p[1] + s]);
    const ws = sc.workspace;
    if (ws && isPt(ws.min) && isPt(ws.max)) { xs.push(ws.min[0], ws.max[0]); ys.push(ws.min[1], ws.max[1]); }
    const end = sceneEnd(obstacles) * (1 + HOLD) + 1;
    for (const o of obstacles) {
      const [x0, y0, x1, y1] = bounds(o.shape);
      xs.push(x0 - s, x1 + s); ys.push(y0 - s, y1 + s);
      const traj = trajectory(o);
      if (traj) {
        for (const off of [...traj.offsets, offsetAt(traj, end)]) {
          xs.push(x0 - s + off[0], x1 + s + off[0]); ys.push(y0 - s + off[1], y1 + s + off[1]);
        }
      }
    }
    const plans = state.plan ? (state.plan.robots || [state.plan]) : [];
    for (const p of plans) for (const w of p.waypoints) { xs.push(w.x); ys.push(w.y); }
    let [x0, y0, x1, y1] = [Math.min(...xs), Math.min(...ys), Math.max(...xs), Math.max(...ys)];
    const m = 0.03 * Math.max(x1 - x0, y1 - y0);
    return [x0 - m, y0 - m, x1 + m, y1 + m];
  }

  function draw() {
    const svg = $("map");
    svg.replaceChildren();
    state.moving = []; state.waits = []; state.robot = null; state.world = null; state.fleetRobots = [];
    const sc = state.scenario;
    const fleet = isFleet(sc);
    if (!sc || (fleet ? !fleetRobots(sc).length : !isPt(sc.start) || !isPt(sc.goal))) return;
    // A fleet's envelopes are drawn for its smallest robot (each keeps its own radius + clearance).
    const size = (r) => (isNum(r.radius) ? r.radius : 0) + (isNum(r.clearance) ? r.clearance : 0);
    const robot = fleet ? fleetRobots(sc).map((r) => r.robot || {}).reduce((a, b) => (size(b) < size(a) ? b : a)) : sc.robot || {};
    const radius = isNum(robot.radius) && robot.radius > 0 ? robot.radius : 0.1;
    const s = radius + (isNum(robot.clearance) && robot.clearance > 0 ? robot.clearance : 0);
    const obstacles = (Array.isArray(sc.obstacles) ? sc.obstacles : []).filter((o) => o && validShape(o.shape));
    const [x0, y0, x1, y1] = sceneBounds(sc, obstacles, s);
    // y up: the viewBox spans [-y1, -y0] and the world group mirrors y.
    svg.setAttribute("viewBox", `${x0} ${-y1} ${x1 - x0} ${y1 - y0}`);
    const box = svg.getBoundingClientRect();
    state.px = Math.max((x1 - x0) / (box.width || 800), (y1 - y0) / (box.height || 600));
    const px = state.px;
    const defs = el("defs", {}, svg);
    const marker = el("marker", { id: "arrow", viewBox: "0 0 10 10", refX: 9, refY: 5, markerWidth: 6, markerHeight: 6, orient: "auto-start-reverse" }, defs);
    el("path", { d: "M0 0L10 5L0 10z", fill: "#e0933f" }, marker);
    const world = el("g", { id: "world", transform: "scale(1 -1)" }, svg);
    state.world = world;
    const ws = sc.workspace;
    if (ws && isPt(ws.min) && isPt(ws.max)) {
      el("rect", { class: "ws", x: ws.min[0], y: ws.min[1], width: ws.max[0] - ws.min[0], height: ws.max[1] - ws.min[1], "stroke-width": px }, world);
    }
    const kind = state.plan && state.plan.envelope ? state.plan.envelope : $("envelope").value;
    const halos = el("g", { class: "halos" }, world);
    const envelopes = el("g", { class: "envelopes" }, world);
    const motions = el("g", { class: "motions" }, world);
    const shapes = el("g", { class: "obstacles" }, world);
    const alternatives = el("g", { class: "alternatives" }, world);
    const planLayer = el("g", { class: "plan" }, world);
    const movingLayer = el("g", { class: "moving" }, world);
    const movingHalos = el("g", { class: "halos" }, movingLayer);
    const waitLayer = el("g", { class: "waits" }, world);
    const labels = el("g", { class: "labels" }, world);
    const end = sceneEnd(obstacles);
    state.loop = end > 0 ? end + Math.max(HOLD * end, 1) : 0;
    for (const o of obstacles) {
      const id = String(o.id);
      const cls = id === state.culprit ? "ob culprit" : "ob";
      const traj = trajectory(o);
      const attrs = { class: cls, "data-obstacle-id": id, "stroke-width": 0.6 * px };
      const [cx, cy] = centroid(o.shape);
      const tag = { class: "ob-label", "data-label-of": id };
      if (!traj) {
        envelopeElement(o.shape, s, kind, envelopes, halos);
        shapeElement(o.shape, attrs, shapes);
        label(cx, cy, id, labels, tag);
        continue;
      }
      const ref = centroid(o.shape);
      const knots = [...traj.offsets];
      if (traj.tail[0] || traj.tail[1]) knots.push(offsetAt(traj, state.loop));
      const motion = el("g", { "data-motion-of": id }, motions);
      shapeElement(o.shape, { class: "ghost", "stroke-width": 0.8 * px, "stroke-dasharray": `${2 * px} ${2 * px}` }, motion);
      if (knots.length > 1) {
        el("polyline", { class: "mp", points: pts(knots.map((k) => [ref[0] + k[0], ref[1] + k[1]])), "stroke-width": 1.2 * px, "marker-end": "url(#arrow)" }, motion);
      }
      const group = el("g", { class: "mv" }, movingLayer);
      const haloGroup = el("g", {}, movingHalos);
      envelopeElement(o.shape, s, kind, group, haloGroup);
      shapeElement(o.shape, attrs, group);
      label(cx, cy, id, group, tag); // moves with its obstacle
      el("title", {}, group, id);
      state.moving.push({ traj, elements: [group, haloGroup] });
    }
    if (fleet) {
      drawFleet(sc, planLayer, waitLayer, world);
      scaleBar(x0, y0, x1, world);
      finishDraw();
      return;
    }
    if (state.plan) drawPlan(state.plan, alternatives, planLayer, waitLayer);
    for (const [name, p] of [["start", sc.start], ["goal", sc.goal]]) {
      const g = el("g", { id: name }, world);
      el("circle", { class: name, cx: p[0], cy: p[1], r: 5 * px, "stroke-width": 1.5 * px }, g);
      label(p[0] + 8 * px, p[1] - 16 * px, name, g);
    }
    const r = el("g", { id: "robot", class: "robot" }, world);
    el("circle", { class: "safe", r: s, "stroke-width": px, "stroke-dasharray": `${3 * px} ${2 * px}` }, r);
    el("circle", { class: "body", r: radius }, r);
    if (radius / px < 4) el("circle", { class: "pin", r: 4 * px, "stroke-width": px }, r);
    state.robot = r;
    scaleBar(x0, y0, x1, world);
    finishDraw();
  }

  function finishDraw() {
    const slider = $("time");
    slider.max = String(state.loop);
    slider.disabled = state.loop <= 0;
    $("play").disabled = state.loop <= 0;
    setTime(Math.min(state.t, state.loop));
  }

  // Every robot of a fleet: its path, start and goal, waits and disc, in its own colour.
  function drawFleet(sc, layer, waitLayer, world) {
    const px = state.px;
    const plans = new Map(((state.plan && state.plan.robots) || []).map((p) => [p.id, p]));
    const list = $("waits");
    sc.robots.forEach((r, i) => {
      if (!r || !isPt(r.start) || !isPt(r.goal)) return;
      const id = String(r.id);
      const colour = PALETTE[i % PALETTE.length];
      const plan = plans.get(id) || null;
      if (plan) {
        el("polyline", { class: "fleet-path", "data-path-of": id, stroke: colour, points: pts(plan.waypoints.map((w) => [w.x, w.y])), "stroke-width": 2 * px }, layer);
        for (const w of plan.waits) {
          const g = el("g", { class: "wait", "data-wait-of": id }, waitLayer);
          el("circle", { cx: w.position[0], cy: w.position[1], r: 6 * px, stroke: colour, "stroke-width": 1.5 * px }, g);
          state.waits.push({ t0: w.t_start, t1: w.t_start + w.duration, element: g, item: null });
        }
      }
      const g = el("g", { class: "fleet-ends", "data-robot-id": id }, world);
      el("circle", { class: "start", cx: r.start[0], cy: r.start[1], r: 4 * px, fill: colour, "stroke-width": px }, g);
      el("circle", { class: "goal fleet-goal", cx: r.goal[0], cy: r.goal[1], r: 4 * px, fill: colour, "stroke-width": px }, g);
      label(r.goal[0] + 6 * px, r.goal[1] + 6 * px, id, g);
      const rr = r.robot || {};
      const radius = isNum(rr.radius) && rr.radius > 0 ? rr.radius : 2 * px;
      const safety = radius + (isNum(rr.clearance) && rr.clearance > 0 ? rr.clearance : 0);
      const cls = id === state.culprit ? "fleet-disc culprit" : "fleet-disc";
      const disc = el("g", { class: cls, "data-disc-of": id }, world);
      el("circle", { class: "safe", r: safety, stroke: colour, "stroke-width": px, "stroke-dasharray": `${3 * px} ${2 * px}` }, disc);
      el("circle", { class: "body", r: radius, fill: colour }, disc);
      el("title", {}, disc, id);
      state.fleetRobots.push({ id, plan, start: r.start, element: disc });
      if (plan && list) {
        const li = document.createElement("li");
        const waited = plan.waits.reduce((sum, w) => sum + w.duration, 0);
        li.textContent = `${id}: arrival ${plan.duration.toFixed(1)} s, ${plan.waits.length} waits (${waited.toFixed(1)} s)`;
        li.style.borderLeftColor = colour; // CSSOM, which the page's CSP allows
        li.classList.add("fleet-item");
        list.appendChild(li);
      }
    });
  }

  function drawPlan(plan, alternatives, layer, waitLayer) {
    const px = state.px;
    for (const a of plan.alternatives || []) {
      el("polyline", { class: "alt", points: pts(a.points), "stroke-width": px, "data-length": a.length }, alternatives);
    }
    el("polyline", { id: "plan-path", class: "path", points: pts(plan.waypoints.map((w) => [w.x, w.y])), "stroke-width": 2.5 * px }, layer);
    const list = $("waits");
    plan.waits.forEach((w, i) => {
      const g = el("g", { class: "wait", "data-wait-index": i }, waitLayer);
      el("circle", { cx: w.position[0], cy: w.position[1], r: 7 * px, "stroke-width": px }, g);
      const who = w.obstacle ? ` for ${w.obstacle}` : "";
      label(w.position[0] + 9 * px, w.position[1] + 9 * px, `wait ${w.duration.toFixed(1)} s${who}`, g);
      state.waits.push({ t0: w.t_start, t1: w.t_start + w.duration, element: g, item: list.children[i] || null });
    });
  }

  function setTime(t) {
    state.t = Math.max(0, Math.min(t, state.loop));
    const slider = $("time");
    if (Number(slider.value) !== state.t) slider.value = String(state.t);
    const end = state.plan ? (state.plan.robots ? state.plan.makespan : state.plan.duration) : null;
    const arrival = end === null ? "" : state.plan.robots ? ` / makespan ${end.toFixed(1)} s` : ` / arrival ${end.toFixed(1)} s`;
    $("clock").textContent = `t = ${state.t.toFixed(1)} s${arrival}`;
    for (const m of state.moving) {
      const [dx, dy] = offsetAt(m.traj, state.t);
      for (const e of m.elements) e.setAttribute("transform", `translate(${dx} ${dy})`);
    }
    if (state.robot) {
      const sc = state.scenario;
      const [x, y] = state.plan ? robotAt(state.plan, state.t) : sc.start;
      state.robot.setAttribute("transform", `translate(${x} ${y})`);
    }
    for (const r of state.fleetRobots) {
      const [x, y] = r.plan ? robotAt(r.plan, state.t) : r.start;
      r.element.setAttribute("transform", `translate(${x} ${y})`);
    }
    for (const w of state.waits) {
      const active = state.t >= w.t0 && state.t < w.t1;
      w.element.classList.toggle("active", active);
      if (w.item) w.item.classList.toggle("active", active);
    }
  }

  // ---------------------------------------------------------------- figures
  function showFigures(plan) {
    const box = $("figures");
    box.hidden = !plan;
    const list = $("waits");
    list.replaceChildren();
    if (!plan) return;
    if (plan.robots) {
      const first = plan.robots[0] || {};
      const waits = plan.robots.flatMap((r) => r.waits);
      $("fig-planner").textContent = `fleet of ${plan.robots.length}: ${first.algorithm}, ${first.envelope} envelope; order ${plan.order.join(", ")}`;
      $("fig-length").textContent = `${plan.robots.reduce((sum, r) => sum + r.length, 0).toFixed(3)} m in all`;
      $("fig-arrival").textContent = `makespan ${plan.makespan.toFixed(3)} s, sum ${plan.sum_of_arrivals.toFixed(3)} s`;
      $("fig-bound").textContent = `${plan.lower_bounds.makespan.toFixed(3)} s, sum ${plan.lower_bounds.sum_of_arrivals.toFixed(3)} s`;
      $("fig-compute").textContent = `${plan.compute_ms.toFixed(1)} ms`;
      $("fig-waits").textContent = `${waits.length} (${waits.reduce((sum, w) => sum + w.duration, 0).toFixed(1)} s)`;
      return; // the robots' list is filled by drawFleet, in their colours
    }
    $("fig-planner").textContent = `${plan.algorithm}, ${plan.envelope} envelope`;
    $("fig-length").textContent = `${plan.length.toFixed(3)} m`;
    $("fig-arrival").textContent = `${plan.duration.toFixed(3)} s`;
    $("fig-bound").textContent = plan.lower_bound === null ? "–" : `${plan.lower_bound.toFixed(3)} s`;
    $("fig-compute").textContent = `${plan.compute_ms.toFixed(1)} ms`;
    const total = plan.waits.reduce((sum, w) => sum + w.duration, 0);
    $("fig-waits").textContent = `${plan.waits.length} (${total.toFixed(1)} s)`;
    for (const w of plan.waits) {
      const li = document.createElement("li");
      const who = w.obstacle ? ` for ${w.obstacle}` : "";
      li.textContent = `${w.duration.toFixed(1)} s at (${w.position[0].toFixed(2)}, ${w.position[1].toFixed(2)}) from t = ${w.t_start.toFixed(1)} s${who}`;
      li.addEventListener("click", () => setTime(w.t_start));
      list.appendChild(li);
    }
  }

  // ---------------------------------------------------------------- actions
  function setScenario(doc, name) {
    state.scenario = doc;
    state.name = name;
    state.plan = null;
    state.t = 0;
    showError(null);
    showFigures(null);
    const n = Array.isArray(doc.obstacles) ? doc.obstacles.length : 0;
    const robots = isFleet(doc) ? `, a fleet of ${doc.robots.length} robots` : "";
    $("scenario-name").textContent = `${name}: ${n} obstacles${robots}`;
    $("plan").disabled = false;
    $("download").disabled = false;
    draw();
    status(`Loaded ${name}. Choose a planner and press Plan.`);
  }

  function loadText(text, name) {
    let doc;
    try {
      doc = JSON.parse(text);
    } catch (err) {
      showError(errorDoc("invalid", `${name} is not valid JSON: ${err.message}`).error);
      status("Could not read the file.");
      return;
    }
    if (!doc || typeof doc !== "object" || Array.isArray(doc)) {
      showError(errorDoc("invalid", `${name} is not a JSON object`).error);
      return;
    }
    setScenario(doc, name);
  }

  function loadFile(file) {
    if (!file) return;
    $("example").value = ""; // a file is not a bundled example: the link no longer names one
    file.text().then((text) => { loadText(text, file.name); updateLink(); }, (err) => showError(errorDoc("invalid", err.message).error));
  }

  async function loadExamples() {
    const result = await call("v1/examples");
    const select = $("example");
    if (!result.ok) {
      showError(result.document.error);
      status(result.status === 401 ? "This server needs a token: enter it under Access." : "No examples.");
      return;
    }
    select.replaceChildren(new Option("(choose)", ""));
    for (const e of result.document.examples) {
      const moving = e.moving ? `, ${e.moving} moving` : "";
      const robots = e.robots ? `, ${e.robots} robots` : "";
      select.appendChild(new Option(`${e.name} (${e.obstacles} obstacles${moving}${robots})`, e.name));
    }
    showError(null);
    status(result.document.examples.length ? "Pick an example or load a file." : "No bundled examples; load a file.");
    select.dataset.loaded = String(result.document.examples.length);
    await followLink();
  }

  async function loadExample(name) {
    if (!name) return false;
    const result = await call("v1/examples/" + encodeURIComponent(name));
    if (!result.ok) {
      showError(result.document.error);
      return false;
    }
    setScenario(result.document, name);
    updateLink();
    return true;
  }

  async function plan() {
    if (!state.scenario) return;
    $("plan").disabled = true;
    status(`Planning ${state.name}…`);
    const fleet = isFleet(state.scenario);
    const result = await call(fleet ? "v1/fleet/plan" : "v1/plan", { method: "POST", body: requestBody() });
    $("plan").disabled = false;
    if (result.ok && result.document.status === "ok") {
      state.plan = result.document;
      showError(null);
      showFigures(state.plan);
      state.t = 0;
      draw();
      if (fleet) {
        const p = state.plan;
        status(`Planned ${state.name}: ${p.robots.length} robots, makespan ${p.makespan.toFixed(2)} s, sum of arrivals ${p.sum_of_arrivals.toFixed(2)} s.`);
        return;
      }
      status(`Planned ${state.name}: ${state.plan.length.toFixed(2)} m, arrival ${state.plan.duration.toFixed(2)} s.`);
      return;
    }
    state.plan = null;
    showFigures(null);
    showError(result.document.error);
    draw();
    status(`No plan for ${state.name}.`);
  }

  async function downloadSvg() {
    if (!state.scenario) return;
    const path = isFleet(state.scenario) ? "v1/fleet/plan.svg" : "v1/plan.svg";
    const result = await call(path, { method: "POST", body: requestBody() });
    if (!result.ok) {
      showError(result.document.error);
      return;
    }
    const url = URL.createObjectURL(await result.response.blob());
    const a = document.createElement("a");
    a.href = url;
    a.download = (state.name || "plan").replace(/\.json$/, "") + ".svg";
    a.click();
    setTimeout(() => URL.revokeObjectURL(url), 10000);
  }

  function worldPoint(event) {
    const m = state.world.getScreenCTM();
    if (!m) return null;
    return new DOMPoint(event.clientX, event.clientY).matrixTransform(m.inverse());
  }

  function mode() {
    return document.querySelector("input[name=mode]:checked").value;
  }

  function onMapClick(event) {
    const which = mode();
    if (which === "none" || !state.world || !state.scenario || isFleet(state.scenario)) return; // a fleet's ends are edited in its file
    const p = worldPoint(event);
    if (!p) return;
    const round = (v) => Math.round(v * 1000) / 1000;
    state.scenario = { ...state.scenario, [which]: [round(p.x), round(p.y)] };
    state.plan = null;
    showFigures(null);
    draw();
    plan();
  }

  function tick(now) {
    if (!state.playing) return;
    const dt = state.lastFrame === null ? 0 : (now - state.lastFrame) / 1000;
    state.lastFrame = now;
    let t = state.t + dt * Number($("speed").value);
    if (t > state.loop) t = 0;
    setTime(t);
    requestAnimationFrame(tick);
  }

  function setPlaying(on) {
    state.playing = on && state.loop > 0;
    $("play").textContent = state.playing ? "Pause" : "Play";
    state.lastFrame = null;
    if (state.playing) requestAnimationFrame(tick);
  }

  // ---------------------------------------------------------------- wiring
  function init() {
    $("example").addEventListener("change", (e) => loadExample(e.target.value));
    $("file").addEventListener("change", (e) => loadFile(e.target.files[0]));
    $("algorithm").addEventListener("change", (e) => { $("envelope").value = DEFAULT_ENVELOPE[e.target.value]; updateLink(); });
    $("envelope").addEventListener("change", updateLink);
    $("budget").addEventListener("change", updateLink);
    $("plan").addEventListener("click", plan);
    $("download").addEventListener("click", downloadSvg);
    $("play").addEventListener("click", () => setPlaying(!state.playing));
    $("time").addEventListener("input", (e) => setTime(Number(e.target.value)));
    $("token").addEventListener("change", (e) => {
      state.token = e.target.value.trim();
      if (!$("example").dataset.loaded) loadExamples();
    });
    const map = $("map");
    map.addEventListener("click", onMapClick);
    map.addEventListener("mousemove", (e) => {
      const p = state.world && worldPoint(e);
      $("cursor").textContent = p ? `(${p.x.toFixed(2)}, ${p.y.toFixed(2)})` : "";
    });
    for (const input of document.querySelectorAll("input[name=mode]")) {
      input.addEventListener("change", () => map.classList.toggle("editing", mode() !== "none"));
    }
    document.addEventListener("dragover", (e) => { e.preventDefault(); document.body.classList.add("dragging"); });
    document.addEventListener("dragleave", () => document.body.classList.remove("dragging"));
    document.addEventListener("drop", (e) => {
      e.preventDefault();
      document.body.classList.remove("dragging");
      loadFile(e.dataTransfer && e.dataTransfer.files[0]);
    });
    let resize = null;
    window.addEventListener("resize", () => { clearTimeout(resize); resize = setTimeout(draw, 150); });
    loadExamples();
  }

  window.detourViewer = { state, setTime }; // for the console and the browser tests
  init();
})();
