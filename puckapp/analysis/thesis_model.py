"""The thesis's own flight model, eq. 1 taken literally: dw/dt = I^-1 tau in global axes (no -w x Iw term).

Used to measure what the thesis's model did with a spinning puck, for the Magnus baseline
(analysis.magnus_default) and the physics notes (docs/physics.md). Forces and moments are puckapp's
(same table, eqs. 2-5); only the rotational dynamics differ:

    dn/dt = w x n,    dw/dt = I_g^-1 tau,    I_g^-1 = (1/I_x)(1 - n n^T) + (1/I_z) n n^T

with w the angular velocity (spin included) and n the face normal, both global. The spin phase does not
enter (the puck is axisymmetric). With spin w_s the normal then precesses at tau / (I_x w_s) instead of
the rigid body's tau / (I_z w_s): I_z / I_x ~ 1.74 times too fast, and it does not pitch up either.
All shots are one stacked `solve_ivp` system; the plane crossing is read off the dense output.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation

from puckapp.errors import PuckappError
from puckapp.physics import ModelParams


def _rhs(params: ModelParams):
    puck = params.puck
    ix, iz = puck.inertia_transverse, puck.inertia_axial
    qa0 = 0.5 * params.rho * puck.area
    table = params.coefficients
    scd, scl, scm = params.cd_scale, params.cl_scale, params.cm_scale
    cn = table.cn

    def f(t, flat):
        y = flat.reshape(12, -1)
        v, n, w = y[3:6], y[6:9], y[9:12]
        n = n / np.linalg.norm(n, axis=0)
        speed = np.linalg.norm(v, axis=0)
        vh = v / np.maximum(speed, 1e-12)
        sin_a = np.clip(-np.sum(vh * n, axis=0), -1.0, 1.0)
        cos_a = np.sqrt(1.0 - sin_a * sin_a)
        cd, cl, cm = table.evaluate(np.degrees(np.arcsin(sin_a)))
        big_n = (n + sin_a * vh) / np.maximum(cos_a, 1e-9)
        q = qa0 * speed * speed
        acc = (q * (-cd * scd * vh + cl * scl * big_n)) / puck.mass
        acc[2] -= params.gravity
        ws = np.sum(w * n, axis=0)
        tau = q * puck.chord * cm * scm * np.cross(vh, big_n, axis=0) - cn * ws * n
        tn = np.sum(tau * n, axis=0)
        dw = (tau - tn * n) / ix + tn * n / iz
        dn = np.cross(w, n, axis=0)
        return np.concatenate([v, acc, dn, dw]).ravel()

    return f


def thesis_impacts(launch_arrays, params: ModelParams, distance: float,
                   max_time: float = 1.5) -> tuple[np.ndarray, np.ndarray]:
    """(x, z) at y = distance for each launch (arrays as launches_to_arrays gives), and a mask of
    shots that reached the plane before their centre reached the ice."""
    pos, vel, quat, omega = (np.asarray(a, float) for a in launch_arrays)
    n_shots = len(pos)
    if not n_shots:
        raise PuckappError("no launches to fly")
    normal = Rotation.from_quat(quat).apply([0.0, 0.0, 1.0])
    y0 = np.concatenate([pos.T, vel.T, normal.T, omega.T]).ravel()
    sol = solve_ivp(_rhs(params), (0.0, max_time), y0, method="DOP853", rtol=1e-8, atol=1e-10,
                    dense_output=True)
    if not sol.success:
        raise PuckappError(f"thesis-model integration failed: {sol.message}")
    grid = np.linspace(0.0, max_time, int(max_time / 2e-4) + 1)
    states = sol.sol(grid).reshape(12, n_shots, -1)
    y, z = states[1], states[2]
    out = np.full((n_shots, 2), np.nan)
    reached = np.zeros(n_shots, bool)
    for i in range(n_shots):
        k = np.flatnonzero((y[i, :-1] < distance) & (y[i, 1:] >= distance))
        if not k.size:
            continue
        j = k[0]
        if np.any(z[i, : j + 1] <= 0.0):
            continue
        f = (distance - y[i, j]) / (y[i, j + 1] - y[i, j])
        out[i, 0] = states[0, i, j] + f * (states[0, i, j + 1] - states[0, i, j])
        out[i, 1] = z[i, j] + f * (z[i, j + 1] - z[i, j])
        reached[i] = True
    return out, reached


__all__ = ["thesis_impacts"]
