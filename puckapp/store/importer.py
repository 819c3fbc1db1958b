"""Import captures into the store: analyse each file, then store it with its results, all or nothing.

This is the one import path the CLI, the TUI and watch mode share. A file that cannot be read is
reported and not stored; an excluded shot is stored with its reasons (it is a real attempt).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from puckapp.display import without_surrogates
from puckapp.errors import PuckappError
from puckapp.physics.params import PARAMETERS, PROFILE_KEYS, SCALE_KEYS
from puckapp.store.db import Store
from puckapp.store.engine import StoreUnavailable
from puckapp.store.sessions import get_session
from puckapp.store.shots import add_shot, get_shot, list_shots, update_shot_results
from puckapp.store.sidecar import refresh_sidecars
from puckapp.store.players import get_player
from puckapp.store.records import LaunchRecord, Measurement, Prediction


_P = PARAMETERS
# The model parameters ModelOptions carries (the rest of ModelParams: air from the session, puck shipped).
MODEL_OPTION_KEYS: tuple[str, ...] = ("aero", *PROFILE_KEYS)


@dataclass(frozen=True)
class ModelOptions:
    """The flight-model choices stored with every shot, so a result can be traced and re-run."""

    # The model parameters (puckapp.physics.params; test_params checks these fields are its PARAMETERS).
    aero: bool = _P["aero"].default
    magnus: bool = _P["magnus"].default
    cl_scale: float = _P["cl_scale"].default
    cd_scale: float = _P["cd_scale"].default
    cm_scale: float = _P["cm_scale"].default
    coefficients_csv: str | None = None  # path of a user table; None = the shipped default
    magnus_k: float | None = None  # Magnus coefficient; None = the shipped default
    profile: str | None = None  # name of the model profile these options came from, if any
    profile_fitted_at: str | None = None  # ... when it was fitted (a replaced profile keeps its name)
    profile_sessions: tuple[int, ...] | None = None  # ... and on which sessions

    def params(self, rho: float | None = None):
        """ModelParams for these options at air density rho (None = the default 1.29 kg/m^3)."""
        from puckapp.physics import ModelParams, default_table, load_table_csv

        table = load_table_csv(self.coefficients_csv) if self.coefficients_csv else default_table()
        kw = {k: getattr(self, k) for k in MODEL_OPTION_KEYS if getattr(self, k) is not None}
        kw["coefficients"] = table
        if rho is not None:
            kw["rho"] = rho
        return ModelParams(**kw)

    @classmethod
    def from_profile(cls, name: str, parameters: dict, *, fitted_at: str | None = None,
                     sessions=()) -> "ModelOptions":
        """The options a model profile stands for (its parameters: cl/cd/cm scales, magnus, magnus_k)."""
        kw: dict = {}
        for k in PROFILE_KEYS:
            v = parameters.get(k)
            if v is None:  # not stored: the shipped value (magnus_k None means just that)
                kw[k] = None if k == "magnus_k" else _P[k].default
            else:
                kw[k] = bool(v) if _P[k].is_bool else float(v)
        return cls(aero=True, **kw, profile=name, profile_fitted_at=fitted_at or None,
                   profile_sessions=tuple(int(i) for i in sessions) if sessions else None)

    def label(self) -> str:
        """"model profile 'Rink 2'" or "default model" (or "custom model options")."""
        if self.profile:
            return f"model profile '{self.profile}'"
        plain = (self.aero and not self.magnus and not self.coefficients_csv
                 and all(getattr(self, k) == _P[k].default for k in SCALE_KEYS))
        return "default model" if plain else "custom model options"

    def to_json(self, rho: float | None = None) -> dict:
        params = self.params(rho)
        return {**asdict(self), "rho": params.rho, "magnus_k": params.magnus_k,
                "coefficients": params.coefficients.name,
                "coefficient_table": params.coefficients.to_csv_text(),
                "spin_decay": params.coefficients.cn}

    @classmethod
    def from_json(cls, d: dict) -> "ModelOptions":
        kw = {k: d[k] for k in (*MODEL_OPTION_KEYS, "coefficients_csv", "profile", "profile_fitted_at",
                                "profile_sessions") if k in d}
        if kw.get("profile_sessions") is not None:
            kw["profile_sessions"] = tuple(int(i) for i in kw["profile_sessions"])
        return cls(**kw)


def session_model(store: Store, session) -> ModelOptions:
    """The model options a session's imports, watch mode and re-runs use: its profile's, else the
    default model."""
    from puckapp.store.profiles import get_profile

    if getattr(session, "profile_id", None) is None:
        return ModelOptions()
    return get_profile(store, int(session.profile_id)).model_options()


@dataclass(frozen=True)
class ImportOutcome:
    """What happened to one file: stored ok / stored excluded (with reasons) / error (not stored)."""

    file: str
    status: str
    shot_id: int | None
    message: str
    result: dict | None = field(default=None, compare=False)

    def to_json(self) -> dict:
        return {"file": self.file, "status": self.status, "shot_id": self.shot_id,
                "message": self.message, "result": self.result}


@dataclass(frozen=True)
class MarkerInfo:
    """A marker of a sample capture: how far it moves (mm) and how often it is seen (%)."""

    label: str
    motion_mm: float
    visible_pct: float
    position_m: tuple[float, float, float] | None = None  # mean position where seen


def capture_files(paths: Iterable[str | Path]) -> list[Path]:
    """Expand folders into the capture files they hold (sorted); files are kept as given."""
    from puckapp.capture.formats import suffixes

    out: list[Path] = []
    for p in map(Path, paths):
        try:
            is_dir = p.is_dir()
        except OSError:  # e.g. a path longer than PATH_MAX: the reader reports it for this file
            is_dir = False
        if is_dir:
            try:
                found = sorted(f for f in p.iterdir() if f.is_file() and f.suffix.lower() in suffixes())
            except OSError as exc:
                raise PuckappError(f"{p}: cannot list the folder ({exc.strerror or exc})") from None
            if not found:
                raise PuckappError(f"{p}: folder holds no capture files ({', '.join(suffixes())})")
            out += found
        else:
            out.append(p)
    return out


def peek_markers(path: str | Path, fmt: str = "auto") -> list[MarkerInfo]:
    """The markers of a capture with their motion, stillest first (the reference marker candidate)."""
    from puckapp.capture.io import read_capture

    cap = read_capture(path, fmt)
    out = []
    for i, label in enumerate(cap.labels):
        xyz = cap.xyz[:, i, :]
        seen = np.all(np.isfinite(xyz), axis=1)
        position = None
        if seen.any():
            pts = xyz[seen]
            motion = float(np.linalg.norm(pts.max(axis=0) - pts.min(axis=0)) * 1000.0)
            position = tuple(float(v) for v in pts.mean(axis=0))
        else:
            motion = float("nan")
        out.append(MarkerInfo(label, motion, float(seen.mean() * 100.0), position))
    return sorted(out, key=lambda m: (np.isnan(m.motion_mm), m.motion_mm))


def session_reference_position(store: Store, session_id: int) -> tuple[float, float, float] | None:
    """Where the session's reference marker was seen (from its first analysed shot), or None."""
    for shot in list_shots(store, session_id):
        pos = ((shot.extra or {}).get("analysis") or {}).get("reference_position_m")
        if pos:
            return tuple(float(v) for v in pos)
    return None


def analysis_record(res) -> dict:
    """The store's analysis dict (add_shot keys) from a capture ShotAnalysis."""
    j = res.to_json()
    launch = dict(j.get("launch") or {})
    if res.launch is not None:
        st = res.launch.state
        launch["state"] = {"position": list(st.position), "velocity": list(st.velocity),
                           "orientation": list(st.orientation), "omega": list(st.omega)}
    prediction = None
    if j.get("impact"):
        prediction = Prediction.from_json({**j["impact"], "target_centre_m": [float(v) for v in res.target_centre_m]})
    measured = None
    if j.get("measured"):
        error = j.get("error") or {}
        measured = Measurement.from_json({**j["measured"], **({"error_x_cm": error["x_cm"], "error_z_cm": error["z_cm"]}
                                                              if error else {})})
    return {"format": getattr(res, "format", None) or Path(res.file).suffix.lstrip("."),
            "launch": LaunchRecord.from_json(launch).to_json(),
            "prediction": prediction.to_json() if prediction else None,
            "measured": measured.to_json() if measured else None,
            "status": j["status"], "exclusions": list(j.get("reasons") or []),
            "rate_hz": j.get("rate_hz"), "release_frame": j.get("release_frame"),
            "analysis": j}


def import_captures(store: Store, paths: Iterable[str | Path], *, session_id: int, player: str,
                    shot_type: str, target: str, fmt: str = "auto",
                    model_options: ModelOptions | None = None,
                    progress: Callable[[int, int, ImportOutcome], None] | None = None,
                    batch_id: int | None = None, source: str = "import",
                    replaces: int | None = None, max_bytes: int | None = None) -> list[ImportOutcome]:
    """Analyse and store each capture; one file's failure never stops or spoils the others.

    The stored shots form one import batch (a new one unless `batch_id` is given), so the whole
    import can be undone. `replaces` (one file only): the shot this capture supersedes (watch mode).
    Native readers run in a child process (capture.isolate), so a capture that crashes or hangs its
    reader is one error outcome and the files after it are still imported. max_bytes (default the
    readers' 256 MiB) refuses larger files before reading them. model_options=None: the session's
    model (its profile, else the default model), read when the import starts.
    """
    from puckapp.capture.analyze import AnalysisOptions, analyze_capture
    from puckapp.capture.types import DEFAULT_MAX_BYTES

    session = get_session(store, session_id)
    tgt = session.target(target)
    get_player(store, player)  # unknown player: fail before touching any file
    if model_options is None:
        model_options = session_model(store, session)
    params = model_options.params(session.air_density)
    options = AnalysisOptions(target_offset=tuple(tgt.offset), reference_marker=session.reference_marker,
                              target_diameter_m=tgt.diameter_m, target_height_m=tgt.height_m, fmt=fmt,
                              max_bytes=max_bytes or DEFAULT_MAX_BYTES)
    stored_options = model_options.to_json(params.rho)
    files = capture_files(paths)
    if replaces is not None and len(files) != 1:
        raise PuckappError("only one capture can replace a shot")
    if batch_id is None:
        from puckapp.store.batches import new_batch
        batch_id = new_batch(store, source)
    outcomes: list[ImportOutcome] = []
    for i, path in enumerate(files):
        try:
            res = analyze_capture(path, options, params)
            record = analysis_record(res)
            shot_id = add_shot(store, player=player, session_id=session.id, shot_type=shot_type,
                               target=tgt.name, capture_path=path, analysis=record,
                               model_options=stored_options,
                               original_name=without_surrogates(Path(path).name),
                               batch_id=batch_id, replaces=replaces)
            refresh_sidecars(store, [shot_id])  # the assignment beside the capture (store.sidecar)
            if res.status == "ok":
                imp = record["prediction"]
                msg = (f"x {imp['x_cm']:+.1f} cm, z {imp['z_cm']:+.1f} cm, radial {imp['radial_cm']:.1f} cm"
                       + (" (hit the ice first)" if imp.get("hit_ice") else ""))
            else:
                msg = "excluded: " + "; ".join(res.reasons)
            if res.notes:
                msg += " (note: " + "; ".join(res.notes) + ")"
            out = ImportOutcome(str(path), res.status, shot_id, msg, record["analysis"])
        except StoreUnavailable:
            raise  # the server went away: not this file's fault, and nothing was stored
        except PuckappError as exc:
            out = ImportOutcome(str(path), "error", None, str(exc))
        except Exception as exc:  # a capture no check foresaw must not stop the other files
            out = ImportOutcome(str(path), "error", None,
                                f"{path}: cannot analyse this capture ({type(exc).__name__}: "
                                f"{str(exc).strip().splitlines()[0][:200] if str(exc).strip() else 'no details'})")
        outcomes.append(out)
        if progress is not None:
            progress(i + 1, len(files), out)
    return outcomes


def _impact_dict(impact) -> dict:
    keys = ("x_cm", "z_cm", "radial_cm", "time_s", "hit_ice")
    return {k: (bool(getattr(impact, k)) if k == "hit_ice" else float(getattr(impact, k))) for k in keys}


def _rerun_uncertainty(shot, params, impact) -> dict:
    """The impact's 1 sigma ellipse re-propagated through the new model from the stored launch-state
    covariance (sigma_x_cm, sigma_z_cm, corr; None when the shot has none)."""
    from puckapp.capture.uncertainty import LaunchCovariance, impact_uncertainty

    none = {"sigma_x_cm": None, "sigma_z_cm": None, "corr": None}
    stored = ((shot.extra or {}).get("analysis") or {}).get("uncertainty")
    state = shot.launch.launch_state()
    if not stored or state is None or impact.stopped_by != "plane":
        return none
    try:
        cov = LaunchCovariance.from_json(stored)
        u = impact_uncertainty(state, cov, params, impact.plane_y_m)
    except (KeyError, TypeError, ValueError, PuckappError):
        return none
    return u.to_json() if u is not None else none


def rerun_model(store: Store, model_options: ModelOptions | None, *, session_id: int | None = None,
                shot_ids: Iterable[int] | None = None) -> int:
    """Re-fly stored launch states with other model options (no re-import); returns shots updated.

    model_options=None: each shot with its session's model (profile or default)."""
    from puckapp.capture.analyze import predict

    shots = [get_shot(store, i) for i in shot_ids] if shot_ids is not None else list_shots(store, session_id)
    n = 0
    sessions: dict[int, tuple] = {}
    for shot in shots:
        state = shot.launch.launch_state()
        if shot.status != "ok" or state is None or shot.prediction is None or shot.prediction.target_centre_m is None:
            continue
        if shot.session_id not in sessions:
            session = get_session(store, shot.session_id)
            options = model_options if model_options is not None else session_model(store, session)
            sessions[shot.session_id] = (session, options, options.params(session.air_density))
        session, options, params = sessions[shot.session_id]
        centre = np.asarray(shot.prediction.target_centre_m, float)
        eval_y = shot.measured.y_m if shot.measured is not None else None
        impact, model_at_eval = predict(state, centre, params, eval_y)
        prediction = Prediction.from_json({**_impact_dict(impact), "target_centre_m": list(map(float, centre)),
                                           **_rerun_uncertainty(shot, params, impact)})
        update: dict = {"prediction": prediction.to_json()}
        m = shot.measured
        if m is not None and m.x_cm is not None and m.z_cm is not None and model_at_eval is not None:
            update["measured"] = m.with_error((model_at_eval[0] - centre[0]) * 100 - m.x_cm,
                                              (model_at_eval[2] - centre[2]) * 100 - m.z_cm).to_json()
        update_shot_results(store, shot.id, update, options.to_json(params.rho))
        refresh_sidecars(store, [shot.id])
        n += 1
    return n
