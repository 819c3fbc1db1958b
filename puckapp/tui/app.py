"""The puckapp Textual app: six main screens (modes), help, command palette, workers for all I/O."""

from __future__ import annotations

import threading
from collections.abc import Callable
from datetime import date
from pathlib import Path
from typing import Any

from textual.app import App
from textual.binding import Binding
from textual.worker import Worker

from puckapp.errors import PuckappError, PuckappWarning
from puckapp.tui.commands import PuckCommands
from puckapp.tui.components.modals import HelpModal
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
    BINDINGS = [
        Binding("1", "switch_mode('players')", "Players", show=False),
        Binding("2", "switch_mode('sessions')", "Sessions", show=False),
        Binding("3", "switch_mode('import')", "Import", show=False),
        Binding("4", "switch_mode('watch')", "Watch", show=False),
        Binding("5", "switch_mode('shots')", "Shots", show=False),
        Binding("6", "switch_mode('reports')", "Reports", show=False),
        Binding("question_mark,f1", "help", "Help"),
        Binding("q", "quit", "Quit", show=False),
    ]

    def __init__(self, core: Core, *, today: str | None = None, start_dir: Path | None = None,
                 report_dir: Path | None = None, watch_poll_s: float = 0.25) -> None:
        super().__init__()
        self.core = core
        self.today = today or date.today().isoformat()
        self.start_dir = Path(start_dir or Path.cwd())
        self.report_dir = Path(report_dir or Path.cwd() / "reports")  # as the CLI: ./reports
        self.watch_poll_s = watch_poll_s
        self.stop_events: set[threading.Event] = set()
        self.sub_title = str(core.data_dir)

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

    def action_help(self) -> None:
        if not isinstance(self.screen, HelpModal):
            self.push_screen(HelpModal())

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

    def on_unmount(self) -> None:
        import warnings

        if getattr(self, "_showwarning", None) is not None:
            warnings.showwarning = self._showwarning
        for stop in list(self.stop_events):
            stop.set()
