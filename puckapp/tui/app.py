"""The puckapp Textual app: six main screens (modes), help, command palette, workers for all I/O."""

from __future__ import annotations

import threading
from collections.abc import Callable
from datetime import date
from pathlib import Path
from typing import Any

from textual.app import App
from textual.binding import Binding
from textual.reactive import reactive
from textual.worker import Worker

from puckapp.errors import PuckappError, PuckappWarning
from puckapp.tui.commands import PuckCommands
from puckapp.tui.components.fields import is_editing
from puckapp.tui.components.modals import ConfirmModal, HelpModal
from puckapp.tui.core import Core
from puckapp.tui.screens.importing import ImportScreen
from puckapp.tui.screens.players import PlayersScreen
from puckapp.tui.screens.reports import ReportsScreen
from puckapp.tui.screens.sessions import SessionsScreen
from puckapp.tui.screens.shots import ShotsScreen
from puckapp.tui.screens.watching import WatchScreen


class PuckApp(App):
    """Facility staff's tool: players, sessions, import, watch, shots, reports."""

    TITLE = "puckapp"
    CSS_PATH = "puckapp.tcss"
    MODES = {"players": PlayersScreen, "sessions": SessionsScreen, "import": ImportScreen,
             "watch": WatchScreen, "shots": ShotsScreen, "reports": ReportsScreen}
    DEFAULT_MODE = "players"
    COMMANDS = App.COMMANDS | {PuckCommands}
    HORIZONTAL_BREAKPOINTS = [(0, "-narrow"), (110, "-wide")]
    # Keys that type a character (digits, q, ?) are "key_" actions: they never fire while a text
    # input, a select or a list has focus, nor on a form screen (see check_action).
    BINDINGS = [
        Binding("1", "key_mode('players')", "Players", show=False),
        Binding("2", "key_mode('sessions')", "Sessions", show=False),
        Binding("3", "key_mode('import')", "Import", show=False),
        Binding("4", "key_mode('watch')", "Watch", show=False),
        Binding("5", "key_mode('shots')", "Shots", show=False),
        Binding("6", "key_mode('reports')", "Reports", show=False),
        Binding("question_mark", "key_help", "Help"),
        Binding("f1", "help", "Help", show=False),
        Binding("q", "key_quit", "Quit", show=False),
    ]

    # Watch mode, for the indicator in every screen's header: "off", "on", "paused", "waiting" or
    # "stopped" (by itself, e.g. its session was deleted), and where the next file goes
    # ("Alex Tremblay · wrist · near · session 1").
    watch_state: reactive[str] = reactive("off")
    watch_label: reactive[str] = reactive("")
    # Why the (PostgreSQL) store cannot be reached now, for the header's store indicator ("" = fine).
    store_problem: reactive[str] = reactive("")
    watch_session: reactive[int | None] = reactive(None)  # the watched session (the Shots screen follows it)

    def __init__(self, core: Core, *, today: str | None = None, start_dir: Path | None = None,
                 report_dir: Path | None = None, watch_poll_s: float = 0.25,
                 watch_settle_s: float | None = None) -> None:
        super().__init__()
        self.core = core
        self.today = today or date.today().isoformat()
        from puckapp.store.settings import all_settings

        self.settings: dict[str, Any] = core.run(all_settings)
        self.start_dir = Path(start_dir or Path.cwd())
        self.start_dir_given = start_dir is not None
        remembered = self.settings.get("reports_folder")
        # --reports wins, then the folder used last time, then ./reports (as the CLI)
        self.report_dir = Path(report_dir or remembered or Path.cwd() / "reports")
        self.watch_poll_s = watch_poll_s
        self.watch_settle_s = watch_settle_s  # None: the remembered one, else 1 s
        self.stop_events: set[threading.Event] = set()
        self.sub_title = core.where

    def folder_for(self, key: str) -> Path:
        """The folder to start a picker in: the one given on start, else the remembered one
        (`import_folder`, `watch_folder`) if it still exists, else the current folder."""
        if not self.start_dir_given:
            remembered = self.settings.get(key)
            if remembered and Path(remembered).expanduser().is_dir():
                return Path(remembered).expanduser()
        return self.start_dir

    # ------------------------------------------------------------------ remembered settings
    def remember(self, **values: Any) -> None:
        """Remember choices in the data directory (last session, player, folders...), in a worker."""
        changed = {k: v for k, v in values.items() if self.settings.get(k) != v}
        if not changed:
            return
        self.settings.update(changed)
        for k, v in changed.items():
            if v is None:
                self.settings.pop(k, None)
        from puckapp.store.settings import set_settings

        self.background(lambda: self.core.run(set_settings, changed), what="remember choices",
                        group="settings")

    # ------------------------------------------------------------------ keys
    def check_action(self, action: str, parameters: tuple[object, ...]) -> bool | None:
        if action.startswith("key_"):
            if getattr(self.screen, "FORM", False) or is_editing(self.focused):
                return False
        return True

    async def action_key_mode(self, mode: str) -> None:
        await self.switch_mode(mode)

    def action_key_help(self) -> None:
        self.action_help()

    async def action_key_quit(self) -> None:
        await self.action_quit()

    async def action_quit(self) -> None:
        """Quit; while watching a folder, ask first (files landing after that are not imported)."""
        if self.watch_state in ("off", "stopped"):
            self.exit()
            return

        def answer(yes: bool | None) -> None:
            if yes:
                for stop in list(self.stop_events):
                    stop.set()
                self.exit()
        what = "Watching" if self.watch_state == "on" else "Watch mode is paused"
        self.push_screen(ConfirmModal(f"{what} ({self.watch_label}). Quit and stop watching? Captures that "
                                      "land after this are not imported until you watch again.",
                                      yes="Quit"), answer)

    # ------------------------------------------------------------------ running core work in threads
    def background(self, job: Callable[[], Any], done: Callable[[Any], None] | None = None, *,
                   what: str = "", group: str = "default", exclusive: bool = False,
                   on_error: Callable[[], None] | None = None) -> Worker:
        """Run job() in a thread worker; done(result) then runs on the UI thread. Any exception
        becomes an error notification (and on_error()), never a crash."""

        def safe_ui(fn: Callable[..., None], *args: Any) -> None:
            try:
                fn(*args)
            except Exception as exc:  # noqa: BLE001 - a screen that went away must not crash the app
                self.log.error(f"{what}: {exc!r}")
                self.notify(f"{type(exc).__name__}: {exc}", title=what or "error", severity="error", markup=False)

        def runner() -> None:
            try:
                result = job()
            except Exception as exc:  # noqa: BLE001
                text = str(exc) if isinstance(exc, PuckappError) else f"{type(exc).__name__}: {exc}"
                self._from_thread(self.notify, text, title=what or "error", severity="error", markup=False,
                                  timeout=8)
                if on_error is not None:
                    self._from_thread(safe_ui, on_error)
                return
            if done is not None:
                self._from_thread(safe_ui, done, result)

        return self.run_worker(runner, thread=True, group=group, exclusive=exclusive, name=what or "job")

    def _from_thread(self, fn: Callable[..., Any], *args: Any, **kwargs: Any) -> None:
        try:
            self.call_from_thread(fn, *args, **kwargs)
        except RuntimeError:  # the app is closing
            pass

    # ------------------------------------------------------------------------------------- actions
    def action_rerun(self, magnus: bool) -> None:
        """Re-fly every stored shot with or without the Magnus force (no re-import)."""
        def job() -> int:
            from puckapp.store.importer import ModelOptions, rerun_model
            with self.core.fresh() as store:
                return rerun_model(store, ModelOptions(magnus=magnus))

        def done(n: int) -> None:
            self.notify(f"Re-ran the model {'with' if magnus else 'without'} the Magnus force on "
                        f"{n} shot(s); tables and reports now use it", markup=False)
            refresh = getattr(self.screen, "reload", None)
            if callable(refresh):
                refresh()
        self.background(job, done, what="re-run the model", group="rerun", exclusive=True)

    def action_rerun_sessions(self) -> None:
        """Re-fly every stored shot with its session's model (profile or default; no re-import)."""
        def job() -> int:
            from puckapp.store.importer import rerun_model
            with self.core.fresh() as store:
                return rerun_model(store, None)

        def done(n: int) -> None:
            self.notify(f"Re-ran the model on {n} shot(s), each with its session's model", markup=False)
            refresh = getattr(self.screen, "reload", None)
            if callable(refresh):
                refresh()
        self.background(job, done, what="re-run the model", group="rerun", exclusive=True)

    def action_help(self) -> None:
        if not isinstance(self.screen, HelpModal):
            from puckapp.tui.help import UNITS, help_rows

            self.push_screen(HelpModal(help_rows(), UNITS))

    async def goto(self, mode: str, action: str | None = None) -> None:
        """Show a main screen and optionally run one of its actions (command palette)."""
        while len(self.screen_stack) > 1 and self.screen.__class__ not in self.MODES.values():
            self.pop_screen()
        await self.switch_mode(mode)
        if action:
            await self.screen.run_action(action)

    def on_mount(self) -> None:
        """puckapp's own warnings (e.g. a damaged stored shot left out of a list) become notifications."""
        import warnings

        self._showwarning = warnings.showwarning
        ui_thread = threading.get_ident()

        def show(message, category, filename, lineno, file=None, line=None) -> None:
            if not issubclass(category, PuckappWarning):
                return  # library warnings are not for staff
            if threading.get_ident() == ui_thread:
                self.notify(str(message), title="warning", severity="warning", markup=False, timeout=10)
            else:
                self._from_thread(self.notify, str(message), title="warning", severity="warning", markup=False,
                                  timeout=10)

        warnings.showwarning = show
        if self.core.store.is_pg:  # a shared server can go away: the header says so (issue 18)
            self.set_interval(3.0, self._check_store)

    def _check_store(self) -> None:
        """Ping a PostgreSQL store in a worker; the header's store indicator shows an outage until it ends."""
        def job() -> str | None:
            return self.core.health()

        def done(problem: str | None) -> None:
            self.store_problem = problem or ""

        self.background(job, done, what="store check", group="store-check", exclusive=True)

    def on_unmount(self) -> None:  # noqa: D401 - the app is closing: stop every watch thread
        import warnings

        if getattr(self, "_showwarning", None) is not None:
            warnings.showwarning = self._showwarning
        for stop in list(self.stop_events):
            stop.set()
