"""Synthetic validation studies: what a facility records to calibrate puckapp, flown by a truth that is not puckapp.

A study is a set of sessions (one a day), each with left- and right-handed players shooting wrist and
slap shots at a near and a far target, as in the thesis's validation (§4.1, §4.4.3). Every shot is a
capture file that sees the puck where a facility's cameras would:
- around release, for the first ~3 m of flight (the initial flight phase puckapp fits), and
- in a second volume around the target plane, so that the capture itself gives the measured position
  M there (what `puckapp import` stores and `validate` / `calibrate` use).

The flights come from `puckapp.capture.truth` (body-frame Euler equations, analytic coefficient
shapes, a Magnus force), not from puckapp's model; marker noise is Gaussian, per shot around the
study's level, with occasional short gaps that the gap filler bridges. `make_study` writes the
captures, `study.json` (setup, truth, each shot's true impact) and `commands.sh` (the `puckapp`
commands that load it with the ordinary `import`).
"""

from __future__ import annotations

import json
import math
import re
import shlex
from dataclasses import dataclass, field
from datetime import date, timedelta
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from puckapp.capture.io import write_capture
from puckapp.capture.synth import EXTENSIONS, _with_wobble, pre_release_poses, render_capture
from puckapp.capture.truth import TruthModel, equivalent_scales, fly_truth, pose
from puckapp.errors import PuckappError
from puckapp.physics import LaunchState, ModelParams, Stop, air_density, launch_from_angles, simulate
from puckapp.physics.launchset import TABLE2
from puckapp.capture.formats import short_names
from puckapp.physics.model import DEFAULT_POSITION

REFERENCE_LABEL = "REF"
PUCK_LABELS = ("puck:a", "puck:b", "puck:c")
FORMATS = short_names()  # {"csv": "vicon-csv", "c3d": "c3d", "tsv": "qtm-tsv"}: the registry's formats
SESSION_NAMES = "ABCDEFGH"
# Air of successive sessions (degC, % RH, Pa): a rink in winter.
CONDITIONS = ((0.4, 41.0, 101200.0), (-0.6, 38.5, 100850.0), (1.2, 44.0, 101650.0), (0.0, 40.0, 100400.0))


@dataclass(frozen=True)
class StudyPlayer:
    """A shooter of the study: name, hand, aim bias (x, z) and spread (x, z) in metres."""

    name: str
    hand: str
    bias_m: tuple[float, float] = (0.0, 0.0)
    spread_m: tuple[float, float] = (0.15, 0.12)


DEFAULT_PLAYERS = (
    StudyPlayer("Ana Lindqvist", "L", (-0.06, 0.05), (0.16, 0.12)),
    StudyPlayer("Ben Carter", "R", (0.08, -0.03), (0.18, 0.14)),
    StudyPlayer("Chloe Dubois", "L", (0.03, 0.08), (0.14, 0.10)),
    StudyPlayer("Dev Patel", "R", (-0.04, 0.02), (0.20, 0.15)),
)
# Per player and session: (shot type, target, repetitions).
DEFAULT_PROTOCOL = (("wrist", "near", 2), ("slap", "near", 2), ("wrist", "far", 1), ("slap", "far", 1))


@dataclass(frozen=True)
class StudySpec:
    """Everything a study is made from; the same spec and seed give the same files."""

    seed: int = 2026
    n_sessions: int = 2
    players: tuple[StudyPlayer, ...] = DEFAULT_PLAYERS
    protocol: tuple[tuple[str, str, int], ...] = DEFAULT_PROTOCOL
    target_y_m: dict[str, float] = field(default_factory=lambda: {"near": 6.0, "far": 10.0})
    target_height_m: float = 0.76
    target_diameter_m: float = 0.327
    reference_position: tuple[float, float, float] = (-2.0, 1.5, 0.0)
    truth: TruthModel = TruthModel()
    noise_mm: float = 0.5
    rate_hz: float = 240.0
    first_view_s: float = 0.11  # cameras around release see the puck this long after release
    target_view_m: tuple[float, float] = (0.8, 0.5)  # ... and again this far before / after the plane
    fmt: str = "csv"
    start_date: str = "2026-11-14"
    wobble_deg: float = 4.0  # SD of the face normal's nutation (peak to peak) at release

    def __post_init__(self) -> None:
        if not 1 <= self.n_sessions <= len(SESSION_NAMES):
            raise PuckappError(f"a study has 1 to {len(SESSION_NAMES)} sessions, got {self.n_sessions}")
        if not self.players:
            raise PuckappError("a study needs at least one player")
        for p in self.players:
            if p.hand not in ("L", "R"):
                raise PuckappError(f"player {p.name!r}: hand must be L or R")
        for kind, target, count in self.protocol:
            if kind not in TABLE2 or target not in self.target_y_m or count < 0:
                raise PuckappError(f"protocol entry ({kind}, {target}, {count}) is not a shot type, a "
                                   f"target of the study and a count")
        if not (math.isfinite(self.noise_mm) and 0 <= self.noise_mm <= 5):
            raise PuckappError(f"marker noise must be between 0 and 5 mm, got {self.noise_mm!r}")
        if self.fmt not in (*FORMATS, "mixed"):
            raise PuckappError(f"format must be one of {', '.join(FORMATS)}, mixed; got {self.fmt!r}")
        for name, y in self.target_y_m.items():
            if not (math.isfinite(y) and 3.0 <= y <= 20.0):
                raise PuckappError(f"target {name!r} must be 3-20 m from the release line, got {y!r}")

    def offset(self, target: str) -> tuple[float, float, float]:
        """Target centre minus reference marker (Appendix C vector c), m."""
        centre = (0.0, self.target_y_m[target], self.target_height_m)
        return tuple(round(c - r, 6) for c, r in zip(centre, self.reference_position))


@dataclass(frozen=True)
class StudyResult:
    folder: Path
    manifest: dict
    n_shots: int


def _slug(text: str) -> str:
    return re.sub(r"[^a-z0-9]+", "_", text.lower()).strip("_")


def _aim(point, speed, aoa, spin, position, params) -> tuple[float, float]:
    """Elevation and azimuth whose flight (puckapp's model, close to the truth) passes `point`."""
    dy = point[1] - position[1]
    elev = math.degrees(math.atan2(point[2] - position[2] + 0.15, dy))
    azim = math.degrees(math.atan2(point[0] - position[0], dy))
    for _ in range(3):
        f = simulate(launch_from_angles(speed, elev, azim, aoa, spin, position), params,
                     Stop(plane_y=float(point[1])))
        elev += math.degrees(math.atan2(point[2] - f.position[2], dy))
        azim += math.degrees(math.atan2(point[0] - f.position[0], dy))
    return elev, azim


def _spun(launch: LaunchState, phase: float) -> LaunchState:
    """The same launch with the puck turned by `phase` about its face normal (where the markers and
    any wobble start is arbitrary on the ice)."""
    rot = Rotation.from_rotvec(phase * launch.normal) * Rotation.from_quat(launch.orientation)
    return LaunchState(launch.position, launch.velocity, tuple(map(float, rot.as_quat())), launch.omega)


def _draw(rng, kind: str, hand: str) -> tuple[float, float, float]:
    (vm, vs), (sm, ss), (am, asd) = TABLE2[kind]
    speed = float(np.clip(rng.normal(vm, vs), 20.0, 40.0))
    spin = float(np.clip(rng.normal(sm, ss), 10.0, 40.0)) * (1.0 if hand == "L" else -1.0)
    aoa = float(np.clip(rng.normal(am, asd), 6.0, 38.0))
    return speed, spin, aoa


def make_study(folder: str | Path, spec: StudySpec = StudySpec()) -> StudyResult:
    """Write the study's captures, study.json and commands.sh into `folder` (new or empty)."""
    out = Path(folder)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise PuckappError(f"{out}: the study folder must be new or empty")
    out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(spec.seed)
    truth = spec.truth
    aim_params = ModelParams(cl_scale=truth.lift_factor, cd_scale=truth.drag_factor, magnus=True,
                             magnus_k=truth.magnus_k)
    day0 = date.fromisoformat(spec.start_date)
    sessions, all_equiv = [], []
    formats = list(FORMATS) if spec.fmt == "mixed" else [spec.fmt]
    k = 0
    for s_index in range(spec.n_sessions):
        name = SESSION_NAMES[s_index]
        t_c, rh, p_pa = CONDITIONS[s_index % len(CONDITIONS)]
        rho = air_density(t_c, rh, p_pa)
        plan = []
        for player in spec.players:
            for kind, target, count in spec.protocol:
                for rep in range(count):
                    speed, spin, aoa = _draw(rng, kind, player.hand)
                    position = (float(rng.normal(0.0, 0.15)), float(rng.normal(0.0, 0.25)),
                                DEFAULT_POSITION[2])
                    point = (player.bias_m[0] + rng.normal(0.0, player.spread_m[0]),
                             spec.target_y_m[target],
                             spec.target_height_m + player.bias_m[1] + rng.normal(0.0, player.spread_m[1]))
                    elev, azim = _aim(point, speed, aoa, spin, position, aim_params.with_(rho=rho))
                    launch = _spun(launch_from_angles(speed, elev, azim, aoa, spin, position),
                                   float(rng.uniform(0.0, 2 * math.pi)))
                    launch = _with_wobble(launch, float(abs(rng.normal(0.0, spec.wobble_deg))), aim_params)
                    plan.append(dict(player=player, kind=kind, target=target, rep=rep, launch=launch,
                                     speed=speed, spin=spin, aoa=aoa, elev=elev, azim=azim,
                                     noise=spec.noise_mm * 1e-3 * float(rng.uniform(0.7, 1.3)),
                                     gap=bool(rng.random() < 0.25), gap_row=int(rng.integers(-20, 20)),
                                     gap_marker=int(rng.integers(0, 3)), seed=int(rng.integers(2**31))))
        t_end = max(1.2 * (spec.target_y_m[p["target"]] - p["launch"].position[1]) / p["launch"].velocity[1]
                    for p in plan) + 0.1
        flights = fly_truth([p["launch"] for p in plan], truth, rho, t_end)
        plane_t = np.full(len(plan), np.nan)
        shots = []
        for i, p in enumerate(plan):
            plane_y = spec.target_y_m[p["target"]]
            hit = flights.plane_crossing(i, plane_y)
            if hit is None:
                raise PuckappError(f"study shot {i} of session {name} never reaches its target plane")
            plane_t[i] = hit[0]
            k += 1
            rel = _write_shot(out, spec, name, p, flights, i, hit, formats[k % len(formats)])
            centre = (0.0, plane_y, spec.target_height_m)
            launch = p["launch"]
            shots.append({
                "file": rel, "player": p["player"].name, "hand": p["player"].hand,
                "shot_type": p["kind"], "target": p["target"], "marker_noise_mm": p["noise"] * 1e3,
                "launch": {"speed_mps": p["speed"], "spin_rps": p["spin"], "aoa_deg": p["aoa"],
                           "elevation_deg": p["elev"], "azimuth_deg": p["azim"],
                           "position_m": list(launch.position), "velocity_mps": list(launch.velocity),
                           "orientation_xyzw": list(launch.orientation), "omega_radps": list(launch.omega)},
                "truth_at_plane": {"x_cm": float((hit[1][0] - centre[0]) * 100),
                                   "z_cm": float((hit[1][2] - centre[2]) * 100),
                                   "time_s": float(hit[0])},
            })
        equiv = equivalent_scales(flights, truth, np.full(len(plan), rho), plane_t)
        all_equiv.append((len(plan), equiv))
        sessions.append({"name": name, "date": (day0 + timedelta(days=28 * s_index)).isoformat(),
                         "temperature": t_c, "humidity": rh, "pressure": p_pa, "air_density": rho,
                         "equivalent_parameters": equiv, "shots": shots})
    total = sum(n for n, _ in all_equiv)
    pooled = {key: float(sum(n * e[key] for n, e in all_equiv) / total) for key in all_equiv[0][1]}
    manifest = {
        "kind": "puckapp validation study",
        "description": "Synthetic validation sessions: captures of the first ~3 m and of the target "
                       "zone, flown by an independent 6-DOF truth (puckapp.capture.truth), not "
                       "puckapp's model.",
        "seed": spec.seed, "facility": f"Synthetic validation study (seed {spec.seed})",
        "reference_marker": REFERENCE_LABEL, "reference_position_m": list(spec.reference_position),
        "rate_hz": spec.rate_hz, "noise_mm": spec.noise_mm,
        "targets": [{"name": t, "offset": list(spec.offset(t)), "plane_y_m": y,
                     "diameter": spec.target_diameter_m, "height": spec.target_height_m}
                    for t, y in spec.target_y_m.items()],
        "players": [{"name": p.name, "hand": p.hand} for p in spec.players],
        "truth": truth.to_json(),
        "equivalent_parameters": pooled,
        "sessions": sessions,
    }
    (out / "study.json").write_text(json.dumps(manifest, indent=1) + "\n")
    (out / "commands.sh").write_text(load_commands(manifest, out))
    return StudyResult(out, manifest, total)


def _write_shot(out: Path, spec: StudySpec, session: str, p: dict, flights, i: int, hit, fmt_key: str) -> str:
    """Sample the truth at the capture's frames, render the markers, write the file; returns its path."""
    rate = spec.rate_hz
    dt = 1.0 / rate
    n_pre = int(round(0.25 * rate))
    t_hit = hit[0]
    n_after = int(math.ceil((t_hit + 0.06) * rate))
    times = np.arange(n_after + 1) * dt
    com_f, quat_f = pose(flights.state_of(i, times))
    launch = p["launch"]
    com = np.vstack([np.zeros((n_pre, 3)), com_f])
    quat = np.vstack([np.zeros((n_pre, 4)), quat_f])
    com[:n_pre], quat[:n_pre] = pre_release_poses(launch, n_pre, dt, 0.25, 0.3)
    plane_y = spec.target_y_m[p["target"]]
    before, after = spec.target_view_m
    seen = np.ones(len(com), bool)
    flight = np.arange(len(com)) >= n_pre
    t_rel = (np.arange(len(com)) - n_pre) * dt
    in_first = t_rel <= spec.first_view_s
    in_target = (com[:, 1] >= plane_y - before) & (com[:, 1] <= plane_y + after)
    seen[flight] = (in_first | in_target)[flight]
    gaps = ((p["gap_marker"], p["gap_row"], 2),) if p["gap"] else ()
    rng = np.random.default_rng(p["seed"])
    fmt = FORMATS[fmt_key]
    capture, _ = render_capture(com, quat, seen, rng, noise_m=p["noise"], n_pre=n_pre, gaps=gaps,
                                statics={REFERENCE_LABEL: spec.reference_position},
                                puck_labels=PUCK_LABELS, rate_hz=rate, fmt=fmt)
    folder = Path(f"session_{session}") / _slug(p["player"].name) / f"{p['kind']}_{p['target']}"
    (out / folder).mkdir(parents=True, exist_ok=True)
    rel = folder / f"{p['rep'] + 1:02d}.{EXTENSIONS[fmt]}"
    write_capture(capture, out / rel, fmt, units="mm")
    return rel.as_posix()


def groups(manifest: dict, session: dict) -> dict[tuple[str, str, str], str]:
    """(player, shot type, target) -> the folder holding those captures, for one session."""
    out: dict[tuple[str, str, str], str] = {}
    for shot in session["shots"]:
        out.setdefault((shot["player"], shot["shot_type"], shot["target"]), str(Path(shot["file"]).parent))
    return out


def session_new_args(manifest: dict, session: dict) -> list[str]:
    """The `puckapp session new` arguments of one study session."""
    args = ["session", "new", "--date", session["date"], "--facility", manifest["facility"],
            "--temperature", f"{session['temperature']:g}", "--humidity", f"{session['humidity']:g}",
            "--pressure", f"{session['pressure']:g}", "--reference-marker", manifest["reference_marker"]]
    for t in manifest["targets"]:
        args += ["--target", f"{t['name']}:" + ",".join(f"{v:g}" for v in t["offset"])]
    return args


def load_commands(manifest: dict, folder: Path) -> str:
    """A shell script with the plain `puckapp` commands that load the study (players, sessions, import)."""
    q = shlex.quote
    lines = ["#!/bin/sh", "# Load this synthetic validation study with the ordinary puckapp commands.",
             "# Data directory: $PUCKAPP_DATA (or pass --data DIR to each command).",
             "# (`puckapp study load DIR` does the same in one step.)", "set -e",
             f'cd "$(dirname "$0")"', ""]
    for p in manifest["players"]:
        lines.append(f"puckapp player add {q(p['name'])} --hand {p['hand']}")
    lines.append("")
    for s in manifest["sessions"]:
        var = f"SESSION_{s['name']}"
        new = " ".join(q(a) for a in session_new_args(manifest, s))
        lines.append(f"{var}=$(puckapp {new} --json | python3 -c "
                     f"'import json, sys; print(json.load(sys.stdin)[\"id\"])')")
        for (player, kind, target), sub in groups(manifest, s).items():
            lines.append(f"puckapp import {q(sub)} --session \"${var}\" --player {q(player)} "
                         f"--shot-type {kind} --target {target}")
        lines.append("")
    names = " ".join(f"--session \"$SESSION_{s['name']}\"" for s in manifest["sessions"][:1])
    lines.append(f"echo \"calibrate on session {manifest['sessions'][0]['name']}: puckapp calibrate "
                 f"{names} --name study\"")
    return "\n".join(lines) + "\n"


def read_manifest(folder: str | Path) -> dict:
    """study.json of a study folder (PuckappError naming the file when it is missing or damaged)."""
    path = Path(folder) / "study.json"
    try:
        manifest = json.loads(path.read_text())
    except FileNotFoundError:
        raise PuckappError(f"{path}: no study manifest (make one with: puckapp study make DIR)") from None
    except (OSError, ValueError) as exc:
        raise PuckappError(f"{path}: cannot read the study manifest ({exc})") from None
    for key in ("players", "sessions", "targets", "reference_marker"):
        if key not in manifest:
            raise PuckappError(f"{path}: study manifest has no '{key}'")
    return manifest


__all__ = ["StudyPlayer", "StudySpec", "StudyResult", "DEFAULT_PLAYERS", "DEFAULT_PROTOCOL",
           "make_study", "read_manifest", "groups", "session_new_args", "load_commands"]
