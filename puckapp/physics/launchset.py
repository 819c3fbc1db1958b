"""Launch states drawn from the thesis's measured shot parameters (Table 2), for studies and bench.

Table 2 gives speed, spin and angle of attack per shot type; elevation and azimuth are not tabulated,
so they are drawn to match the measured positions at the evaluation planes (M_z 0.61 +/- 0.23 m,
M_x 0.02 +/- 0.34 m at 6-10 m): elevation N(7, 2.2) deg, azimuth N(0, 2.8) deg. Six of the nine
players were left-handed (spin +), three right-handed (spin -); 182 wrist and 101 slap shots.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from puckapp.physics.model import DEFAULT_POSITION, LaunchState, launch_from_angles

# (speed mean, sd m/s), (spin mean, sd rev/s), (aoa mean, sd deg) from Table 2.
TABLE2 = {
    "slap": ((31.4, 3.4), (26.8, 4.6), (20.2, 6.0)),
    "wrist": ((29.0, 3.4), (21.6, 4.1), (21.5, 7.7)),
}
P_WRIST = 182 / 283
P_LEFT = 6 / 9
ELEVATION = (7.0, 2.2)
AZIMUTH = (0.0, 2.8)


@dataclass(frozen=True)
class DrawnShot:
    """One drawn shot: its parameters and launch state."""

    shot_type: str
    hand: str
    speed: float
    elevation_deg: float
    azimuth_deg: float
    aoa_deg: float
    spin_rps: float
    launch: LaunchState


def draw_shots(n: int, seed: int = 2019) -> list[DrawnShot]:
    """n shots from the Table 2 distributions (fixed seed: the same set every run)."""
    rng = np.random.default_rng(seed)
    shots = []
    for _ in range(n):
        kind = "wrist" if rng.random() < P_WRIST else "slap"
        hand = "L" if rng.random() < P_LEFT else "R"
        (vm, vs), (sm, ss), (am, asd) = TABLE2[kind]
        speed = float(np.clip(rng.normal(vm, vs), 15.0, 45.0))
        spin = float(np.clip(rng.normal(sm, ss), 5.0, 45.0)) * (1 if hand == "L" else -1)
        aoa = float(np.clip(rng.normal(am, asd), -10.0, 60.0))
        elev = float(np.clip(rng.normal(*ELEVATION), 0.0, 20.0))
        azim = float(rng.normal(*AZIMUTH))
        shots.append(DrawnShot(kind, hand, speed, elev, azim, aoa, spin,
                               launch_from_angles(speed, elev, azim, aoa, spin, DEFAULT_POSITION)))
    return shots
