"""Marker identification, processing (pose, gaps, filter), phase definition and exclusion criteria."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from puckapp.capture.analyze import AnalysisOptions, analyze_loaded
from puckapp.capture.launch import PhaseDefinition, reason_code
from puckapp.capture.markerset import THESIS_TRIANGLE, MarkerSet, identify_markers, load_marker_set
from puckapp.capture.processing import ProcessingOptions, lowpass, rigid_body_poses, track_puck
from puckapp.capture.synth import shot_launch, synthesize_shot
from puckapp.capture.types import Capture
from puckapp.errors import PuckappError
from puckapp.physics import ModelParams

BALLISTIC = ModelParams(aero=False)


def options_for(sc, centre=(0.0, 7.5, 0.9), **kw) -> AnalysisOptions:
    ref = np.array(sc.truth.reference_position)
    return AnalysisOptions(target_offset=tuple(np.array(centre) - ref), **kw)


# ---------------------------------------------------------------- marker set and identification

def test_default_triangle_is_30_40_50():
    d = THESIS_TRIANGLE.distances() * 1e3
    assert sorted(np.round(d[np.triu_indices(3, 1)], 6)) == [30.0, 40.0, 50.0]
    assert np.all(THESIS_TRIANGLE.body[:, 2] > 0)  # markers on the +Z' face


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_markers_identified_by_distance_whatever_the_labels(seed):
    sc = synthesize_shot(seed=seed, puck_labels=("zz", "aa", "mm"))
    cap = sc.capture
    ident = identify_markers(cap.labels, cap.xyz, THESIS_TRIANGLE)
    assert ident.labels == sc.truth.puck_labels == ("zz", "aa", "mm")
    assert ident.max_distance_error_m < 0.002


def test_explicit_names_and_wrong_names():
    sc = synthesize_shot(seed=1)
    cap = sc.capture
    ms = THESIS_TRIANGLE.with_labels(("puck:m1", "puck:m2", "puck:m3"))
    assert identify_markers(cap.labels, cap.xyz, ms).labels == ("puck:m1", "puck:m2", "puck:m3")
    swapped = THESIS_TRIANGLE.with_labels(("puck:m2", "puck:m1", "puck:m3"))
    with pytest.raises(PuckappError, match="mm apart, the marker set says"):
        identify_markers(cap.labels, cap.xyz, swapped)
    with pytest.raises(PuckappError, match="not in the file"):
        identify_markers(cap.labels, cap.xyz, THESIS_TRIANGLE.with_labels(("a", "b", "c")))


def _drop(cap: Capture, label: str) -> Capture:
    keep = [i for i, l in enumerate(cap.labels) if l != label]
    return Capture("two.csv", cap.format, cap.rate_hz, cap.first_frame,
                   tuple(cap.labels[i] for i in keep), cap.xyz[:, keep, :])


def test_only_two_puck_markers_is_refused():
    cap = _drop(synthesize_shot(seed=2).capture, "puck:m3")
    with pytest.raises(PuckappError, match=r"two\.csv: only 2 of the 3 puck markers found"):
        identify_markers(cap.labels, cap.xyz, THESIS_TRIANGLE, "two.csv")


def test_marker_set_matching_nothing_is_refused():
    cap = synthesize_shot(seed=2).capture
    big = MarkerSet(("a", "b", "c"), ((-0.06, 0, 0.02), (0.06, 0, 0.02), (-0.02, 0.07, 0.02)))
    with pytest.raises(PuckappError, match="no recorded markers match the marker set"):
        identify_markers(cap.labels, cap.xyz, big, "x.csv")


def test_symmetric_marker_set_needs_labels():
    eq = MarkerSet(("a", "b", "c"), ((0.0, 0.03, 0.02), (0.026, -0.015, 0.02), (-0.026, -0.015, 0.02)))
    cap = synthesize_shot(seed=0, marker_set=eq).capture
    with pytest.raises(PuckappError, match="symmetric"):
        identify_markers(cap.labels, cap.xyz, eq)
    ident = identify_markers(cap.labels, cap.xyz, eq.with_labels(("puck:m1", "puck:m2", "puck:m3")))
    assert ident.labels == ("puck:m1", "puck:m2", "puck:m3")


def test_two_pucks_in_view_are_ambiguous():
    sc = synthesize_shot(seed=0)
    cap = sc.capture
    shifted = cap.xyz[:, [cap.index(l) for l in sc.truth.puck_labels], :] + np.array([0.5, 0.0, 0.0])
    xyz = np.concatenate([cap.xyz, shifted], axis=1)
    two = Capture("", cap.format, cap.rate_hz, 1, cap.labels + ("b1", "b2", "b3"), xyz)
    with pytest.raises(PuckappError, match="two sets of markers match"):
        identify_markers(two.labels, two.xyz, THESIS_TRIANGLE)


def test_marker_set_file(tmp_path):
    p = tmp_path / "set.json"
    p.write_text(json.dumps({"units": "mm", "tolerance_mm": 2, "reference_marker": "ref", "markers": [
        {"name": "L", "position": [-25, 0, 20]}, {"name": "R", "position": [25, 0, 20]},
        {"name": "A", "position": [-7, 24, 20]}]}))
    ms = load_marker_set(p)
    np.testing.assert_allclose(ms.body, THESIS_TRIANGLE.body)
    assert ms.tolerance_m == pytest.approx(0.002) and ms.reference_marker == "ref" and ms.labels is None
    bad_cases = [
        ("{", "not a JSON marker-set file"),
        (json.dumps({"markers": [{"position": [0, 0, 0]}, {"position": [1, 0, 0]}]}), "at least 3"),
        (json.dumps({"markers": [{"position": [0, 0, 0]}, {"position": [1, 0, 0]}, {"position": [2, 0, 0]}]}),
         "collinear"),
        (json.dumps({"markers": [{"position": [0, 0]}] * 3}), "three finite numbers"),
        (json.dumps({"units": "in", "markers": []}), "units"),
        (json.dumps({"markers": [{"position": [0, 0, 0], "label": "a"}, {"position": [1, 0, 0]},
                                 {"position": [0, 1, 0]}]}), "every marker or for none"),
        (json.dumps({"markerz": []}), '"markers" list'),
    ]
    for i, (text, msg) in enumerate(bad_cases):
        q = tmp_path / f"bad{i}.json"
        q.write_text(text)
        with pytest.raises(PuckappError, match=msg) as exc:
            load_marker_set(q)
        assert str(q) in str(exc.value) and "\n" not in str(exc.value)


# ---------------------------------------------------------------- processing

def test_filter_is_second_order_butterworth_run_twice():
    """Gain |H|^2 of a digital (bilinear) 2nd-order Butterworth: -6 dB at 50 Hz, zero phase."""
    rate = 240.0
    t = np.arange(2400) / rate
    warp = math.tan(math.pi * 50.0 / rate)
    for f in (10.0, 25.0, 50.0, 80.0):
        expected = 1.0 / (1.0 + (math.tan(math.pi * f / rate) / warp) ** 4)
        x = np.sin(2 * np.pi * f * t)[:, None]
        y = lowpass(x, rate, ProcessingOptions())
        mid = slice(400, -400)
        gain = np.std(y[mid]) / np.std(x[mid])
        assert gain == pytest.approx(expected, rel=0.01)
        # zero phase: the filtered sine is in step with the input
        assert np.corrcoef(x[mid, 0], y[mid, 0])[0, 1] > 0.999
    assert lowpass(np.zeros((9, 3)), rate, ProcessingOptions()) is None  # too short: left unfiltered


def test_kabsch_pose_recovers_truth_without_noise():
    sc = synthesize_shot(seed=0, noise_m=0.0)
    cap = sc.capture
    cols = [cap.index(l) for l in sc.truth.puck_labels]
    ok, com, quat = rigid_body_poses(cap.xyz[:, cols, :], THESIS_TRIANGLE.body)
    r = sc.truth.release_row
    m = len(sc.truth.flight.t)
    assert ok[r:r + m].all()
    np.testing.assert_allclose(com[r:r + m], sc.truth.flight.obs.position, atol=1e-9)
    err = (Rotation.from_quat(quat[r:r + m]) * Rotation.from_quat(sc.truth.flight.obs.quaternion).inv()).magnitude()
    assert err.max() < 1e-7
    # two visible markers: no pose
    pts = cap.xyz[:, cols, :].copy()
    pts[r, 0] = np.nan
    ok2, _, _ = rigid_body_poses(pts, THESIS_TRIANGLE.body)
    assert not ok2[r] and ok2[r + 1]


def test_short_gaps_filled_long_gaps_split_segments():
    sc = synthesize_shot(seed=0, noise_m=0.0, gaps=((0, 10, 3), (1, 40, 8)), flight_s=0.3)
    cap = sc.capture
    cols = [cap.index(l) for l in sc.truth.puck_labels]
    tr = track_puck(cap.xyz[:, cols, :], THESIS_TRIANGLE.body, cap.rate_hz)
    r = sc.truth.release_row
    assert not tr.measured[r + 10:r + 13].any() and tr.valid[r + 10:r + 13].all()
    truth = sc.truth.flight.obs
    np.testing.assert_allclose(tr.com_raw[r + 10:r + 13], truth.position[10:13], atol=2e-4)
    err = (Rotation.from_quat(tr.quat[r + 10:r + 13]) * Rotation.from_quat(truth.quaternion[10:13]).inv())
    assert np.degrees(err.magnitude()).max() < 1.0  # a 45 deg/frame spin carried across the gap
    assert not tr.valid[r + 40:r + 48].any()
    assert len(tr.segments) == 2 and tr.segments[0][1] == r + 40 and tr.segments[1][0] == r + 48


def test_phase_frames_scale_with_rate():
    ph = PhaseDefinition()
    assert ph.frames(240.0) == (5, 14)
    assert ph.frames(480.0) == (10, 27)
    assert ph.frames(100.0) == (2, 6)


# ---------------------------------------------------------------- exclusions

def test_clean_shot_is_ok():
    sc = synthesize_shot(seed=4)
    a = analyze_loaded(sc.capture, options_for(sc), BALLISTIC)
    assert a.status == "ok" and a.reasons == ()
    assert abs(a.release_frame - (sc.capture.first_frame + sc.truth.release_row)) <= 2


def test_wobble_is_excluded():
    sc = synthesize_shot(seed=4, wobble_deg=45.0)
    a = analyze_loaded(sc.capture, options_for(sc), BALLISTIC)
    assert a.status == "excluded" and a.reason_codes == ("excessive_wobble",)
    assert a.launch.fit.wobble_deg > 30
    loose = options_for(sc, thresholds=type(AnalysisOptions.__dataclass_fields__["thresholds"].default_factory())(
        max_wobble_deg=60.0))
    assert analyze_loaded(sc.capture, loose, BALLISTIC).status == "ok"
    mild = synthesize_shot(seed=4, wobble_deg=15.0)
    assert analyze_loaded(mild.capture, options_for(mild), BALLISTIC).status == "ok"


def test_position_jump_is_a_measurement_error():
    """A 10 cm jump of the whole puck inside the phase (a calibration or labelling glitch): |v| dips."""
    jump = tuple((j, row, (0.0, -0.10, 0.0)) for j in range(3) for row in range(10, 29))
    sc = synthesize_shot(seed=5, spikes=jump)
    a = analyze_loaded(sc.capture, options_for(sc), BALLISTIC)
    assert a.reason_codes == ("measurement_error",)
    assert a.launch.fit.speed_change_mps > 4.5
    # the same capture without the jump passes
    clean = synthesize_shot(seed=5)
    assert analyze_loaded(clean.capture, options_for(clean), BALLISTIC).status == "ok"


def test_noise_spike_moves_release_like_the_thesis_definition():
    """A single-frame spike inside the phase is the fastest frame: release (max speed) moves to it."""
    spike = tuple((j, 9, (0.0, 0.05, 0.0)) for j in range(3))
    sc = synthesize_shot(seed=5, spikes=spike, flight_s=0.2)
    a = analyze_loaded(sc.capture, options_for(sc), BALLISTIC)
    assert a.release_frame > sc.capture.first_frame + sc.truth.release_row + 5


def test_missing_marker_in_phase_is_insufficient_data():
    sc = synthesize_shot(seed=6, gaps=((2, 8, 6),))
    a = analyze_loaded(sc.capture, options_for(sc), BALLISTIC)
    assert a.status == "excluded" and a.reason_codes == ("insufficient_data",)
    # the marker is named as the capture labels it, not by its role in the marker set ("apex")
    named = a.reasons[0].split("marker(s) ", 1)[1].split(" missing", 1)[0]
    assert named in sc.capture.labels and named != "ref" and "apex" not in a.reasons[0] and a.launch is None
    # The same gap, short enough to fill, is recovered
    sc2 = synthesize_shot(seed=6, gaps=((2, 8, 3),))
    assert analyze_loaded(sc2.capture, options_for(sc2), BALLISTIC).status == "ok"


def test_puck_not_seen_long_enough_is_insufficient_data():
    sc = synthesize_shot(seed=7, flight_s=0.05)
    a = analyze_loaded(sc.capture, options_for(sc), BALLISTIC)
    assert a.status == "excluded" and a.reason_codes == ("insufficient_data",)
    assert reason_code(a.reasons[0]) == "insufficient_data"


def test_low_rate_spin_aliasing_is_flagged():
    sc = synthesize_shot(shot_launch(spin_rps=45.0), rate_hz=100.0, seed=1)
    a = analyze_loaded(sc.capture, options_for(sc, processing=ProcessingOptions(cutoff_hz=40.0)), BALLISTIC)
    assert any("aliasing" in r for r in a.reasons)
    ok = synthesize_shot(shot_launch(spin_rps=25.0), rate_hz=120.0, seed=1)
    assert analyze_loaded(ok.capture, options_for(ok), BALLISTIC).status == "ok"


def test_reference_marker_is_the_still_one_or_the_named_one():
    sc = synthesize_shot(seed=3, extra_markers={"wand": (1.0, 2.0, 0.5)})
    cap = sc.capture
    xyz = cap.xyz.copy()
    j = cap.index("wand")
    xyz[:, j, 0] += np.linspace(0, 0.03, cap.n_frames)  # the wand drifts a little: ref stays stiller
    moved = Capture("", cap.format, cap.rate_hz, 1, cap.labels, xyz)
    a = analyze_loaded(moved, options_for(sc), BALLISTIC)
    assert a.reference_marker == "ref"
    np.testing.assert_allclose(a.reference_position_m, sc.truth.reference_position, atol=1e-4)
    np.testing.assert_allclose(a.target_centre_m, (0.0, 7.5, 0.9), atol=1e-4)
    b = analyze_loaded(moved, options_for(sc, reference_marker="wand"), BALLISTIC)
    assert b.reference_marker == "wand"
    assert b.target_centre_m[0] - a.target_centre_m[0] == pytest.approx(3.0 + 0.015, abs=1e-3)
    with pytest.raises(PuckappError, match="one of the puck markers"):
        analyze_loaded(moved, options_for(sc, reference_marker="puck:m1"), BALLISTIC)
    only_puck = Capture("p.csv", cap.format, cap.rate_hz, 1, sc.truth.puck_labels,
                        cap.xyz[:, [cap.index(l) for l in sc.truth.puck_labels], :])
    with pytest.raises(PuckappError, match="no reference marker"):
        analyze_loaded(only_puck, options_for(sc), BALLISTIC)
