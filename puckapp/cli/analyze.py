"""`puckapp analyze`: motion captures of shots -> launch state, predicted impact, measured position."""

from __future__ import annotations

import argparse
import sys

from puckapp.capture import formats as capture_formats
from puckapp import jsontext
from puckapp.cli.common import add_air_options, add_model_options, finite, megabytes, model_params, offset3, positive, whole
from puckapp.errors import PuckappError


def _names(text: str) -> tuple[str, ...]:
    parts = tuple(p.strip() for p in text.split(","))
    if len(parts) < 3 or not all(parts):
        raise argparse.ArgumentTypeError(f"expected at least three comma-separated marker labels, got {text!r}")
    return parts


def _frames(text: str) -> int:
    n = whole(text)
    if not 0 <= n <= 100_000:
        raise argparse.ArgumentTypeError(f"must be 0-100000 frames: {text[:40]!r}")
    return n


def register(sub) -> None:
    p = sub.add_parser(
        "analyze", help="analyse shot captures (Vicon CSV, C3D, QTM TSV)",
        description="Find release and the initial flight phase in each capture, fit the launch state, "
                    "fly it with the flight model to the target plane (target centre = reference marker "
                    "+ --target-offset) and compare with where the capture sees the puck at the "
                    "evaluation plane. Excluded shots (thesis 4.4.4) are reported with their reasons.")
    p.add_argument("captures", nargs="+", metavar="CAPTURE", help="capture file(s)")
    p.add_argument("--format", dest="fmt", choices=["auto", *capture_formats.names()], default="auto",
                   help="capture format (default: detected from the content)")
    p.add_argument("--target-offset", type=offset3, required=True, metavar="DX,DY,DZ",
                   help="target centre minus reference marker, m, global axes (Appendix C vector c)")
    p.add_argument("--reference-marker", metavar="NAME",
                   help="the static reference marker (default: the stillest non-puck marker)")
    p.add_argument("--marker-set", metavar="FILE",
                   help="puck marker-set JSON (default: the thesis 30-40-50 mm triangle)")
    p.add_argument("--marker-names", type=_names, metavar="A,B,C",
                   help="recorded labels of the marker-set markers, in marker-set order (default: "
                        "identified from the inter-marker distances)")
    p.add_argument("--marker-tolerance", type=positive, metavar="MM",
                   help="distance tolerance when identifying puck markers, mm (default 3)")
    p.add_argument("--marker-handedness", choices=["auto", "as-given", "mirrored"], default="auto",
                   help="whether the puck's markers are the marker set or its mirror image (same "
                        "distances, face normal flipped); auto (default) tells from the puck on the ice "
                        "before release and excludes the shot where that cannot decide")
    p.add_argument("--evaluate-at", type=finite, metavar="Y_M",
                   help="y of the plane where measured and model positions are compared "
                        "(default: the target plane)")
    g = p.add_argument_group("exclusion criteria (thesis 4.4.4)")
    g.add_argument("--max-speed-change", type=positive, default=4.5, metavar="M_S",
                   help="largest |v| variation in the initial flight phase, m/s (default 4.5)")
    g.add_argument("--max-wobble", type=positive, default=30.0, metavar="DEG",
                   help="largest face-normal variation in the initial flight phase, deg (default 30)")
    g.add_argument("--max-gap-frames", type=_frames, default=3, metavar="N",
                   help="longest gap filled by interpolation, frames (default 3)")
    g.add_argument("--late-window", action="store_true",
                   help="when markers are missing in the initial flight phase (release + 20 ms, 54 ms), "
                        "fit the first fully tracked window up to 0.25 s later instead of excluding the "
                        "shot; the result says so (late_window in --json, a note). Off by default: the "
                        "thesis excludes such shots as insufficient data")
    g = p.add_argument_group("input limits")
    g.add_argument("--capture-volume", type=positive, default=50.0, metavar="M",
                   help="marker positions farther than this from the origin on any axis are treated as "
                        "missing, m (default 50)")
    g.add_argument("--max-file-mb", type=megabytes, default=256.0, metavar="MB",
                   help="refuse capture files larger than this, MiB (default 256)")
    add_air_options(p)
    add_model_options(p, scale=False)
    p.add_argument("--json", action="store_true", help="one JSON object per file per line")
    p.set_defaults(func=run)


def build_options(args: argparse.Namespace):
    from dataclasses import replace

    from puckapp.capture.analyze import AnalysisOptions
    from puckapp.capture.launch import ExclusionThresholds
    from puckapp.capture.markerset import THESIS_TRIANGLE, load_marker_set
    from puckapp.capture.processing import ProcessingOptions

    ms = load_marker_set(args.marker_set) if args.marker_set else THESIS_TRIANGLE
    if args.marker_tolerance is not None:
        ms = replace(ms, tolerance_m=args.marker_tolerance * 1e-3)
    return AnalysisOptions(
        target_offset=args.target_offset, reference_marker=args.reference_marker, marker_set=ms,
        evaluate_at=args.evaluate_at, fmt=args.fmt, marker_names=args.marker_names,
        thresholds=ExclusionThresholds(max_speed_change_mps=args.max_speed_change,
                                       max_wobble_deg=args.max_wobble),
        processing=ProcessingOptions(max_gap_frames=args.max_gap_frames),
        capture_volume_m=args.capture_volume, max_bytes=int(args.max_file_mb * 2**20),
        marker_handedness=args.marker_handedness, late_window=args.late_window)


def run(args: argparse.Namespace) -> int:
    from puckapp.capture.analyze import analyze_capture
    from puckapp.display import printable

    params = model_params(args)
    options = build_options(args)
    rc = 0
    for path in args.captures:
        try:
            result = analyze_capture(path, options, params)
        except PuckappError as exc:
            msg = str(exc)
            if path not in msg:
                msg = f"{path}: {msg}"
            sys.stderr.write(f"puckapp: error: {printable(msg)}\n")
            sys.stderr.flush()
            rc = 2
            continue
        if args.json:
            print(jsontext.dumps(result.to_json()), flush=True)
        else:
            print(printable_lines(summary_text(result, params)), flush=True)
    return rc


def printable_lines(text: str) -> str:
    """Each line of text made terminal-safe (labels and file names come from the wild)."""
    from puckapp.display import printable

    return "\n".join(printable(line) for line in text.split("\n"))


def summary_text(r, params) -> str:
    """A readable per-file summary, distances in cm."""
    lines = [f"{r.file}: {r.status}  ({r.rate_hz:g} Hz, release frame {r.release_frame}, "
             f"reference {r.reference_marker}, puck markers {', '.join(r.puck_markers)})"]
    for reason in r.reasons:
        lines.append(f"  excluded: {reason}")
    for note in getattr(r, "notes", ()):
        lines.append(f"  note: {note}")
    c = r.target_centre_m
    lines.append(f"  target   centre x {c[0]:.3f} m  y {c[1]:.3f} m  z {c[2]:.3f} m")
    if r.launch:
        L = r.launch
        lines.append(f"  launch   speed {L.speed_mps:.2f} m/s  spin {L.spin_rps:+.1f} rev/s  aoa {L.aoa_deg:.1f} deg"
                     f"  elevation {L.elevation_deg:.1f} deg  azimuth {L.azimuth_deg:+.1f} deg"
                     f"  advance ratio {L.advance_ratio:.3f}")
    if r.impact:
        i = r.impact
        where = {"plane": "at the target plane", "ice": "HIT THE ICE first", "time": "never reached the plane"}
        lines.append(f"  impact   x {i.x_cm:+.1f} cm  z {i.z_cm:+.1f} cm  radial {i.radial_cm:.1f} cm  "
                     f"{i.time_s:.3f} s after the launch epoch ({where[i.stopped_by]})")
    if r.measured:
        m = r.measured
        lines.append(f"  measured x {m['x_cm']:+.1f} cm  z {m['z_cm']:+.1f} cm at y {m['y_m']:.3f} m")
        if r.error:
            lines.append(f"  model-measured  x {r.error['x_cm']:+.2f} cm  z {r.error['z_cm']:+.2f} cm")
    elif r.launch:
        lines.append(f"  measured none: the capture does not see the puck at y {r.evaluate_at_m:.3f} m")
    lines.append(f"  model    {'aero' if params.aero else 'gravity only'}{' + Magnus' if params.magnus else ''}, "
                 f"rho {params.rho:.4f} kg/m³")
    return "\n".join(lines)
