"""`puckapp fmu build`: package the PuckFlight co-simulation slave (fmu/PuckFlight.py) as an FMI 2.0 FMU.

The FMU ships the slave, the puckapp code it runs (puckapp/__init__.py, errors.py, physics/ with its
data) and a requirements.txt (numpy, scipy) as pythonfmu project files. Works from a checkout and from
an installed package (the slave is installed as data under <prefix>/share/puckapp/fmu).
"""

from __future__ import annotations

import argparse
import math
import shutil
import sys
import tempfile
from pathlib import Path

from puckapp.errors import PuckappError

SLAVE = "PuckFlight.py"
DATA_DIR = "share/puckapp/fmu"  # where pyproject's data-files put fmu/ in an installed package
REQUIREMENTS = "numpy>=1.26\nscipy>=1.11\n"


def register(sub) -> None:
    p = sub.add_parser("fmu", help="FMI 2.0 co-simulation FMU of the flight model",
                       description="Build the PuckFlight FMI 2.0 co-simulation FMU (pythonfmu).")
    fsub = p.add_subparsers(dest="fmu_command", metavar="ACTION", parser_class=type(p))
    b = fsub.add_parser("build", help="build PuckFlight.fmu",
                        description="Build PuckFlight.fmu with pythonfmu, shipping puckapp's physics.")
    b.add_argument("--out", default="fmu/PuckFlight.fmu", metavar="FILE.fmu",
                   help="FMU to write (default fmu/PuckFlight.fmu)")
    b.set_defaults(func=run_build)
    p.set_defaults(func=lambda args: (p.print_help(), 0)[1])


def run_build(args: argparse.Namespace) -> int:
    out = build_fmu(Path(args.out))
    print(f"wrote {out} ({out.stat().st_size / 1024:.0f} KiB)")
    return 0


def slave_dir() -> Path:
    """The folder holding PuckFlight.py (and README.md): the checkout's fmu/ or the installed data."""
    import puckapp

    candidates = [Path(puckapp.__file__).resolve().parent.parent / "fmu"]
    try:
        from importlib.metadata import PackageNotFoundError, distribution
        try:
            for f in distribution("puckapp").files or ():
                if str(f).replace("\\", "/").endswith(f"{DATA_DIR}/{SLAVE}"):
                    candidates.append(Path(f.locate()).resolve().parent)
        except PackageNotFoundError:
            pass
    except ImportError:  # pragma: no cover
        pass
    candidates += [Path(sys.prefix) / DATA_DIR, Path(sys.base_prefix) / DATA_DIR]
    for c in candidates:
        if (c / SLAVE).is_file():
            return c
    raise PuckappError(f"cannot find the FMU slave {SLAVE} (looked in "
                       f"{', '.join(str(c) for c in candidates)}); reinstall puckapp")


def _stage_package(dest: Path) -> Path:
    """Copy the puckapp files the slave needs into dest/puckapp (no caches)."""
    import puckapp

    src = Path(puckapp.__file__).resolve().parent
    pkg = dest / "puckapp"
    pkg.mkdir(parents=True)
    for name in ("__init__.py", "errors.py"):
        shutil.copy2(src / name, pkg / name)
    shutil.copytree(src / "physics", pkg / "physics",
                    ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "*.pyo"))
    return pkg


def build_fmu(out: Path = Path("fmu/PuckFlight.fmu")) -> Path:
    """Build the FMU at `out` (.fmu); returns its path."""
    try:
        from pythonfmu.builder import FmuBuilder
    except ImportError as exc:
        raise PuckappError(f"pythonfmu is not installed: {exc}") from None
    out = Path(out)
    if out.suffix != ".fmu":
        raise PuckappError(f"{out}: the FMU file name must end in .fmu")
    if out.parent != Path() and not out.parent.is_dir():
        raise PuckappError(f"{out}: directory {out.parent} does not exist")
    src = slave_dir()
    with tempfile.TemporaryDirectory(prefix="puckapp_fmu_") as tmp:
        stage = Path(tmp)
        script = stage / SLAVE
        shutil.copy2(src / SLAVE, script)
        project = [_stage_package(stage / "project"), stage / "requirements.txt"]
        project[1].write_text(REQUIREMENTS)
        doc = None
        if (src / "README.md").is_file():
            doc = stage / "documentation"
            doc.mkdir()
            shutil.copy2(src / "README.md", doc / "README.md")
        part = out.with_name(out.name + ".part.fmu")
        path_before = list(sys.path)
        try:
            FmuBuilder.build_FMU(script, dest=part, project_files=project, documentation_folder=doc,
                                 canGetAndSetFMUstate=True, canSerializeFMUstate=True)
        except PuckappError:
            raise
        except Exception as exc:
            raise PuckappError(f"{out}: FMU build failed: {exc}") from exc
        finally:
            sys.path[:] = path_before  # pythonfmu leaves the staging folder on sys.path
            sys.modules.pop(Path(SLAVE).stem, None)  # an FMU loaded later imports its own copy
        _finish_model_description(part)
        part.replace(out)
    return out


# SI base-unit exponents and factor of the units the slave's descriptions name in brackets.
UNITS = {
    "m": ({"m": 1}, 1.0), "m/s": ({"m": 1, "s": -1}, 1.0), "s": ({"s": 1}, 1.0),
    "kg": ({"kg": 1}, 1.0), "kg/m3": ({"kg": 1, "m": -3}, 1.0),
    "rad/s": ({"s": -1, "rad": 1}, 1.0), "deg": ({"rad": 1}, math.pi / 180.0),
    "rev/s": ({"s": -1, "rad": 1}, 2.0 * math.pi),
}


def _finish_model_description(fmu: Path) -> None:
    """Complete pythonfmu 0.7's modelDescription.xml: InitialUnknowns and units.

    pythonfmu writes only ModelStructure/Outputs; the outputs are calculated from the parameters
    during initialisation, so FMI 2.0 wants them under InitialUnknowns too (fmpy's validation checks
    this). The unit named in brackets in each variable's description becomes its `unit`, with a
    UnitDefinitions entry in SI base units.
    """
    import re
    import xml.etree.ElementTree as ET
    import zipfile

    with zipfile.ZipFile(fmu) as zf:
        entries = [(info, zf.read(info)) for info in zf.infolist()]
    md = next(data for info, data in entries if info.filename == "modelDescription.xml")
    root = ET.fromstring(md)
    variables = list(root.find("ModelVariables"))
    used: list[str] = []
    for v in variables:
        m = re.search(r"\[([^\]]+)\]", v.get("description", ""))
        real = v.find("Real")
        if m and real is not None and m.group(1) in UNITS:
            real.set("unit", m.group(1))
            used += [m.group(1)] if m.group(1) not in used else []
    if used and root.find("UnitDefinitions") is None:
        defs = ET.Element("UnitDefinitions")
        for name in used:
            exps, factor = UNITS[name]
            unit = ET.SubElement(defs, "Unit", name=name)
            base = ET.SubElement(unit, "BaseUnit", {k: str(e) for k, e in exps.items()})
            if factor != 1.0:
                base.set("factor", repr(factor))
        after = max(i for i, el in enumerate(root) if el.tag in ("CoSimulation", "ModelExchange"))
        root.insert(after + 1, defs)
    unknowns = [str(i) for i, v in enumerate(variables, start=1)
                if v.get("causality") == "output" and v.get("initial", "calculated") != "exact"]
    structure = root.find("ModelStructure")
    if structure.find("InitialUnknowns") is None and unknowns:
        node = ET.SubElement(structure, "InitialUnknowns")
        for index in unknowns:
            ET.SubElement(node, "Unknown", index=index)
    ET.indent(root, space="\t")
    new_md = ET.tostring(root, encoding="UTF-8", xml_declaration=True)
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as zf:
        for info, data in entries:
            zf.writestr(info.filename, new_md if info.filename == "modelDescription.xml" else data)
