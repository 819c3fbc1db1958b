"""`puckapp simulate`: fly one launch state and print where and when it stopped."""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

from puckapp import jsontext
from puckapp.cli.common import add_air_options, add_model_options, finite, model_params, positive, vector3
from puckapp.errors import PuckappError


def register(sub) -> None:
    p = sub.add_parser("simulate", help="fly one launch state with the 6-DOF model",
                       description="Fly one puck launch state to a target plane, the ice, or a time.")
    p.add_argument("--speed", type=positive, required=True, metavar="M_S", help="launch speed, m/s")
    p.add_argument("--elevation", type=finite, required=True, metavar="DEG",
                   help="velocity angle above the horizontal, deg")
    p.add_argument("--azimuth", type=finite, required=True, metavar="DEG",
                   help="velocity angle from +Y toward +X, deg")
    p.add_argument("--aoa", type=finite, required=True, metavar="DEG",
                   help="angle of attack, deg (+ when the air meets the bottom face)")
    p.add_argument("--spin", type=finite, required=True, metavar="RPS",
                   help="spin about the face normal, rev/s (+ counter-clockwise from above: a "
                        "left-handed shooter; - right-handed)")
    p.add_argument("--position", type=vector3, default=None, metavar="X,Y,Z",
                   help="centre of mass at launch, m (default 0,0,0.0127: lying on the ice)")
    stop = p.add_mutually_exclusive_group()
    stop.add_argument("--target-distance", type=finite, metavar="Y_M",
                      help="stop where the centre of mass crosses y = Y_M")
    stop.add_argument("--time", type=positive, metavar="S", help="stop at this time, s")
    add_air_options(p)
    add_model_options(p)
    p.add_argument("--trajectory", metavar="OUT.csv",
                   help="write t, position, velocity, quaternion (w,x,y,z), omega, alpha as CSV")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from puckapp.physics import DEFAULT_POSITION, Stop, launch_from_angles, simulate

    params = model_params(args)
    launch = launch_from_angles(args.speed, args.elevation, args.azimuth, args.aoa, args.spin,
                                args.position or DEFAULT_POSITION)
    if args.target_distance is not None and args.target_distance <= launch.position[1]:
        raise PuckappError(f"--target-distance {args.target_distance:g} m is not ahead of the "
                           f"launch position (y = {launch.position[1]:g} m)")
    stop = Stop(plane_y=args.target_distance, time=args.time)
    if args.trajectory:
        out = Path(args.trajectory)
        if out.parent and not out.parent.exists():
            raise PuckappError(f"{out}: directory {out.parent} does not exist")
    flight = simulate(launch, params, stop, trajectory=bool(args.trajectory))
    if args.trajectory:
        tmp = out.with_name(out.name + ".part")
        with tmp.open("w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(flight.trajectory.CSV_HEADER)
            w.writerows([[f"{v:.9g}" for v in row] for row in flight.trajectory.csv_rows()])
        tmp.replace(out)
    if args.json:
        print(jsontext.dumps(flight.to_json()))
        return 0
    x, y, z = flight.position
    how = {"plane": f"crossed the target plane y = {y:.3f} m",
           "ice": "hit the ice first (centre of mass reached z = 0)",
           "time": f"reached t = {flight.t:.3f} s"}[flight.stopped_by]
    print(f"Stopped: {how}")
    print(f"  time of flight   {flight.t:.4f} s")
    print(f"  position         x {x * 100:+.2f} cm   y {y:.3f} m   z {z * 100:.2f} cm")
    print(f"  speed            {flight.speed:.2f} m/s")
    print(f"  angle of attack  {flight.alpha_deg:.2f} deg")
    print(f"  spin             {flight.spin_rps:+.2f} rev/s")
    print(f"  model            {'aero' if params.aero else 'gravity only'}"
          f"{' + Magnus' if params.magnus else ''}, rho {params.rho:.4f} kg/m³")
    if args.trajectory:
        print(f"  trajectory       {args.trajectory} ({len(flight.trajectory.t)} rows)")
    return 0
