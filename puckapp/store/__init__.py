"""SQLite store for players, sessions (with target setups) and shots, one file per data directory."""

from puckapp.store.db import (
    DB_FILENAME,
    ENV_DATA,
    Store,
    default_data_dir,
    open_store,
    resolve_data_dir,
)
from puckapp.store.models import (
    DEFAULT_TARGET_DIAMETER_M,
    DEFAULT_TARGET_HEIGHT_M,
    Player,
    Session,
    Shot,
    Target,
    TargetSpec,
    parse_target,
)
from puckapp.store.audit import AuditEntry, list_audit
from puckapp.store.batches import Batch, last_batch
from puckapp.store.corrections import (
    SessionEdit,
    SessionEditResult,
    TargetChange,
    apply_session_model,
    delete_shots,
    edit_session,
    effective_density,
    exclude_shots,
    include_shots,
    move_shots,
    new_session_like,
    undo_import,
)
from puckapp.store.players import add_player, delete_player, edit_player, find_player, get_player, list_players
from puckapp.store.schema import LATEST_VERSION
from puckapp.store.settings import all_settings, get_setting, set_setting, set_settings
from puckapp.store.sessions import (
    add_target,
    create_session,
    delete_session,
    get_session,
    get_target,
    list_sessions,
)
from puckapp.store.shots import (
    add_shot,
    capture_path_for,
    cleanup_captures,
    delete_shot,
    get_shot,
    list_shots,
    set_shot_status,
    update_shot_results,
)

__all__ = [
    "AuditEntry", "Batch", "SessionEdit", "apply_session_model", "SessionEditResult", "TargetChange", "delete_shots", "edit_session",
    "effective_density", "exclude_shots", "include_shots", "last_batch", "list_audit", "move_shots",
    "new_session_like", "undo_import", "get_setting", "set_setting", "set_settings", "all_settings",
    "DB_FILENAME", "DEFAULT_TARGET_DIAMETER_M", "DEFAULT_TARGET_HEIGHT_M", "ENV_DATA", "LATEST_VERSION",
    "Player", "Session", "Shot", "Store", "Target", "TargetSpec",
    "add_player", "add_shot", "add_target", "capture_path_for", "cleanup_captures", "create_session",
    "default_data_dir", "delete_player", "delete_session", "delete_shot", "edit_player", "find_player",
    "get_player", "get_session", "get_shot", "get_target", "list_players", "list_sessions", "list_shots",
    "open_store", "parse_target", "resolve_data_dir", "set_shot_status", "update_shot_results",
]
