"""How often the calibration's 95 % intervals cover the truth, measured over synthetic studies.

One study seed says little about a 95 % interval: it misses 1 time in 20 by design, so a test that
checks coverage on one seed either fails by chance or was passed by choosing the seed. This module
measures it honestly instead. For each seed, a two-session study (puckapp.capture.study, flown by
the independent truth) is analysed as `puckapp import` does, session A is calibrated as
`puckapp calibrate` does, and the result is judged as the issue's done criterion is:
- coverage: does each 95 % interval contain the pseudo-true value, the same fit on the noise-free
  data of both sessions (the true launch states and true positions; docs/physics.md says why a
  truth with its own coefficient shapes has no other "true scale");
- on the hold-out session B: the MAE with the calibrated model over the MAE with the default model,
  and each hand's mean lateral error.

`puckapp study coverage` runs it and prints the figures; docs/physics.md quotes them.
"""

from __future__ import annotations

import math
import tempfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from puckapp.analysis.profile_fit import (DEFAULT_FIT, PARAM_KEYS, CalibrationRefused, CalibrationShot, _parse_fit,
                                        calibrate, model_errors, truth_shots)
from puckapp.errors import PuckappError
from puckapp.physics import ModelParams


@dataclass(frozen=True)
class StudyTrial:
    """One study: the calibration on session A, its pseudo-true reference, and the hold-out figures on B."""

    seed: int | None
    n_calibration: int
    n_holdout: int
    parameters: dict  # fitted key -> value
    ci95: dict  # fitted key -> (lo, hi)
    reference: dict  # fitted key -> pseudo-true value
    mae_before_cm: float  # session B, default model
    mae_after_cm: float  # session B, calibrated model
    bias_x_cm: dict  # session B, calibrated model, mean lateral error per hand ("L", "R")
    refused: str | None = None  # the calibration refused (then the figures above are NaN)

    @property
    def covered(self) -> dict[str, bool]:
        return {k: bool(lo <= self.reference[k] <= hi) for k, (lo, hi) in self.ci95.items()}

    @property
    def mae_ratio(self) -> float:
        return self.mae_after_cm / self.mae_before_cm if self.mae_before_cm > 0 else math.nan

    def to_json(self) -> dict:
        return {"seed": self.seed, "n_calibration": self.n_calibration, "n_holdout": self.n_holdout,
                "parameters": self.parameters, "ci95": {k: list(v) for k, v in self.ci95.items()},
                "reference": self.reference, "covered": self.covered, "mae_before_cm": self.mae_before_cm,
                "mae_after_cm": self.mae_after_cm, "mae_ratio": self.mae_ratio, "bias_x_cm": self.bias_x_cm,
                "refused": self.refused}


@dataclass(frozen=True)
class CoverageSummary:
    """Trials over several seeds and how often each interval covered (refused calibrations counted apart)."""

    trials: tuple[StudyTrial, ...]
    fitted: tuple[str, ...] = field(default=DEFAULT_FIT)

    @property
    def judged(self) -> tuple[StudyTrial, ...]:
        return tuple(t for t in self.trials if t.refused is None)

    def coverage(self) -> dict[str, tuple[int, int]]:
        """Per fitted parameter key: (intervals that covered, trials)."""
        keys = [PARAM_KEYS[n] for n in self.fitted]
        return {k: (sum(t.covered[k] for t in self.judged), len(self.judged)) for k in keys}

    def to_json(self) -> dict:
        judged = self.judged
        ratios = [t.mae_ratio for t in judged]
        bias = [max(abs(t.bias_x_cm["L"]), abs(t.bias_x_cm["R"])) for t in judged]
        return {"n_trials": len(self.trials), "n_refused": len(self.trials) - len(judged),
                "coverage": {k: {"covered": c, "trials": n, "fraction": c / n if n else None}
                             for k, (c, n) in self.coverage().items()},
                "both_covered": sum(all(t.covered.values()) for t in judged),
                "mae_ratio": {"median": float(np.median(ratios)) if ratios else None,
                              "max": max(ratios) if ratios else None,
                              "within_0.30": sum(r <= 0.30 for r in ratios)},
                "max_abs_bias_x_cm": {"median": float(np.median(bias)) if bias else None,
                                      "max": max(bias) if bias else None,
                                      "below_0.3": sum(b < 0.3 for b in bias)},
                "trials": [t.to_json() for t in self.trials]}


def study_shots(folder: str | Path, manifest: dict) -> dict[str, list[CalibrationShot]]:
    """Each session's shots analysed as `puckapp import` stores them (the session's air, the target's
    offset, the default model), as CalibrationShots with their measured position; per session name."""
    from puckapp.capture.analyze import AnalysisOptions, analyze_capture

    targets = {t["name"]: t for t in manifest["targets"]}
    out: dict[str, list[CalibrationShot]] = {}
    for s in manifest["sessions"]:
        params = ModelParams(rho=float(s["air_density"]))
        shots = []
        for sh in s["shots"]:
            t = targets[sh["target"]]
            options = AnalysisOptions(target_offset=tuple(t["offset"]), reference_marker=manifest["reference_marker"],
                                      target_diameter_m=t.get("diameter", 0.327), target_height_m=t.get("height", 0.76))
            a = analyze_capture(Path(folder) / sh["file"], options, params)
            if a.status != "ok" or a.launch is None or a.measured is None:
                continue
            c, m = a.target_centre_m, a.measured
            shots.append(CalibrationShot(a.launch.state, float(m["y_m"]),
                                         (c[0] + m["x_cm"] / 100.0, float(m["y_m"]), c[2] + m["z_cm"] / 100.0),
                                         float(s["air_density"]), sh["hand"], len(shots), None, sh["shot_type"],
                                         sh["target"]))
        out[s["name"]] = shots
    return out


def _holdout(shots: Sequence[CalibrationShot], params: ModelParams) -> tuple[float, dict]:
    """MAE (cm, mean of sqrt(Dx^2 + Dz^2)) and per-hand mean Dx (cm) of D = E - M, as `validate` gives them."""
    d, ok = model_errors(shots, lambda rho: params.with_(rho=rho))
    hands = np.array([s.hand for s in shots])
    mae = float(np.mean(np.hypot(d[ok, 0], d[ok, 1])))
    bias = {h: (float(np.mean(d[ok & (hands == h), 0])) if (ok & (hands == h)).any() else math.nan)
            for h in ("L", "R")}
    return mae, bias


def study_trial(folder: str | Path, manifest: dict, fit: Sequence[str] | str = DEFAULT_FIT, *,
                seed: int | None = None, calibrate_on: str = "A", hold_out: str = "B",
                reference: dict | None = None) -> StudyTrial:
    """Calibrate on one session of a study folder and judge it against the truth and the other session.

    reference: the pseudo-true parameters if already known (default: fitted to truth_shots here)."""
    names = _parse_fit(fit)
    keys = [PARAM_KEYS[n] for n in names]
    shots = study_shots(folder, manifest)
    if calibrate_on not in shots or hold_out not in shots:
        raise PuckappError(f"the study needs sessions {calibrate_on} and {hold_out}")
    if reference is None:
        reference = calibrate(truth_shots(manifest), names, folds=0).parameters
    nan = {h: math.nan for h in ("L", "R")}
    try:
        result = calibrate(shots[calibrate_on], names, folds=0)
    except CalibrationRefused as exc:
        return StudyTrial(seed, len(shots[calibrate_on]), len(shots[hold_out]), {}, {},
                          {k: reference[k] for k in keys}, math.nan, math.nan, nan, str(exc))
    before, _ = _holdout(shots[hold_out], ModelParams())
    after, bias = _holdout(shots[hold_out], result.model_params())
    return StudyTrial(seed, result.n_shots, len(shots[hold_out]), {k: result.parameters[k] for k in keys},
                      {k: tuple(result.ci95[k]) for k in keys}, {k: reference[k] for k in keys},
                      before, after, bias)


def measure_coverage(seeds: Sequence[int], fit: Sequence[str] | str = DEFAULT_FIT, *, noise_mm: float = 0.5,
                     progress: Callable[[StudyTrial], None] | None = None) -> CoverageSummary:
    """Make a two-session study for each seed (in a temporary folder), and run study_trial on it."""
    from puckapp.capture.study import StudySpec, make_study

    names = _parse_fit(fit)
    trials = []
    with tempfile.TemporaryDirectory(prefix="puckapp-coverage-") as tmp:
        for seed in seeds:
            study = make_study(Path(tmp) / f"seed{seed}", StudySpec(seed=int(seed), noise_mm=noise_mm))
            trial = study_trial(study.folder, study.manifest, names, seed=int(seed))
            trials.append(trial)
            if progress is not None:
                progress(trial)
    return CoverageSummary(tuple(trials), names)


__all__ = ["CoverageSummary", "StudyTrial", "measure_coverage", "study_shots", "study_trial"]
