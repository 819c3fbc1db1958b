"""How the default Magnus coefficient was chosen: reproduce the thesis's lateral bias (section 5.2).

Without a side force the thesis's model sat 1.46 cm right of the measured position for left-handed
shooters and 1.78 cm left for right-handed ones. A Magnus force C_Y = k * advance ratio moves shots by
an amount linear in k, so k is the least-squares fit of that shift to (-1.46, +1.78) cm over a launch
set drawn from Table 2, evaluated like the thesis: 222 near shots at 6 m and 59 far shots at 10 m.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from puckapp.analysis.sensitivity import impacts
from puckapp.physics import ModelParams, launches_to_arrays
from puckapp.physics.launchset import draw_shots

THESIS_BIAS_CM = {"L": -1.46, "R": 1.78}  # shift Magnus must supply: measured - model(no Magnus)


@dataclass(frozen=True)
class MagnusFit:
    k: float
    shift_per_k_cm: dict[str, float]  # mean lateral shift per unit k, by hand

    def shift_cm(self, hand: str) -> float:
        return self.k * self.shift_per_k_cm[hand]


def fit_magnus_k(n_near: int = 222, n_far: int = 59, seed: int = 2019,
                 base: ModelParams | None = None) -> MagnusFit:
    """Least-squares k so that switching Magnus on shifts L/R shots by the thesis's lateral bias."""
    base = base or ModelParams()
    shots = draw_shots(n_near + n_far, seed)
    shifts: dict[str, list[np.ndarray]] = {"L": [], "R": []}
    for dist, group in ((6.0, shots[:n_near]), (10.0, shots[n_near:])):
        arrays = launches_to_arrays([s.launch for s in group])
        off, ok_off = impacts(arrays, base.with_(magnus=False), dist)
        on, ok_on = impacts(arrays, base.with_(magnus=True, magnus_k=1.0), dist)
        hands = np.array([s.hand for s in group])
        for h in shifts:
            m = ok_off & ok_on & (hands == h)
            shifts[h].append((on - off)[m, 0] * 100.0)
    per_k = {h: float(np.concatenate(v).mean()) for h, v in shifts.items()}
    a = np.array([per_k["L"], per_k["R"]])
    b = np.array([THESIS_BIAS_CM["L"], THESIS_BIAS_CM["R"]])
    return MagnusFit(float(a @ b / (a @ a)), per_k)
