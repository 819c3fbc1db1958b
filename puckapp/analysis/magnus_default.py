"""How the default Magnus coefficient was chosen: reproduce the thesis's lateral bias (section 5.2).

The thesis's model sat 1.46 cm right of the measured position for left-handed shooters and 1.78 cm
left for right-handed ones. Its model had no side force, so the real pucks went that far further left
(right) *than the thesis's model flew them*. What Magnus must supply in puckapp is therefore measured
from a baseline: the flight of the thesis's own model, not puckapp's no-Magnus flight, because
puckapp's gyroscopic model already drifts (+0.43 / -0.38 cm at the thesis's mix of 6 m and 10 m
shots) as the pitch moment precesses the spin axis and tilts the lift.

Baselines (`BASELINES`):
- "thesis-eq1" (the default, and the one the shipped k comes from): the thesis's eq. 1 as written,
  dw/dt = I^-1 tau (analysis.thesis_model). It precesses too, at I_z / I_x ~ 1.74 times the rigid
  body's rate, so it drifted further than puckapp does;
- "no-precession": a model whose face normal does not turn at all (puckapp with C_M = 0).

Fit: for each hand the shift s_h that Magnus makes per unit k (mean over a launch set drawn from
Table 2, evaluated like the thesis: 222 near shots at 6 m and 59 far shots at 10 m) and the target
T_h = (E_baseline - E_puckapp, no Magnus) + (M - E_thesis). The Magnus force is antisymmetric in the
hand, so k = (T_R - T_L) / (s_R - s_L), and the symmetric rest (T_L + T_R - k (s_L + s_R)) / 2 is a
sideways offset of the thesis's setup that no spin can make. The standard error of k comes from the
thesis's per-hand bias estimates (SD 4.7 / 4.5 cm, ~189 / ~94 shots: six of nine players
left-handed, 283 shots).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from puckapp.analysis.sensitivity import impacts
from puckapp.physics import ModelParams, launches_to_arrays
from puckapp.physics.launchset import P_LEFT, draw_shots

THESIS_BIAS_CM = {"L": -1.46, "R": 1.78}  # M - E of the thesis's model, x, by hand (section 5.2)
THESIS_BIAS_SD_CM = {"L": 4.7, "R": 4.5}  # SD of D_x by hand (section 5.2)
THESIS_N_SHOTS = 283
BASELINES = ("thesis-eq1", "no-precession")


@dataclass(frozen=True)
class MagnusFit:
    k: float
    k_se: float  # 1 sigma, from the thesis's per-hand bias uncertainty
    baseline: str
    shift_per_k_cm: dict[str, float]  # mean lateral shift per unit k, by hand
    baseline_drift_cm: dict[str, float]  # E_baseline - E_puckapp(no Magnus), x, by hand
    target_cm: dict[str, float]  # the shift Magnus must supply, by hand
    offset_cm: float  # symmetric rest of M - E (both hands): a sideways offset of the thesis's setup

    def shift_cm(self, hand: str) -> float:
        return self.k * self.shift_per_k_cm[hand]

    def predicted_bias_cm(self, hand: str) -> float:
        """The thesis's model error E - M this k implies for one hand (to compare with 5.2)."""
        return self.baseline_drift_cm[hand] - self.shift_cm(hand) - self.offset_cm


def _baseline_x(baseline: str, arrays, base: ModelParams, distance: float):
    if baseline == "thesis-eq1":
        from puckapp.analysis.thesis_model import thesis_impacts

        xz, ok = thesis_impacts(arrays, base.with_(magnus=False), distance)
        return xz[:, 0], ok
    if baseline == "no-precession":
        xz, ok = impacts(arrays, base.with_(magnus=False, cm_scale=0.0), distance)
        return xz[:, 0], ok
    raise ValueError(f"baseline must be one of {', '.join(BASELINES)}, not {baseline!r}")


def fit_magnus_k(n_near: int = 222, n_far: int = 59, seed: int = 2019, base: ModelParams | None = None,
                 baseline: str = "thesis-eq1") -> MagnusFit:
    """k such that puckapp with Magnus reproduces, by hand, the thesis's lateral bias against `baseline`."""
    base = base or ModelParams()
    shots = draw_shots(n_near + n_far, seed)
    per_k: dict[str, list[np.ndarray]] = {"L": [], "R": []}
    drift: dict[str, list[np.ndarray]] = {"L": [], "R": []}
    for dist, group in ((6.0, shots[:n_near]), (10.0, shots[n_near:])):
        arrays = launches_to_arrays([s.launch for s in group])
        off, ok_off = impacts(arrays, base.with_(magnus=False), dist)
        on, ok_on = impacts(arrays, base.with_(magnus=True, magnus_k=1.0), dist)
        ref, ok_ref = _baseline_x(baseline, arrays, base, dist)
        hands = np.array([s.hand for s in group])
        for h in per_k:
            m = ok_off & ok_on & ok_ref & (hands == h)
            per_k[h].append((on - off)[m, 0] * 100.0)
            drift[h].append((ref - off[:, 0])[m] * 100.0)
    s = {h: float(np.concatenate(v).mean()) for h, v in per_k.items()}
    d = {h: float(np.concatenate(v).mean()) for h, v in drift.items()}
    target = {h: d[h] + THESIS_BIAS_CM[h] for h in s}
    k = (target["R"] - target["L"]) / (s["R"] - s["L"])
    offset = 0.5 * (target["L"] + target["R"] - k * (s["L"] + s["R"]))
    n_l = THESIS_N_SHOTS * P_LEFT
    se_l = THESIS_BIAS_SD_CM["L"] / math.sqrt(n_l)
    se_r = THESIS_BIAS_SD_CM["R"] / math.sqrt(THESIS_N_SHOTS - n_l)
    k_se = math.hypot(se_l, se_r) / abs(s["R"] - s["L"])
    return MagnusFit(float(k), float(k_se), baseline, s, d, target, float(offset))
