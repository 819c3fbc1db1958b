"""What the display's pages show, as JSON-ready dicts read from a (read-only) Store.

Plain functions of a Store, no web framework: the numbers are the stored predictions (the same as
`puckapp shot show ID --json`), and the coach's view takes its metrics from the functions behind the
player's PDF report (report.build.shot_points, analysis.accuracy). Lengths in cm, speeds in m/s.
"""

from __future__ import annotations

import math
from typing import Any

from puckapp.analysis.accuracy import NET_HEIGHT_M, NET_WIDTH_M, accuracy_table, session_trend
from puckapp.analysis.spread import shot_type_ellipses
from puckapp.errors import PuckappError
from puckapp.store import Store, get_player, get_session, list_sessions, list_shots
from puckapp.store.models import Session, Shot

TREND_SESSIONS = 8          # the coach's trend: this many sessions, up to the one shown
MAX_PATH_POINTS = 400       # a flight path sent to the browser is thinned to at most this many points


class NotFound(PuckappError):
    """Asked for a session, shot or player the store does not hold (HTTP 404)."""


def _num(v: Any) -> float | None:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return None
    return float(v) if math.isfinite(v) else None


def _session(store: Store, session_id: int) -> Session:
    try:
        return get_session(store, session_id)
    except PuckappError:
        raise NotFound(f"no session {session_id}") from None


def _target_of(session: Session, name: str):
    try:
        return session.target(name)
    except PuckappError:
        return None


def shot_summary(shot: Shot, session: Session | None = None) -> dict[str, Any]:
    """The contract fields of one shot (shot_id, player, x_cm, z_cm, radial_cm, on_target, speed_mps,
    status, stored_at) and what the lane view shows beside them."""
    p = shot.prediction or {}
    x, z, r = _num(p.get("x_cm")), _num(p.get("z_cm")), _num(p.get("radial_cm"))
    if r is None and x is not None and z is not None:
        r = math.hypot(x, z)
    tgt = _target_of(session, shot.target) if session is not None else None
    diameter_m = tgt.diameter_m if tgt is not None else 0.327
    on_target = None if r is None else bool(r <= 50.0 * diameter_m + 1e-9)
    return {
        "shot_id": shot.id, "player": shot.player, "x_cm": x, "z_cm": z, "radial_cm": r,
        "on_target": on_target, "speed_mps": _num((shot.launch or {}).get("speed_mps")),
        "status": shot.status, "stored_at": shot.created_at,
        "updated_at": shot.updated_at, "player_id": shot.player_id, "session_id": shot.session_id,
        "shot_type": shot.shot_type, "target": shot.target, "file": shot.original_name,
        "reasons": list(shot.reasons), "excluded_by_staff": shot.excluded_by_staff,
        "hit_ice": bool(p.get("hit_ice")), "target_diameter_cm": 100.0 * diameter_m,
        "target_height_cm": 100.0 * (tgt.height_m if tgt is not None else 0.76),
    }


def default_session_id(store: Store) -> int | None:
    """The session a lane view without one shows: that of the newest stored shot, else the newest session."""
    shots = list_shots(store)
    if shots:
        return shots[-1].session_id
    sessions = list_sessions(store)
    return sessions[0].id if sessions else None


def session_info(session: Session) -> dict[str, Any]:
    return {"id": session.id, "date": session.date, "facility": session.facility,
            "targets": [{"name": t.name, "diameter_cm": 100.0 * t.diameter_m, "height_cm": 100.0 * t.height_m}
                        for t in session.targets]}


def latest(store: Store, session_id: int | None) -> dict[str, Any]:
    """`GET /api/latest`: the newest shot of the session (None: of the default session)."""
    sid = default_session_id(store) if session_id is None else session_id
    if sid is None:
        raise NotFound("no sessions stored yet")
    session = _session(store, sid)
    shots = list_shots(store, session.id)
    if not shots:
        raise NotFound(f"no shots in session {session.id} yet")
    return shot_summary(shots[-1], session)


def lane(store: Store, session_id: int | None) -> dict[str, Any]:
    """The lane view: the session, its newest shot and that player's earlier shots at the same target."""
    sid = default_session_id(store) if session_id is None else session_id
    if sid is None:
        return {"session": None, "latest": None, "earlier": [], "today": None}
    session = _session(store, sid)
    shots = list_shots(store, session.id)
    if not shots:
        return {"session": session_info(session), "latest": None, "earlier": [], "today": None}
    newest = shots[-1]
    mine = [s for s in shots if s.player_id == newest.player_id]
    earlier = [shot_summary(s, session) for s in mine[:-1] if s.target == newest.target]
    counted = [shot_summary(s, session) for s in mine if s.status == "ok"]
    counted = [c for c in counted if c["on_target"] is not None]
    today = {"n": len(mine), "n_counted": len(counted), "n_on_target": sum(c["on_target"] for c in counted),
             "number": len(mine)}
    return {"session": session_info(session), "latest": shot_summary(newest, session), "earlier": earlier,
            "today": today}


# ------------------------------------------------------------------------------------ shot flight

def _launch_state(launch: dict):
    from puckapp.physics import LaunchState, launch_from_angles

    state = launch.get("state")
    if state:
        return LaunchState(**{k: tuple(map(float, v)) for k, v in state.items()})
    if launch.get("speed_mps"):
        return launch_from_angles(float(launch["speed_mps"]), float(launch.get("elevation_deg", 0.0)),
                                  float(launch.get("azimuth_deg", 0.0)), float(launch.get("aoa_deg", 0.0)),
                                  float(launch.get("spin_rps", 0.0)),
                                  tuple(launch.get("position_m") or (0.0, 0.0, 0.0127)))
    return None


def fly_shot(shot: Shot):
    """The stored launch flown again to the shot's target plane with the model options stored with its
    prediction (the session's model when it was analysed): a Flight with its trajectory, or None."""
    from puckapp.physics import Stop, simulate
    from puckapp.store.importer import ModelOptions

    try:
        ls = _launch_state(shot.launch or {})
    except (TypeError, ValueError):
        return None
    if ls is None:
        return None
    opts = shot.model_options or {}
    params = ModelOptions.from_json(opts).params(_num(opts.get("rho")))
    centre = (shot.prediction or {}).get("target_centre_m")
    stop = Stop(plane_y=float(centre[1])) if centre else Stop()
    return simulate(ls, params, stop, trajectory=True, sample_dt=0.002)


def _thin(n: int, most: int) -> list[int]:
    if n <= most:
        return list(range(n))
    step = (n - 1) / (most - 1)
    return sorted({round(i * step) for i in range(most)})


def shot_detail(store: Store, shot_id: int) -> dict[str, Any]:
    """`/shot/ID`: the shot, its flown path (world frame, m) and the net and target to scale."""
    from puckapp.store import get_shot

    try:
        shot = get_shot(store, shot_id)
    except PuckappError:
        raise NotFound(f"no shot {shot_id}") from None
    session = _session(store, shot.session_id)
    out: dict[str, Any] = {"shot": shot_summary(shot, session), "session": session_info(session),
                           "path": None, "message": ""}
    pred = shot.prediction or {}
    centre = pred.get("target_centre_m")
    tgt = _target_of(session, shot.target)
    try:
        flight = fly_shot(shot)
    except PuckappError as exc:
        flight, out["message"] = None, f"the flight could not be re-flown: {exc}"
    if flight is None or flight.trajectory is None:
        out["message"] = out["message"] or "this shot has no launch state to fly"
        return out
    pos = flight.trajectory.obs.position
    idx = _thin(len(pos), MAX_PATH_POINTS)
    out["path"] = {"t_s": [float(flight.trajectory.t[min(i, len(flight.trajectory.t) - 1)]) for i in idx],
                   "x_m": [float(pos[i, 0]) for i in idx], "y_m": [float(pos[i, 1]) for i in idx],
                   "z_m": [float(pos[i, 2]) for i in idx]}
    out["end_m"] = [float(v) for v in flight.position]
    out["stopped_by"] = flight.stopped_by
    cx, cy, cz = (float(v) for v in centre) if centre else (float(flight.position[0]), float(flight.position[1]),
                                                             tgt.height_m if tgt else 0.76)
    out["target"] = {"centre_m": [cx, cy, cz], "diameter_m": tgt.diameter_m if tgt else 0.327,
                     "height_m": tgt.height_m if tgt else 0.76}
    # The net opening stands on the ice in the target plane, centred left-right on the target.
    out["net"] = {"width_m": NET_WIDTH_M, "height_m": NET_HEIGHT_M, "centre_x_m": cx, "plane_y_m": cy,
                  "ice_z_m": cz - (tgt.height_m if tgt else 0.76)}
    return out


# ------------------------------------------------------------------------------------ coach's view

def player_view(store: Store, player_id: int, session_id: int | None) -> dict[str, Any]:
    """`/player/ID`: the player's shots of a session on each target face, a dispersion ellipse per shot
    type, the Appendix B cells of the PDF report and the trend over the last sessions."""
    from puckapp.report.build import shot_points

    try:
        who = get_player(store, int(player_id))
    except PuckappError:
        raise NotFound(f"no player {player_id}") from None
    own = list_shots(store, player=who.id)
    sessions = {s.id: s for s in list_sessions(store)}
    played = sorted({s.session_id for s in own}, key=lambda i: (sessions[i].date, i))
    if session_id is None:
        session_id = played[-1] if played else None
    base = {"player": {"id": who.id, "name": who.name, "hand": who.hand},
            "sessions": [{"id": i, "date": sessions[i].date} for i in played]}
    if session_id is None:
        return {**base, "session": None, "faces": [], "cells": [], "trend": [], "excluded": []}
    session = _session(store, session_id)
    mine = [s for s in own if s.session_id == session.id]
    points = shot_points(store, player=who.id, session_ids=[session.id], shots=mine)
    ok_ids = [s.id for s in mine if s.status == "ok" and "x_cm" in (s.prediction or {})]
    faces = []
    for t in session.targets:
        sel = [(sid, p) for sid, p in zip(ok_ids, points) if p.target == t.name]
        if not sel:
            continue
        ellipses = [{"shot_type": kind, **e.to_json(), "outline_1sd": e.outline(1.0, 72),
                     "outline_2sd": e.outline(2.0, 72)}
                    for kind, e in shot_type_ellipses([p for _, p in sel], t.name).items()]
        faces.append({"target": t.name, "diameter_cm": 100.0 * t.diameter_m, "height_cm": 100.0 * t.height_m,
                      "points": [{"shot_id": sid, "shot_type": p.shot_type, "x_cm": 100.0 * p.x_m,
                                  "z_cm": 100.0 * p.z_m, "on_target": p.on_target} for sid, p in sel],
                      "ellipses": ellipses})
    upto = [i for i in played if (sessions[i].date, i) <= (session.date, session.id)][-TREND_SESSIONS:]
    history = shot_points(store, player=who.id, session_ids=upto, shots=own)
    trend = [{"date": tp.date, "n": tp.n, "on_target_pct": tp.on_target_pct, "on_target_lo": tp.on_target_lo,
              "on_target_hi": tp.on_target_hi, "mean_radial_cm": tp.mean_radial_cm,
              "mean_radial_lo": _num(tp.mean_radial_lo), "mean_radial_hi": _num(tp.mean_radial_hi)}
             for tp in session_trend(history)]
    excluded = [{"shot_id": s.id, "file": s.original_name, "status": s.status, "reasons": list(s.reasons)}
                for s in mine if s.id not in ok_ids]
    return {**base, "session": session_info(session), "faces": faces,
            "cells": [c.to_json() for c in accuracy_table(points)], "trend": trend, "excluded": excluded}
