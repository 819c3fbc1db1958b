"""The launch fit follows the face normal's precession: no spin-signed sideways velocity error."""

from __future__ import annotations

import numpy as np
import pytest

from puckapp.capture.analyze import AnalysisOptions, analyze_loaded
from puckapp.capture.synth import synthesize_shot
from puckapp.physics import ModelParams, launch_from_angles


@pytest.mark.parametrize("spin", [25.0, -25.0])
def test_noise_free_launch_velocity_is_exact_for_a_precessing_puck(spin):
    # The pitch moment turns a spinning puck's face normal at ~0.4 rad/s; the markers sit 20 mm above
    # the centre, so a fixed normal would read ~9 mm/s of sideways velocity, with the sign of the spin.
    params = ModelParams()
    syn = synthesize_shot(launch_from_angles(30, 7, 0, 20, spin), params=params, noise_m=0.0, seed=3)
    r = analyze_loaded(syn.capture, AnalysisOptions(target_offset=(2.0, 9.0, 0.76)), params)
    truth = syn.truth.state_at(r.launch.epoch_s - syn.truth.release_time_s)
    dv = np.array(r.launch.state.velocity) - truth.velocity
    assert np.max(np.abs(dv)) < 1e-3
    dr = np.array(r.launch.state.position) - truth.position
    assert np.max(np.abs(dr)) < 1e-4  # the model's acceleration is taken out, not only gravity
