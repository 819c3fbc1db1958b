"""One capture -> launch state -> predicted impact and measured position: what `puckapp analyze` runs.

Steps: identify the puck markers by distances (markerset), find the static reference marker and the
target centre (target), track the puck (processing), find release and fit the initial flight phase
(launch), apply the exclusion criteria, fly the launch state with the model to the target plane,
and compare with where the capture itself still sees the puck at the evaluation plane.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from puckapp.capture.io import read_capture
from puckapp.capture.handedness import STATED, Handedness, resolve_handedness
from puckapp.capture.launch import (ExclusionThresholds, PhaseDefinition, PhaseFit, check_coverage,
                                    find_release, fit_phase, late_window, phase_rows, quality_reasons,
                                    reason_code)
from puckapp.capture.markerset import THESIS_TRIANGLE, MarkerSet, identify_markers
from puckapp.capture.processing import ProcessingOptions, track_puck
from puckapp.capture.target import Impact, find_reference, make_impact, plane_crossing, relative_cm
from puckapp.capture.types import DEFAULT_MAX_BYTES, DEFAULT_VOLUME_M, Capture, mask_outside
from puckapp.capture.uncertainty import (ImpactUncertainty, LaunchCovariance, impact_uncertainty,
                                         launch_covariance, marker_noise)
from puckapp.errors import PuckappError
from puckapp.physics import (Derivative, LaunchState, ModelParams, Stop, initial_state, observables,
                             simulate)
from puckapp.physics.model import check_launch_ranges


@dataclass(frozen=True)
class AnalysisOptions:
    """Everything about the setup that is not in the capture file."""

    target_offset: tuple[float, float, float]  # c of Appendix C, m, global axes
    reference_marker: str | None = None
    marker_set: MarkerSet | None = None  # default: the thesis triangle
    evaluate_at: float | None = None  # y of the evaluation plane; default the target plane
    target_diameter_m: float = 0.327
    target_height_m: float = 0.76
    fmt: str = "auto"
    thresholds: ExclusionThresholds = field(default_factory=ExclusionThresholds)
    marker_names: tuple[str, ...] | None = None  # recorded labels of the marker-set markers, in order
    processing: ProcessingOptions = field(default_factory=ProcessingOptions)
    phase: PhaseDefinition = field(default_factory=PhaseDefinition)
    capture_volume_m: float = DEFAULT_VOLUME_M  # marker positions beyond +- this (any axis) are missing
    max_bytes: int = DEFAULT_MAX_BYTES  # capture files larger than this are refused before reading
    marker_handedness: str = "auto"  # "auto": told from the pose before release; "as-given" | "mirrored"
    late_window: bool = False  # fit a later fully tracked window when the initial flight phase is not

    def __post_init__(self) -> None:
        if self.marker_handedness not in STATED:
            raise PuckappError(f"marker handedness must be one of {', '.join(STATED)}, got {self.marker_handedness!r}")
        if not (math.isfinite(self.capture_volume_m) and self.capture_volume_m > 0):
            raise PuckappError(f"capture volume must be a positive number of metres, got {self.capture_volume_m!r}")
        off = tuple(float(c) for c in self.target_offset)
        if len(off) != 3 or not all(math.isfinite(c) for c in off):
            raise PuckappError(f"target offset must be three finite numbers, got {self.target_offset!r}")
        object.__setattr__(self, "target_offset", off)
        if self.evaluate_at is not None and not math.isfinite(self.evaluate_at):
            raise PuckappError(f"evaluation plane must be finite, got {self.evaluate_at!r}")

    @property
    def markers(self) -> MarkerSet:
        ms = self.marker_set or THESIS_TRIANGLE
        return ms.with_labels(self.marker_names) if self.marker_names is not None else ms


@dataclass(frozen=True)
class LaunchSummary:
    """The launch state at the epoch and the numbers people read off it."""

    speed_mps: float
    spin_rps: float  # about the face normal, + counter-clockwise seen from +Z' (as in simulate)
    aoa_deg: float  # + when the air meets the bottom face (as in simulate)
    elevation_deg: float
    azimuth_deg: float  # from +Y toward +X
    advance_ratio: float  # r |omega_spin| / air speed |v - wind|
    position_m: tuple[float, float, float]
    velocity_mps: tuple[float, float, float]
    state: LaunchState
    epoch_s: float  # te, s since the capture's first frame
    release_time_s: float  # s since the capture's first frame
    fit: PhaseFit

    def to_json(self) -> dict:
        return {"speed_mps": self.speed_mps, "spin_rps": self.spin_rps, "aoa_deg": self.aoa_deg,
                "elevation_deg": self.elevation_deg, "azimuth_deg": self.azimuth_deg,
                "advance_ratio": self.advance_ratio, "position_m": list(self.position_m),
                "velocity_mps": list(self.velocity_mps),
                "orientation_xyzw": list(self.state.orientation), "omega_radps": list(self.state.omega),
                "epoch_s": self.epoch_s, "release_time_s": self.release_time_s,
                "speed_change_mps": self.fit.speed_change_mps, "wobble_deg": self.fit.wobble_deg,
                "fit_rms_mm": self.fit.fit_rms_m * 1e3}

    def with_noise(self, marker_noise_mm: float | None) -> dict:
        return {**self.to_json(), "marker_noise_mm": marker_noise_mm}


def summarize(state: LaunchState, params: ModelParams, epoch_s: float, release_time_s: float,
              fit: PhaseFit) -> LaunchSummary:
    """Speed, spin, angle of attack (computed exactly as `simulate` reports them), angles, advance ratio.

    The advance ratio r|omega_s|/V is an aerodynamic quantity, so V is the air speed |v - wind|.
    """
    obs = observables(initial_state(state, params)[:, None], params)
    v = np.asarray(state.velocity)
    speed = float(np.linalg.norm(v))
    air_speed = float(np.linalg.norm(v - np.asarray(params.wind, float)))
    spin = float(obs.spin_rps[0])
    return LaunchSummary(
        speed, spin, float(obs.alpha_deg[0]),
        math.degrees(math.asin(max(-1.0, min(1.0, v[2] / speed)))),
        math.degrees(math.atan2(v[0], v[1])),
        params.puck.radius * abs(2 * math.pi * spin) / max(air_speed, 1e-9),
        state.position, state.velocity, state, epoch_s, release_time_s, fit)


@dataclass(frozen=True)
class ShotAnalysis:
    """One file's outcome: "ok" or "excluded" (with reasons); launch/impact None when not computable."""

    file: str
    status: str
    reasons: tuple[str, ...]
    rate_hz: float
    release_frame: int | None  # as the file numbers frames
    launch: LaunchSummary | None
    impact: Impact | None
    measured: dict | None  # {"x_cm", "z_cm", "y_m", "time_s"}: the capture at the evaluation plane
    error: dict | None  # {"x_cm", "z_cm"}: E - M
    reference_position_m: tuple[float, float, float]
    target_centre_m: tuple[float, float, float]
    reference_marker: str
    puck_markers: tuple[str, ...]  # recorded labels, in marker-set order
    evaluate_at_m: float
    model_at_eval: dict | None = None  # {"x_cm", "z_cm"}: E
    phase_frames: tuple[int, int] | None = None  # first and last frame of the phase, file numbering
    uncertainty: ImpactUncertainty | None = None  # 1 sigma impact ellipse from the marker noise
    launch_covariance: LaunchCovariance | None = None  # what it was propagated from
    notes: tuple[str, ...] = ()  # what reading and cleaning changed (a dropped cut row, outliers), one line each
    handedness: Handedness | None = None  # marker set as given or its mirror image, and what decided it
    late_window: dict | None = None  # set when a later window than the thesis's was fitted (late_window option)

    @property
    def reason_codes(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(reason_code(r) for r in self.reasons))

    def to_json(self) -> dict:
        """The issue's contract keys (status, reasons, file, rate_hz, release_frame, launch, impact,
        measured, error) plus a few extras."""
        return {
            "status": self.status,
            "reasons": list(self.reasons),
            "file": self.file,
            "rate_hz": self.rate_hz,
            "release_frame": self.release_frame,
            "launch": (self.launch.with_noise(self.launch_covariance.marker_noise_m * 1e3
                                              if self.launch_covariance else None)
                       if self.launch else None),
            "impact": self._impact_json(),
            "measured": self.measured,
            "error": self.error,
            "reason_codes": list(self.reason_codes),
            "reference_marker": self.reference_marker,
            "reference_position_m": list(self.reference_position_m),
            "target_centre_m": list(self.target_centre_m),
            "puck_markers": list(self.puck_markers),
            "evaluate_at_m": self.evaluate_at_m,
            "model_at_eval": self.model_at_eval,
            "phase_frames": list(self.phase_frames) if self.phase_frames else None,
            "uncertainty": self.launch_covariance.to_json() if self.launch_covariance else None,
            "notes": list(self.notes),
            "marker_handedness": self.handedness.to_json() if self.handedness else None,
            "late_window": self.late_window,
        }

    def _impact_json(self) -> dict | None:
        """The impact with its 1 sigma ellipse (sigma_x_cm, sigma_z_cm, corr; None if not computed)."""
        if self.impact is None:
            return None
        u = self.uncertainty
        return {**self.impact.to_json(), "sigma_x_cm": u.sigma_x_cm if u else None,
                "sigma_z_cm": u.sigma_z_cm if u else None, "corr": u.corr if u else None}


def phase_dynamics(state: LaunchState, params: ModelParams) -> tuple[np.ndarray, np.ndarray]:
    """The model's acceleration of the centre of mass and the face normal's precession rate at a launch
    state, for the second pass of the launch fit (see launch.fit_phase).

    Precession: dH/dt = tau with H ~ I_z w_s n turns n at tau_perp / (I_z w_s), i.e. with angular
    velocity n x tau / (I_z w_s); none for a puck spinning slower than 2 rev/s (it tumbles instead).
    """
    y = initial_state(state, params)
    rates = Derivative(params)(0.0, y)
    acc = np.asarray(rates[3:6], float)
    n = state.normal
    ws = float(np.dot(state.omega, n))
    tau = np.asarray(rates[10:13], float)
    tau_perp = tau - np.dot(tau, n) * n
    if abs(ws) < 2 * math.pi * 2.0:
        return acc, np.zeros(3)
    return acc, np.cross(n, tau_perp) / (params.puck.inertia_axial * ws)


def predict(launch_state: LaunchState, target_centre, params: ModelParams | None = None,
            evaluate_at: float | None = None) -> tuple[Impact, np.ndarray | None]:
    """Fly a stored launch state to the target plane: (impact, model position at y = evaluate_at or None).

    The second value is None when the model's puck stops (ice) before the evaluation plane; with
    evaluate_at None or equal to the target plane it is the impact position (if it reached the plane).
    """
    params = params or ModelParams()
    centre = tuple(map(float, target_centre))
    plane = centre[1]
    if plane <= launch_state.position[1]:
        raise PuckappError(f"the target plane y = {plane:.3f} m is not ahead of the launch position "
                           f"(y = {launch_state.position[1]:.3f} m); check --target-offset")
    flight = simulate(launch_state, params, Stop(plane_y=plane))
    impact = make_impact(flight.position, flight.t, flight.stopped_by, plane, centre)
    if evaluate_at is None or evaluate_at == plane:
        at_eval = np.array(flight.position) if flight.stopped_by == "plane" else None
        return impact, at_eval
    if evaluate_at <= launch_state.position[1]:
        return impact, None
    ev = simulate(launch_state, params, Stop(plane_y=float(evaluate_at)))
    return impact, (np.array(ev.position) if ev.stopped_by == "plane" else None)


def _unflyable(fit: PhaseFit) -> str | None:
    """Why the fitted launch cannot be flown (not finite, or outside the model's physical range), or None."""
    values = (*fit.position, *fit.velocity, *fit.orientation, *fit.omega)
    if not all(math.isfinite(v) for v in values):
        return "the launch-state fit is not finite (degenerate phase)"
    speed = float(np.linalg.norm(fit.velocity))
    spin = float(np.linalg.norm(fit.omega)) / (2 * math.pi)
    try:
        check_launch_ranges(fit.position, speed, spin)
    except PuckappError as exc:
        return f"{exc} (fitted launch state)"
    return None


def analyze_capture(path: str | Path, options: AnalysisOptions, params: ModelParams | None = None) -> ShotAnalysis:
    """Read one capture file and analyse it (PuckappError naming the file when it cannot be used)."""
    capture = read_capture(path, options.fmt, max_bytes=options.max_bytes, volume_m=options.capture_volume_m)
    return analyze_loaded(capture, options, params, file=os.fspath(path))


def analyze_loaded(capture: Capture, options: AnalysisOptions, params: ModelParams | None = None,
                   *, file: str | None = None) -> ShotAnalysis:
    """Analyse an in-memory capture (the same as analyze_capture after reading)."""
    params = params or ModelParams()
    file = file if file is not None else capture.path
    where = file or "capture"
    capture = mask_outside(capture, options.capture_volume_m)
    ms = options.markers
    ident = identify_markers(capture.labels, capture.xyz, ms, where)
    ref = find_reference(capture, ident.columns, options.reference_marker or ms.reference_marker)
    centre = tuple(float(a + c) for a, c in zip(ref.position, options.target_offset))
    eval_y = float(options.evaluate_at) if options.evaluate_at is not None else centre[1]
    points = capture.xyz[:, list(ident.columns), :]
    track = track_puck(points, ms.body, capture.rate_hz, options.processing)
    notes = capture.notes
    if track.n_rejected:
        points = np.where(track.rejected[:, :, None], np.nan, points)
        frames = int(track.rejected.any(axis=1).sum())
        notes += (f"{track.n_rejected} puck marker position(s) in {frames} frame(s) broke the marker set's "
                  f"distances by more than {options.processing.outlier_tolerance_m * 1e3:g} mm and were "
                  f"treated as missing",)
    common = dict(file=file, rate_hz=capture.rate_hz, reference_position_m=ref.position,
                  target_centre_m=centre, reference_marker=ref.label, puck_markers=ident.labels,
                  evaluate_at_m=eval_y, notes=notes)

    tol = options.phase.release_tolerance_mps
    found = find_release(track, tol)
    if found is None:
        return ShotAnalysis(status="excluded", reasons=(
            "insufficient data: the puck is never tracked (no two consecutive frames with a pose)",),
            release_frame=None, launch=None, impact=None, measured=None, error=None, **common)
    # Frames before release: all before the release row, or, where the puck came into view already in
    # flight (release not captured), those before it came into view.
    before = found.row if found.captured else next((a for a, b in track.segments if a <= found.row < b), found.row)
    hand = resolve_handedness(points, ms, track, before, ident.labels, params.puck, options.marker_handedness)
    common["handedness"] = hand
    if hand.mirrored:  # the markers are the set's mirror image: track the puck with that
        ms = ms.mirrored()
        track = track_puck(points, ms.body, capture.rate_hz, options.processing)
        found = find_release(track, tol) or found
        how = (f"from {hand.votes[1]} frame(s) before release, on the ice face up" if hand.decided_by ==
               "pre-release pose" else "by the rigid-body fit" if hand.decided_by == "fit residual" else "as stated")
        common["notes"] = notes + (f"the puck markers {', '.join(ident.labels)} are the mirror image of the marker "
                                   f"set (told {how}); the puck is tracked with the mirror image",)
    release = found.row
    rows = phase_rows(release, capture.rate_hz, options.phase)
    release_no = capture.first_frame + release
    phase_no = (capture.first_frame + rows[0], capture.first_frame + rows[1] - 1)
    reasons = check_coverage(track, found, rows, ident.labels)  # name markers as the capture labels them
    late = None
    if reasons and options.late_window and hand.mirrored is not None:
        later = late_window(track, rows)
        if later is not None:
            late = {"phase_frames": [capture.first_frame + later[0], capture.first_frame + later[1] - 1],
                    "thesis_phase_frames": list(phase_no), "frames_late": later[0] - rows[0],
                    "ms_late": (later[0] - rows[0]) / capture.rate_hz * 1e3, "instead_of": list(reasons)}
            common["notes"] = common["notes"] + (
                f"late window: the launch state is fitted over frames {late['phase_frames'][0]}-"
                f"{late['phase_frames'][1]}, {late['frames_late']} frames ({late['ms_late']:.0f} ms) later than "
                f"the thesis's initial flight phase (frames {phase_no[0]}-{phase_no[1]}), which the thesis "
                f"would exclude: {'; '.join(reasons)}",)
            rows, reasons = later, []
            phase_no = (capture.first_frame + rows[0], capture.first_frame + rows[1] - 1)
    if hand.mirrored is None:
        reasons.append(hand.reason)
    if reasons:
        return ShotAnalysis(status="excluded", reasons=tuple(reasons), release_frame=release_no,
                            launch=None, impact=None, measured=None, error=None, phase_frames=phase_no,
                            **common)
    body = ms.body
    fit = fit_phase(track, release, rows, params.gravity, points, body)
    unflyable = _unflyable(fit)  # before the model sees it: an absurd fit is excluded, not flown
    if params.aero and not unflyable:
        acc, turn = phase_dynamics(LaunchState(fit.position, fit.velocity, fit.orientation, fit.omega),
                                   params)
        fit = fit_phase(track, release, rows, params.gravity, points, body, acceleration=acc,
                        precession=turn)
        unflyable = _unflyable(fit)
    reasons += quality_reasons(fit, options.thresholds)
    if unflyable:
        return ShotAnalysis(status="excluded", reasons=tuple(reasons) + (f"measurement error: {unflyable}",),
                            release_frame=release_no, launch=None, impact=None, measured=None, error=None,
                            phase_frames=phase_no, late_window=late, **common)
    state = LaunchState(fit.position, fit.velocity, fit.orientation, fit.omega)
    launch = summarize(state, params, fit.epoch_s, float(track.t[release]), fit)
    impact, at_eval = predict(state, centre, params, eval_y)
    sigma, dof = marker_noise(points, body, track, rows)
    cov = (launch_covariance(points, body, track, rows, fit.orientation, sigma, dof)
           if math.isfinite(sigma) else None)
    spread = (impact_uncertainty(state, cov, params, impact.plane_y_m)
              if cov is not None and impact.stopped_by == "plane" else None)
    measured = error = model_at_eval = None
    if at_eval is not None:
        ex, ez = relative_cm(at_eval, centre)
        model_at_eval = {"x_cm": ex, "z_cm": ez, "y_m": float(at_eval[1])}
    hit = plane_crossing(track.t, track.com, track.valid, eval_y, rows[0])
    if hit is not None:
        t_m, pos_m = hit
        mx, mz = relative_cm(pos_m, centre)
        measured = {"x_cm": mx, "z_cm": mz, "y_m": float(pos_m[1]), "time_s": float(t_m - fit.epoch_s)}
        if model_at_eval is not None:
            error = {"x_cm": model_at_eval["x_cm"] - mx, "z_cm": model_at_eval["z_cm"] - mz}
    return ShotAnalysis(status="excluded" if reasons else "ok", reasons=tuple(reasons),
                        release_frame=release_no, launch=launch, impact=impact, measured=measured,
                        error=error, model_at_eval=model_at_eval, phase_frames=phase_no,
                        uncertainty=spread, launch_covariance=cov, late_window=late, **common)


__all__ = ["AnalysisOptions", "LaunchSummary", "ShotAnalysis", "analyze_capture", "analyze_loaded",
           "predict", "summarize"]
