"""Trap: markers hidden right after release (by the stick, the shooter) and seen again later.

The release is still found where it is, at the end of blade contact, and the thesis's rule applies:
a marker missing in the initial flight phase beyond the gap fill excludes the shot as insufficient
data. Fitting a later window is an option, off by default and flagged in the result.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from puckapp.capture.analyze import AnalysisOptions, analyze_loaded
from puckapp.capture.synth import synthesize_shot
from puckapp.physics import ModelParams

BALLISTIC = ModelParams(aero=False)
LABELS = ("puck:a", "puck:b", "puck:c")


def _options(sc, **kw) -> AnalysisOptions:
    ref = np.array(sc.truth.reference_position)
    return AnalysisOptions(target_offset=tuple(np.array((0.0, 7.5, 0.9)) - ref), **kw)


def _occluded(start: int, markers=(0, 1, 2), length: int = 25, params=BALLISTIC, seed: int = 3):
    """Markers hidden from `start` rows after release for `length` rows."""
    return synthesize_shot(seed=seed, params=params, flight_s=0.3, puck_labels=LABELS,
                           gaps=tuple((j, start, length) for j in markers))


@pytest.mark.parametrize("params", [BALLISTIC, ModelParams()], ids=["ballistic", "aero"])
@pytest.mark.parametrize("start,markers", [(1, (0, 1, 2)), (2, (0, 1, 2)), (1, (1,)), (3, (2,))])
def test_hidden_right_after_release_is_insufficient_data_at_the_true_release(start, markers, params):
    sc = _occluded(start, markers, params=params)
    true_release = sc.capture.first_frame + sc.truth.release_row
    a = analyze_loaded(sc.capture, _options(sc), params)
    assert a.status == "excluded" and a.reason_codes == ("insufficient_data",) and a.launch is None
    assert abs(a.release_frame - true_release) <= 1, (a.release_frame, true_release)
    assert a.phase_frames == (a.release_frame + 5, a.release_frame + 18)  # release + 20 ms, 54 ms at 240 Hz
    (reason,) = a.reasons
    hidden = ", ".join(LABELS[j] for j in markers)
    assert f"puck marker(s) {hidden} missing" in reason and "initial flight phase" in reason
    assert a.late_window is None and a.to_json()["late_window"] is None


def test_the_late_window_option_analyses_the_shot_and_flags_it():
    sc = _occluded(1)
    true_release = sc.capture.first_frame + sc.truth.release_row
    a = analyze_loaded(sc.capture, _options(sc, late_window=True), BALLISTIC)
    assert a.status == "ok" and a.reasons == ()
    assert abs(a.release_frame - true_release) <= 1  # the release stays where it is
    late = a.to_json()["late_window"]
    # The gap ends 26 rows after release: the first fully tracked 14 frames start there.
    assert late["phase_frames"][0] == true_release + 26 and late["frames_late"] == late["phase_frames"][0] - (
        a.release_frame + 5)
    assert late["thesis_phase_frames"] == [a.release_frame + 5, a.release_frame + 18]
    assert any("initial flight phase" in r for r in late["instead_of"])
    assert a.phase_frames == tuple(late["phase_frames"])
    (note,) = [n for n in a.notes if n.startswith("late window")]
    assert f"{late['frames_late']} frames" in note and "thesis" in note
    truth = sc.truth.state_at(a.launch.epoch_s - sc.truth.release_time_s)
    assert np.linalg.norm(np.subtract(a.launch.position_m, truth.position)) < 2e-3
    assert np.linalg.norm(np.subtract(a.launch.velocity_mps, truth.velocity)) < 0.05
    # The stored shot carries both (the importer stores the analysis JSON with its notes).
    from puckapp.store.importer import analysis_record

    rec = analysis_record(a)
    assert rec["analysis"]["late_window"] == late and note in rec["analysis"]["notes"]


def test_late_window_needs_a_tracked_window_within_a_quarter_second():
    sc = _occluded(1, length=200)  # lost for the rest of the capture
    a = analyze_loaded(sc.capture, _options(sc, late_window=True), BALLISTIC)
    assert a.status == "excluded" and a.late_window is None


def test_release_hidden_in_the_gap_is_not_captured():
    """Lost 4 frames before release, seen again in flight: the release itself was never seen."""
    sc = _occluded(-4)
    a = analyze_loaded(sc.capture, _options(sc), BALLISTIC)
    assert a.status == "excluded" and any(r.startswith("insufficient data: release not captured") for r in a.reasons)
    flagged = analyze_loaded(sc.capture, _options(sc, late_window=True), BALLISTIC)
    assert flagged.status == "ok" and any("release not captured" in r for r in flagged.late_window["instead_of"])


def test_a_gap_after_the_initial_flight_phase_changes_nothing():
    sc = _occluded(25, length=20)
    clean = synthesize_shot(seed=3, params=BALLISTIC, flight_s=0.3, puck_labels=LABELS)
    a, b = (analyze_loaded(s.capture, _options(s), BALLISTIC) for s in (sc, clean))
    assert a.status == b.status == "ok" and a.release_frame == b.release_frame and a.late_window is None
    assert a.impact.z_cm == pytest.approx(b.impact.z_cm, abs=0.05)


def test_analyze_cli_late_window_flag(tmp_path, capsys):
    from puckapp.capture.io import write_capture
    from puckapp.cli.main import main

    sc = _occluded(1)
    path = tmp_path / "occluded.csv"
    write_capture(sc.capture, path, "vicon-csv", units="mm")
    off = ",".join(f"{v:.4f}" for v in np.array((0.0, 7.5, 0.9)) - np.array(sc.truth.reference_position))
    assert main(["analyze", str(path), "--target-offset", off, "--no-aero", "--json"]) == 0
    plain = json.loads(capsys.readouterr().out)
    assert plain["status"] == "excluded" and plain["late_window"] is None
    assert main(["analyze", str(path), "--target-offset", off, "--no-aero", "--json", "--late-window"]) == 0
    late = json.loads(capsys.readouterr().out)
    assert late["status"] == "ok" and late["late_window"]["frames_late"] > 0
    assert late["release_frame"] == plain["release_frame"]
    assert main(["analyze", str(path), "--target-offset", off, "--no-aero", "--late-window"]) == 0
    assert "note: late window" in capsys.readouterr().out
