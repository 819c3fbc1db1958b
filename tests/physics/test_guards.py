"""`simulate` and the physics API on extreme input (issue 13): ranges stated, guards, no "unexpected"."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from puckapp.cli.main import main
from puckapp.errors import PuckappError
from puckapp.physics import (LaunchState, ModelParams, Stop, advance_state, launch_from_angles, simulate,
                             simulate_batch)

SHOT = {"--speed": "30", "--elevation": "7", "--azimuth": "0", "--aoa": "20", "--spin": "25"}


def simulate_cli(capsys, **changes) -> tuple[int, str, str]:
    args = {**SHOT, **changes}
    argv = ["simulate", *[x for kv in args.items() for x in kv if x is not None], "--json"]
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("changes, message", [
    ({"--speed": "1e150"}, "argument --speed: 1e+150 is out of range"),  # bounded where it is read (issue 22)
    ({"--speed": "150"}, "launch speed must be at most 100 m/s, got 150"),
    ({"--spin": "1e5", "--position": "0,0,100"}, "spin must be within +-200 rev/s, got 100000"),
    ({"--spin": "-250"}, "spin must be within +-200 rev/s"),
    ({"--position": "1e6,0,0", "--time": "1e6"}, "start position x must be within +-100 m, got 1e+06"),
    ({"--position": "0,-101,1"}, "start position y must be within +-100 m"),
    ({"--position": "0,0,-1"}, "start height z must be >= 0 m (the ice is z = 0), got -1"),
    ({"--time": "61"}, "stop time must be at most 60 s, got 61"),
])
def test_out_of_range_input_is_one_line_stating_the_range(capsys, changes, message):
    code, out, err = simulate_cli(capsys, **changes)
    assert code == 2 and out == "" and err.count("\n") == 1
    assert message in err and "unexpected" not in err


def test_the_limits_themselves_fly(capsys):
    code, out, err = simulate_cli(capsys, **{"--speed": "100", "--spin": "200", "--position": "100,-100,100",
                                             "--time": "60", "--elevation": "30"})
    assert code == 0 and err == ""
    assert json.loads(out)["stopped_by"] in ("ice", "time")
    code, out, err = simulate_cli(capsys, **{"--spin": "-200", "--position": "0,0,0"})
    assert code == 0 and json.loads(out)["stopped_by"] == "ice"  # starts on the ice: stops at once


def test_max_steps_guard_ends_in_a_clear_error():
    launch = launch_from_angles(30, 7, 0, 20, 25)
    with pytest.raises(PuckappError, match=r"flight integration stopped: more than 5 integrator steps \(t = "):
        simulate(launch, stop=Stop(plane_y=10.0, max_steps=5))
    with pytest.raises(PuckappError, match=r"flight integration stopped: more than 5 integrator steps \(t = "):
        simulate(launch, stop=Stop(plane_y=10.0, max_steps=5), engine="numpy")
    with pytest.raises(TypeError):  # no wall-clock limit in the physics: time limits belong to callers
        Stop(plane_y=10.0, wall_limit_s=1.0)
    with pytest.raises(PuckappError, match="max_steps must be a whole number"):
        Stop(max_steps=0)
    assert simulate(launch, stop=Stop(plane_y=10.0)).stopped_by == "plane"


def test_batch_names_the_out_of_range_shot():
    launch = launch_from_angles(30, 7, 0, 20, 25)
    pos = np.array([launch.position] * 3)
    vel = np.array([launch.velocity] * 3)
    vel[1] *= 10  # 300 m/s
    quat = np.array([launch.orientation] * 3)
    omega = np.array([launch.omega] * 3)
    with pytest.raises(PuckappError, match=r"launch speed must be at most 100 m/s, got 300 \(shot 2\)"):
        simulate_batch(pos, vel, quat, omega, stop=Stop(plane_y=10.0))


@pytest.mark.parametrize("state", [
    LaunchState((0, 0, -1.0), (0, 30, 0), (0, 0, 0, 1), (0, 0, 0)),
    LaunchState((0, 0, 0.1), (0, 1e5, 0), (0, 0, 0, 1), (0, 0, 0)),
    LaunchState((0, 0, 0.1), (0, 30, 0), (0, 0, 0, 1), (0, 0, 2 * math.pi * 1e4)),
])
def test_api_refuses_states_outside_the_range(state):
    with pytest.raises(PuckappError, match="must be"):
        simulate(state, stop=Stop(plane_y=5.0))


def test_advance_state_refuses_a_non_finite_state():
    y = np.full(14, np.nan)
    with pytest.raises(PuckappError, match="finite"):
        advance_state(y, ModelParams(), 0.0, 0.1)


def test_random_extreme_simulate_input_never_gives_an_unexpected_error(capsys):
    """A seeded sweep of hostile numbers through every simulate option: exit 0 or one line with exit 2."""
    import random

    r = random.Random(13)
    hostile = ["0", "-0", "1e-300", "-1", "1e308", "-1e308", "nan", "inf", "-inf", "1e150", "abc", "", "7",
               "99.9", "100", "200", "-200", "89.9", "90", "-90", "1e6"]
    plausible = {"--speed": (1, 100), "--elevation": (-80, 80), "--azimuth": (-90, 90), "--aoa": (-90, 90),
                 "--spin": (-200, 200)}
    flown = 0
    for _ in range(120):
        opts = {k: r.choice(hostile) if r.random() < 0.2 else f"{r.uniform(*plausible[k]):.6g}" for k in SHOT}
        extra = []
        if r.random() < 0.5:
            extra += ["--position", ",".join(r.choice(hostile + ["0", "0.02", "50"]) for _ in range(3))]
        if r.random() < 0.5:
            extra += [r.choice(["--time", "--target-distance"]), r.choice(hostile + ["0.3", "5", "60", "61"])]
        if r.random() < 0.3:
            extra += ["--rho", r.choice(hostile + ["1.2"])]
        argv = ["simulate", *[x for kv in opts.items() for x in kv], *extra, "--json"]
        code = main(argv)
        out, err = capsys.readouterr()
        assert "unexpected" not in err and "Traceback" not in err, (argv, err)
        if code == 0:
            assert err == "" and "stopped_by" in json.loads(out), (argv, err)
            flown += 1
        else:
            assert code == 2 and out == "" and err.count("\n") == 1 and err.startswith("puckapp: error: "), (argv, err)
    assert 5 <= flown <= 110  # both flights and refusals were exercised (seeded: 10 flights)
