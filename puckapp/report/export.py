"""Shot export: one row per stored shot (who, where, launch, prediction, measurement, status,
model options) as a pandas DataFrame, written as CSV, Parquet (pyarrow) or JSON.

The columns are documented in docs/export.md; `COLUMNS` is their order. Values are SI or cm as in
the store (no rounding); missing values are empty (NaN / null). Files are written next to the
destination and renamed into place, so a failed export never leaves half a file.
"""

from __future__ import annotations

import json
import math
import os
import uuid
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import pandas as pd

from puckapp import jsontext
from puckapp.errors import PuckappError
from puckapp.physics.params import SCALE_KEYS, spec
from puckapp.store.records import Measurement, Prediction

FORMATS: tuple[str, ...] = ("csv", "parquet", "json")
REASON_SEPARATOR = "; "

# (column, pandas dtype) in export order.
# The model parameters of a shot's options, as `model_<name>` columns in this order (switches, k, scales).
MODEL_COLUMN_KEYS: tuple[str, ...] = ("aero", "magnus", "magnus_k", *SCALE_KEYS)
COLUMNS: tuple[tuple[str, str], ...] = (
    ("shot_id", "Int64"), ("player", "string"), ("player_id", "Int64"), ("hand", "string"),
    ("session_id", "Int64"), ("date", "string"), ("facility", "string"),
    ("target", "string"), ("target_diameter_m", "float64"), ("target_height_m", "float64"),
    ("shot_type", "string"), ("file", "string"), ("capture_file", "string"), ("format", "string"),
    ("launch_speed_mps", "float64"), ("launch_speed_kmh", "float64"),
    ("elevation_deg", "float64"), ("azimuth_deg", "float64"), ("aoa_deg", "float64"),
    ("spin_rps", "float64"),
    ("release_x_m", "float64"), ("release_y_m", "float64"), ("release_z_m", "float64"),
    ("predicted_x_cm", "float64"), ("predicted_z_cm", "float64"),
    ("predicted_radial_cm", "float64"), ("predicted_time_s", "float64"),
    ("predicted_sigma_x_cm", "float64"), ("predicted_sigma_z_cm", "float64"), ("predicted_corr", "float64"),
    ("hit_ice", "boolean"),
    ("on_target", "boolean"),
    ("measured_x_cm", "float64"), ("measured_z_cm", "float64"), ("measured_y_m", "float64"),
    ("error_x_cm", "float64"), ("error_z_cm", "float64"), ("error_radial_cm", "float64"),
    ("status", "string"), ("reasons", "string"), ("reason_codes", "string"),
    ("excluded_by_staff", "boolean"), ("staff_reason", "string"),
    ("model_profile", "string"),
    *((f"model_{k}", "boolean" if spec(k).is_bool else "float64") for k in MODEL_COLUMN_KEYS),
    ("model_coefficients", "string"), ("model_rho_kg_m3", "float64"),
    ("model_options", "string"), ("created_at", "string"), ("updated_at", "string"),
)
COLUMN_NAMES: tuple[str, ...] = tuple(c for c, _ in COLUMNS)


def _num(v: Any) -> float:
    if isinstance(v, bool) or v is None:
        return math.nan
    try:
        x = float(v)
    except (TypeError, ValueError, OverflowError):  # OverflowError: a 400-digit stored integer
        return math.nan
    return x if math.isfinite(x) else math.nan


def _vec(v: Any, i: int) -> float:
    return _num(v[i]) if isinstance(v, (list, tuple)) and len(v) > i else math.nan


def _flag(v: Any) -> bool | None:
    return bool(v) if isinstance(v, bool) else None


def _model_options_text(o: Mapping[str, Any]) -> str:
    """The model options as compact JSON, without the (long) coefficient table itself."""
    return jsontext.dumps({k: v for k, v in sorted(o.items()) if k != "coefficient_table"},
                      ensure_ascii=False, separators=(",", ":"))


def shot_row(shot, player, session) -> dict[str, Any]:
    """One export row of a stored shot (see COLUMNS)."""
    launch = shot.launch
    pred = shot.prediction or Prediction(None, None)
    meas = shot.measured or Measurement(None, None)
    opts = shot.model_options or {}
    target = next((t for t in session.targets if t.id == shot.target_id), None)
    px, pz = _num(pred.x_cm), _num(pred.z_cm)
    dia = target.diameter_m if target else math.nan
    # on_target is a call only for analysed shots: an excluded shot's stored impact is never counted.
    on = None if shot.status != "ok" or math.isnan(px) or math.isnan(pz) or math.isnan(dia) else \
        bool(math.hypot(px, pz) <= 50.0 * dia)
    ex, ez = _num(meas.error_x_cm), _num(meas.error_z_cm)
    analysis = (shot.extra or {}).get("analysis") or {}
    codes = analysis.get("reason_codes") or []
    speed = _num(launch.speed_mps)
    coeff = opts.get("coefficients_csv") or opts.get("coefficients")
    return {
        "shot_id": shot.id, "player": player.name, "player_id": player.id, "hand": player.hand,
        "session_id": session.id, "date": session.date, "facility": session.facility or None,
        "target": shot.target, "target_diameter_m": dia,
        "target_height_m": target.height_m if target else math.nan,
        "shot_type": shot.shot_type, "file": shot.original_name, "capture_file": shot.capture_file,
        "format": shot.format,
        "launch_speed_mps": speed, "launch_speed_kmh": 3.6 * speed,
        "elevation_deg": _num(launch.elevation_deg),
        "azimuth_deg": _num(launch.azimuth_deg), "aoa_deg": _num(launch.aoa_deg),
        "spin_rps": _num(launch.spin_rps),
        "release_x_m": _vec(launch.position_m, 0),
        "release_y_m": _vec(launch.position_m, 1),
        "release_z_m": _vec(launch.position_m, 2),
        "predicted_x_cm": px, "predicted_z_cm": pz,
        "predicted_radial_cm": _num(pred.radial_cm),
        "predicted_time_s": _num(pred.time_s),
        "predicted_sigma_x_cm": _num(pred.sigma_x_cm), "predicted_sigma_z_cm": _num(pred.sigma_z_cm),
        "predicted_corr": _num(pred.corr), "hit_ice": pred.hit_ice if shot.prediction is not None else None,
        "on_target": on,
        "measured_x_cm": _num(meas.x_cm), "measured_z_cm": _num(meas.z_cm),
        "measured_y_m": _num(meas.y_m), "error_x_cm": ex, "error_z_cm": ez,
        "error_radial_cm": math.hypot(ex, ez) if not (math.isnan(ex) or math.isnan(ez)) else math.nan,
        "status": shot.status,
        "reasons": REASON_SEPARATOR.join(str(r) for r in shot.reasons) or None,
        "reason_codes": ",".join(str(c) for c in codes) or None,
        "excluded_by_staff": bool(shot.excluded_by_staff), "staff_reason": shot.manual_exclusion,
        "model_profile": str(opts["profile"]) if opts.get("profile") else None,
        **{f"model_{k}": (_flag if spec(k).is_bool else _num)(opts.get(k)) for k in MODEL_COLUMN_KEYS},
        "model_coefficients": str(coeff) if coeff is not None else None,
        "model_rho_kg_m3": _num(opts.get("rho")),
        "model_options": _model_options_text(opts) if opts else None,
        "created_at": shot.created_at or None, "updated_at": shot.updated_at or None,
    }


def frame(rows: Iterable[Mapping[str, Any]]) -> pd.DataFrame:
    """Rows as a DataFrame with the export's column order and dtypes."""
    df = pd.DataFrame(list(rows), columns=list(COLUMN_NAMES))
    return df.astype({c: t for c, t in COLUMNS})


def shots_frame(store, *, session_id: int | None = None, player: str | int | None = None) -> pd.DataFrame:
    """The export of one session, one player (both: their intersection) or every shot, ordered by
    session date, session, player and shot id. Unknown session or player: PuckappError."""
    from puckapp.store import get_player, get_session, list_players, list_sessions, list_shots

    if session_id is not None:
        get_session(store, session_id)            # a clear error for an unknown session
    who = get_player(store, player) if player is not None else None
    players = {p.id: p for p in list_players(store)}
    sessions = {s.id: s for s in list_sessions(store)}
    shots = list_shots(store, session_id=session_id, player=who.id if who else None)
    shots.sort(key=lambda s: (sessions[s.session_id].date, s.session_id,
                              players[s.player_id].name.casefold(), s.id))
    return frame(shot_row(s, players[s.player_id], sessions[s.session_id]) for s in shots)


def default_export_name(player_name: str | None, player_id: int | None, session_id: int | None,
                        fmt: str) -> str:
    """shots_all.csv, shots_s3.csv, <name>_p<id>_shots.csv or <name>_p<id>_s3_shots.csv."""
    from puckapp.report.naming import report_filename

    scope = f"s{session_id}_shots" if session_id is not None else "shots"
    if player_name is None or player_id is None:
        return f"shots_{'all' if session_id is None else f's{session_id}'}.{fmt}"
    return report_filename(player_name, player_id, scope).removesuffix(".pdf") + f".{fmt}"


def read_export(path: str | Path, fmt: str | None = None) -> pd.DataFrame:
    """An export file read back with pandas, with the export's dtypes (for checks and notebooks)."""
    p = Path(path)
    fmt = (fmt or p.suffix.lstrip(".")).lower()
    if fmt == "csv":
        # pandas 3 parses floats exactly by default; pandas 2 needs "round_trip" for that.
        exact = {} if int(pd.__version__.split(".")[0]) >= 3 else {"float_precision": "round_trip"}
        df = pd.read_csv(p, dtype={c: ("object" if t == "boolean" else t) for c, t in COLUMNS},
                         keep_default_na=False, na_values=[""], encoding="utf-8-sig", **exact)
        for c, t in COLUMNS:
            if t == "boolean":
                df[c] = df[c].map({"True": True, "False": False, True: True, False: False}).astype("boolean")
        return df
    if fmt == "parquet":
        return pd.read_parquet(p).astype({c: t for c, t in COLUMNS})
    if fmt == "json":
        raw = json.loads(p.read_text(encoding="utf-8"))
        return frame(raw)
    raise PuckappError(f"{p}: unknown export format {fmt!r} (use {', '.join(FORMATS)})")


def _plain(v: Any) -> Any:
    """numpy scalars as Python values, for json."""
    if hasattr(v, "item"):
        return v.item()
    raise TypeError(f"cannot export {type(v).__name__}")


def write_export(df: pd.DataFrame, out: str | Path, fmt: str, *, excel: bool = False) -> Path:
    """Write df to out as csv, parquet or json, atomically; PuckappError naming out on failure.
    excel: CSV as UTF-8 with a byte-order mark, so Excel reads accented and CJK names right."""
    path = Path(out)
    if fmt not in FORMATS:
        raise PuckappError(f"unknown export format {fmt!r} (use {', '.join(FORMATS)})")
    if fmt == "parquet":
        try:
            import pyarrow  # noqa: F401
        except ImportError:
            raise PuckappError("parquet export needs pyarrow: pip install 'puckapp[parquet]' "
                               "(or use --format csv or json)") from None
    if path.is_dir():
        raise PuckappError(f"{path}: is a folder; give a file name for --out")
    blocker = next((a for a in path.parents if a.exists() and not a.is_dir()), None)
    if blocker is not None:
        raise PuckappError(f"{path}: cannot write the export: {blocker} is a file, not a folder")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise PuckappError(f"{path}: cannot create folder {path.parent}: {exc.strerror or exc}") from None
    tmp = path.with_name(f".puckapp-export-{os.getpid()}-{uuid.uuid4().hex[:8]}.part")
    try:
        if fmt == "csv":
            df.to_csv(tmp, index=False, encoding="utf-8-sig" if excel else "utf-8")
        elif fmt == "parquet":
            df.to_parquet(tmp, index=False, engine="pyarrow")
        else:
            # json (not DataFrame.to_json, which keeps 10 digits) writes every float exactly.
            records = df.astype(object).where(df.notna(), None).to_dict(orient="records")
            tmp.write_text(jsontext.dumps(records, ensure_ascii=False, indent=1, default=_plain) + "\n",
                           encoding="utf-8")
        os.replace(tmp, path)
    except OSError as exc:
        raise PuckappError(f"{path}: cannot write the export: {exc.strerror or exc}") from None
    finally:
        try:
            tmp.unlink(missing_ok=True)
        except OSError:
            pass
    return path
