// Lane view: the newest shot of the session, large, for a TV at 3-5 m. Follows new shots and players.
"use strict";

const LANE_SESSION = pathId("session");
let lastShown = null;

function laneUrl() {
  return "/api/lane" + (LANE_SESSION != null ? "?session=" + LANE_SESSION : "");
}

function badge(shot) {
  const b = $("badge");
  b.className = "badge";
  if (shot.status !== "ok") { b.classList.add("excluded"); return setText(b, shot.status === "error" ? "NOT ANALYSED" : "EXCLUDED"); }
  if (shot.on_target == null) { b.classList.add("wait"); return setText(b, "NO RESULT"); }
  if (shot.on_target) { b.classList.add("hit"); return setText(b, "ON TARGET"); }
  b.classList.add("miss");
  return setText(b, shot.hit_ice ? "MISSED · ICE" : "MISSED");
}

function render(view) {
  const shot = view.latest;
  const face = $("face");
  if (!shot) {
    setText($("player"), view.session ? "Session " + view.session.id : "puckapp");
    const b = $("badge"); b.className = "badge wait"; setText(b, "waiting");
    for (const id of ["x", "z", "r", "speed"]) setText($(id), "–");
    setText($("meta"), view.session ? "waiting for the first shot of session " + view.session.id + " (" + view.session.date + ")"
                                    : "no session stored yet");
    $("reason").hidden = true;
    $("shotlink").hidden = true;
    const t = view.session && view.session.targets[0];
    drawFace(face, { diameterCm: t ? t.diameter_cm : 32.7, heightCm: t ? t.height_cm : 76, aspect: aspectOf(face) });
    return;
  }
  setText($("player"), shot.player);
  badge(shot);
  setText($("x"), signed(shot.x_cm, 1));
  setText($("z"), signed(shot.z_cm, 1));
  setText($("r"), fixed(shot.radial_cm, 1));
  setText($("speed"), fixed(shot.speed_mps, 1));
  const excluded = shot.status !== "ok";
  $("numbers").classList.toggle("excluded", excluded);
  const reason = $("reason");
  reason.hidden = !excluded;
  setText(reason, excluded ? (shot.reasons.length ? shot.reasons.join("; ") : shot.status) : "");
  const today = view.today || { number: 1, n_counted: 0, n_on_target: 0 };
  setText($("meta"), "shot " + today.number + " today · " + shot.shot_type + " · " + shot.target + " target · "
          + today.n_on_target + " of " + today.n_counted + " on target · session " + view.session.id
          + " · " + view.session.date);
  const link = $("shotlink"); link.hidden = false; link.setAttribute("href", "/shot/" + shot.shot_id);

  const pts = view.earlier.filter((e) => e.x_cm != null).map((e) => ({ x: e.x_cm, z: e.z_cm }));
  if (shot.x_cm != null) pts.push({ x: shot.x_cm, z: shot.z_cm });
  const g = drawFace(face, { diameterCm: shot.target_diameter_cm, heightCm: shot.target_height_cm,
                            points: pts, aspect: aspectOf(face) });
  for (const e of view.earlier) {
    if (e.x_cm == null) continue;
    puck(g, e.x_cm, e.z_cm, e.status === "ok" ? "earlier" : "earlier out");
  }
  if (shot.x_cm != null) {
    const cls = excluded ? "out" : (shot.on_target ? "hit" : "miss");
    puck(g, shot.x_cm, shot.z_cm, "halo " + cls, 11);
    puck(g, shot.x_cm, shot.z_cm, "newest " + cls);
  }
  if (lastShown !== null && lastShown !== shot.shot_id + ":" + shot.updated_at) {
    document.body.classList.remove("flash"); void document.body.offsetWidth; document.body.classList.add("flash");
  }
  lastShown = shot.shot_id + ":" + shot.updated_at;
  document.body.dataset.shotId = String(shot.shot_id);
}


let pending = false, again = false;
async function refresh() {
  if (pending) { again = true; return; }
  pending = true;
  try {
    render(await getJSON(laneUrl()));
  } catch (e) {
    setText($("meta"), "cannot read the store: " + e.message);
  } finally {
    pending = false;
    if (again) { again = false; refresh(); }
  }
}

document.addEventListener("DOMContentLoaded", () => {
  refresh();
  live(LANE_SESSION, () => refresh(), $("conn"));
  window.setInterval(refresh, 10000);                 // a safety net if the stream is held up
  window.addEventListener("resize", refresh);
});
