"""The screens of the puckapp TUI: layout and wiring only; the work is done by core functions in workers."""
