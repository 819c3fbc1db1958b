// The shot's flight (thesis Fig. 9): the re-flown path from release to the target plane, side and
// top views with the net and the target drawn to scale, and the final position on the net face.
"use strict";

const SHOT_ID = pathId("shot");

function ticks(lo, hi, step) {
  const out = [];
  for (let v = Math.ceil(lo / step) * step; v <= hi + 1e-9; v += step) out.push(Number(v.toFixed(6)));
  return out;
}

// One view of the path: horizontal = downrange y (m), vertical = v (m, up the page). Equal scales.
function view(svg, ys, vs, v0, v1, extras, vlabel, tickText) {
  clear(svg);
  const W = 1200, pad = { l: 56, r: 20, t: 24, b: 34 };
  const y0 = Math.min(0, ...ys) - 0.2, y1 = Math.max(...ys, extras.plane + 0.6);
  const s = (W - pad.l - pad.r) / (y1 - y0);               // px per metre, both axes
  const H = Math.max(120, (v1 - v0) * s + pad.t + pad.b);
  svg.setAttribute("viewBox", `0 0 ${W} ${H.toFixed(1)}`);
  const X = (y) => pad.l + (y - y0) * s, Y = (v) => H - pad.b - (v - v0) * s;
  const step = (y1 - y0) > 10 ? 2 : 1;
  for (const t of ticks(y0, y1, step)) {
    svgEl("line", { x1: X(t), y1: Y(v0), x2: X(t), y2: Y(v1), class: "grid" }, svg);
    svgText(svg, X(t), H - 10, t + " m", { class: "ticklabel", "text-anchor": "middle" });
  }
  for (const t of ticks(v0, v1, 0.5)) {
    svgEl("line", { x1: X(y0), y1: Y(t), x2: X(y1), y2: Y(t), class: "grid" }, svg);
    svgText(svg, pad.l - 6, Y(t) + 4, tickText ? tickText(t) : t.toFixed(1), { class: "ticklabel", "text-anchor": "end" });
  }
  svgText(svg, pad.l + 8, pad.t + 14, vlabel, { class: "viewlabel" });
  extras.draw(svg, X, Y);
  const d = ys.map((y, i) => (i ? "L" : "M") + X(y).toFixed(1) + " " + Y(vs[i]).toFixed(1)).join(" ");
  svgEl("path", { d: d, class: "path" }, svg);
  svgEl("circle", { cx: X(ys[0]), cy: Y(vs[0]), r: 5, class: "release" }, svg);
  svgText(svg, X(ys[0]) + 8, Y(vs[0]) - 8, "release", { class: "ticklabel" });
  const ex = X(ys[ys.length - 1]), ey = Y(vs[vs.length - 1]);
  svgEl("path", { d: `M ${ex - 7} ${ey - 7} L ${ex + 7} ${ey + 7} M ${ex - 7} ${ey + 7} L ${ex + 7} ${ey - 7}`, class: "endmark" }, svg);
}

function fact(parent, label, value) {
  const d = el("span", null, label + " ", parent);
  el("b", null, value, d);
}

async function main() {
  let v;
  try { v = await getJSON("/api/shot/" + SHOT_ID); }
  catch (e) { setText($("title"), "Shot " + SHOT_ID); setText($("sub"), e.message); return; }
  const s = v.shot;
  setText($("title"), s.player + " — shot " + s.shot_id);
  setText($("sub"), s.shot_type + " · " + s.target + " target · session " + v.session.id + " · " + v.session.date
          + " · " + s.file);
  const f = $("facts");
  fact(f, "x", signed(s.x_cm, 1) + " cm"); fact(f, "z", signed(s.z_cm, 1) + " cm");
  fact(f, "radial", fixed(s.radial_cm, 1) + " cm"); fact(f, "speed", fixed(s.speed_mps, 1) + " m/s");
  fact(f, "", s.status !== "ok" ? "EXCLUDED: " + (s.reasons.join("; ") || s.status)
                                : (s.on_target ? "ON TARGET" : (s.on_target == null ? "no result" : "missed")));
  $("lanelink").setAttribute("href", "/session/" + v.session.id);
  $("playerlink").setAttribute("href", "/player/" + s.player_id + "?session=" + v.session.id);
  if (v.message) { const m = $("message"); m.hidden = false; setText(m, v.message); }
  if (!v.path) return;
  const p = v.path, net = v.net, tg = v.target, r = tg.diameter_m / 2;
  const ice = net.ice_z_m, top = ice + net.height_m;
  // side view: height above the ice
  view($("side"), p.y_m, p.z_m.map((z) => z - ice), 0, Math.max(top - ice, ...p.z_m.map((z) => z - ice)) + 0.3,
       { plane: net.plane_y_m, draw: (svg, X, Y) => {
         svgEl("line", { x1: X(Math.min(0, ...p.y_m) - 0.2), y1: Y(0), x2: X(net.plane_y_m + 0.6), y2: Y(0), class: "axis" }, svg);
         svgEl("line", { x1: X(net.plane_y_m), y1: Y(0), x2: X(net.plane_y_m), y2: Y(net.height_m), class: "netline" }, svg);
         svgEl("line", { x1: X(net.plane_y_m), y1: Y(tg.centre_m[2] - ice - r), x2: X(net.plane_y_m), y2: Y(tg.centre_m[2] - ice + r), class: "padline" }, svg);
       } }, "height (m)");
  // top view: left-right relative to the target centre
  const xs = p.x_m.map((x) => x - net.centre_x_m);
  const half = net.width_m / 2;
  view($("top"), p.y_m, xs.map((x) => -x), Math.min(-half, ...xs.map((x) => -x)) - 0.3, Math.max(half, ...xs.map((x) => -x)) + 0.3,
       { plane: net.plane_y_m, draw: (svg, X, Y) => {
         svgEl("line", { x1: X(net.plane_y_m), y1: Y(-half), x2: X(net.plane_y_m), y2: Y(half), class: "netline" }, svg);
         svgEl("line", { x1: X(net.plane_y_m), y1: Y(-r), x2: X(net.plane_y_m), y2: Y(r), class: "padline" }, svg);
       } }, "left–right of the target centre (m, + right)", (t) => signed(-t, 1));
  // the net face, from the shooter
  const front = $("front");
  const pts = s.x_cm != null ? [{ x: s.x_cm, z: s.z_cm }] : [];
  const g = drawFace(front, { diameterCm: tg.diameter_m * 100, heightCm: (tg.centre_m[2] - ice) * 100, points: pts, aspect: aspectOf(front) });
  if (s.x_cm != null) {
    const x = s.x_cm, z = -s.z_cm;
    svgEl("path", { d: `M ${x - 6} ${z - 6} L ${x + 6} ${z + 6} M ${x - 6} ${z + 6} L ${x + 6} ${z - 6}`, class: "endmark big" }, g);
  }
  document.body.dataset.ready = "1";
}


document.addEventListener("DOMContentLoaded", main);
