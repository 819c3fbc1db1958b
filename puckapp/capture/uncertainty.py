"""Per-shot uncertainty: marker noise from the capture itself -> launch-state covariance -> impact ellipse.

1. Marker noise: the rigid-body (Kabsch) fit residual of the initial flight phase's frames. A frame
   with k markers leaves 3k - 6 residual degrees of freedom, so sigma^2 = RSS / sum(3k - 6): the
   capture's own estimate, independent of the flight model.
2. Launch-state covariance, linearised (first order in the noise) through the launch fit of
   launch.fit_phase, in 11 coordinates: centre of mass (3), velocity (3), tilt of the face normal
   about two axes e1, e2 perpendicular to it (2), angular velocity (3, global):
   - per-frame pose errors: rotation sigma^2 (sum_j |c_j|^2 I - c_j c_j^T)^-1 in the body frame (c_j
     the centred marker positions; the standard result for least-squares point registration), centre
     of the visible markers sigma^2 / k;
   - centre of mass and velocity: the straight-line least squares over the phase (design [1, t - te]);
     the smooth orientation's tilt error moves every frame's centre by the marker height times it;
   - face normal: the mean of the frames' normals;
   - angular velocity: the slope of the accumulated frame-to-frame rotation vectors, each step's
     error J_l^-1(s) (dtheta_k+1 - S dtheta_k) with J_l the SO(3) left Jacobian of the step s.
3. Impact ellipse: the impact's Jacobian with respect to those 11 coordinates (central differences
   for velocity, tilt and angular velocity, the 16 perturbed launches flown in one batch; exact for
   the centre of mass), and Sigma_impact = J Sigma J^T (1 sigma, cm).

Not included (they are not marker noise): the model's own error, and wobble that the smooth
orientation does not follow.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from puckapp.capture.processing import PuckTrack
from puckapp.physics import LaunchState, ModelParams, Stop, simulate_batch

N_COORDS = 11
# Central-difference steps of the velocity, tilt and angular-velocity coordinates (m/s, rad, rad/s);
# small tilts and rates keep the perturbed flights from nutating, so the batch takes few steps. The
# centre-of-mass columns are exact without flights: a shift moves the crossing along the velocity.
STEPS = np.array([1e-2] * 3 + [2e-4] * 2 + [0.02] * 3)


@dataclass(frozen=True)
class LaunchCovariance:
    """Covariance (11 x 11) of the launch state in the coordinates above, with its tilt axes."""

    marker_noise_m: float
    dof: int
    e1: tuple[float, float, float]
    e2: tuple[float, float, float]
    matrix: tuple[tuple[float, ...], ...]

    @property
    def array(self) -> np.ndarray:
        return np.array(self.matrix, float)

    def to_json(self) -> dict:
        return {"marker_noise_mm": self.marker_noise_m * 1e3, "dof": self.dof, "e1": list(self.e1),
                "e2": list(self.e2), "covariance": [list(r) for r in self.matrix]}

    @classmethod
    def from_json(cls, d: dict) -> "LaunchCovariance":
        return cls(float(d["marker_noise_mm"]) / 1e3, int(d["dof"]), tuple(d["e1"]), tuple(d["e2"]),
                   tuple(tuple(float(v) for v in r) for r in d["covariance"]))


@dataclass(frozen=True)
class ImpactUncertainty:
    """1 sigma ellipse of the predicted impact (cm) and the noise it came from."""

    sigma_x_cm: float
    sigma_z_cm: float
    corr: float
    marker_noise_mm: float

    def to_json(self) -> dict:
        return {"sigma_x_cm": self.sigma_x_cm, "sigma_z_cm": self.sigma_z_cm, "corr": self.corr}


def marker_noise(points: np.ndarray, body: np.ndarray, track: PuckTrack, rows: tuple[int, int]) -> tuple[float, int]:
    """(sigma per coordinate in m, degrees of freedom) from the phase frames' rigid-body fit residual."""
    ks = np.arange(*rows)
    ks = ks[track.measured[ks]]
    vis = ~np.isnan(points[ks]).any(axis=2)  # (m, k)
    n_vis = vis.sum(axis=1)
    ks, vis, n_vis = ks[n_vis >= 3], vis[n_vis >= 3], n_vis[n_vis >= 3]
    if not ks.size:
        return math.nan, 0
    # every frame's model of all markers at once; unseen markers contribute nothing
    rot = Rotation.from_quat(track.quat[ks]).as_matrix()
    model = track.com_raw[ks][:, None, :] + np.einsum("mij,kj->mki", rot, body)
    resid = np.where(vis[:, :, None], points[ks] - model, 0.0)
    rss = float(np.sum(resid ** 2))
    dof = int(np.sum(3 * n_vis - 6))
    return (math.sqrt(rss / dof) if dof > 0 else math.nan), dof


def _left_jacobian_inv(phi: np.ndarray) -> np.ndarray:
    """SO(3) left Jacobian inverse J_l^-1(phi): log(exp(e) exp(phi)) = phi + J_l^-1(phi) e + O(e^2)."""
    theta = float(np.linalg.norm(phi))
    k = np.array([[0.0, -phi[2], phi[1]], [phi[2], 0.0, -phi[0]], [-phi[1], phi[0], 0.0]])
    if theta < 1e-6:
        return np.eye(3) - 0.5 * k
    c = 1.0 / theta**2 - (1.0 + math.cos(theta)) / (2.0 * theta * math.sin(theta))
    return np.eye(3) - 0.5 * k + c * (k @ k)


def _left_jacobian_inv_many(phi: np.ndarray) -> np.ndarray:
    """_left_jacobian_inv for rows of rotation vectors (m, 3) -> (m, 3, 3)."""
    theta = np.linalg.norm(phi, axis=1)
    k = np.zeros((len(phi), 3, 3))
    k[:, 0, 1], k[:, 0, 2], k[:, 1, 2] = -phi[:, 2], phi[:, 1], -phi[:, 0]
    k[:, 1, 0], k[:, 2, 0], k[:, 2, 1] = phi[:, 2], -phi[:, 1], phi[:, 0]
    small = theta < 1e-6
    th = np.where(small, 1.0, theta)
    c = np.where(small, 0.0, 1.0 / th**2 - (1.0 + np.cos(th)) / (2.0 * th * np.sin(th)))
    return np.eye(3) - 0.5 * k + c[:, None, None] * (k @ k)


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def launch_covariance(points: np.ndarray, body: np.ndarray, track: PuckTrack, rows: tuple[int, int],
                      orientation, sigma: float, dof: int) -> LaunchCovariance:
    """Linearised covariance of fit_phase's launch state for marker noise sigma (m)."""
    a, b = rows
    idx = np.arange(a, b)
    n_f = len(idx)
    t = track.t[idx]
    dt = t - 0.5 * (t[0] + t[-1])
    rots = Rotation.from_quat(track.quat[idx])
    s2 = sigma * sigma
    # Per-frame rotation error covariance (global) and centre-of-markers variance; the body-frame
    # part depends only on which markers a frame sees (computed once per visibility pattern).
    vis_all = ~np.isnan(points[idx]).any(axis=2)  # (n_f, k)
    inv_m: dict[bytes, np.ndarray] = {}
    body_inv = np.empty((n_f, 3, 3))
    for i in range(n_f):
        vis = vis_all[i] if vis_all[i].sum() >= 3 else np.ones(len(body), bool)
        key = vis.tobytes()
        if key not in inv_m:
            c = body[vis] - body[vis].mean(axis=0)
            inv_m[key] = np.linalg.inv(np.sum(c * c) * np.eye(3) - c.T @ c)
        body_inv[i] = inv_m[key]
    r = rots.as_matrix()
    sig_th = s2 * (r @ body_inv @ np.swapaxes(r, 1, 2))
    var_c = s2 / np.maximum(vis_all.sum(axis=1), 3)
    n = Rotation.from_quat(orientation).apply([0.0, 0.0, 1.0])
    e1 = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(n, e1)
    proj = np.vstack([e1, e2])  # tilt coordinates of a rotation vector

    # Angular velocity: slope of the accumulated steps; coefficients G_k of each frame's error.
    w = (dt - dt.mean()) / np.sum((dt - dt.mean()) ** 2)
    big_w = np.cumsum(w[::-1])[::-1][1:]  # weight of step i in the slope: sum of w[i + 1:]
    steps = rots[1:] * rots[:-1].inv()
    jl = _left_jacobian_inv_many(steps.as_rotvec()) * big_w[:, None, None]  # (n_f - 1, 3, 3)
    g = np.zeros((n_f, 3, 3))
    g[1:] += jl
    g[:-1] -= jl @ steps.as_matrix()
    # Mean-normal tilt: a = proj @ mean(dtheta_k).
    h_tilt = np.repeat((proj / n_f)[None], n_f, axis=0)  # (n_f, 2, 3)
    cov_w = np.einsum("kab,kbc,kdc->ad", g, sig_th, g)
    cov_a = np.einsum("kab,kbc,kdc->ad", h_tilt, sig_th, h_tilt)
    cov_aw = np.einsum("kab,kbc,kdc->ad", h_tilt, sig_th, g)

    # Centre of mass and velocity: line fit of frame centres with per-frame variance var_c.
    design = np.column_stack([np.ones(n_f), dt])
    pinv = np.linalg.pinv(design)  # (2, n_f)
    var_r0 = float(np.sum(pinv[0] ** 2 * var_c))
    var_v0 = float(np.sum(pinv[1] ** 2 * var_c))
    cov_rv = float(np.sum(pinv[0] * pinv[1] * var_c))
    # The smooth orientation's tilt error shifts every frame's centre by -(dtheta x (R b_bar)); the
    # part along the normal (the marker height) is the same in every frame: dr0 = -h (dtheta x n).
    height = float(body.mean(axis=0)[2])
    # dtheta_perp = a1 e1 + a2 e2 -> dtheta x n = a1 (e1 x n) + a2 (e2 x n) = -a1 e2 + a2 e1.
    tilt_to_dn = np.column_stack([-e2, e1])  # (3, 2)
    r_from_a = -height * tilt_to_dn

    cov = np.zeros((N_COORDS, N_COORDS))
    cov[0:3, 0:3] = var_r0 * np.eye(3) + r_from_a @ cov_a @ r_from_a.T
    cov[3:6, 3:6] = var_v0 * np.eye(3)
    cov[0:3, 3:6] = cov[3:6, 0:3] = cov_rv * np.eye(3)
    cov[6:8, 6:8] = cov_a
    cov[8:11, 8:11] = cov_w
    cov[6:8, 8:11] = cov_aw
    cov[8:11, 6:8] = cov_aw.T
    cov[0:3, 6:8] = r_from_a @ cov_a
    cov[6:8, 0:3] = cov[0:3, 6:8].T
    cov[0:3, 8:11] = r_from_a @ cov_aw
    cov[8:11, 0:3] = cov[0:3, 8:11].T
    cov = 0.5 * (cov + cov.T)
    return LaunchCovariance(float(sigma), int(dof), tuple(map(float, e1)), tuple(map(float, e2)),
                            tuple(tuple(float(v) for v in row) for row in cov))


def perturbed(state: LaunchState, cov: LaunchCovariance, deltas: np.ndarray) -> tuple[np.ndarray, ...]:
    """Launch arrays (positions, velocities, quaternions, omegas) for rows of 11-coordinate deltas."""
    d = np.atleast_2d(deltas)
    e1, e2 = np.array(cov.e1), np.array(cov.e2)
    pos = np.asarray(state.position) + d[:, 0:3]
    vel = np.asarray(state.velocity) + d[:, 3:6]
    tilt = Rotation.from_rotvec(np.outer(d[:, 6], e1) + np.outer(d[:, 7], e2))
    quat = (tilt * Rotation.from_quat(state.orientation)).as_quat()
    omega = np.asarray(state.omega) + d[:, 8:11]
    return pos, vel, quat, omega


def impact_uncertainty(state: LaunchState, cov: LaunchCovariance, params: ModelParams,
                       plane_y: float) -> ImpactUncertainty | None:
    """The 1 sigma impact ellipse at y = plane_y; None when a perturbed flight misses the plane."""
    if not math.isfinite(cov.marker_noise_m):
        return None
    m = len(STEPS)
    steps = np.diag(STEPS)
    deltas = np.vstack([np.zeros(N_COORDS), np.pad(steps, ((0, 0), (3, 0))),
                        np.pad(-steps, ((0, 0), (3, 0)))])
    arrays = perturbed(state, cov, deltas)
    res = simulate_batch(*arrays, params=params, stop=Stop(plane_y=float(plane_y)))
    if any(s != "plane" for s in res.stopped_by):
        return None
    xz = res.obs.position[:, [0, 2]]
    vx, vy, vz = res.obs.velocity[0]
    jac = np.empty((2, N_COORDS))
    jac[:, 0:3] = [[1.0, -vx / vy, 0.0], [0.0, -vz / vy, 1.0]]  # a shifted launch, a shifted crossing
    jac[:, 3:] = ((xz[1:1 + m] - xz[1 + m:]) / (2.0 * STEPS[:, None])).T
    sig = jac @ cov.array @ jac.T * 1e4  # cm^2
    sx, sz = math.sqrt(max(sig[0, 0], 0.0)), math.sqrt(max(sig[1, 1], 0.0))
    corr = float(sig[0, 1] / (sx * sz)) if sx > 0 and sz > 0 else 0.0
    return ImpactUncertainty(sx, sz, corr, cov.marker_noise_m * 1e3)


__all__ = ["LaunchCovariance", "ImpactUncertainty", "marker_noise", "launch_covariance",
           "impact_uncertainty", "perturbed"]
