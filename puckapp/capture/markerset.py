"""The puck's marker set (body-frame marker positions) and telling recorded markers apart by distances.

Body frame: origin at the puck's centre of mass, Z' normal to the faces, markers on the +Z' face.
The default is the thesis's 30-40-50 mm scalene triangle with the midpoint of the 50 mm base over
the centre (Fig. 3). Because the triangle is scalene, the inter-marker distances alone say which
recorded marker is which, so labels in the file need no renaming.

Marker-set file (JSON, lengths in mm unless "units" is "m"):

    {
      "units": "mm",                      optional, "mm" (default) or "m"
      "tolerance_mm": 3.0,                optional, distance match tolerance
      "reference_marker": "ref",          optional, recorded label of the static reference marker
      "markers": [
        {"name": "base_left",  "position": [-25, 0, 20], "label": "puck:m1"},
        {"name": "base_right", "position": [25, 0, 20]},
        {"name": "apex",       "position": [-7, 24, 20]}
      ]
    }

"label" (the recorded marker to use, skipping the distance search) is optional, for all markers
or none. At least three non-collinear markers are needed for a unique rigid-body pose.
"""

from __future__ import annotations

import itertools
import json
import math
import os
from dataclasses import dataclass
from typing import Final

import numpy as np

from puckapp.errors import PuckappError

DEFAULT_TOLERANCE_M: Final[float] = 0.003
MAX_SET_MARKERS: Final[int] = 8
"""A marker set has at most this many markers (its symmetry check tries every relabelling)."""


@dataclass(frozen=True)
class MarkerSet:
    """Body-frame marker positions (metres), their names, and optional recorded labels."""

    names: tuple[str, ...]
    positions: tuple[tuple[float, float, float], ...]
    tolerance_m: float = DEFAULT_TOLERANCE_M
    labels: tuple[str, ...] | None = None
    reference_marker: str | None = None
    source: str = "thesis triangle"

    def __post_init__(self) -> None:
        where = f"{self.source}: " if self.source else ""
        names = tuple(str(n) for n in self.names)
        pos = tuple(tuple(float(c) for c in p) for p in self.positions)
        object.__setattr__(self, "names", names)
        object.__setattr__(self, "positions", pos)
        if len(names) != len(pos):
            raise PuckappError(f"{where}{len(names)} marker names for {len(pos)} positions")
        if len(names) < 3:
            raise PuckappError(f"{where}a marker set needs at least 3 markers for a unique pose, "
                               f"got {len(names)}")
        if len(names) > MAX_SET_MARKERS:
            raise PuckappError(f"{where}a marker set has at most {MAX_SET_MARKERS} markers, got {len(names)}")
        if len(set(names)) != len(names):
            raise PuckappError(f"{where}duplicated marker names in the marker set")
        if any(len(p) != 3 or not all(math.isfinite(c) for c in p) for p in pos):
            raise PuckappError(f"{where}each marker position must be three finite numbers")
        if not (math.isfinite(self.tolerance_m) and self.tolerance_m > 0):
            raise PuckappError(f"{where}tolerance must be positive, got {self.tolerance_m!r}")
        arr = np.array(pos)
        centred = arr - arr.mean(axis=0)
        sv = np.linalg.svd(centred, compute_uv=False)
        if sv[1] < 1e-3 * max(sv[0], 1e-12) or sv[0] < 1e-6:
            raise PuckappError(f"{where}marker positions are collinear (or coincide): no unique pose")
        if self.labels is not None:
            labels = tuple(str(lab) for lab in self.labels)
            object.__setattr__(self, "labels", labels)
            if len(labels) != len(names):
                raise PuckappError(f"{where}{len(labels)} labels for {len(names)} markers "
                                   f"(give a label for every marker or none)")
            if len(set(labels)) != len(labels):
                raise PuckappError(f"{where}the same recorded label is given to two markers")

    @property
    def body(self) -> np.ndarray:
        """(n, 3) body-frame positions in metres."""
        return np.array(self.positions, dtype=np.float64)

    @property
    def n(self) -> int:
        return len(self.names)

    def distances(self) -> np.ndarray:
        """(n, n) inter-marker distances in metres."""
        b = self.body
        return np.linalg.norm(b[:, None, :] - b[None, :, :], axis=2)

    def with_labels(self, labels: tuple[str, ...] | list[str] | None) -> "MarkerSet":
        from dataclasses import replace

        return replace(self, labels=None if labels is None else tuple(labels))

    def mirrored(self) -> "MarkerSet":
        """The mirror image (body x -> -x): the same distances, the other handedness.

        The centre of mass stays at the origin and Z' stays the face normal on the marker side, so a
        puck whose markers were placed the other way round is described exactly by this set.
        """
        from dataclasses import replace

        pos = tuple((-x, y, z) for x, y, z in self.positions)
        return replace(self, positions=pos, source=f"{self.source} (mirror image)" if self.source
                       else "mirror image")


THESIS_TRIANGLE: Final[MarkerSet] = MarkerSet(
    names=("base_left", "base_right", "apex"),
    positions=((-0.025, 0.0, 0.020), (0.025, 0.0, 0.020), (-0.007, 0.024, 0.020)),
)
"""The thesis's scalene 30-40-50 mm triangle (sides: apex-base_left 30, apex-base_right 40, base 50)."""


def _symmetric(body: np.ndarray, tol: float) -> bool:
    """True when a non-identity relabelling preserves all distances within 2 tol."""
    d = np.linalg.norm(body[:, None] - body[None, :], axis=2)
    n = len(body)
    for perm in itertools.permutations(range(n)):
        if perm == tuple(range(n)):
            continue
        if np.all(np.abs(d[np.ix_(perm, perm)] - d) <= 2 * tol):
            return True
    return False


MAX_MARKER_SET_BYTES: Final[int] = 1 << 20
"""A marker-set file larger than this (1 MiB) is refused before it is parsed."""
MAX_MARKER_SET_DEPTH: Final[int] = 16
MAX_MARKER_COORD_M: Final[float] = 10.0
_MAX_INT_DIGITS = 30


def _nesting_depth(text: str) -> int:
    """The deepest [ / { nesting of a JSON text (strings skipped), found without recursion."""
    depth = deepest = 0
    in_string = escaped = False
    for ch in text:
        if in_string:
            if escaped:
                escaped = False
            elif ch == "\\":
                escaped = True
            elif ch == '"':
                in_string = False
        elif ch == '"':
            in_string = True
        elif ch in "[{":
            depth += 1
            if depth > deepest:
                deepest = depth
                if deepest > MAX_MARKER_SET_DEPTH:
                    return deepest
        elif ch in "]}":
            depth -= 1
    return deepest


def _bounded_int(text: str) -> int:
    if len(text.lstrip("-")) > _MAX_INT_DIGITS:
        raise ValueError(f"a {len(text)}-digit integer")
    return int(text)


def _no_constant(text: str) -> float:
    raise ValueError(f"{text} is not a finite number")


def _short(value: object) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def load_marker_set(path: str | os.PathLike[str]) -> MarkerSet:
    """Read a marker-set JSON file (format in the module docstring); one-line errors name the file."""
    p = os.fspath(path)
    try:
        with open(p, "rb") as fh:
            raw = fh.read(MAX_MARKER_SET_BYTES + 1)  # bounded: /dev/zero or a huge file stops here
    except FileNotFoundError:
        raise PuckappError(f"{p}: no such marker-set file") from None
    except OSError as exc:
        raise PuckappError(f"{p}: cannot read ({exc.strerror or exc})") from None
    if len(raw) > MAX_MARKER_SET_BYTES:
        raise PuckappError(f"{p}: marker-set file is larger than {MAX_MARKER_SET_BYTES // 1024} KiB")
    try:
        text = raw.decode("utf-8")
        depth = _nesting_depth(text)
        if depth > MAX_MARKER_SET_DEPTH:
            raise PuckappError(f"{p}: marker-set JSON nests {depth} levels deep (at most {MAX_MARKER_SET_DEPTH})")
        doc = json.loads(text, parse_int=_bounded_int, parse_constant=_no_constant)
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise PuckappError(f"{p}: not a JSON marker-set file ({str(exc).splitlines()[0]})") from None
    except (ValueError, RecursionError) as exc:
        raise PuckappError(f"{p}: not a usable JSON marker-set file ({str(exc).splitlines()[0][:120]})") from None
    if not isinstance(doc, dict) or not isinstance(doc.get("markers"), list):
        raise PuckappError(f'{p}: expected a JSON object with a "markers" list')
    unknown = set(doc) - {"units", "tolerance_mm", "reference_marker", "markers"}
    if unknown:
        raise PuckappError(f"{p}: unknown key(s) {', '.join(sorted(unknown))}")
    units = doc.get("units", "mm")
    if units not in ("mm", "m"):
        raise PuckappError(f'{p}: units must be "mm" or "m", got {units!r}')
    scale = 1e-3 if units == "mm" else 1.0
    tol_mm = doc.get("tolerance_mm", DEFAULT_TOLERANCE_M * 1e3)
    if (not isinstance(tol_mm, (int, float)) or isinstance(tol_mm, bool) or not math.isfinite(tol_mm)
            or not 0 < tol_mm <= 1000):
        raise PuckappError(f"{p}: tolerance_mm must be a number in 0-1000 mm, got {_short(tol_mm)}")
    names, positions, labels = [], [], []
    for i, m in enumerate(doc["markers"]):
        if not isinstance(m, dict) or "position" not in m:
            raise PuckappError(f'{p}: marker {i + 1} must be an object with a "position"')
        extra = set(m) - {"name", "position", "label"}
        if extra:
            raise PuckappError(f"{p}: marker {i + 1}: unknown key(s) {', '.join(sorted(extra))}")
        pos = m["position"]
        limit = MAX_MARKER_COORD_M / scale
        if (not isinstance(pos, list) or len(pos) != 3
                or not all(isinstance(c, (int, float)) and not isinstance(c, bool) and math.isfinite(c)
                           and abs(c) <= limit for c in pos)):
            raise PuckappError(f"{p}: marker {i + 1}: position must be three finite numbers within "
                               f"{limit:g} {units}, got {_short(pos)}")
        for key in ("name", "label"):
            if key in m and not (isinstance(m[key], str) and len(m[key]) <= 200):
                raise PuckappError(f"{p}: marker {i + 1}: {key} must be a string (at most 200 characters)")
        names.append(str(m.get("name", f"m{i + 1}")))
        positions.append(tuple(scale * float(c) for c in pos))
        labels.append(m.get("label"))
    given = [lab is not None for lab in labels]
    if any(given) and not all(given):
        raise PuckappError(f"{p}: give a recorded label for every marker or for none")
    ref = doc.get("reference_marker")
    if ref is not None and not isinstance(ref, str):
        raise PuckappError(f"{p}: reference_marker must be a string")
    try:
        return MarkerSet(tuple(names), tuple(positions), tolerance_m=float(tol_mm) * 1e-3,
                         labels=tuple(map(str, labels)) if all(given) and labels else None,
                         reference_marker=ref, source=p)
    except PuckappError as exc:
        msg = str(exc)
        raise PuckappError(msg if msg.startswith(p) else f"{p}: {msg}") from None


def pair_distances(xyz: np.ndarray) -> np.ndarray:
    """(m, m) median distance between recorded markers over frames where both are seen (NaN if never).

    Quadratic in the number of markers: identification uses candidate_pairs instead.
    """
    m = xyz.shape[1]
    out = np.full((m, m), np.nan)
    for i in range(m):
        d = np.linalg.norm(xyz[:, i + 1:, :] - xyz[:, i:i + 1, :], axis=2)  # (frames, m-i-1)
        if d.size:
            with np.errstate(all="ignore"):
                ok = np.isfinite(d).any(axis=0)
                med = np.full(d.shape[1], np.nan)
                if ok.any():
                    med[ok] = np.nanmedian(d[:, ok], axis=0)
            out[i, i + 1:] = med
            out[i + 1:, i] = med
    np.fill_diagonal(out, 0.0)
    return out


@dataclass(frozen=True)
class Identification:
    """Which recorded marker column plays each marker-set marker, and how well distances agree."""

    columns: tuple[int, ...]  # column in the capture for marker_set.names[k]
    labels: tuple[str, ...]
    max_distance_error_m: float


DENSE_PAIR_LIMIT: Final[int] = 4_000_000
"""Up to this many (pair x frame) distances, every pair of recorded markers is measured directly."""

MAX_CANDIDATE_PAIRS: Final[int] = 2_000_000
"""More recorded marker pairs than this within puck size of each other: refused (a cloud, not markers)."""

_MAX_SEARCH_STEPS = 200_000


def _median_distances(xyz: np.ndarray, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """Median distance of recorded pairs (i[k], j[k]) over the frames where both are seen (NaN if never)."""
    out = np.full(len(i), np.nan)
    n_frames = max(xyz.shape[0], 1)
    step = max(1, DENSE_PAIR_LIMIT // n_frames)
    for a in range(0, len(i), step):
        ii, jj = i[a:a + step], j[a:a + step]
        with np.errstate(all="ignore"):
            d = np.linalg.norm(xyz[:, ii, :] - xyz[:, jj, :], axis=2)  # (frames, pairs)
            ok = np.isfinite(d).any(axis=0)
            if ok.any():
                med = np.full(len(ii), np.nan)
                med[ok] = np.nanmedian(d[:, ok], axis=0)
                out[a:a + step] = med
    return out


def candidate_pairs(xyz: np.ndarray, radius_m: float, where: str = "") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Recorded marker pairs (i < j) that could belong to one rigid body of size radius_m, with their
    median distance over the frames where both are seen.

    Few markers: every pair is measured. Many: a KD-tree (scipy cKDTree) per frame (every frame, or
    an even sample of frames for very large captures) lists the pairs closer than radius_m, so the
    cost grows with the number of markers, not its square. More than MAX_CANDIDATE_PAIRS such pairs
    is refused.
    """
    n_frames, m = xyz.shape[0], xyz.shape[1]
    if m < 2:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty, np.zeros(0)
    if m * (m - 1) // 2 * max(n_frames, 1) <= DENSE_PAIR_LIMIT:
        i, j = np.triu_indices(m, 1)
    else:
        from scipy.spatial import cKDTree

        seen = ~np.isnan(xyz).any(axis=2)
        budget = max(24, (DENSE_PAIR_LIMIT // 4) // m)  # frames to query: ~10^6 marker positions in all
        frames = np.unique(np.linspace(0, n_frames - 1, min(n_frames, budget)).round().astype(np.int64))
        codes: list[np.ndarray] = []
        total = 0
        for f in frames:
            idx = np.flatnonzero(seen[f])
            if len(idx) < 2:
                continue
            tree = cKDTree(xyz[f, idx])
            near = int(tree.query_ball_point(xyz[f, idx], radius_m, return_length=True).sum()) - len(idx)
            if near // 2 > MAX_CANDIDATE_PAIRS:
                raise PuckappError(f"{where}{near // 2} recorded marker pairs lie within {radius_m * 1e3:.0f} mm of "
                                   f"each other in one frame (more than {MAX_CANDIDATE_PAIRS}); cannot tell the "
                                   f"puck's markers apart")
            pairs = tree.query_pairs(radius_m, output_type="ndarray")
            if len(pairs):
                a, b = idx[pairs[:, 0]], idx[pairs[:, 1]]
                codes.append(np.minimum(a, b) * m + np.maximum(a, b))
                total += len(pairs)
            if total > 4 * MAX_CANDIDATE_PAIRS:
                codes = [np.unique(np.concatenate(codes))]
                total = len(codes[0])
                if total > MAX_CANDIDATE_PAIRS:
                    raise PuckappError(f"{where}more than {MAX_CANDIDATE_PAIRS} recorded marker pairs lie within "
                                       f"{radius_m * 1e3:.0f} mm of each other; cannot tell the puck's markers apart")
        code = np.unique(np.concatenate(codes)) if codes else np.zeros(0, dtype=np.int64)
        if len(code) > MAX_CANDIDATE_PAIRS:
            raise PuckappError(f"{where}more than {MAX_CANDIDATE_PAIRS} recorded marker pairs lie within "
                               f"{radius_m * 1e3:.0f} mm of each other; cannot tell the puck's markers apart")
        i, j = code // m, code % m
    d = _median_distances(xyz, i, j)
    keep = np.isfinite(d)
    return i[keep], j[keep], d[keep]


def identify_markers(labels: tuple[str, ...], xyz: np.ndarray, marker_set: MarkerSet,
                     path: str = "") -> Identification:
    """Match the marker set to recorded markers by inter-marker distances (or by explicit labels).

    Cost grows about linearly with the number of recorded markers (candidate_pairs prunes by the
    marker set's size); more than MAX_MARKERS recorded markers are refused.
    """
    from puckapp.capture.types import MAX_MARKERS

    where = f"{path}: " if path else ""
    if len(labels) > MAX_MARKERS:
        raise PuckappError(f"{where}{len(labels)} markers; puckapp identifies the puck among at most "
                           f"{MAX_MARKERS} markers")
    body_d = marker_set.distances()
    tol = marker_set.tolerance_m
    if marker_set.labels is not None:
        cols = []
        for lab in marker_set.labels:
            hits = [i for i, l in enumerate(labels) if l == lab or l.rsplit(":", 1)[-1] == lab]
            if len(hits) != 1:
                what = "is ambiguous" if hits else "is not in the file"
                shown = ", ".join(labels[:20]) + (", ..." if len(labels) > 20 else "")
                raise PuckappError(f"{where}puck marker {lab!r} {what} (markers: {shown})")
            cols.append(hits[0])
        if len(set(cols)) != len(cols):
            raise PuckappError(f"{where}two puck markers name the same recorded marker")
        n = len(cols)
        ii, jj = np.triu_indices(n, 1)
        sub = np.zeros((n, n))
        sub[ii, jj] = sub[jj, ii] = _median_distances(xyz, np.array(cols)[ii], np.array(cols)[jj])
        err = np.abs(sub - body_d)
        if np.isnan(err).any():
            raise PuckappError(f"{where}named puck markers {', '.join(marker_set.labels)} are never seen together")
        worst = float(err.max())
        if worst > tol:
            i, j = np.unravel_index(int(np.argmax(err)), err.shape)
            raise PuckappError(
                f"{where}named markers {labels[cols[i]]} and {labels[cols[j]]} are "
                f"{sub[i, j] * 1e3:.1f} mm apart, the marker set says "
                f"{body_d[i, j] * 1e3:.1f} mm (tolerance {tol * 1e3:g} mm)")
        return Identification(tuple(cols), tuple(labels[c] for c in cols), worst)

    if _symmetric(marker_set.body, tol):
        raise PuckappError(f"{where}the marker set is symmetric, so distances cannot tell its markers "
                           f"apart: give recorded labels for them")
    n = marker_set.n
    sides = body_d[np.triu_indices(n, 1)]
    pi, pj, pd = candidate_pairs(xyz, float(sides.max()) + tol, where)
    # Keep only the recorded pairs whose distance matches some side of the marker set.
    fits = (np.abs(pd[:, None] - sides[None, :]) <= tol).any(axis=1)
    pi, pj, pd = pi[fits], pj[fits], pd[fits]
    adjacency: dict[int, dict[int, float]] = {}
    for a, b, d in zip(pi.tolist(), pj.tolist(), pd.tolist()):
        adjacency.setdefault(a, {})[b] = d
        adjacency.setdefault(b, {})[a] = d

    found: list[tuple[float, tuple[int, ...]]] = []
    best_partial: tuple[int, ...] = ()
    steps = 0

    def distinct_sets() -> int:
        return len({frozenset(f[1]) for f in found})

    def extend(assigned: tuple[int, ...]) -> None:
        nonlocal best_partial, steps
        steps += 1
        if steps > _MAX_SEARCH_STEPS:
            raise PuckappError(f"{where}too many recorded markers fit the marker set's distances; cannot tell "
                               f"the puck's markers apart (name them in a marker-set file)")
        if len(assigned) > len(best_partial):
            best_partial = assigned
        k = len(assigned)
        if k == n:
            errs = [abs(adjacency[assigned[a]][assigned[b]] - body_d[a, b]) for a, b in zip(*np.triu_indices(n, 1))]
            found.append((float(max(errs)), assigned))
            return
        for c in sorted(adjacency.get(assigned[0], {})):
            if c in assigned:
                continue
            row = adjacency[c]
            if all(a in row and abs(row[a] - body_d[k, j]) <= tol for j, a in enumerate(assigned)):
                extend(assigned + (c,))
                if distinct_sets() > 1:
                    return

    for c in sorted(adjacency):
        extend((c,))
        if distinct_sets() > 1:
            break
    if not found:
        shown = ", ".join(f"{d * 1e3:.1f}" for d in sorted(sides))
        if len(best_partial) < 2:  # the search extends body markers in order; try every pair too
            for i, j in itertools.combinations(range(n), 2):
                hit = np.flatnonzero(np.abs(pd - body_d[i, j]) <= tol)
                if hit.size:
                    best_partial = (int(pi[hit[0]]), int(pj[hit[0]]))
                    break
        if len(best_partial) >= 2:
            got = ", ".join(labels[c] for c in best_partial)
            raise PuckappError(
                f"{where}only {len(best_partial)} of the {n} puck markers found ({got}); the marker "
                f"set (sides {shown} mm, tolerance {tol * 1e3:g} mm) needs all {n} for a pose")
        raise PuckappError(
            f"{where}no recorded markers match the marker set's distances (sides {shown} mm within "
            f"{tol * 1e3:g} mm); use --marker-set for another puck or name the markers")
    found.sort()
    best_err, best = found[0]
    # A second, different set of recorded markers also matching: two pucks (or a lookalike) in view.
    others = [f for f in found[1:] if set(f[1]) != set(best)]
    if others:
        a = ", ".join(labels[c] for c in best)
        b = ", ".join(labels[c] for c in others[0][1])
        raise PuckappError(f"{where}two sets of markers match the puck's marker set ({a} and {b}); "
                           f"name the puck markers in a marker-set file")
    return Identification(best, tuple(labels[c] for c in best), best_err)
