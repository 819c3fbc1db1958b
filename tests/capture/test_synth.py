"""The capture synthesiser: truth consistency, pre-release phase, gaps, visibility, file formats."""

from __future__ import annotations

import numpy as np
import pytest

from puckapp.capture.io import read_capture
from puckapp.capture.markerset import THESIS_TRIANGLE
from puckapp.capture.processing import rigid_body_poses
from puckapp.capture.synth import shot_launch, synthesize_shot, write_formats
from puckapp.physics import ModelParams, Stop, simulate


def test_noise_free_markers_follow_the_closed_form_truth():
    sc = synthesize_shot(shot_launch(28.0, 8.0, -2.0, 15.0, -30.0), noise_m=0.0, seed=1)
    cap, truth = sc.capture, sc.truth
    cols = [cap.index(l) for l in truth.puck_labels]
    pts = cap.xyz[:, cols, :]
    r = truth.release_row
    m = len(truth.flight.t)
    t = np.arange(m) / cap.rate_hz
    np.testing.assert_allclose(truth.flight.t, t, atol=1e-12)
    closed = np.array([truth.position_at(x) for x in t])
    np.testing.assert_allclose(truth.flight.obs.position, closed, atol=1e-9)
    d = np.linalg.norm(pts[:, :, None, :] - pts[:, None, :, :], axis=3)
    seen = ~np.isnan(d).any(axis=(1, 2))
    np.testing.assert_allclose(d[seen], np.broadcast_to(THESIS_TRIANGLE.distances(), d[seen].shape), atol=1e-9)
    # the reference marker does not move; the capture ends flight_s after release
    ref = cap.marker("ref")
    assert np.ptp(ref, axis=0).max() == 0.0
    assert cap.n_frames == r + 1 + round(0.12 * cap.rate_hz)


def test_maximum_speed_is_at_release():
    sc = synthesize_shot(noise_m=0.0, seed=0)
    cap, truth = sc.capture, sc.truth
    _, com, _ = rigid_body_poses(cap.xyz[:, [cap.index(l) for l in truth.puck_labels], :],
                                 THESIS_TRIANGLE.body)
    speed = np.linalg.norm(np.diff(com, axis=0), axis=1) * cap.rate_hz
    pre = speed[: truth.release_row]
    assert pre.max() < truth.launch.speed
    assert np.all(np.diff(pre) > 0)  # the stick accelerates the puck


def test_gaps_visibility_and_extra_markers():
    sc = synthesize_shot(seed=2, gaps=((1, 3, 4),), visible_until_y=2.0, flight_s=0.2,
                         extra_markers={"goal_post": (1.0, 7.5, 0.5)})
    cap, truth = sc.capture, sc.truth
    r = truth.release_row
    present = cap.present()
    j = cap.index(truth.puck_labels[1])
    assert not present[r + 3:r + 7, j].any() and present[r + 2, j] and present[r + 7, j]
    com_y = truth.flight.obs.position[:, 1]
    gone = r + int(np.flatnonzero(com_y > 2.0)[0])
    assert not present[gone:, cap.index(truth.puck_labels[0])].any()
    assert present[:, cap.index("goal_post")].all() and present[:, cap.index("ref")].all()


def test_aero_truth_is_the_flight_model():
    params = ModelParams()
    sc = synthesize_shot(params=params, seed=0, noise_m=0.0)
    f = simulate(sc.truth.launch, params, Stop(plane_y=10.0))
    pos, t = sc.truth.at_plane(10.0)
    np.testing.assert_allclose(pos, f.position, atol=1e-12)
    with pytest.raises(Exception):
        sc.truth.position_at(0.1)


def test_ballistic_truth_at_plane_is_closed_form():
    sc = synthesize_shot(seed=0)
    pos, t = sc.truth.at_plane(7.5)
    f = simulate(sc.truth.launch, ModelParams(aero=False), Stop(plane_y=7.5))
    np.testing.assert_allclose(pos, f.position, atol=1e-6)
    assert t == pytest.approx(f.t, abs=1e-7)


def test_written_in_all_three_formats(tmp_path):
    sc = synthesize_shot(seed=3)
    paths = write_formats(sc.capture, tmp_path)
    assert {p.suffix for p in paths.values()} == {".csv", ".c3d", ".tsv"}
    for fmt, p in paths.items():
        back = read_capture(p)
        assert back.format == fmt and back.labels == sc.capture.labels
        np.testing.assert_allclose(back.xyz, sc.capture.xyz, atol=2e-6, equal_nan=True)
