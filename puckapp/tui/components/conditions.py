"""Air conditions inputs with the density shown as they are typed."""

from __future__ import annotations

from dataclasses import dataclass

from textual.app import ComposeResult
from textual.containers import Horizontal, Vertical
from textual.message import Message
from textual.widgets import Input, Label, Static

from puckapp.errors import PuckappError
from puckapp.tui.components.fields import TextField


@dataclass(frozen=True)
class Conditions:
    temperature_c: float | None
    humidity_pct: float | None
    pressure_pa: float | None
    air_density: float | None
    error: str | None


def _num(text: str) -> float | None:
    text = text.strip().replace(",", ".")
    return float(text) if text else None


class AirConditions(Vertical):
    """Temperature (°C), humidity (%) and pressure (Pa); posts Changed on every keystroke."""

    DEFAULT_CSS = """
    AirConditions { height: auto; }
    AirConditions Horizontal { height: auto; }
    AirConditions Vertical { height: auto; width: 1fr; padding: 0 1 0 0; }
    AirConditions #rho { height: auto; padding: 0 1; }
    """

    class Changed(Message):
        def __init__(self, conditions: Conditions) -> None:
            super().__init__()
            self.conditions = conditions

    def compose(self) -> ComposeResult:
        with Horizontal():
            with Vertical():
                yield Label("Temperature °C")
                yield TextField(placeholder="e.g. 15", id="temperature")
            with Vertical():
                yield Label("Humidity %")
                yield TextField(placeholder="e.g. 40", id="humidity")
            with Vertical():
                yield Label("Pressure Pa")
                yield TextField(placeholder="e.g. 101325", id="pressure")
        yield Static(self.EMPTY, id="rho")

    EMPTY = "air density: give all three, or none (then the model uses 1.29 kg/m³)"
    stored_density: float | None = None  # a density stored without conditions (session edit)

    def set_values(self, temperature_c: float | None, humidity_pct: float | None, pressure_pa: float | None,
                   air_density: float | None = None) -> None:
        """Fill the fields (editing a session); a density stored without conditions is shown."""
        for key, v in (("temperature", temperature_c), ("humidity", humidity_pct), ("pressure", pressure_pa)):
            self.query_one(f"#{key}", Input).value = "" if v is None else f"{v:g}"
        self.stored_density = air_density if temperature_c is None else None
        self._show(self.read())

    def read(self) -> Conditions:
        """The values as typed, the density they give, or the problem with them."""
        from puckapp.physics import air_density

        try:
            t, rh, p = (_num(self.query_one(f"#{k}", Input).value) for k in ("temperature", "humidity", "pressure"))
        except ValueError:
            return Conditions(None, None, None, None, "conditions must be numbers")
        given = [v is not None for v in (t, rh, p)]
        if not any(given):
            return Conditions(None, None, None, None, None)
        if not all(given):
            missing = [n for n, g in zip(("temperature", "humidity", "pressure"), given) if not g]
            return Conditions(t, rh, p, None, "also give " + ", ".join(missing))
        try:
            rho = air_density(t, rh, p)  # type: ignore[arg-type]
        except PuckappError as exc:
            hint = " (pressure in pascals, e.g. 101325)" if p is not None and p < 2000 else ""
            return Conditions(t, rh, p, None, str(exc) + hint)
        return Conditions(t, rh, p, rho, None)

    def _show(self, cond: Conditions) -> None:
        from rich.markup import escape

        rho = self.query_one("#rho", Static)
        if cond.error:
            rho.update(f"[red]air density: {escape(cond.error)}[/]")
        elif cond.air_density is None and self.stored_density is not None:
            rho.update(f"air density: {self.stored_density:.4f} kg/m³ as stored (no conditions); "
                       "give all three to recompute it")
        elif cond.air_density is None:
            rho.update(self.EMPTY)
        else:
            rho.update(f"[green]air density: {cond.air_density:.4f} kg/m³[/]")

    def on_input_changed(self, event: Input.Changed) -> None:
        event.stop()
        cond = self.read()
        self._show(cond)
        self.post_message(self.Changed(cond))
