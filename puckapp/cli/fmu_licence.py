"""The licence file an FMU carries in documentation/: puckapp's own (MIT), the FMI 2.0 headers' notice
(2-Clause BSD) and, for the Python kind, pythonfmu's (MIT); read from what is installed, never restated."""

from __future__ import annotations

from pathlib import Path


def _dist_text(dist: str, names: tuple[str, ...]) -> str | None:
    """A licence file of an installed distribution's dist-info (None if it has none of `names`)."""
    from importlib import metadata

    try:
        d = metadata.distribution(dist)
    except metadata.PackageNotFoundError:
        return None
    for name in names:
        text = d.read_text(name)
        if text:
            return text.strip()
    return None


def puckapp_licence() -> str:
    """LICENSE of this checkout, else of the installed wheel's dist-info."""
    root = Path(__file__).resolve().parents[2] / "LICENSE"
    if root.is_file():
        return root.read_text(encoding="utf-8").strip()
    return _dist_text("puckapp", ("licenses/LICENSE", "LICENSE")) or "MIT License (puckapp)"


def fmi_header_notice(header: Path) -> str:
    """The copyright and 2-Clause BSD notice at the foot of fmi2Functions.h's opening comment."""
    lines = header.read_text(encoding="utf-8", errors="replace").splitlines()
    start = next((i for i, line in enumerate(lines) if "Copyright (C)" in line), None)
    if start is None:
        return "FMI 2.0 headers: 2-Clause BSD License (Modelica Association Project FMI)."
    end = next((i for i in range(start, len(lines)) if "*/" in lines[i]), len(lines))
    return "\n".join(line.strip() for line in lines[start:end]).strip()


def licence_text(header: Path, *, python_kind: bool = False) -> bytes:
    """documentation/LICENSE.txt of an FMU."""
    parts = ["This FMU was built by puckapp. Its model code (binaries/, sources/puck_core.*, "
             "sources/puckflight_fmi2.c, resources/) is under puckapp's licence:", "",
             puckapp_licence(), "", "-" * 72, "",
             "The FMI 2.0 headers (sources/fmi2*.h, compiled into the binaries):", "",
             fmi_header_notice(header)]
    if python_kind:
        pf = _dist_text("pythonfmu", ("licenses/LICENSE", "LICENSE", "LICENSE.txt"))
        parts += ["", "-" * 72, "", "pythonfmu's slave runtime (resources/, Python kind):", "",
                  pf or "pythonfmu: MIT License (NTNU, Safran SA)"]
    return ("\n".join(parts) + "\n").encode("utf-8")
