"""Build the native PuckFlight FMU: puckapp's compiled flight core behind a plain-C FMI 2.0 glue.

The FMU's binaries hold the compiled model only (no Python, no numpy on the host). They are built
from the same C files as Python's compiled path (puckapp/physics/native/puck_core.c) plus
fmu/native/puckflight_fmi2.c; `sources/` ships them with a build description so any host can
compile its own. Per-build data (GUID, start values, coefficient table) go into
resources/puckflight.cfg, read by the binary at fmi2Instantiate, so one binary serves every build.
Toolchains, and why (fmu/README.md, "Native binaries"): linux64 with zig (the `ziglang` package)
targeting glibc 2.17; win64 with mingw-w64, or zig when it is missing.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
import uuid
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

from puckapp import __version__
from puckapp.errors import PuckappError

FORMAT = 1  # layout of the native FMU; part of the content hash
GLIBC = "2.17"
GLUE = "puckflight_fmi2.c"
FMI_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")
CORE_FILES = ("puck_core.c", "puck_core.h")
CFLAGS = ("-std=c99", "-O2", "-DNDEBUG")



def run_compiler(cmd: list[str], cwd: str | Path, what: str, *, limit: int = 2000) -> None:
    """Run one compile command (zig's cache in the temp dir unless set); PuckappError naming `what`."""
    env = dict(os.environ)
    env.setdefault("ZIG_GLOBAL_CACHE_DIR", str(Path(tempfile.gettempdir()) / "puckapp-zig-cache"))
    r = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, env=env)
    if r.returncode != 0:
        raise PuckappError(f"compiling {what} failed: {(r.stderr or r.stdout).strip()[:limit]}")

@dataclass(frozen=True)
class Var:
    """One model variable: name, value reference, causality, unit, start, [min, max] as declared."""

    name: str
    vr: int
    causality: str  # parameter | input | output
    unit: str
    text: str
    start: float | bool | None = None
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    boolean: bool = False
    discrete: bool = False

    def declared_min(self) -> float | None:
        """min as declared: an open bound is the nearest double inside it (FMI has no open bounds)."""
        if self.lo is None:
            return None
        return math.nextafter(self.lo, math.inf) if self.lo_open else self.lo

    def declared_max(self) -> float | None:
        if self.hi is None:
            return None
        return math.nextafter(self.hi, -math.inf) if self.hi_open else self.hi

    def problem(self, value: float) -> str | None:
        """Why value is refused (the binary's check_param, said the same way), or None."""
        if self.boolean:
            return None
        if not math.isfinite(value):
            return f"{self.name} = {value!r}: must be a finite number"
        lo, hi = self.declared_min(), self.declared_max()
        if (lo is not None and value < lo) or (hi is not None and value > hi):
            lo_t = f"{self.lo:g} {'<' if self.lo_open else '<='} " if self.lo is not None else ""
            hi_t = f" {'<' if self.hi_open else '<='} {self.hi:g}" if self.hi is not None else ""
            return f"{self.name} = {value!r}: out of range, needs {lo_t}{self.name}{hi_t}"
        return None


def _p(name, vr, unit, text, start, lo=None, hi=None, lo_open=False, hi_open=False):
    return Var(name, vr, "parameter", unit, text, start, lo, hi, lo_open, hi_open)


# The value references are the C file's enum (tests/fmu check they agree) and the Python FMU's.
VARIABLES: tuple[Var, ...] = (
    _p("x0", 0, "m", "launch centre of mass x (right of the shooter)", 0.0, -100.0, 100.0),
    _p("y0", 1, "m", "launch centre of mass y (toward the target)", 0.0, -100.0, 100.0),
    _p("z0", 2, "m", "launch centre of mass z (above the ice)", 0.0127, 0.0, 100.0),
    _p("speed", 3, "m/s", "launch speed (0 < speed <= 100)", 30.0, 0.0, 100.0, lo_open=True),
    _p("elevation", 4, "deg", "velocity angle above the horizontal (-90 < e < 90)", 7.0, -90.0, 90.0,
       lo_open=True, hi_open=True),
    _p("azimuth", 5, "deg", "velocity angle from +Y toward +X", 0.0),
    _p("aoa", 6, "deg", "angle of attack, + when the air meets the bottom face", 20.0, -90.0, 90.0),
    _p("spin", 7, "rev/s", "spin about the face normal, + counter-clockwise seen from above", 25.0, -200.0, 200.0),
    _p("rho", 8, "kg/m3", "air density (0 < rho <= 5)", 1.29, 0.0, 5.0, lo_open=True),
    _p("mass", 9, "kg", "puck mass (> 0)", 0.17, 0.0, lo_open=True),
    _p("radius", 10, "m", "puck radius (> 0)", 0.0381, 0.0, lo_open=True),
    _p("thickness", 11, "m", "puck thickness (> 0)", 0.0254, 0.0, lo_open=True),
    Var("aero", 12, "parameter", "", "aerodynamic forces and moments on (false: gravity only)", True, boolean=True),
    Var("magnus", 13, "parameter", "", "Magnus side force on", False, boolean=True),
    _p("cl_scale", 14, "1", "lift coefficient factor", 1.0, 0.0),
    _p("cd_scale", 15, "1", "drag coefficient factor", 1.0, 0.0),
    _p("cm_scale", 16, "1", "pitch moment coefficient factor", 1.0, 0.0),
    _p("max_step", 17, "s", "longest internal integration piece; 0 = adaptive over the whole step", 0.0, 0.0),
    *(Var(f"wind_{a}", 18 + i, "input", "m/s", f"wind velocity {a}, global axes", 0.0) for i, a in enumerate("xyz")),
    Var("x", 21, "output", "m", "centre of mass x"), Var("y", 22, "output", "m", "centre of mass y"),
    Var("z", 23, "output", "m", "centre of mass z"),
    Var("vx", 24, "output", "m/s", "velocity x"), Var("vy", 25, "output", "m/s", "velocity y"),
    Var("vz", 26, "output", "m/s", "velocity z"),
    Var("q0", 27, "output", "1", "orientation quaternion body->global, scalar part (continuous in time)"),
    Var("q1", 28, "output", "1", "orientation quaternion x"), Var("q2", 29, "output", "1", "orientation quaternion y"),
    Var("q3", 30, "output", "1", "orientation quaternion z"),
    Var("wx", 31, "output", "rad/s", "angular velocity x, global"),
    Var("wy", 32, "output", "rad/s", "angular velocity y, global"),
    Var("wz", 33, "output", "rad/s", "angular velocity z, global"),
    Var("speed_out", 34, "output", "m/s", "ground speed"),
    Var("alpha", 35, "output", "deg", "angle of attack (air-relative)"),
    Var("hit_ice", 36, "output", "", "the puck's rim has touched the ice", boolean=True, discrete=True),
    Var("impact_time", 37, "output", "s", "time the rim touched the ice, -1 until then", discrete=True),
    Var("distance", 38, "output", "m", "distance travelled by the centre of mass along its path"),
    _p("magnus_k", 39, "1", "Magnus coefficient per unit advance ratio, C_Y = k r|w|/V", 0.17, 0.0),
)
BY_NAME = {v.name: v for v in VARIABLES}
PARAMETER_NAMES = tuple(v.name for v in VARIABLES if v.causality == "parameter")

# Which knowns each output depends on when initialisation ends (structural: the launch conversion;
# the same sets the Python build measures by perturbation; alpha also sees the wind).
INITIAL_DEPENDENCIES = {
    "x": ("x0",), "y": ("y0",), "z": ("z0",),
    "vx": ("speed", "elevation", "azimuth"), "vy": ("speed", "elevation", "azimuth"),
    "vz": ("speed", "elevation"),
    "q0": ("elevation", "azimuth", "aoa"), "q1": ("elevation", "azimuth", "aoa"),
    "q2": ("elevation", "azimuth", "aoa"), "q3": ("elevation", "azimuth", "aoa"),
    "wx": ("elevation", "azimuth", "aoa", "spin"), "wy": ("elevation", "azimuth", "aoa", "spin"),
    "wz": ("elevation", "aoa", "spin"), "speed_out": ("speed",),
    "alpha": ("speed", "elevation", "azimuth", "aoa", "wind_x", "wind_y", "wind_z"),
    "hit_ice": ("z0",), "impact_time": ("z0",), "distance": (),
}

UNITS = {
    "m": ({"m": 1}, 1.0), "m/s": ({"m": 1, "s": -1}, 1.0), "s": ({"s": 1}, 1.0),
    "kg": ({"kg": 1}, 1.0), "kg/m3": ({"kg": 1, "m": -3}, 1.0),
    "rad/s": ({"s": -1, "rad": 1}, 1.0), "deg": ({"rad": 1}, math.pi / 180.0),
    "rev/s": ({"s": -1, "rad": 1}, 2.0 * math.pi),
}
LOG_CATEGORIES = (("logStatusWarning", "messages of calls that return fmi2Warning"),
                  ("logStatusDiscard", "messages of calls that return fmi2Discard"),
                  ("logStatusError", "messages of calls that return fmi2Error"),
                  ("logStatusFatal", "messages of calls that return fmi2Fatal"),
                  ("logAll", "fmi2OK-level messages (only with debug logging on)"))


@dataclass(frozen=True)
class ProfileInfo:
    """The model profile a build bakes in: its name, fit date and parameters (for the description)."""

    name: str
    fitted_at: str | None
    parameters: dict = field(hash=False)


@dataclass(frozen=True)
class NativeBuild:
    """What a native build wrote."""

    path: Path
    guid: str
    platforms: tuple[str, ...]
    notes: tuple[str, ...] = ()


# ---- sources ------------------------------------------------------------------------------------
def core_dir() -> Path:
    """puckapp/physics/native/: the compiled core's C files (the same ones Python's path builds)."""
    import puckapp.physics

    d = Path(puckapp.physics.__file__).resolve().parent / "native"
    missing = [f for f in CORE_FILES if not (d / f).is_file()]
    if missing:
        raise PuckappError(f"{d}: the flight core's C files are missing ({', '.join(missing)}); reinstall puckapp")
    return d


def source_files(fmu_dir: Path) -> dict[str, bytes]:
    """The C files of the native FMU by their name in sources/."""
    files = {GLUE: (fmu_dir / "native" / GLUE).read_bytes()}
    for h in FMI_HEADERS:
        files[h] = (fmu_dir / "native" / h).read_bytes()
    core = core_dir()
    for f in CORE_FILES:
        files[f] = (core / f).read_bytes()
    return files


def build_description() -> bytes:
    """sources/buildDescription.xml (FMI 2.0.4 / 3.0 convention)."""
    return (
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        '<fmiBuildDescription fmiVersion="3.0">\n'
        '  <!-- Any C99 compiler: cc -std=c99 -O2 -shared -fPIC -o PuckFlight.so puckflight_fmi2.c puck_core.c -lm\n'
        '       (no other library; see CMakeLists.txt and the FMU\'s documentation/README.md) -->\n'
        '  <BuildConfiguration modelIdentifier="PuckFlight" description="PuckFlight native model">\n'
        '    <SourceFileSet language="C99">\n'
        f'      <SourceFile name="{GLUE}"/>\n'
        '      <SourceFile name="puck_core.c"/>\n'
        '    </SourceFileSet>\n'
        '    <Library name="m" description="libm (not needed on Windows and macOS)"/>\n'
        '  </BuildConfiguration>\n'
        '</fmiBuildDescription>\n').encode()


CMAKE = b"""# Build PuckFlight's binary from these sources alone (any platform with a C99 compiler):
#   cmake -S . -B build -DCMAKE_BUILD_TYPE=Release && cmake --build build
# then copy build/PuckFlight.(so|dll|dylib) to binaries/<platform>/ of the unzipped FMU.
cmake_minimum_required(VERSION 3.10)
project(PuckFlight C)
set(CMAKE_C_STANDARD 99)
add_library(PuckFlight SHARED puckflight_fmi2.c puck_core.c)
set_target_properties(PuckFlight PROPERTIES PREFIX "" C_VISIBILITY_PRESET hidden)
if(NOT WIN32 AND NOT APPLE)
  target_link_libraries(PuckFlight m)
endif()
"""


# ---- toolchains ---------------------------------------------------------------------------------
def _zig() -> list[str] | None:
    """`python -m ziglang cc` when the ziglang package is importable here."""
    try:
        import importlib.util

        if importlib.util.find_spec("ziglang") is None:
            return None
    except (ImportError, ValueError):
        return None
    return [sys.executable, "-m", "ziglang", "cc"]


def _host_cc() -> str | None:
    for c in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if c and shutil.which(c):
            return shutil.which(c)
    return None


@dataclass(frozen=True)
class Target:
    """One binaries/<platform> entry and the command that builds it."""

    platform: str
    filename: str
    command: tuple[str, ...]  # compiler and target flags; sources and -o are added
    how: str


def targets() -> tuple[list[Target], list[str]]:
    """The binaries this machine can build, and a note for each it cannot."""
    out: list[Target] = []
    notes: list[str] = []
    zig = _zig()
    if zig:
        out.append(Target("linux64", "PuckFlight.so",
                          (*zig, "-target", f"x86_64-linux-gnu.{GLIBC}", "-shared", "-fPIC",
                           "-fvisibility=hidden", "-s", "-lm"),
                          f"zig cc (ziglang) for x86_64-linux-gnu, glibc {GLIBC}"))
    else:
        cc = _host_cc()
        if cc and sys.platform.startswith("linux"):
            out.append(Target("linux64", "PuckFlight.so",
                              (cc, "-shared", "-fPIC", "-fvisibility=hidden", "-s", "-lm"),
                              f"{Path(cc).name} (no ziglang: loads only where this machine's glibc or a newer one is)"))
        else:
            notes.append("linux64: no ziglang and no C compiler; sources/ covers it")
    mingw = shutil.which("x86_64-w64-mingw32-gcc")
    if mingw:
        out.append(Target("win64", "PuckFlight.dll", (mingw, "-shared", "-s", "-static-libgcc"),
                          "mingw-w64 (x86_64-w64-mingw32-gcc)"))
    elif zig:
        out.append(Target("win64", "PuckFlight.dll", (*zig, "-target", "x86_64-windows-gnu", "-shared", "-s"),
                          "zig cc (ziglang) for x86_64-windows-gnu"))
    else:
        notes.append("win64: no mingw-w64 and no ziglang; sources/ covers it")
    return out, notes


_COMPILED: dict[str, bytes] = {}  # (sources, command) hash -> binary, per process


def _compiler_identity(command: tuple[str, ...]) -> str:
    """Which compiler a command runs (its file's size and time; ziglang's version): part of the cache key."""
    if len(command) > 2 and command[1:3] == ("-m", "ziglang"):
        try:
            from importlib.metadata import version

            return f"ziglang {version('ziglang')}"
        except Exception:
            return "ziglang"
    try:
        st = Path(command[0]).stat()
        return f"{command[0]} {st.st_size} {int(st.st_mtime)}"
    except OSError:
        return command[0]


def compile_target(t: Target, sources: dict[str, bytes]) -> bytes:
    """Compile the sources for one target (cached per process); raises PuckappError with the reason."""
    key = hashlib.sha256(json.dumps([t.command, CFLAGS, _compiler_identity(t.command),
                                     sorted((k, hashlib.sha256(v).hexdigest())
                                            for k, v in sources.items())]).encode()).hexdigest()
    if key in _COMPILED:
        return _COMPILED[key]
    cached = _cache_dir() / f"{key}-{t.filename}"
    if cached.is_file():
        _COMPILED[key] = cached.read_bytes()
        return _COMPILED[key]
    with tempfile.TemporaryDirectory(prefix="puckapp_native_") as tmp:
        for name, data in sources.items():
            (Path(tmp) / name).write_bytes(data)
        cmd = [t.command[0], *t.command[1:], *CFLAGS, "-o", t.filename, GLUE, "puck_core.c"]
        # -lm last (after the sources) for linkers that resolve in order
        if "-lm" in cmd:
            cmd.remove("-lm")
            cmd.append("-lm")
        run_compiler(cmd, tmp, f"the {t.platform} binary ({t.how})", limit=1500)
        data = (Path(tmp) / t.filename).read_bytes()
    _COMPILED[key] = data
    try:  # a cache for the next process; the same sources and command give the same binary
        cached.parent.mkdir(parents=True, exist_ok=True)
        part = cached.with_name(f"{cached.name}.{os.getpid()}.part")
        part.write_bytes(data)
        part.replace(cached)
    except OSError:
        pass
    return data


def _cache_dir() -> Path:
    """Compiled binaries by (sources, command) hash, in the temp folder (never the user's data)."""
    uid = os.getuid() if hasattr(os, "getuid") else "user"
    return Path(tempfile.gettempdir()) / f"puckapp-fmu-binaries-{uid}"


# ---- the build ----------------------------------------------------------------------------------
def check_start_values(start: dict) -> dict:
    """Start values as plain JSON values, checked against the declared ranges (PuckappError)."""
    out = {}
    for name, value in sorted(start.items()):
        var = BY_NAME.get(name)
        if var is None or var.causality != "parameter":
            raise PuckappError(f"unknown start value {name} (parameters: {', '.join(PARAMETER_NAMES)})")
        if var.boolean:
            if not isinstance(value, bool):
                raise PuckappError(f"start value {name} = {value!r}: must be true or false")
            out[name] = value
            continue
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise PuckappError(f"start value {name} = {value!r}: must be a number")
        msg = var.problem(float(value))
        if msg:
            raise PuckappError(f"invalid start value {msg}")
        out[name] = float(value)
    return out


def _config(guid: str, start: dict, table) -> bytes:
    lines = [f"# PuckFlight native FMU build data (read by the binary at fmi2Instantiate)", f"guid {guid}"]
    for v in VARIABLES:
        if v.causality in ("parameter", "input"):
            value = start.get(v.name, v.start)
            lines.append(f"start {v.name} {float(value)!r}")
    if table is not None:
        lines.append(f"cn {float(table.cn)!r}")
        for a, d, l, m in zip(table.alpha_deg, table.cd, table.cl, table.cm):
            lines.append(f"row {float(a)!r} {float(d)!r} {float(l)!r} {float(m)!r}")
    return ("\n".join(lines) + "\n").encode()


def _stop_time(start: dict, table) -> float:
    """DefaultExperiment stop: the start-value shot's flight to the ice + 50 ms, rounded up to 0.1 s."""
    from puckapp.physics import Stop, launch_from_angles, simulate
    from puckapp.physics.cosim import CosimSetup

    values = {v.name: start.get(v.name, v.start) for v in VARIABLES if v.causality == "parameter"}
    setup = CosimSetup(**{k: (bool(x) if BY_NAME[k].boolean else float(x)) for k, x in values.items()})
    params = setup.params()
    if table is not None:
        params = params.with_(coefficients=table)
    launch = launch_from_angles(setup.speed, setup.elevation, setup.azimuth, setup.aoa, setup.spin,
                                (setup.x0, setup.y0, setup.z0))
    flight = simulate(launch, params, Stop(plane_y=None, time=None))
    t = flight.t if flight.stopped_by == "ice" else 10.0
    return math.ceil((t + 0.05) * 10.0 - 1e-9) / 10.0


def build_native(out: Path | str, *, start_values: dict | None = None, table=None,
                 profile: ProfileInfo | None = None, fmu_dir: Path | None = None) -> NativeBuild:
    """Write the native PuckFlight.fmu at `out`; start values and a CoefficientTable baked in."""
    from puckapp.cli.fmu_build import _write_zip, slave_dir

    out = Path(out)
    if out.suffix != ".fmu":
        raise PuckappError(f"{out}: the FMU file name must end in .fmu")
    if out.parent != Path() and not out.parent.is_dir():
        raise PuckappError(f"{out}: directory {out.parent} does not exist")
    start = check_start_values(start_values or {})
    src = Path(fmu_dir) if fmu_dir else slave_dir()
    sources = source_files(src)
    table_rows = None if table is None else [list(map(float, r)) for r in
                                             zip(table.alpha_deg, table.cd, table.cl, table.cm)]
    digest = hashlib.sha256()
    for part in (f"puckapp-native-fmu {FORMAT}", json.dumps(start, sort_keys=True),
                 json.dumps({"table": table_rows, "cn": None if table is None else table.cn}),
                 json.dumps(None if profile is None else [profile.name, profile.fitted_at, profile.parameters],
                            sort_keys=True, default=str),
                 *(f"{k}\0{hashlib.sha256(v).hexdigest()}" for k, v in sorted(sources.items()))):
        digest.update(part.encode() + b"\n")
    guid = "{" + str(uuid.UUID(bytes=digest.digest()[:16], version=5)) + "}"

    tlist, notes = targets()
    files: dict[str, bytes] = {}
    built = []
    for t in tlist:
        files[f"binaries/{t.platform}/{t.filename}"] = compile_target(t, sources)
        built.append(t.platform)
        notes.append(f"binaries/{t.platform}: {t.how}")
    for name, data in sources.items():
        files[f"sources/{name}"] = data
    files["sources/buildDescription.xml"] = build_description()
    files["sources/CMakeLists.txt"] = CMAKE
    files["resources/puckflight.cfg"] = _config(guid, start, table)
    if table is not None:
        files["resources/coefficients.csv"] = table.to_csv_text().encode()
    readme = src / "README.md"
    if readme.is_file():
        files["documentation/README.md"] = readme.read_bytes()
    from puckapp.cli.fmu_licence import licence_text

    files["documentation/LICENSE.txt"] = licence_text(src / "native" / "fmi2Functions.h")
    stop = _stop_time(start, table)
    files["modelDescription.xml"] = model_description(guid, start, stop, profile, table)
    part = out.with_name(out.name + ".part")
    _write_zip(part, files)
    part.replace(out)
    return NativeBuild(out, guid, tuple(built), tuple(notes))


def _num(x: float) -> str:
    return repr(float(x))


def model_description(guid: str, start: dict, stop: float, profile: ProfileInfo | None, table) -> bytes:
    """modelDescription.xml of the native FMU (FMI 2.0 co-simulation)."""
    desc = "6-DOF ice-hockey puck flight (puckapp's compiled core): launch state -> pose, wind input"
    if profile is not None:
        params = ", ".join(f"{k} {v}" for k, v in sorted(profile.parameters.items()))
        desc += (f"; model profile '{profile.name}'"
                 + (f", fitted {profile.fitted_at}" if profile.fitted_at else "") + f" ({params})")
    if table is not None:
        desc += f"; coefficient table {Path(str(table.name)).name} ({len(table.alpha_deg)} rows)"
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "2.0", "modelName": "PuckFlight", "guid": guid, "description": desc,
        "author": "puckapp", "version": __version__,
        "generationTool": f"puckapp {__version__} (native: puck_core C99 flight core + FMI 2.0 C glue)",
        "variableNamingConvention": "structured", "numberOfEventIndicators": "0"})
    epoch = os.environ.get("SOURCE_DATE_EPOCH")
    if epoch and epoch.isdigit():
        root.set("generationDateAndTime", time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(int(epoch))))
    cs = ET.SubElement(root, "CoSimulation", {
        "modelIdentifier": "PuckFlight", "needsExecutionTool": "false",
        "canHandleVariableCommunicationStepSize": "true", "canInterpolateInputs": "false",
        "maxOutputDerivativeOrder": "0", "canRunAsynchronuously": "false",
        "canBeInstantiatedOnlyOncePerProcess": "false", "canNotUseMemoryManagementFunctions": "true",
        "canGetAndSetFMUstate": "true", "canSerializeFMUstate": "true",
        "providesDirectionalDerivative": "false"})
    sf = ET.SubElement(cs, "SourceFiles")
    for name in (GLUE, "puck_core.c"):
        ET.SubElement(sf, "File", name=name)
    used = []
    for v in VARIABLES:
        if v.unit in UNITS and v.unit not in used:
            used.append(v.unit)
    defs = ET.SubElement(root, "UnitDefinitions")
    for name in used:
        exps, factor = UNITS[name]
        unit = ET.SubElement(defs, "Unit", name=name)
        base = ET.SubElement(unit, "BaseUnit", {k: str(e) for k, e in exps.items()})
        if factor != 1.0:
            base.set("factor", repr(factor))
    cats = ET.SubElement(root, "LogCategories")
    for name, text in LOG_CATEGORIES:
        ET.SubElement(cats, "Category", name=name, description=text)
    ET.SubElement(root, "DefaultExperiment", startTime="0", stopTime=f"{stop:g}", stepSize="0.001")
    va = ET.SubElement(root, "VendorAnnotations")
    tool = ET.SubElement(ET.SubElement(va, "Tool", name="puckapp"), "Build", kind="native")  # one child
    if profile is not None:
        prof = ET.SubElement(tool, "Profile", name=profile.name, fitted=profile.fitted_at or "")
        for k, v in sorted(profile.parameters.items()):
            ET.SubElement(prof, "Parameter", name=k, value=str(v).lower() if isinstance(v, bool) else repr(v))
    ET.SubElement(tool, "CoefficientTable", name="default" if table is None else Path(str(table.name)).name,
                  rows=str(len(table.alpha_deg)) if table is not None else "default",
                  resource="coefficients.csv" if table is not None else "")
    mv = ET.SubElement(root, "ModelVariables")
    index = {}
    for i, v in enumerate(sorted(VARIABLES, key=lambda v: v.vr), start=1):
        index[v.name] = i
        attrs = {"name": v.name, "valueReference": str(v.vr),
                 "description": f"{v.text} [{v.unit}]" if v.unit else v.text, "causality": v.causality}
        if v.causality == "parameter":
            attrs["variability"] = "fixed"
        elif v.causality == "input":
            attrs["variability"] = "continuous"
        else:
            attrs["variability"] = "discrete" if v.discrete else "continuous"
            attrs["initial"] = "calculated"
        sv = ET.SubElement(mv, "ScalarVariable", attrs)
        if v.boolean:
            el = ET.SubElement(sv, "Boolean")
            if v.causality != "output":
                el.set("start", "true" if start.get(v.name, v.start) else "false")
            continue
        el = ET.SubElement(sv, "Real")
        if v.causality != "output":
            el.set("start", _num(start.get(v.name, v.start)))
        if v.unit in UNITS:
            el.set("unit", v.unit)
        if v.declared_min() is not None:
            el.set("min", _num(v.declared_min()))
        if v.declared_max() is not None:
            el.set("max", _num(v.declared_max()))
    ms = ET.SubElement(root, "ModelStructure")
    outputs = [v.name for v in sorted(VARIABLES, key=lambda v: v.vr) if v.causality == "output"]
    node = ET.SubElement(ms, "Outputs")
    for name in outputs:
        ET.SubElement(node, "Unknown", index=str(index[name]), dependencies="")
    node = ET.SubElement(ms, "InitialUnknowns")
    for name in outputs:
        deps = sorted(index[k] for k in INITIAL_DEPENDENCIES[name])
        ET.SubElement(node, "Unknown", index=str(index[name]), dependencies=" ".join(map(str, deps)))
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"


def c_enum(c_source: str) -> dict[str, int]:
    """The value-reference enum of the C glue: name -> vr (tests compare it with VARIABLES)."""
    body = re.search(r"typedef enum \{(.*?)\} ValueReference;", c_source, re.S)
    if not body:
        raise PuckappError("no ValueReference enum in the C glue")
    text = re.sub(r"/\*.*?\*/", "", body.group(1), flags=re.S)
    return {m.group(1): int(m.group(2)) for m in re.finditer(r"vr_(\w+)\s*=\s*(\d+)", text)}
