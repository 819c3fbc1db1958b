"""`puckapp sensitivity`: the thesis's coefficient sensitivity study (Tables 5-7) on our model."""

from __future__ import annotations

import argparse

from puckapp import jsontext
from puckapp.cli.common import add_air_options, air_rho, finite, whole_at_least


_count = whole_at_least(2, "need at least 2 shots for paired statistics")


def register(sub) -> None:
    p = sub.add_parser("sensitivity", help="coefficient sensitivity study (thesis Tables 5-7)",
                       description="Fly a launch set drawn from thesis Table 2 with the base model and "
                                   "with C_L, C_D, C_M each +/-10 %, no forces and the worst case; "
                                   "print the paired change in Z and X at the plane (base - altered).")
    p.add_argument("--shots", type=_count, default=283, metavar="N", help="shots drawn (default 283)")
    p.add_argument("--distance", type=finite, default=6.0, metavar="Y",
                   help="evaluation plane y, m (default 6; the thesis used 6 and 10)")
    p.add_argument("--seed", type=int, default=2019, help="random seed of the launch set")
    p.add_argument("--magnus", action="store_true", help="base model with the Magnus force")
    add_air_options(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from puckapp.analysis.sensitivity import run_sensitivity
    from puckapp.errors import PuckappError
    from puckapp.physics import ModelParams

    if args.distance <= 0.5:
        raise PuckappError("--distance must be more than 0.5 m ahead of the launch")
    rho = air_rho(args)
    base = ModelParams(magnus=args.magnus, **({"rho": rho} if rho else {}))
    res = run_sensitivity(args.shots, args.distance, base, args.seed)
    if args.json:
        print(jsontext.dumps(res.to_json()))
        return 0
    print(f"Sensitivity at y = {res.distance_m:g} m: {res.n_reached} of {res.n_shots} shots reached "
          f"the plane in every condition. Change = base - altered, cm.")
    print(f"{'Condition':40s} {'dZ mean +/- SD':>18s} {'t':>9s} {'p':>9s}   {'dX mean +/- SD':>18s} {'t':>9s}")
    for c in res.changes:
        print(f"{c.condition:40s} {c.mean_dz_cm:+8.3f} +/- {c.sd_dz_cm:6.3f} {c.t_z:9.2f} {c.p_z:9.2g}"
              f"   {c.mean_dx_cm:+8.3f} +/- {c.sd_dx_cm:6.3f} {c.t_x:9.2f}")
    return 0
