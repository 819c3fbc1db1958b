"""puckapp.capture: read/write Vicon CSV, C3D and QTM TSV captures; turn a shot capture into a launch
state, a predicted impact and a measured position (`puckapp analyze`); synthesise test captures."""

from puckapp.capture.analyze import (AnalysisOptions, LaunchSummary, ShotAnalysis, analyze_capture,
                                     analyze_loaded, predict, summarize)
from puckapp.capture.c3d import read_c3d, write_c3d
from puckapp.capture.io import detect_format, read_capture, write_capture
from puckapp.capture.handedness import Handedness, resolve_handedness
from puckapp.capture.launch import (ExclusionThresholds, PhaseDefinition, PhaseFit, Release, find_release,
                                    fit_phase, late_window, phase_rows, reason_code, release_frame)
from puckapp.capture.markerset import (THESIS_TRIANGLE, Identification, MarkerSet, identify_markers,
                                       load_marker_set, pair_distances)
from puckapp.capture.processing import (ProcessingOptions, PuckTrack, fill_pose_gaps, lowpass,
                                        rigid_body_poses, track_puck)
from puckapp.capture.qtm import read_qtm_tsv, write_qtm_tsv
from puckapp.capture.synth import SynthCapture, SynthTruth, shot_launch, synthesize_shot, write_formats
from puckapp.capture.target import Impact, Reference, find_reference, plane_crossing
from puckapp.capture.types import FORMATS, Capture
from puckapp.capture.vicon import read_vicon_csv, write_vicon_csv

__all__ = [
    "AnalysisOptions", "LaunchSummary", "ShotAnalysis", "analyze_capture", "analyze_loaded", "predict",
    "summarize", "read_c3d", "write_c3d", "detect_format", "read_capture", "write_capture",
    "ExclusionThresholds", "PhaseDefinition", "PhaseFit", "fit_phase", "phase_rows", "reason_code",
    "release_frame", "Release", "find_release", "late_window", "Handedness", "resolve_handedness",
    "THESIS_TRIANGLE", "Identification", "MarkerSet", "identify_markers",
    "load_marker_set", "pair_distances", "ProcessingOptions", "PuckTrack", "fill_pose_gaps", "lowpass",
    "rigid_body_poses", "track_puck", "read_qtm_tsv", "write_qtm_tsv", "SynthCapture", "SynthTruth",
    "shot_launch", "synthesize_shot", "write_formats", "Impact", "Reference", "find_reference",
    "plane_crossing", "FORMATS", "Capture", "read_vicon_csv", "write_vicon_csv",
]
