"""Sensitivity of the predicted impact to the aerodynamic coefficients (thesis 4.6, Tables 5-7)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

from puckapp.physics import ModelParams, Stop, launches_to_arrays, simulate_batch
from puckapp.physics.launchset import draw_shots

# (label, changes to the base ModelParams) in the order of Tables 5-7.
CONDITIONS: tuple[tuple[str, dict], ...] = (
    ("No forces", {"aero": False}),
    ("C_L +10%", {"cl_scale": 1.1}),
    ("C_L -10%", {"cl_scale": 0.9}),
    ("C_D +10%", {"cd_scale": 1.1}),
    ("C_D -10%", {"cd_scale": 0.9}),
    ("C_M +10%", {"cm_scale": 1.1}),
    ("C_M -10%", {"cm_scale": 0.9}),
    ("Worst case (C_L +10, C_D -10, C_M -10)", {"cl_scale": 1.1, "cd_scale": 0.9, "cm_scale": 0.9}),
)


@dataclass(frozen=True)
class Change:
    """Paired change base - altered at the plane, in cm, with its paired t-test."""

    condition: str
    mean_dz_cm: float
    sd_dz_cm: float
    t_z: float
    p_z: float
    mean_dx_cm: float
    sd_dx_cm: float
    t_x: float
    p_x: float
    n: int

    def to_json(self) -> dict:
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                for k, v in self.__dict__.items()}


@dataclass(frozen=True)
class SensitivityResult:
    distance_m: float
    n_shots: int
    n_reached: int
    changes: tuple[Change, ...]

    def to_json(self) -> dict:
        return {"distance_m": self.distance_m, "n_shots": self.n_shots, "n_reached": self.n_reached,
                "conditions": [c.to_json() for c in self.changes]}


def _paired(label: str, base: np.ndarray, alt: np.ndarray) -> Change:
    d = (base - alt) * 100.0
    n = d.shape[0]
    with np.errstate(all="ignore"):
        tz = stats.ttest_rel(base[:, 1], alt[:, 1]) if n > 1 else None
        tx = stats.ttest_rel(base[:, 0], alt[:, 0]) if n > 1 else None
    nan = float("nan")
    return Change(label, float(d[:, 1].mean()), float(d[:, 1].std(ddof=1)) if n > 1 else nan,
                  float(tz.statistic) if tz else nan, float(tz.pvalue) if tz else nan,
                  float(d[:, 0].mean()), float(d[:, 0].std(ddof=1)) if n > 1 else nan,
                  float(tx.statistic) if tx else nan, float(tx.pvalue) if tx else nan, n)


def impacts(launch_arrays, params: ModelParams, distance: float) -> tuple[np.ndarray, np.ndarray]:
    """(x, z) at the plane y = distance for each shot, and a mask of shots that reached it."""
    res = simulate_batch(*launch_arrays, params=params, stop=Stop(plane_y=distance))
    reached = np.array([s == "plane" for s in res.stopped_by])
    return res.obs.position[:, [0, 2]], reached


def run_sensitivity(n_shots: int = 283, distance: float = 6.0, base: ModelParams | None = None,
                    seed: int = 2019) -> SensitivityResult:
    """Fly the drawn launch set with the base model and each altered model; compare at the plane."""
    base = base or ModelParams()
    arrays = launches_to_arrays([s.launch for s in draw_shots(n_shots, seed)])
    e_base, ok = impacts(arrays, base, distance)
    alts = []
    for label, change in CONDITIONS:
        e_alt, ok_alt = impacts(arrays, base.with_(**change), distance)
        alts.append((label, e_alt))
        ok &= ok_alt
    changes = tuple(_paired(label, e_base[ok], e_alt[ok]) for label, e_alt in alts)
    return SensitivityResult(distance, n_shots, int(ok.sum()), changes)
