"""`puckapp study coverage`: how often the calibration's 95 % intervals cover the truth, over study seeds.

A 95 % interval misses 1 time in 20 by design, so one study cannot show it is right; this makes a
study per seed, calibrates session A as `puckapp calibrate` does, and counts (puckapp.analysis.coverage).
"""

from __future__ import annotations

import argparse
import math
import sys

from puckapp import jsontext
from puckapp.cli.common import non_negative, whole_at_least


def _fmt(v: float) -> str:
    return "-" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:.3f}"


def trial_line(t) -> str:
    if t.refused:
        return f"seed {t.seed}: calibration refused ({t.refused})"
    parts = [f"{k} {t.parameters[k]:.3f} [{t.ci95[k][0]:.3f}, {t.ci95[k][1]:.3f}] true {t.reference[k]:.3f} "
             f"{'covered' if t.covered[k] else 'MISSED'}" for k in t.parameters]
    return (f"seed {t.seed}: " + "; ".join(parts) + f"; hold-out MAE {t.mae_before_cm:.2f} -> {t.mae_after_cm:.2f} cm "
            f"(ratio {t.mae_ratio:.2f}), bias x L {t.bias_x_cm['L']:+.2f} R {t.bias_x_cm['R']:+.2f} cm")


def run_study_coverage(args: argparse.Namespace) -> int:
    from puckapp.analysis.coverage import measure_coverage

    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    if not args.json:
        sys.stderr.write(f"{len(seeds)} studies (seeds {seeds[0]}-{seeds[-1]}), two sessions each; "
                         f"about 15 s a study ...\n")
        sys.stderr.flush()
    summary = measure_coverage(seeds, args.fit, noise_mm=args.noise_mm,
                               progress=None if args.json else (lambda t: print(trial_line(t), flush=True)))
    out = summary.to_json()
    if args.json:
        sys.stdout.write(jsontext.dumps(out) + "\n")
        return 0
    print(f"95 % interval coverage over {out['n_trials'] - out['n_refused']} studies"
          + (f" ({out['n_refused']} calibration(s) refused)" if out["n_refused"] else "") + ":")
    for key, c in out["coverage"].items():
        print(f"  {key}: {c['covered']} of {c['trials']} ({100 * (c['fraction'] or 0):.0f} %)")
    print(f"  both at once: {out['both_covered']} of {out['n_trials'] - out['n_refused']}")
    r, b = out["mae_ratio"], out["max_abs_bias_x_cm"]
    print(f"hold-out MAE ratio (calibrated / default): median {_fmt(r['median'])}, worst {_fmt(r['max'])}; "
          f"at most 0.30 in {r['within_0.30']}")
    print(f"hold-out lateral bias, larger hand: median {_fmt(b['median'])} cm, worst {_fmt(b['max'])} cm; "
          f"below 0.3 cm in {b['below_0.3']}")
    return 0


def register(ssub) -> None:
    """Add `coverage` to the `study` subcommands."""
    from puckapp.analysis.profile_fit import DEFAULT_FIT
    from puckapp.cli.calibrate_cmd import _fit_list

    cv = ssub.add_parser(
        "coverage", help="how often calibration intervals cover the truth, over study seeds",
        description="Make a two-session synthetic study for each seed, analyse it as `import` does, "
                    "calibrate on session A as `calibrate` does, and count how often each 95 % "
                    "interval contains the pseudo-true value (the same fit on the noise-free data). "
                    "Also gives the hold-out session B's MAE ratio and lateral bias per seed. A 95 % "
                    "interval misses about 1 study in 20, so judge it over many seeds, not one.")
    cv.add_argument("--seeds", type=whole_at_least(1, "need at least one seed"), default=20, metavar="N",
                    help="number of studies (default 20; about 15 s each)")
    cv.add_argument("--first-seed", type=int, default=2026, metavar="S",
                    help="seeds S, S+1, ... (default 2026, the study default)")
    cv.add_argument("--fit", type=_fit_list, default=DEFAULT_FIT, metavar="cl,cd,cm,magnus",
                    help=f"parameters to fit (default {','.join(DEFAULT_FIT)})")
    cv.add_argument("--noise-mm", type=non_negative, default=0.5, metavar="MM", help="marker noise SD (default 0.5)")
    cv.add_argument("--json", action="store_true", help="print one JSON object")
    cv.set_defaults(func=run_study_coverage)
