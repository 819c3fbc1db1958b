"""The Textual terminal UI of puckapp (`puckapp tui`, see puckapp.cli.tui_cmd): screens in screens/,
widgets in components/, styles in puckapp.tcss. Screens hold no business logic; they call the core
(puckapp.store, .physics, .report) in worker threads through puckapp.tui.core.Core."""
