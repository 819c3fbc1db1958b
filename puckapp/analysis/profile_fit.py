"""Calibrate the flight model to a facility's validation shots: fit coefficient scales and the Magnus k to E - M.

Pure numerics, no store: the inputs are `CalibrationShot` values (a stored launch state, the measured
position M at its evaluation plane, the air density, the shooter's hand), the output a frozen
`CalibrationResult`.

Method:
- residuals: for each shot the model error D = E - M in x and z (cm), E flown from the shot's launch
  state to M's plane with the batch integrator, all shots at once (one batch per air density; each
  shot is translated so that every plane is y = 0, which the equations of motion do not notice);
- fit: bounded robust least squares, `scipy.optimize.least_squares(loss="soft_l1")`. The robust
  scale is set from the data: a first pass with f_scale = 2 cm, then f_scale = 2 x the pass's robust
  residual SD (1.4826 MAD), at least 0.3 cm, so that good shots count as in least squares and the
  odd bad shot (a wrong marker, a deflection) counts only linearly;
- 95 % intervals: the sandwich (Huber-White) covariance of the soft_l1 M-estimator, clustered by
  shot (a shot's x and z errors share its launch), with a central-difference Jacobian at the
  solution and Student's t with n - p degrees of freedom. The sandwich stays honest when the
  model's coefficient shapes are not the truth's (a "true scale" is then the best scale for the
  shots' own angles of attack, see docs/physics.md);
- cross-validation: 5 folds stratified by hand and target; each fold is fitted on the others and its
  shots predicted, cv_mae_cm is the mean planar error of those predictions.

Refusals (`CalibrationRefused`, with a reason code): fewer than 10 usable shots; a parameter the data
cannot identify (Magnus from one handedness only, C_D from one distance, a parameter without effect,
a rank-deficient or ill-conditioned Jacobian, an interval wider than the parameter's plausible range);
a fit that does not converge or ends on a bound.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy import stats
from scipy.optimize import least_squares

from puckapp.errors import PuckappError
from puckapp.physics import LaunchState, ModelParams, Stop, simulate_batch
from puckapp.physics import params as _spec
from puckapp.physics.model import DEFAULT_MAGNUS_K

FIT_NAMES: tuple[str, ...] = _spec.FIT_NAMES  # ("cl", "cd", "cm", "magnus"), from puckapp.physics.params
# C_L and the Magnus k move the puck by centimetres at 6-10 m and are identified by a session of
# validation shots; C_D moves it by tenths of a millimetre to a few millimetres (thesis Table 5) and
# C_M hardly at all, so both are opt-in (--fit cl,cd,magnus).
DEFAULT_FIT: tuple[str, ...] = ("cl", "magnus")
PARAM_KEYS = {p.fit_name: p.name for p in _spec.FITTABLE}  # "cl" -> "cl_scale", "magnus" -> "magnus_k"
LABELS = {p.fit_name: p.label for p in _spec.FITTABLE}
BOUNDS = {p.fit_name: p.fit_bounds for p in _spec.FITTABLE}
# Widest 95 % half-interval that still counts as "identified" (beyond it the data say nothing useful).
MAX_HALF_WIDTH = {p.fit_name: p.max_half_width for p in _spec.FITTABLE}
MIN_SHOTS = 10
MIN_PER_HAND = 3
MIN_PER_DISTANCE = 3
MIN_DISTANCE_SPREAD_M = 2.0
MAX_CONDITION = 200.0  # of the column-normalised Jacobian (pairwise correlation ~0.99995)
FOLDS = 5


class CalibrationRefused(PuckappError):
    """The data cannot support the asked-for fit; `code` says why (for programs), str() for people."""

    def __init__(self, code: str, message: str) -> None:
        super().__init__(message)
        self.code = code


@dataclass(frozen=True)
class CalibrationShot:
    """One validation shot: launch state, measured position M (global, m) at y = plane_y, and its air."""

    launch: LaunchState
    plane_y: float
    measured: tuple[float, float, float]
    rho: float
    hand: str  # "L" | "R"
    shot_id: int | None = None
    session_id: int | None = None
    shot_type: str = ""
    target: str = ""

    @property
    def distance_m(self) -> float:
        return float(self.plane_y - self.launch.position[1])


def _parse_fit(fit: Sequence[str] | str) -> tuple[str, ...]:
    items = fit.split(",") if isinstance(fit, str) else list(fit)
    names = [str(s).strip().lower() for s in items if str(s).strip()]
    unknown = [s for s in names if s not in FIT_NAMES]
    if unknown or not names:
        raise PuckappError(f"--fit takes a comma list of {', '.join(FIT_NAMES)}; got {fit!r}")
    return tuple(n for n in FIT_NAMES if n in names)


def _params(base: ModelParams, names: tuple[str, ...], theta: np.ndarray, rho: float) -> ModelParams:
    kw = {"rho": rho}
    for name, value in zip(names, theta):
        kw[PARAM_KEYS[name]] = float(value)
    if "magnus" in names:
        kw["magnus"] = True
    return base.with_(**kw)


def model_errors(shots: Sequence[CalibrationShot], params_for_rho) -> tuple[np.ndarray, np.ndarray]:
    """D = E - M (n, 2) in cm (x, z) and a mask of shots whose flight reached M's plane.

    params_for_rho(rho) gives the ModelParams at one air density; shots are flown in one batch per
    density, each translated so that its plane is y = 0 (translation does not change the flight).
    """
    n = len(shots)
    d = np.full((n, 2), np.nan)
    ok = np.zeros(n, bool)
    rhos = np.array([s.rho for s in shots])
    for rho in np.unique(rhos):
        idx = np.flatnonzero(rhos == rho)
        pos = np.array([shots[i].launch.position for i in idx], float)
        pos[:, 1] -= np.array([shots[i].plane_y for i in idx])
        vel = np.array([shots[i].launch.velocity for i in idx], float)
        quat = np.array([shots[i].launch.orientation for i in idx], float)
        omega = np.array([shots[i].launch.omega for i in idx], float)
        res = simulate_batch(pos, vel, quat, omega, params=params_for_rho(float(rho)), stop=Stop(plane_y=0.0))
        m = np.array([shots[i].measured for i in idx], float)
        e = res.obs.position
        d[idx, 0] = (e[:, 0] - m[:, 0]) * 100.0
        d[idx, 1] = (e[:, 2] - m[:, 2]) * 100.0
        ok[idx] = np.array([s == "plane" for s in res.stopped_by])
    return d, ok


@dataclass(frozen=True)
class FitStats:
    """Model-error summary of a set of shots under one parameter set (cm)."""

    n: int
    mae_x_cm: float
    mae_z_cm: float
    mae_cm: float  # mean planar error sqrt(Dx^2 + Dz^2), Table 3's "total"
    bias_x_cm: dict[str, float]  # mean Dx by hand
    bias_z_cm: float

    def to_json(self) -> dict:
        return {"n": self.n, "mae_x_cm": self.mae_x_cm, "mae_z_cm": self.mae_z_cm, "mae_cm": self.mae_cm,
                "bias_x_cm": dict(self.bias_x_cm), "bias_z_cm": self.bias_z_cm}


def error_stats(d: np.ndarray, hands: Sequence[str]) -> FitStats:
    hands = np.asarray(hands)
    bias = {h: (float(np.mean(d[hands == h, 0])) if np.any(hands == h) else math.nan) for h in ("L", "R")}
    return FitStats(len(d), float(np.mean(np.abs(d[:, 0]))), float(np.mean(np.abs(d[:, 1]))),
                    float(np.mean(np.hypot(d[:, 0], d[:, 1]))), bias, float(np.mean(d[:, 1])))


@dataclass(frozen=True)
class CalibrationResult:
    """A fitted model profile and how well it fits (the issue's JSON keys plus diagnostics)."""

    name: str
    n_shots: int
    fitted: tuple[str, ...]
    parameters: dict  # cl_scale, cd_scale, cm_scale, magnus, magnus_k
    ci95: dict  # same keys; [lo, hi] for fitted parameters, None otherwise
    std_error: dict
    dof: dict  # effective degrees of freedom of each interval
    mae_before_cm: float
    mae_after_cm: float
    cv_mae_cm: float
    before: FitStats
    after: FitStats
    correlation: tuple[tuple[float, ...], ...]
    condition_number: float
    f_scale_cm: float
    evaluations: int
    shot_ids: tuple[int, ...] = ()
    session_ids: tuple[int, ...] = ()
    excluded: tuple[str, ...] = field(default=())  # why a shot was left out

    def model_params(self, base: ModelParams | None = None) -> ModelParams:
        """The flight model this profile stands for (at the base's air density)."""
        p = self.parameters
        return (base or ModelParams()).with_(**_spec.check_values(p, _spec.PROFILE_KEYS, "profile parameter"))

    def to_json(self) -> dict:
        return {"name": self.name, "n_shots": self.n_shots, "parameters": dict(self.parameters),
                "ci95": {k: (list(v) if v is not None else None) for k, v in self.ci95.items()},
                "mae_before_cm": self.mae_before_cm, "mae_after_cm": self.mae_after_cm,
                "cv_mae_cm": self.cv_mae_cm, "fitted": list(self.fitted),
                "std_error": dict(self.std_error), "dof": dict(self.dof), "before": self.before.to_json(),
                "after": self.after.to_json(), "correlation": [list(r) for r in self.correlation],
                "condition_number": self.condition_number, "f_scale_cm": self.f_scale_cm,
                "evaluations": self.evaluations, "shot_ids": list(self.shot_ids),
                "session_ids": list(self.session_ids), "excluded": list(self.excluded)}


# ------------------------------------------------------------------------------------------ checks

def usable_shots(shots: Sequence[CalibrationShot], base: ModelParams) -> tuple[list[CalibrationShot], list[str]]:
    """The shots whose base-model flight reaches the measured plane (and why the others are left out)."""
    keep, why = [], []
    ahead = [s for s in shots if s.distance_m > 0.5]
    for s in shots:
        if s.distance_m <= 0.5:
            why.append(f"shot {s.shot_id}: measured plane is not ahead of the launch position")
    if not ahead:
        return [], why
    _, ok = model_errors(ahead, lambda rho: base.with_(rho=rho))
    for s, good in zip(ahead, ok):
        if good:
            keep.append(s)
        else:
            why.append(f"shot {s.shot_id}: the model's puck stops before the measured plane")
    return keep, why


def check_design(shots: Sequence[CalibrationShot], names: tuple[str, ...]) -> None:
    """Refuse fits the shots cannot support before any fitting (count, hands, distances)."""
    n = len(shots)
    if n < MIN_SHOTS:
        raise CalibrationRefused(
            "too_few_shots", f"only {n} usable shot(s) with a measured position; calibration needs at "
                             f"least {MIN_SHOTS} (record more validation shots, see docs/physics.md)")
    p = len(names)
    if n - p < 2:
        raise CalibrationRefused("too_few_shots", f"{n} shots cannot fit {p} parameters")
    hands = [s.hand for s in shots]
    if "magnus" in names:
        n_l, n_r = hands.count("L"), hands.count("R")
        if min(n_l, n_r) < MIN_PER_HAND:
            raise CalibrationRefused(
                "magnus_one_hand",
                f"cannot identify the Magnus k: it needs left- and right-handed shots (at least "
                f"{MIN_PER_HAND} of each), found {n_l} left and {n_r} right. With one hand only, the "
                f"Magnus push cannot be told from a sideways offset of the setup; add shots of the other "
                f"hand or leave magnus out (--fit {','.join(x for x in names if x != 'magnus') or 'cl'})")
    if "cd" in names:
        dist = np.sort([s.distance_m for s in shots])
        gaps = np.diff(dist)
        j = int(np.argmax(gaps))
        near, far = dist[: j + 1], dist[j + 1:]
        if min(near.size, far.size) < MIN_PER_DISTANCE or far.mean() - near.mean() < MIN_DISTANCE_SPREAD_M:
            raise CalibrationRefused(
                "cd_one_distance",
                f"cannot identify the C_D scale: it needs shots at two distances at least "
                f"{MIN_DISTANCE_SPREAD_M:g} m apart (at least {MIN_PER_DISTANCE} at each); these shots "
                f"were measured {dist[0]:.1f}-{dist[-1]:.1f} m from launch. At one distance drag and lift "
                f"move the puck the same way; add shots at a second target or leave cd out "
                f"(--fit {','.join(x for x in names if x != 'cd') or 'cl'})")


def _identifiability(jac: np.ndarray, names: tuple[str, ...]) -> float:
    """Condition number of the column-normalised Jacobian; refuses a parameter without effect or a
    rank-deficient / ill-conditioned design, naming the parameters involved."""
    norms = np.linalg.norm(jac, axis=0)
    scale = np.sqrt(jac.shape[0])
    for name, nrm in zip(names, norms):
        if not np.isfinite(nrm) or nrm < 1e-6 * scale:
            raise CalibrationRefused(
                "not_identifiable", f"cannot identify the {LABELS[name]}: changing it does not move "
                                    f"these shots' predicted positions")
    if len(names) == 1:
        return 1.0
    unit = jac / norms
    _, sv, vt = np.linalg.svd(unit, full_matrices=False)
    cond = float(sv[0] / sv[-1]) if sv[-1] > 0 else math.inf
    if cond > MAX_CONDITION:
        weak = vt[-1]
        involved = [names[i] for i in np.argsort(-np.abs(weak)) if abs(weak[i]) > 0.3]
        raise CalibrationRefused(
            "ill_conditioned",
            f"cannot identify {' and '.join(LABELS[n] for n in involved)} separately from these shots "
            f"(their effects on the predicted positions are nearly the same: condition number "
            f"{cond:.0f}); fit fewer parameters, e.g. --fit "
            f"{','.join(n for n in names if n != involved[-1])}")
    return cond


# ------------------------------------------------------------------------------------------- fit

class _Problem:
    """Residuals r(theta) (2n,) in cm for least_squares, flown with the batch integrator."""

    def __init__(self, shots, names, base):
        self.shots, self.names, self.base = list(shots), names, base
        self.evaluations = 0

    def errors(self, theta) -> tuple[np.ndarray, np.ndarray]:
        self.evaluations += 1
        return model_errors(self.shots, lambda rho: _params(self.base, self.names, theta, rho))

    def __call__(self, theta) -> np.ndarray:
        d, ok = self.errors(theta)
        d = np.where(ok[:, None], d, np.nan_to_num(d, nan=0.0))  # a stopped flight keeps its last value
        return d.ravel()


def _start(names, base) -> np.ndarray:
    start = {n: getattr(base, PARAM_KEYS[n]) for n in names}
    if "magnus" in start and not start["magnus"] > 0:
        start["magnus"] = DEFAULT_MAGNUS_K
    lo, hi = _bounds(names)
    return np.clip(np.array([start[n] for n in names], float), lo + 1e-6, hi - 1e-6)


def _bounds(names) -> tuple[np.ndarray, np.ndarray]:
    return (np.array([BOUNDS[n][0] for n in names]), np.array([BOUNDS[n][1] for n in names]))


def _solve(problem: _Problem, theta0: np.ndarray, f_scale: float, max_nfev: int = 60):
    lo, hi = _bounds(problem.names)
    return least_squares(problem, theta0, bounds=(lo, hi), loss="soft_l1", f_scale=f_scale,
                         diff_step=1e-2, x_scale="jac", xtol=1e-6, ftol=1e-8, gtol=1e-8,
                         max_nfev=max_nfev)


def _robust_sd(r: np.ndarray) -> float:
    return float(1.4826 * np.median(np.abs(r - np.median(r))))


def _jacobian(problem: _Problem, theta: np.ndarray) -> np.ndarray:
    """Central-difference Jacobian of the residuals (2n, p)."""
    lo, hi = _bounds(problem.names)
    cols = []
    for j in range(len(theta)):
        h = 0.02 * max(abs(theta[j]), 0.1)
        a, b = theta.copy(), theta.copy()
        a[j] = max(lo[j], theta[j] - h)
        b[j] = min(hi[j], theta[j] + h)
        cols.append((problem(b) - problem(a)) / (b[j] - a[j]))
    return np.column_stack(cols)


def _sandwich(jac: np.ndarray, r: np.ndarray, f_scale: float, n_shots: int) -> tuple[np.ndarray, np.ndarray]:
    """Cluster-robust covariance of the soft_l1 M-estimator (clusters = shots) and, per parameter, the
    effective degrees of freedom of its variance estimate.

    Covariance: the larger (per parameter) of the sandwich A^-1 B A^-1 n/(n - p) and the
    leave-one-shot-out jackknife of the one-step estimates -(A - A_i)^-1 g_i (the cluster "CR3"
    form, which does not shrink when a few influential shots carry the fit). Degrees of freedom:
    Satterthwaite's (sum_i c_i^2)^2 / sum_i c_i^4 over the shots' influences c_i. A parameter that
    rests on a handful of shots (the far ones, for the Magnus k) gets few degrees of freedom and so a
    wider Student-t interval than n - p would give.
    """
    z = (r / f_scale) ** 2
    psi = r / np.sqrt(1.0 + z)  # d/dr of f^2 rho(z)/2 for rho = soft_l1
    dpsi = (1.0 + z) ** -1.5
    p = jac.shape[1]
    jw = dpsi[:, None] * jac
    a = jac.T @ jw
    g = (jac * psi[:, None]).reshape(n_shots, 2, p).sum(axis=1)  # per-shot score
    a_inv = np.linalg.pinv(a)
    hc1 = a_inv @ (g.T @ g) @ a_inv * n_shots / max(n_shots - p, 1)
    jr = jac.reshape(n_shots, 2, p)
    wr = jw.reshape(n_shots, 2, p)
    delta = np.array([np.linalg.pinv(a - jr[i].T @ wr[i]) @ g[i] for i in range(n_shots)])
    delta -= delta.mean(axis=0)
    jack = (n_shots - 1) / n_shots * delta.T @ delta
    sd_j = np.sqrt(np.clip(np.diag(jack), 0.0, None))
    sd = np.maximum(sd_j, np.sqrt(np.clip(np.diag(hc1), 0.0, None)))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = np.where(np.outer(sd_j, sd_j) > 0, jack / np.outer(sd_j, sd_j), np.eye(p))
        c2 = delta**2
        dof = np.sum(c2, axis=0) ** 2 / np.sum(c2**2, axis=0)
    dof = np.clip(np.nan_to_num(dof, nan=1.0), 1.0, max(n_shots - p, 1))
    return corr * np.outer(sd, sd), dof


def _folds(shots: Sequence[CalibrationShot], k: int) -> np.ndarray:
    """Fold index per shot, stratified by hand and target (round robin within each stratum)."""
    order = sorted(range(len(shots)), key=lambda i: (shots[i].hand, shots[i].target,
                                                     shots[i].distance_m, i))
    fold = np.empty(len(shots), int)
    for j, i in enumerate(order):
        fold[i] = j % k
    return fold


def calibrate(shots: Sequence[CalibrationShot], fit: Sequence[str] | str = DEFAULT_FIT, *,
              name: str = "profile", base: ModelParams | None = None, folds: int = FOLDS,
              progress: Callable[[float, str], None] | None = None) -> CalibrationResult:
    """Fit the named parameters (cl, cd, cm, magnus) to the shots' model errors; refuses what the data
    cannot support (CalibrationRefused). progress(fraction, what) is told each stage (for a UI)."""
    def step(fraction: float, what: str) -> None:
        if progress is not None:
            progress(fraction, what)

    names = _parse_fit(fit)
    base = (base or ModelParams()).with_(magnus=False)
    step(0.0, f"checking {len(shots)} shot(s)")
    usable, excluded = usable_shots(shots, base)
    check_design(usable, names)
    step(0.05, f"fitting {len(usable)} shot(s)")
    problem = _Problem(usable, names, base)
    hands = [s.hand for s in usable]
    before = error_stats(_errors_base(usable, base), hands)

    theta0 = _start(names, base)
    _identifiability(_jacobian(problem, theta0), names)  # refuse a hopeless design before fitting
    first = _solve(problem, theta0, 2.0)
    step(0.3, "robust re-fit")
    f_scale = max(0.3, 2.0 * _robust_sd(first.fun))
    res = _solve(problem, first.x, f_scale)
    step(0.45, "intervals")
    if not res.success or res.status <= 0:
        raise CalibrationRefused("no_convergence",
                                 f"the fit did not converge ({res.message.rstrip('.')}; "
                                 f"{res.nfev} evaluations); check the shots or fit fewer parameters")
    theta = res.x
    lo, hi = _bounds(names)
    at_bound = [n for n, t, a, b in zip(names, theta, lo, hi) if t <= a + 1e-4 * (b - a) or t >= b - 1e-4 * (b - a)]
    if at_bound:
        n0 = at_bound[0]
        raise CalibrationRefused(
            "no_convergence", f"the fit did not converge to a plausible value: the {LABELS[n0]} ran to its "
                              f"limit {BOUNDS[n0][0] if theta[names.index(n0)] <= lo[names.index(n0)] + 1e-3 else BOUNDS[n0][1]:g}; "
                              f"check the shots (units, target setup, player hands) or leave {n0} out")
    jac = _jacobian(problem, theta)
    cond = _identifiability(jac, names)
    r = problem(theta)
    cov, dof = _sandwich(jac, r, f_scale, len(usable))
    se = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    tqs = stats.t.ppf(0.975, dof)
    for n, s, tq in zip(names, se, tqs):
        if not np.isfinite(s) or tq * s > MAX_HALF_WIDTH[n]:
            raise CalibrationRefused(
                "not_identifiable",
                f"cannot identify the {LABELS[n]} from these shots: its 95 % interval would be "
                f"+/-{tq * s:.2f}, wider than the plausible range (+/-{MAX_HALF_WIDTH[n]:g}); record more "
                f"shots or leave {n} out")
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(se, se)
    d1 = r.reshape(-1, 2)
    after = error_stats(d1, hands)
    step(0.55, "cross-validation")
    cv = (_cross_validate(usable, names, base, f_scale, folds, theta,
                          lambda f: step(0.55 + 0.45 * f / folds, f"cross-validation fold {f} of {folds}"))
          if folds >= 2 else math.nan)
    step(1.0, "done")

    values = {k: getattr(base, k) for k in _spec.PROFILE_KEYS}
    values["magnus"] = "magnus" in names
    ci = {k: None for k in values}
    sd = {k: None for k in values}
    eff = {k: None for k in values}
    for n, t, s, tq, nu in zip(names, theta, se, tqs, dof):
        key = PARAM_KEYS[n]
        values[key] = float(t)
        ci[key] = (float(t - tq * s), float(t + tq * s))
        sd[key] = float(s)
        eff[key] = float(nu)
    return CalibrationResult(
        name=name, n_shots=len(usable), fitted=names, parameters=values, ci95=ci, std_error=sd, dof=eff,
        mae_before_cm=before.mae_cm, mae_after_cm=after.mae_cm, cv_mae_cm=cv, before=before, after=after,
        correlation=tuple(tuple(float(c) for c in row) for row in corr), condition_number=cond,
        f_scale_cm=f_scale, evaluations=problem.evaluations,
        shot_ids=tuple(s.shot_id for s in usable if s.shot_id is not None),
        session_ids=tuple(sorted({s.session_id for s in usable if s.session_id is not None})),
        excluded=tuple(excluded))


def _errors_base(shots, base) -> np.ndarray:
    d, _ = model_errors(shots, lambda rho: base.with_(rho=rho))
    return d


def _cross_validate(shots, names, base, f_scale, k, start, done=None) -> float:
    """Mean planar error (cm) of each shot predicted by the fit on the other folds (each fold's fit
    starts from `start`, the full fit, and converges to the fold's own optimum)."""
    fold = _folds(shots, k)
    err = np.full(len(shots), np.nan)
    for f in range(k):
        test = np.flatnonzero(fold == f)
        train = np.flatnonzero(fold != f)
        if not test.size or train.size <= len(names):
            continue
        sub = _Problem([shots[i] for i in train], names, base)
        res = _solve(sub, start, f_scale)
        d, _ = model_errors([shots[i] for i in test], lambda rho: _params(base, names, res.x, rho))
        err[test] = np.hypot(d[:, 0], d[:, 1])
        if done is not None:
            done(f + 1)
    return float(np.nanmean(err))


def truth_shots(manifest: dict, sessions: Sequence[str] | None = None) -> list[CalibrationShot]:
    """A synthetic study's shots (puckapp.capture.study manifest) with their true launch states (at
    release) and true positions at the target plane: the noise-free data that define what a
    calibration on that study should converge to (its pseudo-true parameters)."""
    plane = {t["name"]: t["plane_y_m"] for t in manifest["targets"]}
    height = {t["name"]: t["height"] for t in manifest["targets"]}
    out = []
    for s in manifest["sessions"]:
        if sessions and s["name"] not in sessions:
            continue
        for sh in s["shots"]:
            lau = sh["launch"]
            state = LaunchState(tuple(lau["position_m"]), tuple(lau["velocity_mps"]),
                                tuple(lau["orientation_xyzw"]), tuple(lau["omega_radps"]))
            tr, y = sh["truth_at_plane"], plane[sh["target"]]
            out.append(CalibrationShot(state, y, (tr["x_cm"] / 100.0, y, height[sh["target"]] + tr["z_cm"] / 100.0),
                                       s["air_density"], sh["hand"], len(out), None, sh["shot_type"],
                                       sh["target"]))
    return out


__all__ = ["FIT_NAMES", "DEFAULT_FIT", "CalibrationShot", "CalibrationResult", "CalibrationRefused",
           "FitStats", "calibrate", "check_design", "error_stats", "model_errors", "truth_shots",
           "usable_shots"]
