"""Choosing capture files: a folder tree showing only capture files, a path box, the chosen list."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Vertical
from textual.message import Message
from rich.text import Text
from textual.widgets import DirectoryTree, Input, Label

from puckapp.tui.components.fields import TextField
from puckapp.tui.components.fit_table import Col, FitTable
from puckapp.tui.core import middle_truncate



def _suffixes() -> tuple[str, ...]:
    """The capture suffixes the registry knows (puckapp.capture.formats)."""
    from puckapp.capture.formats import suffixes

    return suffixes()


class CaptureTree(DirectoryTree):
    """A DirectoryTree listing folders and capture files only (no hidden entries); names too long
    for the width are cut in the middle, keeping the take number and the extension."""

    def filter_paths(self, paths: Iterable[Path]) -> Iterable[Path]:
        suffixes = _suffixes()
        return [p for p in paths if not p.name.startswith(".")
                and (p.is_dir() or p.suffix.lower() in suffixes)]

    def render_label(self, node, base_style, style):
        label = node._label
        depth, parent = 0, node.parent
        while parent is not None:
            depth, parent = depth + 1, parent.parent
        room = self.scrollable_content_region.width - depth * self.guide_depth - 3
        name = label.plain
        if self.is_mounted and 6 < room < len(name):
            node._label = Text(middle_truncate(name, room))
            try:
                return super().render_label(node, base_style, style)
            finally:
                node._label = label
        return super().render_label(node, base_style, style)


class ChosenTable(FitTable):
    """The files chosen for import: name (cut in the middle if need be) and folder."""

    COLUMNS = (Col("name", "chosen", 12, flex=1, cut="middle", want=60), Col("folder", "folder", 8, flex=2))


class FilePicker(Vertical):
    """Enter on a file or folder in the tree (or a typed path) adds it; x clears. Posts Changed."""

    DEFAULT_CSS = """
    FilePicker { height: 1fr; }
    FilePicker CaptureTree { height: 2fr; min-height: 5; }
    FilePicker DataTable { height: 1fr; min-height: 3; }
    """
    BINDINGS = [Binding("a", "add_highlighted", "Add file/folder"), Binding("x", "clear", "Clear files"),
                Binding("ctrl+o", "open_folder", "Tree at the typed folder", show=False)]

    class Changed(Message):
        def __init__(self, paths: list[Path]) -> None:
            super().__init__()
            self.paths = paths

    def __init__(self, root: Path, *, id: str | None = None) -> None:
        super().__init__(id=id)
        self.root = root
        self.paths: list[Path] = []

    def compose(self) -> ComposeResult:
        yield Label("Files: [b]enter[/] adds a file, [b]a[/] adds the highlighted file or whole folder")
        yield TextField(placeholder="e.g. /data/captures or a file, then enter", id="path-input")
        yield CaptureTree(self.root, id="tree")
        yield ChosenTable(id="chosen")

    def add(self, path: Path) -> None:
        """Add a file, or every capture file in a folder."""
        path = Path(path).expanduser()
        if path.is_dir():
            found = sorted(p for p in path.iterdir() if p.is_file() and p.suffix.lower() in _suffixes())
            if not found:
                self.app.notify(f"{path}: no capture files ({', '.join(_suffixes())})", severity="warning",
                                markup=False)
            new = found
        elif path.exists():
            new = [path]
        else:
            self.app.notify(f"{path}: no such file or folder", severity="error", markup=False)
            return
        table = self.query_one("#chosen", ChosenTable)
        for p in new:
            if p not in self.paths:
                self.paths.append(p)
                table.append(None, (p.name, str(p.parent)))
        self.post_message(self.Changed(list(self.paths)))

    def action_clear(self) -> None:
        self.paths = []
        self.query_one("#chosen", ChosenTable).set_rows([])
        self.post_message(self.Changed([]))

    def action_open_folder(self) -> None:
        """Show the folder typed in the path box in the tree (or the highlighted folder)."""
        typed = self.query_one("#path-input", Input).value.strip()
        path = Path(typed).expanduser() if typed else None
        if path is None or not path.is_dir():
            node = self.query_one(CaptureTree).cursor_node
            path = node.data.path if node is not None and node.data is not None and node.data.path.is_dir() else None
        if path is not None:
            self.query_one(CaptureTree).path = path
            self.root = path

    def action_add_highlighted(self) -> None:
        node = self.query_one(CaptureTree).cursor_node
        if node is not None and node.data is not None:
            self.add(node.data.path)

    def on_directory_tree_file_selected(self, event: DirectoryTree.FileSelected) -> None:
        event.stop()
        self.add(event.path)

    def on_input_submitted(self, event: Input.Submitted) -> None:
        event.stop()
        if event.value.strip():
            self.add(Path(event.value.strip()))
            event.input.value = ""
