"""Trap: a marker triangle placed the other way round (mirror image) has the same distances.

Without the pre-release pose it is fitted with zero residual, the face normal flipped and the
centre of mass 40 mm off; puckapp tells the handedness from the puck on the ice before release and
excludes the shot, naming its markers, where that cannot decide.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from puckapp.capture.analyze import AnalysisOptions, analyze_loaded, predict, summarize
from puckapp.capture.handedness import mirror_ambiguous, mirror_offset_m
from puckapp.capture.markerset import THESIS_TRIANGLE, MarkerSet
from puckapp.capture.synth import shot_launch, synthesize_shot
from puckapp.capture.types import Capture
from puckapp.physics import ModelParams

BALLISTIC = ModelParams(aero=False)
MIRROR = THESIS_TRIANGLE.mirrored()
LABELS = ("puck:a", "puck:b", "puck:c")


def _options(sc, **kw) -> AnalysisOptions:
    ref = np.array(sc.truth.reference_position)
    return AnalysisOptions(target_offset=tuple(np.array((0.0, 7.5, 0.9)) - ref), **kw)


def _normal(q) -> np.ndarray:
    return Rotation.from_quat(q).apply([0.0, 0.0, 1.0])


def test_the_mirror_image_has_the_same_distances_and_puts_the_centre_40_mm_away():
    np.testing.assert_allclose(MIRROR.distances(), THESIS_TRIANGLE.distances(), atol=1e-15)
    assert mirror_ambiguous(THESIS_TRIANGLE) and mirror_offset_m(THESIS_TRIANGLE) == pytest.approx(0.040)


@pytest.mark.parametrize("params", [BALLISTIC, ModelParams()], ids=["ballistic", "aero"])
@pytest.mark.parametrize("marker_set", [THESIS_TRIANGLE, MIRROR], ids=["as-given", "mirrored"])
def test_either_handedness_gives_the_true_launch_and_impact(marker_set, params):
    launch = shot_launch(30.0, 6.0, 1.0, 18.0, -24.0)  # right-handed: spin negative
    sc = synthesize_shot(launch, seed=11, marker_set=marker_set, params=params, puck_labels=LABELS)
    a = analyze_loaded(sc.capture, _options(sc), params)
    assert a.status == "ok", a.reasons
    assert a.handedness.mirrored is (marker_set is MIRROR) and a.handedness.decided_by == "pre-release pose"
    assert a.handedness.votes[int(marker_set is MIRROR)] >= 50 and a.handedness.votes[int(marker_set is not MIRROR)] == 0
    truth = sc.truth.state_at(a.launch.epoch_s - sc.truth.release_time_s)
    assert np.linalg.norm(np.subtract(a.launch.position_m, truth.position)) < 1.5e-3  # centre of mass
    cos = float(_normal(a.launch.state.orientation) @ _normal(truth.orientation))
    assert np.degrees(np.arccos(min(1.0, cos))) < 2.0  # face normal
    expected = summarize(truth, params, 0.0, 0.0, a.launch.fit)
    assert a.launch.spin_rps < 0 and abs(a.launch.spin_rps - expected.spin_rps) < 0.3
    assert abs(a.launch.aoa_deg - expected.aoa_deg) < 1.5
    true_impact, _ = predict(sc.truth.launch, a.target_centre_m, params)
    assert np.hypot(a.impact.x_cm - true_impact.x_cm, a.impact.z_cm - true_impact.z_cm) < 0.6
    j = a.to_json()
    assert j["marker_handedness"]["mirrored"] is (marker_set is MIRROR)
    assert any("mirror image" in n for n in a.notes) is (marker_set is MIRROR)


def test_taking_the_mirror_image_as_given_is_the_trap():
    """What puckapp did before: zero residual, the normal flipped, the centre 40 mm off, 3.6 cm at 7.5 m."""
    sc = synthesize_shot(shot_launch(30.0, 6.0, 1.0, 18.0, 24.0), seed=11, marker_set=MIRROR, params=BALLISTIC)
    trap = analyze_loaded(sc.capture, _options(sc, marker_handedness="as-given"), BALLISTIC)
    right = analyze_loaded(sc.capture, _options(sc), BALLISTIC)
    assert trap.status == right.status == "ok"
    assert trap.launch.fit.fit_rms_m < 1e-3  # nothing in the fit shows it
    truth = sc.truth.state_at(trap.launch.epoch_s - sc.truth.release_time_s)
    assert np.linalg.norm(np.subtract(trap.launch.position_m, truth.position)) == pytest.approx(0.040, abs=2e-3)
    assert float(_normal(trap.launch.state.orientation) @ _normal(truth.orientation)) < -0.99
    assert trap.launch.spin_rps < 0 < right.launch.spin_rps and trap.launch.aoa_deg * right.launch.aoa_deg < 0
    assert np.hypot(trap.impact.x_cm - right.impact.x_cm, trap.impact.z_cm - right.impact.z_cm) > 3.0
    stated = analyze_loaded(sc.capture, _options(sc, marker_handedness="mirrored"), BALLISTIC)
    assert stated.handedness.decided_by == "stated" and stated.impact.z_cm == pytest.approx(right.impact.z_cm, abs=0.05)


def _reason(a) -> str:
    hits = [r for r in a.reasons if "mirror image" in r]
    assert len(hits) == 1, a.reasons
    return hits[0]


def test_puck_not_on_the_ice_before_release_is_excluded_naming_its_markers():
    """A lab whose z = 0 is 30 cm below the ice: neither handedness puts the puck on the ice."""
    sc = synthesize_shot(seed=3, puck_labels=LABELS, params=BALLISTIC)
    cap = sc.capture
    raised = Capture(cap.path, cap.format, cap.rate_hz, cap.first_frame, cap.labels, cap.xyz + [0.0, 0.0, 0.30])
    a = analyze_loaded(raised, _options(sc), BALLISTIC)
    assert a.status == "excluded" and a.reason_codes == ("insufficient_data",) and a.launch is None
    reason = _reason(a)
    assert "puck:a, puck:b, puck:c" in reason and "not on the ice" in reason and "apex" not in reason
    assert a.release_frame is not None and a.to_json()["marker_handedness"]["mirrored"] is None
    # Staff who know the puck can say so.
    assert analyze_loaded(raised, _options(sc, marker_handedness="as-given"), BALLISTIC).status == "ok"


def test_puck_not_seen_before_release_is_excluded_naming_its_markers():
    sc = synthesize_shot(seed=3, puck_labels=LABELS, params=BALLISTIC,
                         gaps=tuple((j, -60, 60) for j in range(3)))
    a = analyze_loaded(sc.capture, _options(sc), BALLISTIC)
    assert a.status == "excluded" and a.reason_codes == ("insufficient_data",)
    reason = _reason(a)
    assert "puck:a, puck:b, puck:c" in reason and "not seen before release" in reason


def test_a_pre_release_pose_that_says_both_is_ambiguous():
    """The first half of the frames before release from a mirrored puck, the rest from the true one."""
    kw = dict(seed=5, puck_labels=LABELS, params=BALLISTIC, shuffle_columns=False)
    given = synthesize_shot(marker_set=THESIS_TRIANGLE, **kw)
    mirrored = synthesize_shot(marker_set=MIRROR, **kw)
    xyz = given.capture.xyz.copy()
    xyz[:30] = mirrored.capture.xyz[:30]
    cap = given.capture
    a = analyze_loaded(Capture(cap.path, cap.format, cap.rate_hz, cap.first_frame, cap.labels, xyz),
                       _options(given), BALLISTIC)
    assert a.status == "excluded" and "ambiguous" in _reason(a) and "puck:a, puck:b, puck:c" in _reason(a)
    assert a.handedness.votes[0] > 10 and a.handedness.votes[1] > 10


def test_a_marker_set_off_one_plane_tells_its_mirror_image_from_the_fit():
    four = MarkerSet(("a", "b", "c", "rim"), ((-0.025, 0.0, 0.020), (0.025, 0.0, 0.020), (-0.007, 0.024, 0.020),
                                              (0.012, -0.030, 0.008)), source="four markers")
    assert not mirror_ambiguous(four)
    for ms in (four, four.mirrored()):
        sc = synthesize_shot(seed=2, marker_set=ms, params=BALLISTIC)
        a = analyze_loaded(sc.capture, _options(sc, marker_set=four), BALLISTIC)
        assert a.status == "ok" and a.handedness.decided_by == "fit residual"
        assert a.handedness.mirrored is (ms is not four)
        truth = sc.truth.state_at(a.launch.epoch_s - sc.truth.release_time_s)
        assert np.linalg.norm(np.subtract(a.launch.position_m, truth.position)) < 1.5e-3


def test_analyze_json_reports_the_handedness(tmp_path, capsys):
    from puckapp.capture.io import write_capture
    from puckapp.cli.main import main

    sc = synthesize_shot(seed=4, marker_set=MIRROR, params=BALLISTIC)
    path = tmp_path / "mirrored.csv"
    write_capture(sc.capture, path, "vicon-csv", units="mm")
    off = ",".join(f"{v:.4f}" for v in np.array((0.0, 7.5, 0.9)) - np.array(sc.truth.reference_position))
    assert main(["analyze", str(path), "--target-offset", off, "--no-aero", "--json"]) == 0
    j = json.loads(capsys.readouterr().out)
    assert j["status"] == "ok" and j["marker_handedness"]["mirrored"] is True and j["late_window"] is None
    assert j["launch"]["spin_rps"] > 0  # the synthesiser's default shot spins + (left-handed)
