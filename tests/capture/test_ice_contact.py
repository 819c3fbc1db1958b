"""Ice contact through `analyze`: the shot stops where the puck's rim touches the ice, not where its centre
of mass would reach z = 0 (the flight model's own check is in tests/physics/test_flight.py)."""

from __future__ import annotations

import math

import numpy as np

from puckapp.capture.analyze import AnalysisOptions, analyze_loaded
from puckapp.capture.synth import shot_launch, synthesize_shot
from puckapp.physics import ModelParams, Puck

BALLISTIC = ModelParams(aero=False)
G = BALLISTIC.gravity


def test_a_low_shot_hits_the_ice_when_its_rim_touches():
    launch = shot_launch(20.0, 4.0, 0.0, 25.0, 22.0)  # face tilted 29 deg: the rim is 24 mm below the centre
    sc = synthesize_shot(launch, seed=8, params=BALLISTIC)
    ref = np.array(sc.truth.reference_position)
    a = analyze_loaded(sc.capture, AnalysisOptions(target_offset=tuple(np.array((0.0, 15.0, 0.76)) - ref)),
                       BALLISTIC)
    assert a.status == "ok" and a.impact.hit_ice and a.impact.stopped_by == "ice"
    # Gravity only: the face normal stays put, so the rim's lowest point is a constant c below the centre.
    nz = launch.normal[2]
    puck = Puck()
    c = 0.5 * puck.thickness * abs(nz) + puck.radius * math.sqrt(1 - nz * nz)
    vz, z0 = launch.velocity[2], launch.position[2]
    t_rim = (vz + math.sqrt(vz * vz + 2 * G * (z0 - c))) / G
    t_centre = (vz + math.sqrt(vz * vz + 2 * G * z0)) / G
    t = a.impact.time_s + a.launch.epoch_s - sc.truth.release_time_s  # since release
    assert abs(t - t_rim) < 2e-3 and t_centre - t_rim > 5e-3
    assert abs((a.impact.z_cm / 100 + 0.76) - c) < 2e-3  # the centre stops c above the ice
