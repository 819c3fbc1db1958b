"""Model profiles: named calibrations of the flight model (parameters, fit statistics, sessions, date).

A profile is what `puckapp calibrate` stores: the coefficient scales and Magnus k fitted to a
facility's validation shots, with the statistics that say how far to trust them. `calibration_shots`
turns a session's stored shots into the inputs of `puckapp.analysis.profile_fit`.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

from puckapp.errors import PuckappError
from puckapp.physics import params as params_spec
from puckapp.store import audit
from puckapp.store.db import Store, from_json, to_json, utc_now
from puckapp.store.engine import StoreIntegrityError
from puckapp.store.models import check_name

# What a profile stores, from the model-parameter spec: cl_scale, cd_scale, cm_scale, magnus, magnus_k.
PARAMETER_KEYS: tuple[str, ...] = params_spec.PROFILE_KEYS
_NUMBER_KEYS = tuple(k for k in PARAMETER_KEYS if not params_spec.spec(k).is_bool)
# What staff type for "no profile: the shipped model" (session edit --profile default); never a profile's name.
DEFAULT_MODEL = "default"

_SELECT = ("SELECT id, name, parameters_json, fit_json, sessions_json, n_shots, notes, created_at "
           "FROM profiles")


@dataclass(frozen=True)
class Profile:
    """A stored model profile; `fit` holds the calibration's statistics (the calibrate JSON)."""

    id: int
    name: str
    parameters: dict[str, Any] = field(hash=False)
    fit: dict[str, Any] = field(default_factory=dict, hash=False)
    session_ids: tuple[int, ...] = ()
    n_shots: int = 0
    notes: str = ""
    created_at: str = ""

    def model_options(self):
        """The import/rerun model options this profile stands for (name, fit date and sessions too,
        so that every shot computed with it says which calibration it came from)."""
        from puckapp.store.importer import ModelOptions

        return ModelOptions.from_profile(self.name, self.parameters, fitted_at=self.created_at,
                                         sessions=self.session_ids)

    def summary(self) -> str:
        """One line for people: the parameters and where they came from."""
        return profile_summary(self.name, self.parameters, self.created_at, self.session_ids)

    def to_dict(self) -> dict[str, Any]:
        return {"id": self.id, "name": self.name, "parameters": dict(self.parameters),
                "session_ids": list(self.session_ids), "n_shots": self.n_shots, "notes": self.notes,
                "created_at": self.created_at, "fit": dict(self.fit)}


def profile_summary(name: str, parameters: dict[str, Any], fitted_at: str | None,
                    session_ids: Iterable[int] | None, date_text=lambda d: d[:10]) -> str:
    """"'Rink 2': C_L x 1.236, Magnus k 0.198; fitted 2026-11-14 on session 3" (what a report's Model
    line, `session show` and the TUI say about a profile)."""
    parts = [f"{params_spec.spec(k).symbol} \u00d7 {float(parameters[k]):.3f}" for k in params_spec.SCALE_KEYS
             if isinstance(parameters.get(k), (int, float)) and abs(float(parameters[k]) - 1.0) > 5e-4]
    if parameters.get("magnus"):
        k = parameters.get("magnus_k")
        parts.append(f"Magnus k {float(k):.3f}" if isinstance(k, (int, float)) else "Magnus force on")
    else:
        parts.append("Magnus force off")
    ids = [int(i) for i in (session_ids or ())]
    where = (f" on session{'s' if len(ids) > 1 else ''} {', '.join(map(str, ids))}" if ids else "")
    when = f"fitted {date_text(fitted_at)}" if fitted_at else ("fitted" if ids else "")
    tail = f"; {when}{where}" if when else ""
    return f"'{name}': " + ", ".join(parts) + tail


def is_default_name(name: str | None) -> bool:
    """True for None, '' and 'default' (any case): the shipped model, no profile."""
    return name is None or not str(name).strip() or str(name).strip().casefold() == DEFAULT_MODEL


def check_profile_name(name: str) -> str:
    """A profile's name: one line, not empty, and not 'default' (which means the shipped model)."""
    name = check_name(name, "profile name")
    if is_default_name(name):
        raise PuckappError(f"'{name}' names the shipped model (no profile); choose another profile name")
    return name


def resolve_profile(store: Store, name: str | int | None) -> Profile | None:
    """The profile a name stands for, None for the default model ('default', '' or None); an
    unknown name is a PuckappError listing the known ones."""
    if isinstance(name, int) and not isinstance(name, bool):
        return get_profile(store, name)
    if is_default_name(name):
        return None
    return get_profile(store, str(name))


def sessions_using(store: Store, profile_id: int) -> list[int]:
    """Ids of the sessions whose model is this profile."""
    return [int(r["id"]) for r in store.conn.execute(
        "SELECT id FROM sessions WHERE profile_id = ? ORDER BY id", (int(profile_id),))]


class DamagedProfile(PuckappError):
    """A stored profile row whose JSON cannot be read: lists leave it out (a warning names it), and
    using it is a one-line error; `puckapp doctor` says what can be repaired."""

    def __init__(self, profile_id: int, name: str, column: str, detail: str) -> None:
        self.profile_id = profile_id
        super().__init__(f"model profile {profile_id} '{name}' is damaged: its stored {column} {detail}; "
                         "run `puckapp doctor` (re-calibrate it with `puckapp calibrate ... --replace` "
                         "if its parameters are lost)")


_PROFILE_JSON = (("parameters_json", dict), ("fit_json", dict), ("sessions_json", list))


def _row(r: Mapping[str, Any]) -> Profile:
    values: dict[str, Any] = {}
    pid, pname = int(r["id"]), r["name"]
    for column, kind in _PROFILE_JSON:
        try:
            value = from_json(r[column], kind())
        except (TypeError, ValueError) as exc:
            raise DamagedProfile(pid, pname, column, f"is not valid JSON ({str(exc).splitlines()[0][:80]})") \
                from None
        if not isinstance(value, kind) or (column == "sessions_json"
                                           and not all(isinstance(v, int) and not isinstance(v, bool) for v in value)):
            raise DamagedProfile(pid, pname, column, f"holds {type(value).__name__} data puckapp did not store")
        values[column] = value
    if not isinstance(values["parameters_json"].get("magnus", False), bool) or any(
            not isinstance(values["parameters_json"].get(k, 1.0), (int, float))
            or isinstance(values["parameters_json"].get(k, 1.0), bool)
            for k in _NUMBER_KEYS):
        raise DamagedProfile(pid, pname, "parameters_json", "holds values that are not numbers")
    return Profile(id=pid, name=pname, parameters=values["parameters_json"], fit=values["fit_json"],
                   session_ids=tuple(values["sessions_json"]), n_shots=int(r["n_shots"]), notes=r["notes"],
                   created_at=r["created_at"])


def _check_parameters(parameters: dict[str, Any]) -> dict[str, Any]:
    missing = [k for k in PARAMETER_KEYS if k not in parameters]
    if missing:
        raise PuckappError(f"profile parameters lack {', '.join(missing)}")
    values = {k: parameters[k] for k in PARAMETER_KEYS}
    values.update({k: bool(v) for k, v in values.items() if params_spec.spec(k).is_bool})
    return params_spec.check_values(values, PARAMETER_KEYS, "profile parameter")


def stored_name(store: Store, name: str) -> str | None:
    """The stored name of the profile called name, damaged or not; None if there is none."""
    row = store.conn.execute("SELECT name FROM profiles WHERE lower(name) = lower(?)", (name.strip(),)).fetchone()
    return None if row is None else str(row["name"])


def find_profile(store: Store, name: str) -> Profile | None:
    row = store.conn.execute(_SELECT + " WHERE lower(name) = lower(?)", (name.strip(),)).fetchone()
    return _row(row) if row else None


def get_profile(store: Store, name: str | int) -> Profile:
    """A profile by name (case-insensitive) or id; PuckappError listing the known names."""
    if isinstance(name, int) and not isinstance(name, bool):
        row = store.conn.execute(_SELECT + " WHERE id = ?", (name,)).fetchone()
        if row is None:
            raise PuckappError(f"no model profile with id {name}")
        return _row(row)
    found = find_profile(store, str(name))
    if found is None:
        known = ", ".join(p.name for p in list_profiles(store))
        raise PuckappError(f"no model profile named '{name}'; "
                           + (f"known: {known}" if known else "none yet (make one with puckapp calibrate)"))
    return found


def list_profiles(store: Store) -> list[Profile]:
    """All profiles, newest first; a damaged one is left out with a warning naming it."""
    import warnings

    from puckapp.errors import PuckappWarning

    out = []
    for r in store.conn.execute(_SELECT + " ORDER BY created_at DESC, id DESC").fetchall():
        try:
            out.append(_row(r))
        except DamagedProfile as exc:
            warnings.warn(PuckappWarning(str(exc)), stacklevel=2)
    return out


def add_profile(store: Store, name: str, parameters: dict[str, Any], *, fit: dict[str, Any] | None = None,
                session_ids: Iterable[int] = (), n_shots: int = 0, notes: str = "",
                replace: bool = False) -> Profile:
    """Store a profile (all or nothing); an existing name is refused unless replace=True.

    A replaced profile keeps its id, so the sessions that use it use the new parameters from now on
    (`apply_session_model` re-runs their shots)."""
    name = check_profile_name(name)
    params = _check_parameters(parameters)
    fit_text = to_json(fit or {}, "profile fit statistics")
    sessions_text = to_json([int(i) for i in session_ids], "profile sessions")
    with store.transaction() as conn:
        damaged_id: int | None = None
        try:
            existing = find_profile(store, name)
        except DamagedProfile as exc:  # replacing is how a damaged profile's parameters come back
            existing, damaged_id = None, exc.profile_id
        if existing is not None or damaged_id is not None:
            if not replace:
                raise PuckappError(f"a model profile named '{existing.name if existing else name}' already exists "
                                   f"(choose another --name, or --replace it)")
        values = (name, to_json(params, "profile parameters"), fit_text, sessions_text, int(n_shots),
                  notes or "", utc_now())
        try:
            if existing is not None or damaged_id is not None:
                profile_id = existing.id if existing is not None else int(damaged_id)  # type: ignore[arg-type]
                conn.execute("UPDATE profiles SET name = ?, parameters_json = ?, fit_json = ?, sessions_json = ?,"
                             " n_shots = ?, notes = ?, created_at = ? WHERE id = ?", (*values, profile_id))
            else:
                profile_id = int(conn.execute(
                    "INSERT INTO profiles (name, parameters_json, fit_json, sessions_json, n_shots, notes,"
                    " created_at) VALUES (?, ?, ?, ?, ?, ?, ?) RETURNING id", values).scalar())
        except StoreIntegrityError as exc:
            raise PuckappError(f"cannot store model profile '{name}': {exc}") from None
        stored = get_profile(store, profile_id)
        using = sessions_using(store, profile_id)
        replaced = existing is not None or damaged_id is not None
        audit.record(conn, "profile.replace" if replaced else "profile.new", "profile", [profile_id],
                     f"{'replaced' if replaced else 'stored'} model profile {stored.summary()}"
                     + (" (the stored one was damaged)" if damaged_id is not None else "")
                     + (f" (the model of session(s) {', '.join(map(str, using))})" if using else ""),
                     {"after": stored.to_dict(), "before": existing.to_dict() if existing else None})
    return stored


def delete_profile(store: Store, name: str | int) -> Profile:
    """Delete a profile; returns what was deleted. Shots keep the options they were computed with.

    Refused while a session uses it: its imports and watch mode would silently fall back to the
    default model. Set those sessions' model first (session edit --profile)."""
    with store.transaction() as conn:
        try:
            profile = get_profile(store, name)
        except DamagedProfile as exc:  # a damaged profile can still be deleted: it names itself
            r = conn.execute(_SELECT + " WHERE id = ?", (exc.profile_id,)).fetchone()
            profile = Profile(id=exc.profile_id, name=r["name"], parameters={}, fit={"damaged": True},
                              session_ids=(), n_shots=int(r["n_shots"]), notes=r["notes"],
                              created_at=r["created_at"])
        using = sessions_using(store, profile.id)
        if using:
            ids = ", ".join(map(str, using))
            raise PuckappError(
                f"model profile '{profile.name}' is the model of session{'s' if len(using) > 1 else ''} {ids}: "
                f"not deleted. Give {'them' if len(using) > 1 else 'it'} another model first "
                f"(puckapp session edit {using[0]} --profile NAME|default)")
        conn.execute("DELETE FROM profiles WHERE id = ?", (profile.id,))
        audit.record(conn, "profile.delete", "profile", [profile.id], f"deleted model profile {profile.summary()}",
                     {"before": profile.to_dict()})
    return profile


def calibration_shots(store: Store, session_ids: Iterable[int], *, player: str | None = None):
    """The stored ok shots of these sessions that have a launch state and a measured position, as
    `CalibrationShot`s (M in global coordinates at its evaluation plane, the session's air density,
    the player's hand). Returns (shots, skipped) with a reason for every shot left out."""
    from puckapp.analysis.profile_fit import CalibrationShot
    from puckapp.physics import DEFAULT_RHO
    from puckapp.store.players import get_player
    from puckapp.store.sessions import get_session
    from puckapp.store.shots import list_shots

    out, skipped = [], []
    hands = {}
    who = get_player(store, player).id if player is not None else None
    for sid in dict.fromkeys(int(i) for i in session_ids):
        session = get_session(store, sid)
        rho = session.air_density if session.air_density is not None else DEFAULT_RHO
        for shot in list_shots(store, session.id, player=who):
            m = shot.measured
            centre = shot.prediction.target_centre_m if shot.prediction is not None else None
            if shot.status != "ok":
                skipped.append(f"shot {shot.id}: {shot.status}")
                continue
            if (not shot.launch.state or centre is None or m is None
                    or m.x_cm is None or m.z_cm is None or m.y_m is None):
                skipped.append(f"shot {shot.id}: no measured position")
                continue
            if shot.player_id not in hands:
                hands[shot.player_id] = get_player(store, shot.player_id).hand
            launch = shot.launch.launch_state()
            if launch is None:
                skipped.append(f"shot {shot.id}: stored launch state is damaged")
                continue
            measured = (float(centre[0]) + m.x_cm / 100.0, m.y_m, float(centre[2]) + m.z_cm / 100.0)
            out.append(CalibrationShot(launch=launch, plane_y=m.y_m, measured=measured,
                                       rho=float(rho), hand=hands[shot.player_id], shot_id=shot.id,
                                       session_id=session.id, shot_type=shot.shot_type,
                                       target=shot.target))
    return out, skipped


@dataclass(frozen=True)
class CalibrationOutcome:
    """A stored calibration: the profile, the calibrate JSON (plus `skipped`), and the shots
    re-analysed per session that already used a profile of that name (a re-fit)."""

    profile: Profile
    fit: dict[str, Any] = field(hash=False)
    reanalysed: dict[int, int] = field(default_factory=dict, hash=False)
    replaced: bool = False


def calibrate_profile(store: Store, session_ids: Iterable[int], name: str, *, fit=None, notes: str = "",
                      replace: bool = False, progress=None) -> CalibrationOutcome:
    """Calibrate the model to these sessions' validation shots and store the result as profile
    `name`: the one path `puckapp calibrate` and the TUI share.

    The name is checked before any fitting; a refusal (CalibrationRefused, with its reason) stores
    nothing. A replaced profile keeps its id, and the ok shots of the sessions that use it are
    re-analysed with the new parameters (`reanalysed`). progress(fraction, what) follows the fit.
    """
    from puckapp.analysis.profile_fit import DEFAULT_FIT, calibrate
    from puckapp.store.corrections import apply_session_model

    name = check_profile_name(name)
    existing = stored_name(store, name)
    if existing is not None and not replace:
        raise PuckappError(f"a model profile named '{existing}' already exists (choose another "
                           f"name, or replace it)")
    ids = tuple(dict.fromkeys(int(i) for i in session_ids))
    if not ids:
        raise PuckappError("choose at least one session with validation shots")
    shots, skipped = calibration_shots(store, ids)
    result = calibrate(shots, fit or DEFAULT_FIT, name=name, progress=progress)
    stats = result.to_json()
    stats["skipped"] = skipped
    profile = add_profile(store, name, result.parameters, fit=stats, session_ids=result.session_ids or ids,
                          n_shots=result.n_shots, notes=notes or "", replace=replace)
    rerun = {sid: apply_session_model(store, sid, why=f"model profile '{profile.name}' was re-fitted")
             for sid in sessions_using(store, profile.id)}
    return CalibrationOutcome(profile, stats, rerun, existing is not None)


__all__ = ["CalibrationOutcome", "DEFAULT_MODEL", "PARAMETER_KEYS", "Profile", "add_profile", "calibrate_profile",
           "calibration_shots", "delete_profile",
           "find_profile", "get_profile", "is_default_name", "list_profiles", "profile_summary",
           "resolve_profile", "sessions_using", "stored_name"]
