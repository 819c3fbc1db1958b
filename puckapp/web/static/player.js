// Coach's view (tablet, 768 x 1024): the player's shots of a session on each target face with a
// dispersion ellipse per shot type, the report's accuracy table and the trend of the last sessions.
"use strict";

const PLAYER_ID = pathId("player");
let SESSION = queryInt("session");

function kindClass(kind) { return kind === "wrist" || kind === "slap" ? kind : "other"; }

function drawFaces(faces) {
  const box = $("faces"); clear(box);
  for (const f of faces) {
    el("h2", null, f.target + " target · " + f.points.length + " shot" + (f.points.length === 1 ? "" : "s"), box);
    const svg = svgEl("svg", { class: "panel face", role: "img" }, box);
    svg.setAttribute("aria-label", f.target + " target face");
    const pts = f.points.map((p) => ({ x: p.x_cm, z: p.z_cm }));
    for (const e of f.ellipses) for (const [x, z] of e.outline_2sd) pts.push({ x: x, z: z });
    const g = drawFace(svg, { diameterCm: f.diameter_cm, heightCm: f.height_cm, points: pts, aspect: 1.55 });
    svg.setAttribute("width", "100%");
    for (const e of f.ellipses) {
      for (const [key, cls] of [["outline_2sd", " sd2"], ["outline_1sd", " sd1"]]) {
        const d = e[key].map(([x, z], i) => (i ? "L" : "M") + x.toFixed(2) + " " + (-z).toFixed(2)).join(" ") + " Z";
        svgEl("path", { d: d, class: "ell-" + kindClass(e.shot_type) + cls }, g);
      }
    }
    for (const p of f.points) {
      const c = puck(g, p.x_cm, p.z_cm, "pt-" + kindClass(p.shot_type), 4.2);
      const t = svgEl("title", {}, c); t.textContent = "shot " + p.shot_id + ": " + signed(p.x_cm, 1) + ", " + signed(p.z_cm, 1) + " cm";
    }
  }
}

function drawCells(cells) {
  const t = $("cells"); clear(t);
  const head = el("tr", null, null, el("thead", null, null, t));
  for (const h of ["type", "target", "n", "on target", "radial cm", "group cm", "x cm", "z cm", "m/s"]) el("th", null, h, head);
  const body = el("tbody", null, null, t);
  for (const c of cells) {
    const r = el("tr", null, null, body);
    for (const v of [c.shot_type, c.target, String(c.n), fixed(c.on_target_pct, 0) + " %", fixed(c.mean_radial_cm, 1),
                     fixed(c.grouping_cm, 1), signed(c.mean_lr_cm, 1), signed(c.mean_vertical_cm, 1),
                     fixed(c.mean_speed_mps, 1)]) el("td", null, v, r);
  }
  if (!cells.length) el("td", null, "no analysed shots in this session", el("tr", null, null, body));
}

// Two series on one chart: on-target % (left axis, 0-100) and mean radial cm (right axis), 95 % whiskers.
function drawTrend(trend) {
  const svg = $("trend"); clear(svg);
  const W = 720, H = 260, L = 50, R = 56, T = 16, B = 44;
  svg.setAttribute("viewBox", `0 0 ${W} ${H}`);
  if (!trend.length) { svgText(svg, W / 2, H / 2, "no sessions yet", { class: "ticklabel", "text-anchor": "middle" }); return; }
  const n = trend.length;
  const X = (i) => n === 1 ? (L + W - R) / 2 : L + i * (W - L - R) / (n - 1);
  const rmax = Math.max(10, ...trend.map((t) => t.mean_radial_hi != null ? t.mean_radial_hi : t.mean_radial_cm)) * 1.1;
  const Yp = (p) => H - B - p / 100 * (H - T - B), Yr = (r) => H - B - r / rmax * (H - T - B);
  for (const p of [0, 25, 50, 75, 100]) {
    svgEl("line", { x1: L, y1: Yp(p), x2: W - R, y2: Yp(p), class: "grid" }, svg);
    svgText(svg, L - 6, Yp(p) + 4, p + "%", { class: "ticklabel", "text-anchor": "end" });
    svgText(svg, W - R + 6, Yp(p) + 4, (rmax * p / 100).toFixed(0) + " cm", { class: "ticklabel" });
  }
  trend.forEach((t, i) => svgText(svg, X(i), H - B + 18, t.date.slice(5) + " (" + t.n + ")", { class: "ticklabel", "text-anchor": "middle" }));
  const series = [["on", (t) => t.on_target_pct, (t) => [t.on_target_lo, t.on_target_hi], Yp],
                  ["radial", (t) => t.mean_radial_cm, (t) => [t.mean_radial_lo, t.mean_radial_hi], Yr]];
  for (const [cls, val, ci, Y] of series) {
    trend.forEach((t, i) => {
      const [lo, hi] = ci(t);
      if (lo != null && hi != null) svgEl("line", { x1: X(i), y1: Y(lo), x2: X(i), y2: Y(hi), class: "whisker " + cls }, svg);
    });
    const d = trend.map((t, i) => (i ? "L" : "M") + X(i).toFixed(1) + " " + Y(val(t)).toFixed(1)).join(" ");
    svgEl("path", { d: d, class: "trend-line " + cls }, svg);
    trend.forEach((t, i) => svgEl("circle", { cx: X(i), cy: Y(val(t)), r: 5, class: "trend-dot " + cls }, svg));
  }
  svgText(svg, L, H - 6, "● on target % (left)", { class: "ticklabel trend-dot on" });
  svgText(svg, W - R, H - 6, "● mean radial distance (right) · whiskers: 95 % intervals", { class: "ticklabel trend-dot radial", "text-anchor": "end" });
}

function render(v) {
  setText($("title"), v.player.name);
  const hand = v.player.hand === "L" ? "left-handed" : "right-handed";
  setText($("sub"), hand + (v.session ? " · session " + v.session.id + " · " + v.session.date : " · no shots yet"));
  const ss = $("sessions"); clear(ss);
  for (const s of v.sessions) {
    const a = el("a", s.id === (v.session && v.session.id) ? "current" : null, s.date + " (" + s.id + ")", ss);
    a.setAttribute("href", "/player/" + v.player.id + "?session=" + s.id);
  }
  const lg = $("legend"); clear(lg);
  const kinds = [...new Set(v.faces.flatMap((f) => f.points.map((p) => p.shot_type)))];
  for (const k of kinds) { const s = el("span", null, null, lg); el("span", "sw " + kindClass(k), null, s); s.appendChild(document.createTextNode(k)); }
  if (kinds.length) el("span", null, "ellipses: 1 SD solid, 2 SD dashed, as in the PDF report", lg);
  drawFaces(v.faces);
  drawCells(v.cells);
  drawTrend(v.trend);
  const ex = $("excluded"); clear(ex);
  if (v.excluded.length) {
    el("h2", null, "Not counted (" + v.excluded.length + ")", ex);
    const ul = el("ul", "excl", null, ex);
    for (const e of v.excluded) el("li", null, "shot " + e.shot_id + " · " + e.file + ": " + (e.reasons.join("; ") || e.status), ul);
  }
  if (v.session) $("lanelink").setAttribute("href", "/session/" + v.session.id);
  document.body.dataset.ready = "1";
}

async function refresh() {
  try { render(await getJSON("/api/player/" + PLAYER_ID + (SESSION != null ? "?session=" + SESSION : ""))); }
  catch (e) { setText($("title"), "Player " + PLAYER_ID); setText($("sub"), e.message); }
}

document.addEventListener("DOMContentLoaded", () => {
  refresh();
  live(SESSION, (m) => { if (m === null || m.shot == null || m.shot.player_id === PLAYER_ID || m.change === "deleted") refresh(); }, $("conn"));
});
