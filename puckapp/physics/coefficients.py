"""Aerodynamic coefficient tables C_D, C_L, C_M(alpha) and spin decay C_N, with symmetric PCHIP.

A table is given for alpha in [0, 90] deg. The puck has two identical faces, so C_D is even in alpha
and C_L, C_M are odd (flipping the puck flips alpha, N and S together, leaving the force unchanged).
Face-on (90 deg) is a symmetry point too: C_D has zero slope there and C_L, C_M vanish. The table is
mirrored about 0 and 90 deg before PCHIP interpolation, so the curves are C1-smooth over the whole
range of orientations with no kink at 0 or 90 deg.
"""

from __future__ import annotations

import bisect
import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.interpolate import PchipInterpolator

from puckapp.errors import PuckappError

DEFAULT_TABLE = Path(__file__).with_name("data") / "default_coefficients.csv"

# Spin decay coefficient C_N of eq. 5 (N m s): torque -C_N * omega_z'. See docs/physics.md.
DEFAULT_SPIN_DECAY = 3.0e-6


@dataclass(frozen=True)
class CoefficientTable:
    """C_D, C_L, C_M at angles of attack alpha_deg (0..90, increasing), plus spin decay C_N."""

    alpha_deg: tuple[float, ...]
    cd: tuple[float, ...]
    cl: tuple[float, ...]
    cm: tuple[float, ...]
    cn: float = DEFAULT_SPIN_DECAY
    name: str = "default"
    _interp: PchipInterpolator = field(default=None, init=False, repr=False, compare=False, hash=False)
    _pieces: tuple = field(default=None, init=False, repr=False, compare=False, hash=False)

    def __post_init__(self) -> None:
        _validate(self.alpha_deg, self.cd, self.cl, self.cm, self.cn, self.name)
        interp = _build(self)
        object.__setattr__(self, "_interp", interp)
        # Per-interval cubic coefficients (cd, cl, cm powers 3..0) as Python floats for evaluate_scalar.
        pieces = [tuple(interp.c[:, i, :].T.ravel().tolist()) for i in range(interp.c.shape[1])]
        object.__setattr__(self, "_pieces", (list(interp.x), pieces))

    def evaluate(self, alpha_deg: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """C_D, C_L, C_M at any alpha in [-90, 90] deg (arrays in, arrays out)."""
        c = self._interp(np.asarray(alpha_deg, dtype=float))
        return c[..., 0], c[..., 1], c[..., 2]

    def evaluate_scalar(self, alpha_deg: float) -> tuple[float, float, float]:
        """C_D, C_L, C_M at one angle, on the same PCHIP polynomials, without numpy overhead."""
        x, c = self._pieces
        i = bisect.bisect_right(x, alpha_deg) - 1
        i = 0 if i < 0 else len(x) - 2 if i > len(x) - 2 else i
        s = alpha_deg - x[i]
        d0, d1, d2, d3, l0, l1, l2, l3, m0, m1, m2, m3 = c[i]
        return (((d0 * s + d1) * s + d2) * s + d3, ((l0 * s + l1) * s + l2) * s + l3,
                ((m0 * s + m1) * s + m2) * s + m3)

    def to_csv_text(self) -> str:
        """The table as CSV text (alpha_deg, cd, cl, cm), for storing with a result."""
        rows = ["alpha_deg,cd,cl,cm"]
        rows += [f"{a:g},{d:.6g},{l:.6g},{m:.6g}" for a, d, l, m in
                 zip(self.alpha_deg, self.cd, self.cl, self.cm)]
        return "\n".join(rows) + "\n"


def _validate(alpha, cd, cl, cm, cn, name) -> None:
    where = f"coefficient table {name}"
    n = len(alpha)
    if n < 3:
        raise PuckappError(f"{where}: need at least 3 rows of alpha_deg, cd, cl, cm, got {n}")
    if not (len(cd) == len(cl) == len(cm) == n):
        raise PuckappError(f"{where}: columns alpha_deg, cd, cl, cm differ in length")
    arr = np.array([alpha, cd, cl, cm], dtype=float)
    if not np.all(np.isfinite(arr)):
        raise PuckappError(f"{where}: every value must be a finite number")
    a = arr[0]
    if a[0] != 0.0 or np.any(np.diff(a) <= 0) or a[-1] > 90.0 or a[-1] < 45.0:
        raise PuckappError(
            f"{where}: alpha_deg must start at 0, increase strictly, and end between 45 and 90 "
            f"(got {a[0]:g}..{a[-1]:g})")
    if np.any(arr[1] <= 0):
        raise PuckappError(f"{where}: cd must be positive at every angle")
    if arr[2][0] != 0.0 or arr[3][0] != 0.0:
        raise PuckappError(f"{where}: cl and cm must be 0 at alpha 0 (the puck is symmetric)")
    if a[-1] == 90.0 and (arr[2][-1] != 0.0 or arr[3][-1] != 0.0):
        raise PuckappError(f"{where}: cl and cm must be 0 at alpha 90 (face-on is symmetric)")
    if not (math.isfinite(cn) and cn >= 0):
        raise PuckappError(f"{where}: spin decay coefficient must be finite and >= 0, got {cn!r}")


def _build(t: CoefficientTable) -> PchipInterpolator:
    """One PCHIP over the mirrored table, the three coefficients as columns (evaluated together)."""
    a = np.asarray(t.alpha_deg, float)
    cols = {"cd": np.asarray(t.cd, float), "cl": np.asarray(t.cl, float),
            "cm": np.asarray(t.cm, float)}
    if a[-1] < 90.0:
        # Extend to face-on: C_D held at its last value, C_L and C_M go to zero.
        a = np.append(a, 90.0)
        cols = {"cd": np.append(cols["cd"], cols["cd"][-1]),
                "cl": np.append(cols["cl"], 0.0), "cm": np.append(cols["cm"], 0.0)}
    # Mirror about 90 (even for cd, odd for cl/cm about 90) and then about 0.
    beyond = 180.0 - a[-2:-4:-1] if len(a) >= 3 else np.array([])
    curves = []
    full_a = np.array([])
    for key, y in cols.items():
        odd = key != "cd"
        y90 = y[-2:-4:-1]
        half_a = np.concatenate([a, beyond])
        half_y = np.concatenate([y, -y90 if odd else y90])
        full_a = np.concatenate([-half_a[:0:-1], half_a])
        full_y = np.concatenate([(-1.0 if odd else 1.0) * half_y[:0:-1], half_y])
        curves.append(full_y)
    return PchipInterpolator(full_a, np.column_stack(curves), axis=0, extrapolate=True)


def load_table_csv(path: str | Path, spin_decay: float | None = None) -> CoefficientTable:
    """Read a table from CSV with header alpha_deg,cd,cl,cm; errors name the file and the row."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise PuckappError(f"{p}: coefficient file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise PuckappError(f"{p}: cannot read coefficient file ({exc.__class__.__name__})") from None
    rows = [r for r in csv.reader(text.splitlines()) if r and any(c.strip() for c in r)]
    rows = [r for r in rows if not r[0].lstrip().startswith("#")]
    if not rows:
        raise PuckappError(f"{p}: coefficient file is empty")
    header = [c.strip().lower() for c in rows[0]]
    need = ["alpha_deg", "cd", "cl", "cm"]
    missing = [c for c in need if c not in header]
    if missing:
        raise PuckappError(f"{p}: header must name columns {','.join(need)}; missing {','.join(missing)}")
    idx = [header.index(c) for c in need]
    values: list[list[float]] = []
    for lineno, row in enumerate(rows[1:], start=2):
        try:
            values.append([float(row[i]) for i in idx])
        except (ValueError, IndexError):
            raise PuckappError(f"{p}: row {lineno} is not four numbers: {','.join(row)}") from None
    if not values:
        raise PuckappError(f"{p}: coefficient file has a header but no rows")
    cols = list(zip(*values))
    try:
        return CoefficientTable(*[tuple(c) for c in cols],
                                cn=DEFAULT_SPIN_DECAY if spin_decay is None else spin_decay,
                                name=str(p))
    except PuckappError as exc:
        raise PuckappError(f"{p}: {str(exc).split(': ', 1)[-1]}") from None


def default_table() -> CoefficientTable:
    """The shipped estimated table (see docs/physics.md for how it was shaped and calibrated)."""
    table = load_table_csv(DEFAULT_TABLE)
    return CoefficientTable(table.alpha_deg, table.cd, table.cl, table.cm, table.cn, "default")
