"""`puckapp fmu build` and `puckapp fmu examples`: the PuckFlight FMI 2.0 co-simulation FMU and
ready-made systems around it (an SSP and an OSP system structure with a wind source FMU).

The building itself is in puckapp/cli/fmu_build.py; see fmu/README.md.
"""

from __future__ import annotations

import argparse
import shutil
import zipfile
from pathlib import Path

from puckapp.cli.fmu_build import (PUCKFLIGHT, WINDSOURCE, WRAPPERS, BuildInfo, build, build_fmu,
                                   build_wind_source, slave_dir)
from puckapp.errors import PuckappError

__all__ = ["build_fmu", "build_wind_source", "build_examples", "register", "slave_dir"]

SSP_NAME = "puck_wind.ssp"
KINDS = ("native", "python")
OSP_DIR = "osp"


def register(sub) -> None:
    p = sub.add_parser("fmu", help="FMI 2.0 co-simulation FMU of the flight model",
                       description="Build the PuckFlight FMI 2.0 co-simulation FMU, and example systems "
                                   "around it. See fmu/README.md.")
    fsub = p.add_subparsers(dest="fmu_command", metavar="ACTION", parser_class=type(p))
    b = fsub.add_parser("build", help="build PuckFlight.fmu",
                        description="Build PuckFlight.fmu, an FMI 2.0 co-simulation FMU. The default "
                                    "(--kind native) holds puckapp's compiled flight core only: no Python "
                                    "on the host; binaries for linux64 (glibc 2.17+) and win64, and "
                                    "sources/ for any other platform. --kind python: puckapp's Python "
                                    "physics behind a pythonfmu slave (needs CPython, numpy and scipy "
                                    "on the host). See fmu/README.md.")
    b.add_argument("--kind", choices=KINDS, default="native",
                   help="native: the compiled core, no Python on the host (default); python: the "
                        "pythonfmu slave over puckapp's Python physics")
    b.add_argument("--coefficients", metavar="FILE.csv",
                   help="bake this coefficient table (alpha_deg,cd,cl,cm, as simulate --coefficients) "
                        "into the native FMU")
    b.add_argument("--out", default="PuckFlight.fmu", metavar="FILE.fmu",
                   help="FMU to write (default ./PuckFlight.fmu)")
    b.add_argument("--profile", metavar="NAME",
                   help="bake this model profile's parameters (C_L, C_D, C_M scales, Magnus force and k) "
                        "into the FMU's start values (puckapp calibrate makes profiles)")
    from puckapp.cli.store_cmds import add_data_argument

    add_data_argument(b)
    _wrapper_option(b)
    b.set_defaults(func=run_build)
    e = fsub.add_parser("examples", help="build puck_wind.ssp and an OSP system structure",
                        description="Write DIR/puck_wind.ssp (PuckFlight fed by a wind source FMU, SSP "
                                    "1.0) and DIR/osp/ (the same system as an OSP system structure for "
                                    "libcosim, with both FMUs beside it).")
    e.add_argument("--dir", default=".", metavar="DIR", help="folder to write into (default .)")
    e.add_argument("--kind", choices=KINDS, default="native",
                   help="PuckFlight's kind (default native); the wind source is a Python FMU either way")
    _wrapper_option(e)
    e.set_defaults(func=run_examples)
    p.set_defaults(func=lambda args: (p.print_help(), 0)[1])


def _wrapper_option(p) -> None:
    p.add_argument("--wrapper", choices=WRAPPERS, default="auto",
                   help="--kind python only: its Linux binary, puckapp's C wrapper (compiled here, needs "
                        "a C compiler), pythonfmu 0.7's, or auto (puckapp's when a compiler is found; default)")


def _report(info: BuildInfo) -> None:
    print(f"wrote {info.path} ({info.path.stat().st_size / 1024:.0f} KiB, GUID {info.guid})")
    for note in info.notes:
        print(f"  {note}")


PROFILE_START_VALUES = ("cl_scale", "cd_scale", "cm_scale", "magnus", "magnus_k")


def profile_start_values(parameters: dict) -> dict:
    """The FMU start values of a model profile's parameters (names as the FMU's parameters)."""
    return {k: (bool(parameters[k]) if k == "magnus" else float(parameters[k])) for k in PROFILE_START_VALUES}


def run_build(args: argparse.Namespace) -> int:
    start = None
    profile = None
    if args.kind == "python" and args.coefficients:
        raise PuckappError("--coefficients: only the native FMU bakes a coefficient table (drop --kind python)")
    if args.kind == "native" and args.wrapper != "auto":
        raise PuckappError("--wrapper: only for --kind python (the native FMU has no Python wrapper)")
    table = None
    if args.coefficients:
        from puckapp.physics.coefficients import load_table_csv

        table = load_table_csv(args.coefficients)
    if args.profile is not None:
        from puckapp.cli.store_cmds import open_store_from_args, store_errors
        from puckapp.store.profiles import resolve_profile

        @store_errors
        def lookup(a):
            with open_store_from_args(a, create=False) as store:
                return resolve_profile(store, a.profile)
        profile = lookup(args)
        if profile is not None:
            start = profile_start_values(profile.parameters)
    if args.kind == "native":
        from puckapp.cli.fmu_native import ProfileInfo, build_native

        info = None if profile is None else ProfileInfo(profile.name, profile.created_at or None,
                                                         dict(start))
        nb = build_native(Path(args.out), start_values=start, table=table, profile=info)
        print(f"wrote {nb.path} ({nb.path.stat().st_size / 1024:.0f} KiB, GUID {nb.guid}, native)")
        for note in nb.notes:
            print(f"  {note}")
    else:
        _report(build(PUCKFLIGHT, Path(args.out), start_values=start, wrapper=args.wrapper))
    if profile is not None:
        from puckapp.display import printable

        print(printable(f"  start values from model profile {profile.summary()}"))
    elif args.profile is not None:
        print("  start values: the default model")
    return 0


def run_examples(args: argparse.Namespace) -> int:
    for path in build_examples(Path(args.dir), wrapper=args.wrapper, kind=args.kind):
        print(f"wrote {path}")
    return 0


def build_examples(folder: Path, *, wrapper: str = "auto", kind: str = "native") -> list[Path]:
    """Write folder/puck_wind.ssp and folder/osp/ (OspSystemStructure.xml and both FMUs)."""
    folder = Path(folder)
    if not folder.is_dir():
        raise PuckappError(f"{folder}: no such directory")
    examples = slave_dir() / "examples"
    osp = folder / OSP_DIR
    osp.mkdir(exist_ok=True)
    if kind == "native":
        from puckapp.cli.fmu_native import build_native

        puck_path = build_native(osp / "PuckFlight.fmu").path
    else:
        puck_path = build(PUCKFLIGHT, osp / "PuckFlight.fmu", wrapper=wrapper).path
    wind = build(WINDSOURCE, osp / "WindSource.fmu", wrapper=wrapper)
    shutil.copyfile(examples / "OspSystemStructure.xml", osp / "OspSystemStructure.xml")
    ssp = folder / SSP_NAME
    part = ssp.with_name(ssp.name + ".part")
    with zipfile.ZipFile(part, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr(zipfile.ZipInfo("SystemStructure.ssd", (1980, 1, 1, 0, 0, 0)),
                    (examples / "SystemStructure.ssd").read_bytes(), zipfile.ZIP_DEFLATED)
        for path in (puck_path, wind.path):
            zf.writestr(zipfile.ZipInfo(f"resources/{path.name}", (1980, 1, 1, 0, 0, 0)),
                        path.read_bytes(), zipfile.ZIP_STORED)
    part.replace(ssp)
    return [ssp, osp / "OspSystemStructure.xml", puck_path, wind.path]
