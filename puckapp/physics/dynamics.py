"""Equations of motion: a pure derivative f(t, y, params) over a batch of puck states.

State rows (14, N), one column per shot:
  0-2  r      centre of mass (m, global)
  3-5  v      velocity (m/s, global)
  6-9  p      orientation of a non-spinning frame (quaternion x, y, z, w): its third axis is the face
              normal n; it turns only with the transverse angular velocity
  10-12 H     angular momentum about the centre of mass (kg m^2/s, global)
  13   psi    spin phase about n (rad); body orientation q = p * Rz(psi)

For an axisymmetric body H = I_x w_t + I_z w_s n, and dH/dt = tau in the inertial frame is exactly the
body-frame Euler equations I dw/dt = tau - w x (I w), gyroscopic term included. Splitting the fast spin
phase psi off the frame p means the integrator never has to follow 25 rev/s of spin: p moves only at
precession/nutation rates, and psi is a plain integral of w_s.
"""

from __future__ import annotations

import math

import numpy as np

from puckapp.physics.model import ModelParams

N_STATE = 14
_EPS = 1e-12
_DEG = 180.0 / math.pi


class _Scalar:
    """Math functions for one shot held as Python floats (much faster than 1-element arrays)."""

    sqrt = staticmethod(math.sqrt)
    asin = staticmethod(math.asin)

    @staticmethod
    def clip(x: float, lo: float, hi: float) -> float:
        return lo if x < lo else hi if x > hi else x

    maximum = staticmethod(max)


class _Vector:
    """The same functions for a batch held as numpy arrays."""

    sqrt = staticmethod(np.sqrt)
    asin = staticmethod(np.arcsin)
    clip = staticmethod(np.clip)
    maximum = staticmethod(np.maximum)


class Derivative:
    """f(t, y) for scipy integrators with the model constants precomputed (callable, side-effect free).

    y is the stacked state, flat (14 N,) or (14, N). One code path serves a batch (numpy arrays) and
    a single shot (Python floats, for latency); both go through `rates`.
    """

    def __init__(self, params: ModelParams, wind=None) -> None:
        puck = params.puck
        self.params = params
        self.mass = puck.mass
        self.ix = puck.inertia_transverse
        self.iz = puck.inertia_axial
        self.qa = 0.5 * params.rho * puck.area  # 1/2 rho A
        self.chord = puck.chord
        self.radius = puck.radius
        self.gravity = params.gravity
        self.aero = params.aero
        self.magnus = params.magnus and params.magnus_k > 0
        self.magnus_k = params.magnus_k
        self.scales = (params.cd_scale, params.cl_scale, params.cm_scale)
        self.table = params.coefficients
        self.wind = tuple(float(w) for w in (params.wind if wind is None else wind))
        self.cn = params.coefficients.cn

    def __call__(self, t: float, y: np.ndarray) -> np.ndarray:
        if y.size == N_STATE:
            out = np.array(self.rates(_Scalar, *y.tolist() if y.ndim == 1 else y.ravel().tolist(),
                                      coeffs=self.table.evaluate_scalar))
            return out if y.ndim == 1 else out.reshape(y.shape)
        s = y.reshape(N_STATE, -1)
        out = np.empty_like(s)
        for i, row in enumerate(self.rates(_Vector, *s, coeffs=self.table.evaluate)):
            out[i] = row
        return out.reshape(y.shape)

    def rates(self, xp, x, y, z, vx, vy, vz, px, py, pz, pw, hx, hy, hz, psi, *, coeffs):
        """The 14 state rates from the 14 state rows (floats or arrays)."""
        # Face normal n = R(p) z, divided by |p|^2 so that a slightly non-unit p still gives a unit n.
        inv = 1.0 / (px * px + py * py + pz * pz + pw * pw)
        nx = 2.0 * (px * pz + pw * py) * inv
        ny = 2.0 * (py * pz - pw * px) * inv
        nz = (pw * pw - px * px - py * py + pz * pz) * inv
        hn = hx * nx + hy * ny + hz * nz
        ws = hn / self.iz  # spin rate about n
        # Transverse angular velocity (global): the rate at which the face normal itself turns.
        ox = (hx - hn * nx) / self.ix
        oy = (hy - hn * ny) / self.ix
        oz = (hz - hn * nz) / self.ix
        ax = ay = tx = ty = tz = 0.0 * vx
        az = ax - self.gravity
        if self.aero:
            ux, uy, uz = vx - self.wind[0], vy - self.wind[1], vz - self.wind[2]
            speed = xp.sqrt(ux * ux + uy * uy + uz * uz)
            inv_s = 1.0 / xp.maximum(speed, _EPS)
            vhx, vhy, vhz = ux * inv_s, uy * inv_s, uz * inv_s
            sin_a = xp.clip(-(vhx * nx + vhy * ny + vhz * nz), -1.0, 1.0)
            cos_a = xp.sqrt(1.0 - sin_a * sin_a)
            cd, cl, cm = coeffs(xp.asin(sin_a) * _DEG)
            qa = self.qa * speed * speed  # 1/2 rho A V^2
            # N = (n + sin(a) V) / cos(a): unit, perpendicular to V in the (V, n) plane.
            inv_c = 1.0 / xp.maximum(cos_a, 1e-9)
            nnx = (nx + sin_a * vhx) * inv_c
            nny = (ny + sin_a * vhy) * inv_c
            nnz = (nz + sin_a * vhz) * inv_c
            fd = -qa * cd * self.scales[0]
            fl = qa * cl * self.scales[1]
            fx = fd * vhx + fl * nnx
            fy = fd * vhy + fl * nny
            fz = fd * vhz + fl * nnz
            if self.magnus:
                # C_Y = k * r|w|/V along w x V  =>  F = 1/2 rho A k r (w x u).
                wx, wy, wz = ox + ws * nx, oy + ws * ny, oz + ws * nz
                km = self.qa * self.magnus_k * self.radius
                fx = fx + km * (wy * uz - wz * uy)
                fy = fy + km * (wz * ux - wx * uz)
                fz = fz + km * (wx * uy - wy * ux)
            m = 1.0 / self.mass
            ax, ay, az = fx * m, fy * m, fz * m - self.gravity
            # Pitch torque about S = V x N (raises alpha for C_M > 0), and spin decay about n.
            tm = qa * self.chord * cm * self.scales[2]
            sx = vhy * nnz - vhz * nny
            sy = vhz * nnx - vhx * nnz
            sz = vhx * nny - vhy * nnx
            tn = -self.cn * ws
            tx, ty, tz = tm * sx + tn * nx, tm * sy + tn * ny, tm * sz + tn * nz
        # dp/dt = 1/2 (Omega, 0) * p with Omega the transverse angular velocity (global frame).
        return (vx, vy, vz, ax, ay, az,
                0.5 * (pw * ox + oy * pz - oz * py),
                0.5 * (pw * oy + oz * px - ox * pz),
                0.5 * (pw * oz + ox * py - oy * px),
                -0.5 * (ox * px + oy * py + oz * pz),
                tx, ty, tz, ws)
