"""Flight model: closed-form checks, symmetry, stops, batch vs single, and the body-frame Euler oracle."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation

from puckapp.physics import (Derivative, ModelParams, Puck, Stop, initial_state, launch_from_angles,
                             launches_to_arrays, simulate, simulate_batch)
from puckapp.physics.launchset import draw_shots

G = 9.81


def parabola(launch, t):
    p0, v0 = np.array(launch.position), np.array(launch.velocity)
    return p0 + v0 * t + np.array([0.0, 0.0, -0.5 * G * t * t])


@pytest.mark.parametrize("speed,elev,azim,aoa,spin", [(30, 7, 0, 20, 25), (18, 15, -12, 5, -30),
                                                      (40, 5, 20, 45, 0)])
def test_no_aero_is_the_closed_form_parabola(speed, elev, azim, aoa, spin):
    launch = launch_from_angles(speed, elev, azim, aoa, spin, (0.1, -0.2, 0.05))
    params = ModelParams(aero=False)
    at_time = simulate(launch, params, Stop(time=0.4))
    assert at_time.stopped_by == "time"
    assert np.allclose(at_time.position, parabola(launch, 0.4), atol=1e-6, rtol=0)
    plane = simulate(launch, params, Stop(plane_y=6.0))
    t_exact = (6.0 - launch.position[1]) / launch.velocity[1]
    assert plane.stopped_by == "plane"
    assert abs(plane.t - t_exact) < 1e-9
    assert np.allclose(plane.position, parabola(launch, t_exact), atol=1e-6, rtol=0)


def test_plane_stop_is_located_exactly_not_at_a_step():
    f = simulate(launch_from_angles(29, 6, 3, 21, 22), stop=Stop(plane_y=7.5))
    assert f.stopped_by == "plane" and abs(f.position[1] - 7.5) < 1e-9


def _rim_gap(f, puck=Puck()):
    """Height of the rim's lowest point above the ice at a flight's stop."""
    nz = Rotation.from_quat(f.quaternion).apply([0, 0, 1])[2]
    return f.position[2] - 0.5 * puck.thickness * abs(nz) - puck.radius * math.sqrt(1 - nz * nz)


def test_ice_stop_reports_where_the_rim_touches():
    f = simulate(launch_from_angles(25, -4, 0, 10, 20, (0, 0, 0.3)), stop=Stop(plane_y=15.0))
    assert f.stopped_by == "ice" and f.hit_ice
    # Contact is the rim touching the ice, z = (h/2)|n_z| + r sqrt(1 - n_z^2), not the centre at 0.
    assert abs(_rim_gap(f)) < 1e-9
    assert 0.01 < f.position[2] < 0.041
    assert 0.5 < f.position[1] < 15.0


def test_a_tilted_puck_touches_the_ice_when_its_rim_does_closed_form():
    # Gravity only: the face normal stays fixed, so the rim's lowest point is a constant c below the
    # centre and contact is where the parabola reaches z = c (the centre would go on to z = 0).
    launch = launch_from_angles(20, -6, 0, 40, 10, (0, 0, 0.5))
    f = simulate(launch, ModelParams(aero=False), Stop(plane_y=30.0))
    nz = launch.normal[2]
    c = 0.5 * Puck().thickness * abs(nz) + Puck().radius * math.sqrt(1 - nz * nz)
    vz, z0 = launch.velocity[2], launch.position[2]
    t_rim = (vz + math.sqrt(vz * vz + 2 * G * (z0 - c))) / G
    t_centre = (vz + math.sqrt(vz * vz + 2 * G * z0)) / G
    # (the orientation rows' looser tolerance lets the face normal wander ~1e-4 rad: ~1e-5 m here)
    assert f.stopped_by == "ice" and abs(f.t - t_rim) < 1e-5 and f.t < t_centre - 1e-3
    assert abs(f.position[2] - c) < 5e-5 and abs(_rim_gap(f)) < 1e-9


def test_a_launch_from_the_ice_arms_the_rim_contact_once_it_has_cleared_it():
    # The default launch position is the centre of a puck lying on the ice (z = h/2) while the face
    # is tilted by elevation + aoa, so its rim starts below the ice: it must still fly.
    f = simulate(launch_from_angles(30, 7, 0, 20, 25), stop=Stop(plane_y=10.0))
    assert f.stopped_by == "plane"
    low = simulate(launch_from_angles(30, 0.5, 0, 2, 25), stop=Stop(plane_y=30.0))
    assert low.stopped_by == "ice" and low.position[1] > 0.3 and abs(_rim_gap(low)) < 1e-9


def test_drag_alone_makes_speed_fall():
    params = ModelParams(cl_scale=0.0, cm_scale=0.0, gravity=0.0)
    f = simulate(launch_from_angles(30, 0, 0, 15, 20), params, Stop(time=0.5), trajectory=True)
    speed = f.trajectory.obs.speed
    assert np.all(np.diff(speed) < 0)
    assert speed[-1] < 29.0


def test_non_spinning_puck_at_zero_azimuth_stays_in_the_vertical_plane():
    f = simulate(launch_from_angles(30, 8, 0, 25, 0.0), stop=Stop(plane_y=12.0), trajectory=True)
    assert np.max(np.abs(f.trajectory.obs.position[:, 0])) < 1e-9


def test_lift_raises_and_spin_makes_the_puck_precess_not_pitch_up():
    launch_spin = launch_from_angles(30, 7, 0, 20, 25)
    launch_still = launch_from_angles(30, 7, 0, 20, 0)
    aero = simulate(launch_spin, stop=Stop(plane_y=10.0))
    ballistic = simulate(launch_spin, ModelParams(aero=False), Stop(plane_y=10.0))
    assert aero.position[2] > ballistic.position[2] + 0.05  # lift is the dominant aerodynamic effect
    still = simulate(launch_still, stop=Stop(plane_y=10.0), trajectory=True)
    spinning = simulate(launch_spin, stop=Stop(plane_y=10.0), trajectory=True)
    # Without spin the destabilising pitch moment tips the puck up (it tumbles); with spin it only
    # precesses and the angle of attack stays near its launch value.
    assert still.trajectory.obs.alpha_deg.max() > 60
    assert np.max(np.abs(spinning.trajectory.obs.alpha_deg - 20)) < 8
    # Left-handed spin (+Z') under a pitch torque about +X rolls the face normal toward +X.
    normal = Rotation.from_quat(aero.quaternion).apply([0, 0, 1])
    assert normal[0] > 0.05


def test_magnus_pushes_a_left_handed_shot_left_and_a_right_handed_shot_right():
    for spin, sign in ((25.0, -1.0), (-25.0, 1.0)):
        launch = launch_from_angles(30, 7, 0, 20, spin)
        off = simulate(launch, ModelParams(), Stop(plane_y=10.0))
        on = simulate(launch, ModelParams(magnus=True), Stop(plane_y=10.0))
        assert sign * (on.position[0] - off.position[0]) > 0.005


def test_flipped_puck_flies_the_same_path():
    launch = launch_from_angles(30, 7, 2, 20, 25)
    flip = Rotation.from_quat(launch.orientation) * Rotation.from_rotvec([math.pi, 0, 0])
    flipped = type(launch)(launch.position, launch.velocity, tuple(flip.as_quat()), launch.omega)
    a = simulate(launch, stop=Stop(plane_y=10.0))
    b = simulate(flipped, stop=Stop(plane_y=10.0))
    assert np.allclose(a.position, b.position, atol=1e-7)
    assert abs(a.alpha_deg + b.alpha_deg) < 1e-5  # alpha changes sign with the face normal


def test_head_wind_shortens_the_flight():
    launch = launch_from_angles(28, 9, 0, 18, 22)
    calm = simulate(launch, stop=Stop(time=0.3))
    head = simulate(launch, ModelParams(wind=(0.0, -10.0, 0.0)), Stop(time=0.3))
    assert head.position[1] < calm.position[1] - 0.01


def test_batch_and_single_shot_agree():
    shots = draw_shots(40, seed=3)
    arrays = launches_to_arrays([s.launch for s in shots])
    batch = simulate_batch(*arrays, stop=Stop(plane_y=10.0), chunk=16)
    for i, s in enumerate(shots):
        single = simulate(s.launch, stop=Stop(plane_y=10.0))
        assert batch.stopped_by[i] == single.stopped_by
        # At the plane the centre of mass decides (tight tolerance); a rim grazing the ice also
        # depends on the face normal, which has the orientation rows' looser tolerance.
        tol = 1e-7 if single.stopped_by == "plane" else 1e-3
        assert np.allclose(batch.obs.position[i], single.position, atol=tol)
        assert abs(batch.t[i] - single.t) < tol


def test_orientation_stays_a_unit_quaternion():
    launch = launch_from_angles(30, 7, 0, 30, 30)
    y0 = initial_state(launch, ModelParams())
    from puckapp.physics.integrate import _fly_chunk

    t, y, code = _fly_chunk(y0[:, None], ModelParams(), Stop(time=2.0), 1e-5)
    assert abs(np.linalg.norm(y[6:10, 0]) - 1.0) < 1e-6
    f = simulate(launch, stop=Stop(time=1.0), trajectory=True)
    assert np.allclose(np.linalg.norm(f.trajectory.obs.quaternion, axis=1), 1.0, atol=1e-12)


def test_trajectory_rows_end_at_the_stop():
    f = simulate(launch_from_angles(30, 7, 0, 20, 25), stop=Stop(plane_y=10.0), trajectory=True)
    tr = f.trajectory
    assert tr.t[0] == 0.0 and abs(tr.t[-1] - f.t) < 1e-12
    assert np.all(np.diff(tr.t) > 0)
    assert np.allclose(tr.obs.position[-1], f.position)
    assert tr.obs.position[-2, 1] < 10.0


# --- an independent oracle: the body-frame Euler equations with a full quaternion ------------------

def _euler_body_reference(params: ModelParams):
    """d/dt of (r, v, q (xyzw), w_body) with I dw/dt = tau - w x (I w), written from scratch."""
    puck = params.puck
    inertia = np.array([puck.inertia_transverse, puck.inertia_transverse, puck.inertia_axial])
    area, chord = puck.area, puck.chord

    def f(t, y):
        r, v, q, wb = y[0:3], y[3:6], y[6:10], y[10:13]
        rot = Rotation.from_quat(q)
        n = rot.apply([0.0, 0.0, 1.0])
        speed = np.linalg.norm(v)
        vh = v / speed
        sin_a = -vh @ n
        alpha = math.degrees(math.asin(sin_a))
        cd, cl, cm = (float(c) for c in params.coefficients.evaluate(alpha))
        big_n = (n + sin_a * vh) / math.sqrt(1 - sin_a * sin_a)
        q_dyn = 0.5 * params.rho * speed * speed
        force = q_dyn * area * (-cd * vh + cl * big_n)
        w_global = rot.apply(wb)
        torque_global = q_dyn * area * chord * cm * np.cross(vh, big_n) - params.coefficients.cn * (w_global @ n) * n
        torque_body = rot.inv().apply(torque_global)
        dwb = (torque_body - np.cross(wb, inertia * wb)) / inertia
        x, yq, z, w = q
        wx, wy, wz = wb  # body rates: dq/dt = 1/2 q * (w_body, 0)
        dq = 0.5 * np.array([w * wx + yq * wz - z * wy, w * wy + z * wx - x * wz,
                             w * wz + x * wy - yq * wx, -x * wx - yq * wy - z * wz])
        return np.concatenate([v, force / puck.mass + [0, 0, -params.gravity], dq, dwb])

    return f


@pytest.mark.parametrize("spin,aoa", [(25.0, 20.0), (-32.0, 12.0), (5.0, 35.0)])
def test_angular_momentum_form_equals_body_frame_euler_equations(spin, aoa):
    params = ModelParams(puck=Puck(mass=0.17))
    launch = launch_from_angles(30, 7, 1, aoa, spin)
    rot = Rotation.from_quat(launch.orientation)
    y0 = np.concatenate([launch.position, launch.velocity, launch.orientation,
                         rot.inv().apply(launch.omega)])
    ref = solve_ivp(_euler_body_reference(params), (0, 0.3), y0, method="DOP853", rtol=1e-11, atol=1e-12)
    ours = simulate(launch, params, Stop(time=0.3), rtol=1e-10)
    assert np.allclose(ours.position, ref.y[0:3, -1], atol=1e-8, rtol=0)
    assert np.allclose(ours.velocity, ref.y[3:6, -1], atol=1e-7, rtol=0)
    # The full orientation (face normal and spin phase) and the angular velocity.
    rel = Rotation.from_quat(ref.y[6:10, -1]).inv() * Rotation.from_quat(ours.quaternion)
    assert np.degrees(rel.magnitude()) < 1e-4
    w_ref = Rotation.from_quat(ref.y[6:10, -1]).apply(ref.y[10:13, -1])
    assert np.allclose(ours.omega, w_ref, atol=1e-5)
    # At the default tolerance the position is still good to a few micrometres.
    default = simulate(launch, params, Stop(time=0.3))
    assert np.allclose(default.position, ref.y[0:3, -1], atol=5e-6, rtol=0)


def test_derivative_has_no_side_effects():
    params = ModelParams()
    f = Derivative(params)
    y = initial_state(launch_from_angles(30, 7, 0, 20, 25), params)
    y_copy = y.copy()
    a, b = f(0.0, y), f(0.0, y)
    assert np.array_equal(a, b) and np.array_equal(y, y_copy)
    stacked = np.repeat(y[:, None], 3, axis=1)
    assert np.allclose(f(0.0, stacked)[:, 1], a, rtol=1e-12, atol=1e-15)
