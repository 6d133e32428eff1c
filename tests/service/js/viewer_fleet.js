// Drives service/static/viewer.js in Node with a minimal DOM stand-in (no browser needed): loads a
// fleet example, plans it against canned API answers, and prints what the page drew as JSON.
// Usage: node viewer_fleet.js VIEWER.js ANSWERS.json  (ANSWERS: {"path": document, ...})
"use strict";
const fs = require("fs");
const [viewerPath, answersPath] = process.argv.slice(2);
const answers = JSON.parse(fs.readFileSync(answersPath, "utf8"));

class Node {
  constructor(tag) {
    this.tagName = tag; this.attrs = {}; this.children = []; this.listeners = {};
    this.textContent = ""; this.hidden = false; this.value = ""; this.disabled = false;
    this.dataset = {}; this.style = {}; this.options = [];
    const cls = new Set();
    this.classList = { add: (c) => cls.add(c), remove: (c) => cls.delete(c), contains: (c) => cls.has(c),
      toggle: (c, on) => (on ? cls.add(c) : cls.delete(c)) };
  }
  setAttribute(k, v) { this.attrs[k] = String(v); }
  getAttribute(k) { return this.attrs[k] ?? null; }
  appendChild(c) { this.children.push(c); if (this.tagName === "select") this.options.push(c); return c; }
  replaceChildren(...c) { this.children = [...c]; if (this.tagName === "select") this.options = [...c]; }
  addEventListener(type, fn) { (this.listeners[type] ||= []).push(fn); }
  dispatch(type, event = {}) { for (const fn of this.listeners[type] || []) fn({ target: this, ...event }); }
  querySelector() { return new Node("code"); }
  getBoundingClientRect() { return { width: 800, height: 600 }; }
  getScreenCTM() { return null; }
  walk(out = []) { out.push(this); for (const c of this.children) c.walk(out); return out; }
}
const byId = {};
const document = {
  getElementById: (id) => (byId[id] ||= new Node(id === "example" ? "select" : id === "map" ? "svg" : "div")),
  createElementNS: (_, tag) => new Node(tag),
  createElement: (tag) => new Node(tag),
  querySelector: () => ({ value: "none" }),
  querySelectorAll: () => [],
  addEventListener: () => {},
  body: new Node("body"),
};
byId.algorithm = Object.assign(new Node("select"), { value: "visibility" });
byId.envelope = Object.assign(new Node("select"), { value: "exact" });
byId.budget = Object.assign(new Node("input"), { value: "" });
byId.speed = Object.assign(new Node("select"), { value: "1" });
globalThis.document = document;
globalThis.window = { addEventListener: () => {}, location: { search: "", pathname: "/" },
  history: { replaceState: () => {} } };
globalThis.history = window.history;
globalThis.location = window.location;
globalThis.Option = function (text, value) { const o = new Node("option"); o.textContent = text; o.value = value; return o; };
globalThis.URLSearchParams = URLSearchParams;
globalThis.requestAnimationFrame = () => 0;
const calls = [];
globalThis.fetch = async (path, options = {}) => {
  calls.push([path, options.method || "GET"]);
  const doc = answers[path];
  if (doc === undefined) throw new Error("unexpected fetch " + path);
  return { ok: !doc.error, status: doc.error ? 422 : 200,
    headers: { get: () => "application/json" }, json: async () => doc };
};
eval(fs.readFileSync(viewerPath, "utf8"));
const settle = () => new Promise((r) => setTimeout(r, 20));
(async () => {
  await settle();
  const example = document.getElementById("example");
  example.value = answers.__example;
  example.dispatch("change");
  await settle();
  document.getElementById("plan").dispatch("click");
  await settle();
  const map = document.getElementById("map").walk();
  const at = (t) => {
    window.detourViewer.setTime(t);
    return Object.fromEntries(map.filter((n) => n.attrs["data-disc-of"]).map((n) => [n.attrs["data-disc-of"], n.attrs.transform]));
  };
  const out = {
    calls,
    status: document.getElementById("status").textContent,
    paths: map.filter((n) => n.attrs["data-path-of"]).map((n) => ({ id: n.attrs["data-path-of"], stroke: n.attrs.stroke, points: n.attrs.points })),
    discs_at_0: at(0),
    discs_at_9: at(9),
    slider_max: Number(document.getElementById("time").max),
    arrival: document.getElementById("fig-arrival").textContent,
    items: document.getElementById("waits").children.map((c) => c.textContent),
  };
  process.stdout.write(JSON.stringify(out));
})().catch((err) => { console.error(err); process.exit(1); });
