"""An independent 6-DOF puck flight: the "real" air of a synthetic validation study (not puckapp's model).

puckapp's own model (puckapp.physics) integrates the angular momentum and a non-spinning frame with a
PCHIP coefficient table. This truth is written separately so that a study made with it tests the
model rather than reproducing it:

- body-frame Euler equations I dw/dt = tau - w x (I w) with a full quaternion (spin phase included),
  all shots of a study stacked into one `scipy.integrate.solve_ivp` (DOP853) system;
- analytic coefficient shapes, not a table: C_L = f_L (a1 sin 2a + a2 sin 4a),
  C_D = f_D (d0 + d1 sin^2 a + d2 sin^4 a), C_M = f_M (m1 sin 2a + m2 sin 4a) with the *diameter* as the
  pitch moment's reference length. At f = 1 the shapes lie within a few per cent of puckapp's default
  table over 5-45 deg (and differ outside it); the factors f set how far the truth is from the table;
- a Magnus side force C_Y = k lambda along (n x V)/|n x V|, lambda = r w_s / V with V the air speed
  and w_s the spin about the face normal (puckapp's force is k r (w x u), a factor cos a smaller);
- its own spin decay coefficient.

`equivalent_scales` says which of puckapp's parameters (cl/cd/cm scales, Magnus k) reproduce this
truth to first order along the study's own flights; that is what "the true scale" of a truth with its
own shapes means (docs/physics.md, "Calibrating to your facility").
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from scipy.integrate import solve_ivp, trapezoid
from scipy.spatial.transform import Rotation

from puckapp.errors import PuckappError
from puckapp.physics import LaunchState, Puck, default_table

GRAVITY = 9.81

# Base shapes (f = 1): least-squares fits of the analytic forms to puckapp's default table over
# 4-45 deg (C_M converted to the diameter as reference length), rounded.
LIFT_SHAPE = (0.2947, -0.00926)  # sin 2a, sin 4a
DRAG_SHAPE = (0.2416, 0.7012, -0.1258)  # 1, sin^2 a, sin^4 a
PITCH_SHAPE = (0.05140, 0.00883)  # sin 2a, sin 4a (reference length 2 r)


@dataclass(frozen=True)
class TruthModel:
    """The study's air: coefficient factors on the analytic shapes, Magnus k, spin decay, density."""

    lift_factor: float = 1.25
    drag_factor: float = 1.10
    pitch_factor: float = 0.90
    magnus_k: float = 0.18
    spin_decay: float = 2.0e-6  # N m s
    puck: Puck = Puck()
    gravity: float = GRAVITY

    def __post_init__(self) -> None:
        for name in ("lift_factor", "drag_factor", "pitch_factor", "magnus_k", "spin_decay"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise PuckappError(f"truth {name.replace('_', ' ')} must be a finite number >= 0, got {v!r}")
        if self.drag_factor <= 0:
            raise PuckappError("truth drag factor must be positive")

    def coefficients(self, alpha: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(C_D, C_L, C_M) at alpha (radians, any sign): C_D even, C_L and C_M odd in alpha."""
        s2, s4, sa = np.sin(2 * alpha), np.sin(4 * alpha), np.sin(alpha) ** 2
        cd = self.drag_factor * (DRAG_SHAPE[0] + DRAG_SHAPE[1] * sa + DRAG_SHAPE[2] * sa * sa)
        cl = self.lift_factor * (LIFT_SHAPE[0] * s2 + LIFT_SHAPE[1] * s4)
        cm = self.pitch_factor * (PITCH_SHAPE[0] * s2 + PITCH_SHAPE[1] * s4)
        return cd, cl, cm

    def to_json(self) -> dict:
        d = asdict(self)
        d["puck"] = asdict(self.puck)
        d["shapes"] = {"lift": list(LIFT_SHAPE), "drag": list(DRAG_SHAPE), "pitch": list(PITCH_SHAPE),
                       "pitch_reference_length": "diameter 2r",
                       "magnus": "C_Y = k r w_s / V along (n x V)/|n x V|"}
        return d


@dataclass(frozen=True, eq=False)
class TruthFlights:
    """Dense solution of a stacked truth flight: state(t) per shot, (13, N) rows r, v, q(xyzw), w_body."""

    t_end: float
    solution: object  # scipy OdeSolution
    n: int

    def states(self, t: np.ndarray | float) -> np.ndarray:
        """States at times t: (13, N) for a scalar t, (13, N, len(t)) for an array."""
        y = self.solution(t)
        return y.reshape(13, self.n) if np.ndim(t) == 0 else y.reshape(13, self.n, -1)

    def state_of(self, i: int, t: np.ndarray) -> np.ndarray:
        """States of shot i at times t: (13, len(t))."""
        return self.solution(np.asarray(t, float)).reshape(13, self.n, -1)[:, i, :]

    def plane_crossing(self, i: int, plane_y: float) -> tuple[float, np.ndarray] | None:
        """(time, state (13,)) where shot i's centre of mass crosses y = plane_y; None if it does not."""
        grid = np.linspace(0.0, self.t_end, 400)
        y = self.state_of(i, grid)[1]
        k = np.flatnonzero((y[:-1] < plane_y) & (y[1:] >= plane_y))
        if not k.size:
            return None
        lo, hi = grid[k[0]], grid[k[0] + 1]
        for _ in range(60):  # bisection on the dense output
            mid = 0.5 * (lo + hi)
            if self.state_of(i, np.array([mid]))[1, 0] < plane_y:
                lo = mid
            else:
                hi = mid
        t = 0.5 * (lo + hi)
        return t, self.state_of(i, np.array([t]))[:, 0]


def _derivative(model: TruthModel, rho: np.ndarray):
    puck = model.puck
    inertia = np.array([puck.inertia_transverse, puck.inertia_transverse, puck.inertia_axial])[:, None]
    area, radius = puck.area, puck.radius
    length = 2.0 * radius  # the truth's pitch-moment reference length

    def f(t, flat):
        y = flat.reshape(13, -1)
        v, q, wb = y[3:6], y[6:10], y[10:13]
        q = q / np.linalg.norm(q, axis=0)
        rot = Rotation.from_quat(q.T)
        mat = rot.as_matrix()  # (N, 3, 3) body -> global
        n = mat[:, :, 2].T  # face normal (3, N)
        speed = np.linalg.norm(v, axis=0)
        vh = v / np.maximum(speed, 1e-12)
        sin_a = np.clip(-np.sum(vh * n, axis=0), -1.0, 1.0)
        cos_a = np.sqrt(1.0 - sin_a * sin_a)
        cd, cl, cm = model.coefficients(np.arcsin(sin_a))
        big_n = (n + sin_a * vh) / np.maximum(cos_a, 1e-9)
        qdyn = 0.5 * rho * speed * speed
        force = qdyn * area * (-cd * vh + cl * big_n)
        ws = wb[2]
        if model.magnus_k > 0:
            side = np.cross(n, vh, axis=0)
            side_norm = np.maximum(np.linalg.norm(side, axis=0), 1e-9)
            lam = radius * ws / np.maximum(speed, 1e-12)
            force = force + qdyn * area * model.magnus_k * lam * side / side_norm
        acc = force / puck.mass
        acc[2] -= model.gravity
        torque = qdyn * area * length * cm * np.cross(vh, big_n, axis=0) - model.spin_decay * ws * n
        torque_body = np.einsum("nji,jn->in", mat, torque)  # R^T tau
        iw = inertia * wb
        dwb = (torque_body - np.cross(wb, iw, axis=0)) / inertia
        x, yq, z, w = q
        wx, wy, wz = wb  # dq/dt = 1/2 q (x) (w_body, 0)
        dq = 0.5 * np.array([w * wx + yq * wz - z * wy, w * wy + z * wx - x * wz,
                             w * wz + x * wy - yq * wx, -x * wx - yq * wy - z * wz])
        return np.concatenate([v, acc, dq, dwb]).ravel()

    return f


def fly_truth(launches: list[LaunchState], model: TruthModel, rho: np.ndarray | float,
              t_end: float, *, rtol: float = 1e-9) -> TruthFlights:
    """Fly launch states (state at release) with the truth for t_end seconds; dense output."""
    if not launches:
        raise PuckappError("no launch states to fly")
    n = len(launches)
    rho = np.broadcast_to(np.asarray(rho, float), (n,)).copy()
    y0 = np.empty((13, n))
    for i, s in enumerate(launches):
        rot = Rotation.from_quat(s.orientation)
        y0[0:3, i] = s.position
        y0[3:6, i] = s.velocity
        y0[6:10, i] = rot.as_quat()
        y0[10:13, i] = rot.inv().apply(s.omega)
    sol = solve_ivp(_derivative(model, rho), (0.0, t_end), y0.ravel(), method="DOP853", rtol=rtol,
                    atol=1e-10, dense_output=True)
    if not sol.success:
        raise PuckappError(f"truth flight integration failed: {sol.message}")
    return TruthFlights(t_end, sol.sol, n)


def pose(states: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(centre of mass (M, 3), unit quaternion (M, 4) xyzw) from truth states (13, M)."""
    q = states[6:10].T
    return states[0:3].T.copy(), q / np.linalg.norm(q, axis=1, keepdims=True)


def equivalent_scales(flights: TruthFlights, model: TruthModel, rho: np.ndarray,
                      plane_times: np.ndarray, *, samples: int = 200) -> dict[str, float]:
    """puckapp parameters that give the truth's aerodynamic impulses along the study's flights.

    A force at time t moves the position at the plane (time T) by (T - t) F/m, so for lift and drag
    the equivalent scale is the ratio of sum_shots int (T - t) q C_truth(a) dt to the same integral
    with puckapp's table; for the Magnus force the ratio of the truth's side force, weighted the same
    way, to puckapp's with k = 1 (k r |w x u|, which carries a factor cos a). The pitch moment acts
    through the precession it causes, whose lateral displacement grows as (T - t)^2, so C_M gets that
    weight. The values are first-order equivalents, exact when the truth's curves are the table's
    times a constant.
    """
    table = default_table()
    puck = model.puck
    sums = {k: [0.0, 0.0] for k in ("cl_scale", "cd_scale", "cm_scale", "magnus_k")}
    for i, big_t in enumerate(plane_times):
        if not np.isfinite(big_t):
            continue
        t = np.linspace(0.0, big_t, samples)
        y = flights.state_of(i, t)
        v = y[3:6]
        speed = np.linalg.norm(v, axis=0)
        n = Rotation.from_quat((y[6:10] / np.linalg.norm(y[6:10], axis=0)).T).apply([0.0, 0.0, 1.0]).T
        sin_a = np.clip(-np.sum(v * n, axis=0) / speed, -1.0, 1.0)
        alpha = np.arcsin(sin_a)
        cd_t, cl_t, cm_t = model.coefficients(alpha)
        cd_p, cl_p, cm_p = table.evaluate(np.degrees(alpha))
        q = 0.5 * rho[i] * speed * speed
        w1 = (big_t - t) * q
        w2 = (big_t - t) ** 2 * q
        ws = np.abs(y[12])
        sums["cl_scale"][0] += trapezoid(w1 * np.abs(cl_t), t)
        sums["cl_scale"][1] += trapezoid(w1 * np.abs(cl_p), t)
        sums["cd_scale"][0] += trapezoid(w1 * cd_t, t)
        sums["cd_scale"][1] += trapezoid(w1 * cd_p, t)
        # puckapp's pitch moment uses the chord 4r/pi, the truth the diameter 2r.
        sums["cm_scale"][0] += trapezoid(w2 * np.abs(cm_t) * 2.0 * puck.radius, t)
        sums["cm_scale"][1] += trapezoid(w2 * np.abs(cm_p) * puck.chord, t)
        side = (big_t - t) * rho[i] * puck.radius * ws * speed
        sums["magnus_k"][0] += trapezoid(side * model.magnus_k, t)
        sums["magnus_k"][1] += trapezoid(side * np.sqrt(1.0 - sin_a * sin_a), t)
    return {k: (float(a / b) if b > 0 else math.nan) for k, (a, b) in sums.items()}


__all__ = ["TruthModel", "TruthFlights", "fly_truth", "pose", "equivalent_scales"]
