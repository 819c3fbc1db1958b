"""Regenerate the shipped demo session (sessions/demo/) with puckapp's capture synthesiser.

Two players (one left-, one right-handed) follow the thesis protocol (Table 1: 20 wrist near,
5 wrist far, 10 slap near, 5 slap far) in two sessions four weeks apart. The "real" flights are
flown with aerodynamics *and* the Magnus force, so that puckapp's default model (no Magnus) shows a
handedness-dependent lateral bias like the thesis's. Near shots are tracked past the near target
plane (7.5 m), so measured positions exist for the validation page; far shots only for 2 m.
A few captures have a marker lost in the initial flight phase or excessive wobble, so that the
exclusion criteria show up as they would in a real session.

Run from the repository root:  python sessions/make_demo.py
"""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np

from puckapp.capture.synth import EXTENSIONS, synthesize_shot
from puckapp.capture.io import write_capture
from puckapp.physics import ModelParams, Stop, launch_from_angles, simulate

OUT = Path(__file__).with_name("demo")
FORMATS = ("vicon-csv", "c3d", "qtm-tsv")
REFERENCE = (-2.0, 1.5, 0.0)  # reference marker on the ice, 2 m left of the shooting lane
TARGETS = {"near": (0.0, 7.5, 0.76), "far": (0.0, 15.0, 0.76)}
PROTOCOL = (("wrist", "near", 20), ("wrist", "far", 5), ("slap", "near", 10), ("slap", "far", 5))
PLAYERS = (
    # name, hand, aim bias (x, z) in m, spread SD in m per session
    ("Alex Tremblay", "L", (-0.10, 0.12), (0.22, 0.16)),
    ("Sam Okafor", "R", (0.15, -0.05), (0.26, 0.20)),
)
SESSIONS = (
    {"date": "2026-11-14", "temperature": 0.4, "humidity": 41.0, "pressure": 101200.0},
    {"date": "2026-12-12", "temperature": -0.6, "humidity": 38.5, "pressure": 100850.0},
)
TRUTH = ModelParams(magnus=True)


def aim(aim_point, speed, aoa, spin, rho):
    """Elevation and azimuth whose true flight passes through aim_point (two secant iterations)."""
    params = TRUTH.with_(rho=rho)
    elev = math.degrees(math.atan2(aim_point[2] + 0.2, aim_point[1]))
    azim = math.degrees(math.atan2(aim_point[0], aim_point[1]))
    for _ in range(3):
        f = simulate(launch_from_angles(speed, elev, azim, aoa, spin), params, Stop(plane_y=aim_point[1]))
        elev += math.degrees(math.atan2(aim_point[2] - f.position[2], aim_point[1]))
        azim += math.degrees(math.atan2(aim_point[0] - f.position[0], aim_point[1]))
    return elev, azim


def main() -> None:
    from puckapp.physics import air_density

    if OUT.exists():
        shutil.rmtree(OUT)
    (OUT / "captures").mkdir(parents=True)
    rng = np.random.default_rng(20261213)
    manifest = {
        "description": "Synthetic demo session made by sessions/make_demo.py with puckapp's capture "
                       "synthesiser: two players, thesis protocol, two sessions.",
        "facility": "Demo rink (synthetic captures)",
        "reference_marker": "REF",
        "targets": [{"name": n, "offset": [round(c - r, 4) for c, r in zip(centre, REFERENCE)],
                     "diameter": 0.327, "height": 0.76} for n, centre in TARGETS.items()],
        "players": [{"name": p[0], "hand": p[1]} for p in PLAYERS],
        "sessions": [],
    }
    k = 0
    for s_index, sess in enumerate(SESSIONS):
        rho = air_density(sess["temperature"], sess["humidity"], sess["pressure"])
        shots = []
        for p_index, (name, hand, bias, spread) in enumerate(PLAYERS):
            improve = 1.0 - 0.25 * s_index  # the second session is tighter
            for kind, target, count in PROTOCOL:
                for i in range(count):
                    k += 1
                    speed = rng.normal(31.4 if kind == "slap" else 29.0, 2.5)
                    spin = rng.normal(26.8 if kind == "slap" else 21.6, 3.0) * (1 if hand == "L" else -1)
                    aoa = float(np.clip(rng.normal(20.2 if kind == "slap" else 21.5, 5.0), 5, 40))
                    centre = np.array(TARGETS[target])
                    point = centre + np.array([bias[0] * improve + rng.normal(0, spread[0] * improve), 0.0,
                                               bias[1] * improve + rng.normal(0, spread[1] * improve)])
                    elev, azim = aim(point, speed, aoa, spin, rho)
                    launch = launch_from_angles(speed, elev, azim, aoa, spin)
                    fmt = FORMATS[k % 3]
                    opts = dict(rate_hz=240.0, params=TRUTH.with_(rho=rho), noise_m=0.0005, seed=k,
                                reference_position=REFERENCE, reference_label="REF",
                                puck_labels=("puck:a", "puck:b", "puck:c"), fmt=fmt,
                                wobble_deg=float(abs(rng.normal(0, 6))))
                    if target == "near":
                        opts.update(flight_s=0.45, visible_until_y=8.0)
                    else:
                        opts.update(flight_s=0.12)
                    if i == 3 and target == "near" and kind == "wrist":
                        opts["gaps"] = ((1, 6, 12),)  # a marker lost through the initial flight phase
                    if i == 7 and target == "near" and kind == "wrist" and p_index == 1:
                        opts["wobble_deg"] = 45.0  # excessive wobble
                    syn = synthesize_shot(launch, **opts)
                    stem = f"s{s_index + 1}_{name.split()[0].lower()}_{kind}_{target}_{i + 1:02d}"
                    rel = f"captures/{stem}.{EXTENSIONS[fmt]}"
                    write_capture(syn.capture, OUT / rel, fmt, units="mm")
                    shots.append({"file": rel, "player": name, "shot_type": kind, "target": target})
        manifest["sessions"].append({**sess, "shots": shots})
    (OUT / "manifest.json").write_text(json.dumps(manifest, indent=1) + "\n")
    print(f"wrote {k} captures and {OUT / 'manifest.json'}")


if __name__ == "__main__":
    main()
