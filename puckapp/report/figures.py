"""The report's figures as JSON: the same functions the PDF prints from, so `--json` says what the
pages say (ellipses, what to work on, the tested change since last time, the staff pages' pool)."""

from __future__ import annotations

import math
from collections.abc import Sequence

from puckapp.analysis.accuracy import ShotPoint, accuracy_cell, study_average_table
from puckapp.analysis.spread import shot_type_ellipses
from puckapp.analysis.validation import position_accuracy, validate
from puckapp.report.headline import previous_change, work_on


def _num(v):
    return v if not isinstance(v, float) or math.isfinite(v) else None


def _clean(d: dict) -> dict:
    return {k: _num(v) for k, v in d.items()}


def player_figures(points: Sequence[ShotPoint], history: Sequence[ShotPoint],
                   validation_points: Sequence[ShotPoint]) -> dict:
    """ellipse (per shot type, all targets; and per target), work_on, since_last, accuracy."""
    ell = {st: _clean(e.to_json()) for st, e in shot_type_ellipses(points).items()}
    by_target = [{"shot_type": st, "target": t, **_clean(e.to_json())}
                 for t in dict.fromkeys(p.target for p in points)
                 for st, e in shot_type_ellipses(points, t).items()]
    ch = previous_change(points, history)
    since = None
    if ch is not None:
        since = {"previous_date": ch.previous_date, "current_date": ch.current_date,
                 "n_previous": ch.previous.n, "n_current": ch.current.n,
                 "on_target_pct_previous": _num(ch.previous.on_target_pct),
                 "on_target_pct_current": _num(ch.current.on_target_pct),
                 "mean_radial_cm_previous": _num(ch.previous.mean_radial_cm),
                 "mean_radial_cm_current": _num(ch.current.mean_radial_cm),
                 **(ch.test.to_json() if ch.test else {})}
    acc = [{"shot_type": a.shot_type, "target": a.target, "error_cm": _num(a.error_cm),
            "source": a.source, "n_validation": a.n_validation, "distance": a.distance}
           for a in position_accuracy(points, validation_points or points).values()]
    return {"ellipse": ell, "ellipse_by_target": by_target, "work_on": work_on(points) if points else "",
            "since_last": since, "position_accuracy": acc}


def handedness_json(study_points: Sequence[ShotPoint]) -> list[dict]:
    """The handedness test as the staff pages print it (empty without both hands measured)."""
    v = validate(study_points)
    hand = [h for h in v.handedness] if v.n else []
    if not any(h.n_left and h.n_right for h in hand):
        return []
    return [{"axis": h.axis, "method": h.method, "n_left": h.n_left, "n_right": h.n_right,
             "mean_left_cm": _num(100 * h.mean_left_m), "sd_left_cm": _num(100 * h.sd_left_m),
             "mean_right_cm": _num(100 * h.mean_right_m), "sd_right_cm": _num(100 * h.sd_right_m),
             "t": _num(h.t), "df": _num(h.df), "p": _num(h.p)} for h in hand]


def pool_json(pool, study_points: Sequence[ShotPoint]) -> dict:
    """The staff pages' pool: sessions (ids), players, shots, its line, the study-average cells
    (and all shots together) and the handedness test."""
    sp = list(study_points)
    cells = [c.to_json() for c in study_average_table(sp)]
    return {"sessions": list(pool.sessions), "players": list(pool.players), "shots": pool.shots,
            "text": pool.text, "study_cells": cells,
            "study_all": accuracy_cell(sp, "all", "all").to_json() if sp else None,
            "handedness": handedness_json(sp)}
