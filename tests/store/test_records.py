"""Typed stored records (puckapp.store.records): a reader for every layout puckapp has stored, and
the current layout round-trips with nothing lost."""

from __future__ import annotations

import json

import pytest

from puckapp.errors import PuckappError
from puckapp.store.records import RECORD_VERSION, LaunchRecord, Measurement, Prediction

# Layouts as the store wrote them (git history of puckapp/store and puckapp/capture/analyze.py).
V0_PREDICTION = {"x_m": -0.05, "z_m": 0.81, "radial": 0.094, "time": 0.33, "hit_ice": False}  # 2eac68d
V0_MEASURED = {"x_m": 0.0, "z_m": 0.8}
V1_PREDICTION = {"x_cm": 4.25, "z_cm": -3.5, "radial_cm": 5.506, "time_s": 0.212, "hit_ice": False,  # 618c113
                 "stopped_by": "plane", "plane_y_m": 6.0, "position_m": [0.11, 6.0, 0.93],
                 "target_centre_m": [0.0675, 6.0, 0.965]}
V1_RERUN_PREDICTION = {"x_cm": 4.0, "z_cm": -3.0, "radial_cm": 5.0, "time_s": 0.21, "hit_ice": True,  # 60acc4b rerun
                       "target_centre_m": [0.0675, 6.0, 0.965]}
V1_MEASURED = {"x_cm": 4.0, "z_cm": -3.1, "y_m": 6.0, "time_s": 0.21, "error_x_cm": 0.25, "error_z_cm": -0.4}
V1_LAUNCH = {"speed_mps": 28.1, "spin_rps": 21.0, "aoa_deg": 12.0, "elevation_deg": 6.5, "azimuth_deg": 0.4,
             "advance_ratio": 0.18, "position_m": [0.0, 0.3, 0.02], "velocity_mps": [0.2, 27.9, 3.2],
             "orientation_xyzw": [0.0, 0.0, 0.0, 1.0], "omega_radps": [0.0, 0.0, 131.9], "epoch_s": 0.1,
             "release_time_s": 0.08, "speed_change_mps": 0.1, "wobble_deg": 1.0, "fit_rms_mm": 0.4,
             "state": {"position": [0.0, 0.3, 0.02], "velocity": [0.2, 27.9, 3.2],
                       "orientation": [0.0, 0.0, 0.0, 1.0], "omega": [0.0, 0.0, 131.9]}}
V2_PREDICTION = {**V1_PREDICTION, "sigma_x_cm": 0.31, "sigma_z_cm": 0.45, "corr": -0.2}  # f829f65
V2_PREDICTION_NO_SIGMA = {**V1_PREDICTION, "sigma_x_cm": None, "sigma_z_cm": None, "corr": None}
V2_LAUNCH = {**V1_LAUNCH, "marker_noise_mm": 0.5}


def test_version_0_metres_are_read_as_centimetres():
    p = Prediction.from_json(V0_PREDICTION)
    assert p.version == 0
    assert (p.x_cm, p.z_cm, p.radial_cm, p.time_s, p.hit_ice) == pytest.approx((-5.0, 81.0, 9.4, 0.33, False))
    assert p.xz_cm == pytest.approx((-5.0, 81.0)) and p.uncertainty is None
    m = Measurement.from_json(V0_MEASURED)
    assert m.version == 0 and (m.x_cm, m.z_cm) == (0.0, 80.0) and m.error_xz_cm is None
    # the mapping view is what was stored, so code reading keys sees the stored layout
    assert p == V0_PREDICTION and p["x_m"] == -0.05 and "x_cm" not in p


def test_version_1_import_and_rerun_layouts():
    p = Prediction.from_json(V1_PREDICTION)
    assert p.version == 1 and p.stopped_by == "plane" and p.plane_y_m == 6.0
    assert p.target_centre_m == (0.0675, 6.0, 0.965) and p.position_m == (0.11, 6.0, 0.93)
    r = Prediction.from_json(V1_RERUN_PREDICTION)
    assert r.version == 1 and r.hit_ice is True and r.stopped_by is None and r.plane_y_m is None
    m = Measurement.from_json(V1_MEASURED)
    assert (m.x_cm, m.z_cm, m.y_m, m.error_x_cm, m.error_z_cm) == (4.0, -3.1, 6.0, 0.25, -0.4)
    launch = LaunchRecord.from_json(V1_LAUNCH)
    assert launch.version == 1 and launch.speed_mps == 28.1 and launch.marker_noise_mm is None
    state = launch.launch_state()
    assert state is not None and state.velocity == (0.2, 27.9, 3.2) and state.omega == (0.0, 0.0, 131.9)
    assert launch.extra["orientation_xyzw"] == [0.0, 0.0, 0.0, 1.0]  # kept, not lost


def test_version_2_uncertainty():
    p = Prediction.from_json(V2_PREDICTION)
    assert p.version == 2 and p.uncertainty is not None
    assert (p.uncertainty.sigma_x_cm, p.uncertainty.sigma_z_cm, p.uncertainty.corr) == (0.31, 0.45, -0.2)
    none = Prediction.from_json(V2_PREDICTION_NO_SIGMA)
    assert none.version == 2 and none.uncertainty is None
    assert LaunchRecord.from_json(V2_LAUNCH).marker_noise_mm == 0.5


@pytest.mark.parametrize("record, data", [
    (Prediction, V0_PREDICTION), (Prediction, V1_PREDICTION), (Prediction, V1_RERUN_PREDICTION),
    (Prediction, V2_PREDICTION), (Measurement, V0_MEASURED), (Measurement, V1_MEASURED),
    (LaunchRecord, V1_LAUNCH), (LaunchRecord, V2_LAUNCH), (Prediction, {**V2_PREDICTION, "future_key": [1, 2]}),
])
def test_every_version_upgrades_to_the_current_one_and_round_trips(record, data):
    rec = record.from_json(data)
    current = rec.to_json()
    assert current["version"] == RECORD_VERSION
    again = record.from_json(json.loads(json.dumps(current)))
    assert again.version == RECORD_VERSION and again == rec and again.to_json() == current
    for k, v in data.items():  # every stored key survives, in its current name
        if k in current:
            assert current[k] == pytest.approx(v) if isinstance(v, float) else current[k] == v, k


def test_a_newer_version_than_this_puckapp_is_refused():
    with pytest.raises(PuckappError, match="record version 99 is newer"):
        Prediction.from_json({**V2_PREDICTION, "version": 99})


def test_a_measurement_gets_a_new_model_error():
    m = Measurement.from_json(V1_MEASURED).with_error(1.5, -2.5)
    assert (m.error_x_cm, m.error_z_cm, m.x_cm, m.version) == (1.5, -2.5, 4.0, RECORD_VERSION)


def test_stored_shots_of_old_layouts_read_as_records(tmp_path):
    from puckapp.store import add_player, add_shot, create_session, get_shot, open_store, parse_target

    capture = tmp_path / "a.csv"
    capture.write_bytes(b"Trajectories\n100\n")
    with open_store(tmp_path / "data") as store:
        add_player(store, "Ann", "L")
        s = create_session(store, date="2026-01-02", targets=[parse_target("top:0,6,1")])
        sid = add_shot(store, player="Ann", session_id=s.id, shot_type="wrist", target="top", capture_path=capture,
                       analysis={"launch": V1_LAUNCH, "prediction": V0_PREDICTION, "measured": V1_MEASURED},
                       model_options={})
        shot = get_shot(store, sid)
        assert isinstance(shot.prediction, Prediction) and shot.prediction.x_cm == pytest.approx(-5.0)
        assert shot.launch.launch_state() is not None and shot.measured.error_x_cm == 0.25
        assert shot.to_dict()["prediction"]["x_cm"] == pytest.approx(-5.0)
        assert shot.to_dict()["prediction"]["version"] == RECORD_VERSION


def test_records_inside_stored_json_are_written_as_their_current_layout():
    from puckapp.store.db import to_json

    text = to_json({"before": {"prediction": Prediction.from_json(V0_PREDICTION)}})
    assert json.loads(text)["before"]["prediction"]["x_cm"] == pytest.approx(-5.0)
    assert "_raw" not in text and json.loads(text)["before"]["prediction"]["version"] == RECORD_VERSION
