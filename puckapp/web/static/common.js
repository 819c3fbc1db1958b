// puckapp display: shared helpers. Every text from the store is set with textContent (never markup).
"use strict";

const NS = "http://www.w3.org/2000/svg";
const PUCK_R_CM = 3.81;           // a regulation puck is 7.62 cm across: shots are drawn to scale
const NET_W_CM = 183, NET_H_CM = 122;

function $(id) { return document.getElementById(id); }

function setText(el, text) { el.textContent = text == null ? "" : String(text); return el; }

function el(tag, cls, text, parent) {
  const e = document.createElement(tag);
  if (cls) e.className = cls;
  if (text != null) e.textContent = String(text);
  if (parent) parent.appendChild(e);
  return e;
}

function svgEl(tag, attrs, parent) {
  const e = document.createElementNS(NS, tag);
  for (const [k, v] of Object.entries(attrs || {})) e.setAttribute(k, String(v));
  if (parent) parent.appendChild(e);
  return e;
}

function svgText(parent, x, y, text, attrs) {
  const t = svgEl("text", Object.assign({ x: x, y: y }, attrs || {}), parent);
  t.textContent = String(text);
  return t;
}

function clear(node) { while (node.firstChild) node.removeChild(node.firstChild); }

function signed(v, digits) {
  if (v == null || !isFinite(v)) return "–";
  const s = Math.abs(v).toFixed(digits);
  if (Number(s) === 0) return s;
  return (v > 0 ? "+" : "\u2212") + s;     // a real minus sign: as wide as the plus, readable from afar
}

function fixed(v, digits) { return v == null || !isFinite(v) ? "–" : Number(v).toFixed(digits); }

async function getJSON(path) {
  const r = await fetch(path, { credentials: "same-origin", cache: "no-store" });
  let body = null;
  try { body = await r.json(); } catch (e) { body = null; }
  if (!r.ok) {
    const msg = body && body.error ? body.error : ("HTTP " + r.status);
    const err = new Error(msg); err.status = r.status; throw err;
  }
  return body;
}

function pathId(prefix) {
  const m = window.location.pathname.match(new RegExp("^/" + prefix + "/(\\d+)"));
  return m ? Number(m[1]) : null;
}

function queryInt(name) {
  const v = new URLSearchParams(window.location.search).get(name);
  return v && /^\d+$/.test(v) ? Number(v) : null;
}

// The live stream: calls onChange(message) for each new / changed / deleted shot; shows the state in
// the element statusEl ("live" or "reconnecting"). EventSource reconnects by itself.
function live(sessionId, onChange, statusEl) {
  const url = "/api/events" + (sessionId != null ? "?session=" + sessionId : "");
  const src = new EventSource(url, { withCredentials: true });
  const state = (ok) => {
    if (!statusEl) return;
    statusEl.classList.toggle("down", !ok);
    setText(statusEl, ok ? "\u25CF live" : "\u25CB reconnecting\u2026");
  };
  src.addEventListener("hello", () => { state(true); onChange(null); });
  src.addEventListener("shot", (ev) => { state(true); onChange(JSON.parse(ev.data)); });
  src.onerror = () => state(false);
  return src;
}

// The target face, in cm relative to the target centre (x right, z up), drawn into an <svg>:
// the net opening standing on the ice, the target pad and the crosshair. Returns {g, toY} where g is
// the group to draw shots in (its y axis already points up: use y = -z).
function drawFace(svg, opts) {
  clear(svg);
  const d = opts.diameterCm, h = opts.heightCm;         // target diameter, centre height above the ice
  const pts = opts.points || [];
  let x0 = -NET_W_CM / 2 - 15, x1 = NET_W_CM / 2 + 15;
  let z0 = -h - 12, z1 = NET_H_CM - h + 15;
  for (const p of pts) {                                 // room for every shot, within reason
    if (p.x == null || p.z == null) continue;
    x0 = Math.min(x0, Math.max(p.x - 12, -400)); x1 = Math.max(x1, Math.min(p.x + 12, 400));
    z0 = Math.min(z0, Math.max(p.z - 12, -h - 40)); z1 = Math.max(z1, Math.min(p.z + 12, 300));
  }
  if (opts.aspect) {                                     // widen the box to the element's shape
    const w = x1 - x0, hh = z1 - z0;
    if (w / hh < opts.aspect) { const extra = hh * opts.aspect - w; x0 -= extra / 2; x1 += extra / 2; }
    else { const extra = w / opts.aspect - hh; z1 += extra * 0.6; z0 -= extra * 0.4; }
  }
  svg.setAttribute("viewBox", [x0, -z1, x1 - x0, z1 - z0].map((v) => v.toFixed(2)).join(" "));
  svg.setAttribute("preserveAspectRatio", "xMidYMid meet");
  const g = svgEl("g", {}, svg);
  const ice = -h;
  svgEl("rect", { x: x0, y: -ice, width: x1 - x0, height: Math.max(z0 < ice ? ice - z0 : 0, 0) + 40, class: "ice" }, g);
  svgEl("rect", { x: -NET_W_CM / 2, y: -(NET_H_CM - h), width: NET_W_CM, height: NET_H_CM, class: "net-mouth" }, g);
  svgEl("path", { d: `M ${-NET_W_CM / 2} ${-ice} V ${-(NET_H_CM - h)} H ${NET_W_CM / 2} V ${-ice}`, class: "net-frame" }, g);
  svgEl("line", { x1: x0, y1: -ice, x2: x1, y2: -ice, class: "ice-line" }, g);
  svgEl("circle", { cx: 0, cy: 0, r: d / 2, class: "target" }, g);
  svgEl("line", { x1: -d / 2 - 6, y1: 0, x2: d / 2 + 6, y2: 0, class: "cross" }, g);
  svgEl("line", { x1: 0, y1: -d / 2 - 6, x2: 0, y2: d / 2 + 6, class: "cross" }, g);
  return g;
}

// The shape of an element on the page (width / height), to fill it with the target face.
function aspectOf(node, fallback) {
  const r = node.getBoundingClientRect();
  return r.width > 0 && r.height > 0 ? r.width / r.height : (fallback || 1.5);
}

function puck(g, x, z, cls, r) {
  return svgEl("circle", { cx: x.toFixed(2), cy: (-z).toFixed(2), r: r || PUCK_R_CM, class: cls }, g);
}
