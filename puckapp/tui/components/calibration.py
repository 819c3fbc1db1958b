"""The calibration form (sessions, profile name, parameters to fit) and the views of its result and of
the stored model profiles. The form posts a typed `CalibrationForm.Submitted`; the screen runs the
numerics in a worker."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from rich.table import Table
from rich.text import Text
from textual.app import ComposeResult
from textual.containers import Horizontal, Vertical
from textual.message import Message
from textual.widgets import Button, Checkbox, Label, SelectionList, Static

from puckapp.physics.params import FITTABLE
from puckapp.tui.components.fields import TextField
from puckapp.tui.components.fit_table import Col, FitTable
from puckapp.tui.text import markup_safe, plain

FIT_CHOICES: tuple[tuple[str, str, bool], ...] = (
    ("C_L scale: lift", "cl", True),
    ("C_D scale: drag (two distances)", "cd", False),
    ("C_M scale: pitch moment (rarely)", "cm", False),
    ("Magnus k: side force (both hands)", "magnus", True),
)
# The fittable parameters (puckapp.physics.params): (name, label).
PARAMETERS: tuple[tuple[str, str], ...] = tuple((p.name, p.label) for p in FITTABLE)


@dataclass(frozen=True)
class CalibrationRequest:
    """What the form asks for."""

    session_ids: tuple[int, ...]
    name: str
    fit: tuple[str, ...]
    notes: str = ""
    replace: bool = False


@dataclass(frozen=True)
class SessionChoice:
    """A session offered for calibration and how many of its shots can be used."""

    session_id: int
    date: str
    facility: str
    usable: int  # analysed shots with a measured position
    n_shots: int


class CalibrationForm(Vertical):
    """Sessions (space picks), the profile's name, the parameters to fit, notes; ctrl+r or the
    button submits (the screen's binding)."""

    DEFAULT_CSS = """
    CalibrationForm { height: auto; }
    CalibrationForm SelectionList { height: auto; max-height: 8; margin: 0 0 0 1; }
    CalibrationForm Checkbox { margin: 0 0 0 1; }
    """

    class Submitted(Message):
        def __init__(self, request: CalibrationRequest) -> None:
            super().__init__()
            self.request = request

    class Invalid(Message):
        """The form cannot be submitted as it is (the text says why)."""

        def __init__(self, problem: str) -> None:
            super().__init__()
            self.problem = problem

    def compose(self) -> ComposeResult:
        yield Label("Sessions (space picks)")
        yield Static("usable: analysed shots with a measured position", classes="hint")
        yield SelectionList[int](id="cal-sessions", compact=True)
        yield Label("Name of the new profile")
        yield TextField(placeholder="e.g. Rink 2, Jan 2027", id="cal-name")
        yield Label("Fit (space picks)")
        yield SelectionList[str](*FIT_CHOICES, id="cal-fit", compact=True)
        yield Checkbox("replace a profile of this name", id="cal-replace", compact=True)
        yield Label("Notes")
        yield TextField(placeholder="optional, e.g. new puck batch", id="cal-notes")
        with Horizontal(classes="buttons"):
            yield Button("Calibrate (ctrl+r)", variant="primary", id="cal-run", compact=True)
            yield Button("Back (esc)", id="cal-back", compact=True)

    def set_sessions(self, choices: Sequence[SessionChoice], chosen: set[int]) -> None:
        sel = self.query_one("#cal-sessions", SelectionList)
        sel.clear_options()
        for c in choices:
            prompt = Text.assemble(f"{c.session_id}: {c.date} ", (f"{c.usable}/{c.n_shots} usable ", "bold"),
                                   plain(c.facility, "dim"))
            sel.add_option((prompt, c.session_id, c.session_id in chosen))

    def request(self) -> CalibrationRequest | str:
        """The request, or why it cannot be made yet."""
        sessions = tuple(self.query_one("#cal-sessions", SelectionList).selected)
        fit = tuple(n for _, n, _ in FIT_CHOICES if n in self.query_one("#cal-fit", SelectionList).selected)
        name = self.query_one("#cal-name", TextField).value.strip()
        if not sessions:
            return "Pick at least one session (space on it)"
        if not name:
            return "Type a name for the profile"
        if not fit:
            return "Pick at least one parameter to fit"
        return CalibrationRequest(sessions, name, fit, self.query_one("#cal-notes", TextField).value.strip(),
                                  self.query_one("#cal-replace", Checkbox).value)

    def submit(self) -> None:
        req = self.request()
        self.post_message(self.Invalid(req) if isinstance(req, str) else self.Submitted(req))

    def on_button_pressed(self, event: Button.Pressed) -> None:
        if event.button.id == "cal-run":
            event.stop()
            self.submit()

    def on_input_submitted(self, event: TextField.Submitted) -> None:
        event.stop()
        self.submit()

    def set_running(self, running: bool) -> None:
        for w in self.query("SelectionList, TextField, Checkbox, #cal-run"):
            w.disabled = running


def _num(v, spec: str = ".3f") -> str:
    return "–" if v is None or (isinstance(v, float) and not math.isfinite(v)) else format(v, spec)


def _cm(v) -> str:
    return "–" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:+.2f}"


def fit_table(name: str, fit: dict, sessions: Sequence[int], reanalysed: dict | None = None, *,
              narrow: bool = False) -> Table:
    """A calibration's result for the screen: parameters with 95 % intervals, MAE before / after /
    cross-validated, the lateral bias per hand (narrow: without the explanations, ~34 cells)."""
    def hint(text: str):
        return "" if narrow else Text(text, style="dim")

    t = Table(box=None, show_header=True, header_style="bold", padding=(0, 1), expand=False,
              title=Text.assemble(("Profile ", "bold"), plain(f"'{name}'", "bold green"),
                                  f" · {fit.get('n_shots', 0)} shots of session(s) "
                                  + ", ".join(map(str, sessions))),
              title_justify="left")
    t.add_column("", no_wrap=True)
    t.add_column("value", justify="right", no_wrap=True)
    t.add_column("95 % interval", no_wrap=True)
    p, ci = fit.get("parameters", {}), fit.get("ci95", {})
    for key, label in PARAMETERS:
        interval = ci.get(key)
        t.add_row(label, _num(p.get(key)),
                  Text("not fitted", style="dim") if interval is None else f"{interval[0]:.3f}–{interval[1]:.3f}")
    t.add_row("Magnus", "on" if p.get("magnus") else "off", "")
    t.add_row(Text("MAE before", style="bold"), f"{_num(fit.get('mae_before_cm'), '.2f')} cm",
              hint("default model"))
    t.add_row(Text("MAE after", style="bold"), f"{_num(fit.get('mae_after_cm'), '.2f')} cm", hint("this fit"))
    t.add_row(Text("CV MAE", style="bold"), f"{_num(fit.get('cv_mae_cm'), '.2f')} cm",
              "5-fold" if narrow else hint("5-fold: what to expect on new shots"))
    b, a = (fit.get("before") or {}).get("bias_x_cm", {}), (fit.get("after") or {}).get("bias_x_cm", {})
    if b and a:
        t.add_row("x bias L", _cm(b.get("L")), f"→ {_cm(a.get('L'))} cm" + ("" if narrow else "  (model − measured)"))
        t.add_row("x bias R", _cm(b.get("R")), f"→ {_cm(a.get('R'))} cm")
    if reanalysed:
        t.add_row("re-analysed", str(sum(reanalysed.values())),
                  "session " + ", ".join(map(str, reanalysed)))
    return t


class ProfilesTable(FitTable):
    """The stored model profiles, newest first, and the sessions whose model each is."""

    COLUMNS = (Col("name", "profile", 8, flex=1, want=24), Col("created", "fitted", 10),
               Col("cl", "C_L", 5), Col("k", "k", 5), Col("mae", "MAE cm", 6), Col("used", "model of", 8, flex=2))

    def columns_for(self, width: int) -> tuple[Col, ...]:
        drop = () if width >= 60 else ("created",) if width >= 50 else ("created", "mae")
        return tuple(c for c in self.cols if c.key not in drop)


def profile_rows(profiles, used: dict[int, list[int]]) -> list[tuple[str, dict]]:
    out = []
    for p in profiles:
        q = p.parameters
        mae = p.fit.get("mae_after_cm")
        ids = used.get(p.id) or []
        out.append((str(p.id), {"name": p.name, "created": p.created_at[:10], "cl": f"{q['cl_scale']:.3f}",
                                "k": f"{q['magnus_k']:.3f}" if q.get("magnus") else "off",
                                "mae": "–" if mae is None else f"{mae:.2f}",
                                "used": ("session " + ", ".join(map(str, ids))) if ids else "–"}))
    return out


def refusal_text(message: str) -> str:
    """A refusal as the status line shows it (markup, the message escaped)."""
    return f"[b red]Refused:[/] {markup_safe(message)} [dim]Nothing was stored.[/]"
