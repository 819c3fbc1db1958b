"""Build FMI 2.0 co-simulation FMUs from pythonfmu slave classes: PuckFlight and the example wind source.

What the build does, and why (fmu/README.md says it for users):
- the slave, puckapp's physics and pythonfmu's slave runtime go under one package name unique to the
  build (`puckflight_<hash>`), the physics' absolute `puckapp` imports rewritten to it, so two
  different FMUs, or a host that imports puckapp itself, never share code;
- the GUID, that name and the zip's bytes follow from a content hash of everything shipped (sources,
  start values, binary), so the same inputs give the same FMU;
- the Linux binary is puckapp's own C wrapper for the pythonfmu protocol (fmu/native), compiled here
  when a C compiler exists; otherwise pythonfmu 0.7's binary, with its limits (fmu/README.md);
- the modelDescription is completed from the slave itself: units, min/max, outputs without direct
  feedthrough, InitialUnknowns with the dependencies measured by perturbing each known, and a
  DefaultExperiment long enough for the default shot to reach the ice.
"""

from __future__ import annotations

import ast
import hashlib
import importlib
import json
import math
import os
import platform
import re
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import time
import uuid
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

from puckapp import __version__
from puckapp.errors import PuckappError

FORMAT = 2  # layout of the FMU this module writes; part of the content hash
DATA_DIR = "share/puckapp/fmu"  # where pyproject's data-files put fmu/ in an installed package
WRAPPERS = ("auto", "puckapp", "pythonfmu")
PYTHONFMU_RUNTIME = ("_version.py", "enums.py", "fmi2slave.py", "logmsg.py", "variables.py",
                     "default_experiment.py")


@dataclass(frozen=True)
class SlaveSpec:
    """One FMU to build: the slave class `model` in `source` (relative to fmu/)."""

    model: str
    source: str
    embed_puckapp: bool
    readme: str | None
    requirements: str


PUCKFLIGHT = SlaveSpec("PuckFlight", "PuckFlight.py", True, "README.md", "numpy>=1.26\nscipy>=1.11\n")
WINDSOURCE = SlaveSpec("WindSource", "examples/WindSource.py", False, None, "")


@dataclass(frozen=True)
class BuildInfo:
    """What a build wrote: the FMU, its GUID and package name, and which binary it carries."""

    path: Path
    guid: str
    package: str
    wrapper: str  # "puckapp" (fmu/native, compiled here) or "pythonfmu" (pythonfmu 0.7's binary)
    notes: tuple[str, ...] = field(default=())


# ---- sources ------------------------------------------------------------------------------------
def slave_dir() -> Path:
    """fmu/ of the checkout, or the installed data folder holding the same files."""
    import puckapp

    candidates = [Path(puckapp.__file__).resolve().parent.parent / "fmu"]
    try:
        from importlib.metadata import PackageNotFoundError, distribution
        try:
            for f in distribution("puckapp").files or ():
                if str(f).replace("\\", "/").endswith(f"{DATA_DIR}/PuckFlight.py"):
                    candidates.append(Path(f.locate()).resolve().parent)
        except PackageNotFoundError:
            pass
    except ImportError:  # pragma: no cover
        pass
    candidates += [Path(sys.prefix) / DATA_DIR, Path(sys.base_prefix) / DATA_DIR]
    for c in candidates:
        if (c / "PuckFlight.py").is_file() and (c / "native").is_dir():
            return c
    raise PuckappError(f"cannot find the FMU sources (PuckFlight.py, native/) in "
                       f"{', '.join(str(c) for c in candidates)}; reinstall puckapp")


def _package_files(package_dir: Path) -> dict[str, bytes]:
    """The puckapp files the physics needs: __init__, errors and physics/ with its data."""
    files = {}
    for name in ("__init__.py", "errors.py"):
        files[name] = (package_dir / name).read_bytes()
    for p in sorted((package_dir / "physics").rglob("*")):
        if p.is_file() and "__pycache__" not in p.parts and p.suffix not in (".pyc", ".pyo"):
            files[p.relative_to(package_dir).as_posix()] = p.read_bytes()
    return files


def _pythonfmu_files() -> dict[str, bytes]:
    import pythonfmu

    here = Path(pythonfmu.__file__).resolve().parent
    files = {name: (here / name).read_bytes() for name in PYTHONFMU_RUNTIME}
    files["__init__.py"] = (
        f'"""pythonfmu {pythonfmu.__version__}, the slave side only (embedded by puckapp\'s FMU build)."""\n'
        "from ._version import __version__\n"
        "from .default_experiment import DefaultExperiment\n"
        "from .enums import Fmi2Causality, Fmi2Initial, Fmi2Status, Fmi2Variability\n"
        "from .fmi2slave import Fmi2Slave\n"
        "from .variables import Boolean, Integer, Real, String\n").encode()
    try:
        from importlib.metadata import distribution

        for f in distribution("pythonfmu").files or ():
            if Path(str(f)).name.upper().startswith("LICENSE"):
                files["LICENSE"] = Path(f.locate()).read_bytes()
                break
    except Exception:  # the license file is a courtesy copy
        pass
    return files


def rewrite_imports(source: str, names: dict[str, str], where: str = "") -> str:
    """Source with absolute imports of the top-level packages in `names` renamed (ast-exact)."""
    tree = ast.parse(source, filename=where or "<fmu source>")
    lines = source.splitlines(keepends=True)
    offsets = [0]
    for line in lines:
        offsets.append(offsets[-1] + len(line))
    edits: list[tuple[int, int, str]] = []  # (start, end, replacement) in character offsets

    def at(lineno: int, col: int) -> int:
        return offsets[lineno - 1] + len(lines[lineno - 1].encode()[:col].decode(errors="ignore"))

    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                top = alias.name.split(".")[0]
                if top in names:
                    start = at(alias.lineno, alias.col_offset)
                    if alias.asname is None:
                        # `import puckapp.x` binds `puckapp`: keep that name bound, to the copy.
                        raise PuckappError(f"{where}: `import {alias.name}` without `as` cannot be "
                                           f"isolated; use `from {alias.name} import ...`")
                    edits.append((start, start + len(top), names[top]))
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            top = node.module.split(".")[0]
            if top in names:
                start = at(node.lineno, node.col_offset)
                m = re.compile(r"from[\s\\]+").match(source, start)
                if not m or not source.startswith(top, m.end()):
                    raise PuckappError(f"{where}:{node.lineno}: cannot locate the module in this import")
                edits.append((m.end(), m.end() + len(top), names[top]))
    for start, end, text in sorted(edits, reverse=True):
        source = source[:start] + text + source[end:]
    return source


def _check_isolated(files: dict[str, bytes], names: dict[str, str]) -> None:
    for rel, data in files.items():
        if rel.endswith(".py"):
            for node in ast.walk(ast.parse(data.decode("utf-8"))):
                mods = ([a.name for a in node.names] if isinstance(node, ast.Import) else
                        [node.module] if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module
                        else [])
                for mod in mods:
                    if mod.split(".")[0] in names:
                        raise PuckappError(f"{rel}: still imports {mod} after renaming")


# ---- the binary ---------------------------------------------------------------------------------
def _platform_dir() -> str | None:
    if sys.platform.startswith("linux") and platform.machine().lower() in ("x86_64", "amd64"):
        return "linux64"
    return None


def _compiler() -> str | None:
    for c in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if c and shutil.which(c):
            return shutil.which(c)
    return None


_COMPILED: dict[str, tuple[bytes, str]] = {}  # sources' hash -> (binary, compiler), per process


def _compile_wrapper(native: Path, dest: Path) -> str:
    """Compile fmu/native/pyfmu_wrapper.c into dest; returns the compiler's version line.

    With the ziglang package (a dependency) the binary targets glibc 2.17, so it loads on RHEL 7/8 and
    Ubuntu 18.04+ (a build with this machine's gcc would need its glibc, 2.34 for dlopen here)."""
    from puckapp.cli.fmu_native import GLIBC, _zig

    zig = _zig()
    cc = " ".join([*zig, "-target", f"x86_64-linux-gnu.{GLIBC}"]) if zig else _compiler()
    if cc is None:
        raise PuckappError("no C compiler (cc, gcc or clang; or set CC)")
    key = hashlib.sha256(b"".join(f.name.encode() + f.read_bytes() for f in sorted(native.iterdir())
                                  if f.suffix in (".c", ".h")) + cc.encode()).hexdigest()
    if key in _COMPILED:
        dest.write_bytes(_COMPILED[key][0])
        return _COMPILED[key][1]
    version = _compile(cc, native, dest)
    _COMPILED[key] = (dest.read_bytes(), version)
    return version


def _compile(cc: str, native: Path, dest: Path) -> str:
    with tempfile.TemporaryDirectory(prefix="puckapp_cc_") as tmp:
        src = Path(tmp) / "pyfmu_wrapper.c"
        for f in native.iterdir():
            if f.suffix in (".c", ".h"):
                shutil.copy2(f, Path(tmp) / f.name)
        prog = cc.split(" ") if " -m ziglang " in cc else [cc]
        cmd = [*prog, "-std=c11", "-shared", "-fPIC", "-O2", "-g0", "-s", "-fvisibility=hidden",
               "-o", str(dest), src.name, "-ldl", "-lpthread", "-lm"]
        from puckapp.cli.fmu_native import run_compiler

        run_compiler(cmd, tmp, f"the FMU binary ({' '.join(cmd)})")
    if len(prog) > 1:
        v = subprocess.run([*prog[:3], "version"], capture_output=True, text=True)
        return f"zig cc {v.stdout.strip()} ({prog[-1]}: loads on glibc 2.17 or newer)"
    v = subprocess.run([cc, "--version"], capture_output=True, text=True)
    return (v.stdout.splitlines() or ["?"])[0]


def _stock_binaries() -> dict[str, Path]:
    import pythonfmu

    root = Path(pythonfmu.__file__).resolve().parent / "resources" / "binaries"
    return {p.parent.name: p for p in root.rglob("*") if p.suffix in (".so", ".dll", ".dylib")}


def _libpython_hint() -> str:
    """Path of this Python's shared libpython, for native hosts (the C wrapper loads it)."""
    if not sysconfig.get_config_var("Py_ENABLE_SHARED"):
        return ""
    libdir = sysconfig.get_config_var("LIBDIR") or ""
    for name in (sysconfig.get_config_var("INSTSONAME"), sysconfig.get_config_var("LDLIBRARY")):
        if name and (Path(libdir) / name).is_file():
            return str(Path(libdir) / name)
    return ""


# ---- building -----------------------------------------------------------------------------------
def build_fmu(out: Path | str = Path("PuckFlight.fmu"), *, start_values: dict | None = None,
              wrapper: str = "auto", package_dir: Path | None = None) -> Path:
    """Build PuckFlight.fmu at `out`; start_values override parameter start values (baked in)."""
    return build(PUCKFLIGHT, out, start_values=start_values, wrapper=wrapper, package_dir=package_dir).path


def build_wind_source(out: Path | str = Path("WindSource.fmu"), *, start_values: dict | None = None,
                      wrapper: str = "auto") -> Path:
    """Build the example wind source FMU (fmu/examples/WindSource.py) at `out`."""
    return build(WINDSOURCE, out, start_values=start_values, wrapper=wrapper).path


def build(spec: SlaveSpec, out: Path | str, *, start_values: dict | None = None, wrapper: str = "auto",
          package_dir: Path | None = None) -> BuildInfo:
    """Build one FMU; see the module docstring. Raises PuckappError with a one-line reason."""
    out = Path(out)
    if out.suffix != ".fmu":
        raise PuckappError(f"{out}: the FMU file name must end in .fmu")
    if out.parent != Path() and not out.parent.is_dir():
        raise PuckappError(f"{out}: directory {out.parent} does not exist")
    if wrapper not in WRAPPERS:
        raise PuckappError(f"unknown wrapper {wrapper!r} (choose from {', '.join(WRAPPERS)})")
    src = slave_dir()
    start = _canonical_start_values(start_values)
    if spec.embed_puckapp:
        import puckapp

        package_dir = Path(package_dir or Path(puckapp.__file__).resolve().parent)
        if not (package_dir / "physics").is_dir():
            raise PuckappError(f"{package_dir}: not a puckapp package (no physics/)")

    notes: list[str] = []
    plat = _platform_dir()
    binaries: dict[str, bytes] = {}
    stock = _stock_binaries()
    use_own = wrapper in ("auto", "puckapp") and plat is not None
    compiled = None
    if use_own:
        with tempfile.TemporaryDirectory(prefix="puckapp_fmu_bin_") as tmp:
            try:
                cc_version = _compile_wrapper(src / "native", Path(tmp) / "w.so")
                compiled = (Path(tmp) / "w.so").read_bytes()
                notes.append(f"binary: puckapp's wrapper (fmu/native), compiled with {cc_version}")
            except PuckappError as exc:
                if wrapper == "puckapp":
                    raise
                notes.append(f"binary: pythonfmu 0.7's, because {exc} (see fmu/README.md for its limits)")
    # linux64 only: pythonfmu's win64/darwin64 binaries were never run with this slave, and
    # puckapp's wrapper is not built for Windows (fmu/README.md, "The Python kind"); the native
    # FMU (the default kind) is the one for Windows hosts.
    if "linux64" in stock:
        binaries["linux64"] = stock["linux64"].read_bytes()
    if compiled is not None:
        binaries[plat] = compiled
    used = "puckapp" if compiled is not None else "pythonfmu"
    if used == "pythonfmu" and not notes:
        notes.append("binary: pythonfmu 0.7's (see fmu/README.md for its limits)")
    ext = {"linux64": ".so", "win64": ".dll", "darwin64": ".dylib"}

    # Everything that defines the FMU's behaviour goes into the hash.
    content: dict[str, bytes] = {"slave.py": (src / spec.source).read_bytes(),
                                 "slavebase.py": (src / "slavebase.py").read_bytes()}
    if spec.embed_puckapp:
        content.update({f"puckapp/{k}": v for k, v in _package_files(package_dir).items()})
    content.update({f"pythonfmu/{k}": v for k, v in _pythonfmu_files().items()})
    if compiled is not None:
        content.update({f"native/{f.name}": f.read_bytes() for f in sorted((src / "native").iterdir())
                        if f.suffix in (".c", ".h")})
    digest = hashlib.sha256()
    for part in (f"puckapp-fmu-format {FORMAT}", spec.model, used, json.dumps(start, sort_keys=True),
                 *(f"{k}\0{hashlib.sha256(v).hexdigest()}" for k, v in sorted(content.items())),
                 *(f"bin {k} {hashlib.sha256(v).hexdigest()}" for k, v in sorted(binaries.items())
                   if k != plat or compiled is None)):
        digest.update(part.encode() + b"\n")
    raw = digest.digest()
    guid = "{" + str(uuid.UUID(bytes=raw[:16], version=5)) + "}"
    tag = digest.hexdigest()[:12]
    package = f"{spec.model.lower()}_{tag}"
    entry = f"{spec.model}_{tag}"
    names = {"puckapp": f"{package}.puckapp", "pythonfmu": f"{package}.pythonfmu"}

    files: dict[str, bytes] = {}
    for rel, data in content.items():
        if rel.startswith("native/"):
            continue
        if rel.endswith(".py"):
            data = rewrite_imports(data.decode("utf-8"), names, rel).encode("utf-8")
        files[f"resources/{package}/{rel}"] = data
    files[f"resources/{package}/__init__.py"] = (
        f'"""{spec.model} FMU runtime package, build {tag}: the slave and the code it runs, isolated."""\n'
        f"FMU_GUID = {guid!r}\nMODEL = {spec.model!r}\nSTART_VALUES = {start!r}\n"
        f"PUCKAPP_VERSION = {__version__!r}\n").encode()
    _check_isolated({k: v for k, v in files.items() if k.endswith(".py")}, names)
    needs = "numpy and scipy" if spec.embed_puckapp else "nothing beyond Python's standard library"
    files[f"resources/{entry}.py"] = _entry_module(spec.model, package, tag, needs).encode()
    files["resources/slavemodule.txt"] = f"{entry}\n{spec.model}\n".encode()
    files["resources/requirements.txt"] = spec.requirements.encode()
    hint = _libpython_hint()
    if hint:
        files["resources/libpython.txt"] = (hint + "\n").encode()
    for plat_name, data in binaries.items():
        files[f"binaries/{plat_name}/{spec.model}{ext.get(plat_name, '.so')}"] = data
    if spec.readme and (src / spec.readme).is_file():
        files["documentation/README.md"] = (src / spec.readme).read_bytes()
    if (src / "native" / "fmi2Functions.h").is_file():
        from puckapp.cli.fmu_licence import licence_text

        files["documentation/LICENSE.txt"] = licence_text(src / "native" / "fmi2Functions.h", python_kind=True)

    with tempfile.TemporaryDirectory(prefix="puckapp_fmu_") as tmp:
        stage = Path(tmp)
        for rel, data in files.items():
            if rel.startswith("resources/"):
                p = stage / rel
                p.parent.mkdir(parents=True, exist_ok=True)
                p.write_bytes(data)
        md = _model_description(stage / "resources", entry, package, spec, guid, used, start)
    files["modelDescription.xml"] = md
    part = out.with_name(out.name + ".part")
    _write_zip(part, files)
    part.replace(out)
    return BuildInfo(out, guid, package, used, tuple(notes))


def _canonical_start_values(start_values: dict | None) -> dict:
    """Start-value overrides as plain JSON values (bool, float), sorted by name."""
    out = {}
    for name, value in sorted((start_values or {}).items()):
        if isinstance(value, bool):
            out[str(name)] = value
        elif isinstance(value, (int, float)) and math.isfinite(value):
            out[str(name)] = float(value)
        else:
            raise PuckappError(f"start value {name} = {value!r}: must be a finite number or a boolean")
    return out


def _entry_module(model: str, package: str, tag: str, needs: str) -> str:
    return (
        f'"""{model} FMU entry module, build {tag}: the slave lives in the package {package}."""\n'
        "try:\n"
        f"    from {package} import FMU_GUID\n"
        f"    from {package}.slave import {model}\n"
        "except ImportError as _exc:\n"
        "    import sys as _sys\n"
        "    raise ImportError(\n"
        f"        f\"{model}.fmu cannot start: {{_exc}}. It needs {needs} importable by the Python \"\n"
        "        f\"that runs it ({_sys.executable or 'embedded'}, Python {_sys.version.split()[0]}): \"\n"
        "        f\"python -m pip install -r <unpacked FMU>/resources/requirements.txt\") from _exc\n"
        "# pythonfmu 0.7's own binary runs this file again at every instantiation and then releases one\n"
        "# reference too many to this module's namespace: keep one per run so the namespace stays alive.\n"
        "globals().setdefault('_namespace_refs', []).append(globals())\n")


def _write_zip(path: Path, files: dict[str, bytes]) -> None:
    """A zip whose bytes depend only on the files (sorted, fixed times; SOURCE_DATE_EPOCH if set)."""
    epoch = os.environ.get("SOURCE_DATE_EPOCH")
    stamp = time.gmtime(int(epoch))[:6] if epoch and epoch.isdigit() else (1980, 1, 1, 0, 0, 0)
    stamp = max(stamp, (1980, 1, 1, 0, 0, 0))
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
        for name in sorted(files):
            info = zipfile.ZipInfo(name, date_time=stamp)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = (0o755 if name.startswith("binaries/") else 0o644) << 16
            zf.writestr(info, files[name])


# ---- model description --------------------------------------------------------------------------
UNITS = {
    "m": ({"m": 1}, 1.0), "m/s": ({"m": 1, "s": -1}, 1.0), "s": ({"s": 1}, 1.0),
    "kg": ({"kg": 1}, 1.0), "kg/m3": ({"kg": 1, "m": -3}, 1.0),
    "rad/s": ({"s": -1, "rad": 1}, 1.0), "deg": ({"rad": 1}, math.pi / 180.0),
    "rev/s": ({"s": -1, "rad": 1}, 2.0 * math.pi),
}


class _Loaded:
    """The staged slave module imported in this process under its unique name, removed afterwards."""

    def __init__(self, resources: Path, entry: str, package: str) -> None:
        self.resources, self.entry, self.package = str(resources), entry, package

    def __enter__(self):
        path_before = list(sys.path)
        sys.path.insert(0, self.resources)
        try:
            importlib.invalidate_caches()
            return importlib.import_module(self.entry)
        except ImportError as exc:
            raise PuckappError(f"the FMU's code does not import here: {exc}") from None
        finally:
            sys.path[:] = path_before

    def __exit__(self, *exc) -> None:
        for name in [n for n in sys.modules if n == self.entry or n == self.package
                     or n.startswith(self.package + ".")]:
            del sys.modules[name]


def _model_description(resources: Path, entry: str, package: str, spec: SlaveSpec, guid: str,
                       wrapper: str, start: dict) -> bytes:
    with _Loaded(resources, entry, package) as module:
        cls = getattr(module, spec.model)

        def make():
            return cls(instance_name="build", resources=str(resources))

        inst = make()
        problems = list(inst._problems.values())
        unknown = sorted(set(start) - set(cls.PARAMETERS))
        if unknown:
            raise PuckappError(f"unknown start value(s) {', '.join(unknown)} (parameters: "
                               f"{', '.join(cls.PARAMETERS)})")
        for name, value in start.items():
            msg = cls.check_parameter(name, value)
            if msg and msg not in problems:
                problems.append(msg)
        if problems:
            raise PuckappError(f"invalid start values: {'; '.join(problems)}")
        options = {"canGetAndSetFMUstate": True, "canSerializeFMUstate": True,
                   "canHandleVariableCommunicationStepSize": True, "needsExecutionTool": True}
        root = inst.to_xml(options)
        stop = _flight_time(make) if spec.embed_puckapp else None
        deps = _initial_dependencies(make, inst)
        # min/max say exactly what is accepted: an open bound is declared as the nearest double inside
        ranges = {n: (None if p.lo is None else math.nextafter(p.lo, math.inf) if p.open else p.lo,
                      None if p.hi is None else math.nextafter(p.hi, -math.inf) if p.open and not p.hi_closed
                      else p.hi) for n, p in cls.PARAMETERS.items()}
    root.set("guid", guid)
    import pythonfmu

    root.set("generationTool", f"puckapp {__version__} (pythonfmu {pythonfmu.__version__} slave runtime; "
                               f"{'puckapp C wrapper' if wrapper == 'puckapp' else 'pythonfmu binary'})")
    epoch = os.environ.get("SOURCE_DATE_EPOCH")
    if epoch and epoch.isdigit():
        root.set("generationDateAndTime", time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(int(epoch))))
    elif "generationDateAndTime" in root.attrib:
        del root.attrib["generationDateAndTime"]  # reproducible: the same inputs give the same bytes
    if stop is not None:
        de = root.find("DefaultExperiment")
        de.set("stopTime", f"{stop:g}")
    variables = list(root.find("ModelVariables"))
    index = {v.get("name"): i for i, v in enumerate(variables, start=1)}
    used: list[str] = []
    for v in variables:
        m = re.search(r"\[([^\]]+)\]$", v.get("description", ""))
        real = v.find("Real")
        if real is None:
            continue
        if m and m.group(1) in UNITS:
            real.set("unit", m.group(1))
            if m.group(1) not in used:
                used.append(m.group(1))
        lo, hi = ranges.get(v.get("name"), (None, None))
        if lo is not None:
            real.set("min", repr(float(lo)))
        if hi is not None:
            real.set("max", repr(float(hi)))
    if used:
        defs = ET.Element("UnitDefinitions")
        for name in used:
            exps, factor = UNITS[name]
            unit = ET.SubElement(defs, "Unit", name=name)
            base = ET.SubElement(unit, "BaseUnit", {k: str(e) for k, e in exps.items()})
            if factor != 1.0:
                base.set("factor", repr(factor))
        after = max(i for i, el in enumerate(root) if el.tag in ("CoSimulation", "ModelExchange"))
        root.insert(after + 1, defs)
    structure = root.find("ModelStructure")
    for child in list(structure):
        structure.remove(child)
    outputs = [v.get("name") for v in variables if v.get("causality") == "output"]
    if outputs:
        node = ET.SubElement(structure, "Outputs")
        for name in outputs:  # no direct feedthrough: outputs change only in fmi2DoStep
            ET.SubElement(node, "Unknown", index=str(index[name]), dependencies="")
        node = ET.SubElement(structure, "InitialUnknowns")
        for name in sorted(outputs, key=lambda n: index[n]):
            ET.SubElement(node, "Unknown", index=str(index[name]),
                          dependencies=" ".join(str(index[k]) for k in sorted(deps.get(name, ()), key=index.get)))
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"


def _flight_time(make) -> float:
    """DefaultExperiment stop time: the start-value shot's flight to the ice + 50 ms, rounded up to 0.1 s."""
    inst = make()
    inst.setup_experiment(0.0)
    inst.enter_initialization_mode()
    if inst.exit_initialization_mode() is not None:
        raise PuckappError("the start values do not initialise: " + "; ".join(m.msg for m in inst.log_queue))
    t, h = 0.0, 0.01
    while t < 10.0 and not inst._landed:
        if inst.do_step(t, h) is not True:
            raise PuckappError("the start-value shot does not fly: " + "; ".join(m.msg for m in inst.log_queue))
        t += h
    impact = inst._impact if inst._landed else 10.0
    return math.ceil((impact + 0.05) * 10.0 - 1e-9) / 10.0


def _initial_dependencies(make, proto) -> dict[str, set[str]]:
    """Which knowns (parameters, inputs) each output depends on when initialisation ends.

    Measured: each known is changed alone, at the start values and at a second generic point (so
    that a zero such as azimuth 0 hides nothing), and every output that moves by more than rounding
    depends on it; the slave class adds what a threshold hides (INITIAL_DEPENDENCIES).
    """
    kinds = {name: kind for name, kind in proto._kind.values()}
    knowns = [n for n, k in kinds.items() if k in ("param", "input")]
    outputs = [n for n, k in kinds.items() if k == "output"]
    vr = {name: v for v, (name, _) in proto._kind.items()}
    booleans = set(proto._bool_vr.values())

    def run(values: dict) -> dict | None:
        inst = make()
        inst.setup_experiment(0.0)
        inst.enter_initialization_mode()
        for name, value in values.items():
            if name in booleans:
                inst.set_boolean([vr[name]], [value])
            else:
                inst.set_real([vr[name]], [value])
        if inst.exit_initialization_mode() is not None:
            return None
        out = {}
        for name in outputs:
            get = inst.get_boolean if name in booleans else inst.get_real
            out[name] = get([vr[name]])[0]
        return out

    start = {n: proto._values[n] for n in knowns}
    generic = dict(start)
    for n in knowns:
        v = start[n]
        if n in booleans:
            generic[n] = not v
        elif kinds[n] == "input":
            generic[n] = 0.7 + 0.3 * len(n)
        else:
            generic[n] = v * 1.07 + 0.013 if v else 0.013
    deps: dict[str, set[str]] = {n: set() for n in outputs}
    for base in (start, generic):
        ref = run(base)
        if ref is None:
            continue
        for k in knowns:
            v = base[k]
            moved = dict(base)
            moved[k] = (not v) if k in booleans else (v * 1.05 + 0.011 if kinds[k] != "input" else v + 1.3)
            got = run(moved)
            if got is None:
                continue
            for o in outputs:
                a, b = float(ref[o]), float(got[o])
                if not (abs(a - b) <= 1e-9 * (1.0 + abs(a)) or (math.isnan(a) and math.isnan(b))):
                    deps[o].add(k)
    for o, extra in getattr(type(proto), "INITIAL_DEPENDENCIES", {}).items():
        deps[o].update(extra)  # thresholds a small perturbation cannot reveal (z0 <= 0: on the ice)
    return deps
