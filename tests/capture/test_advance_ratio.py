"""The launch summary's advance ratio r|omega_s|/V uses the air speed |v - wind|, not the ground speed."""

from __future__ import annotations

import math

import pytest

from puckapp.capture.analyze import summarize
from puckapp.capture.launch import PhaseFit
from puckapp.physics import ModelParams, launch_from_angles


def _fit(state) -> PhaseFit:
    return PhaseFit(0, (0, 14), 0.0, state.position, state.velocity, state.orientation, state.omega,
                    0.0, 0.0, 0.0, 0.0)


def test_advance_ratio_uses_the_air_speed():
    state = launch_from_angles(30.0, 0.0, 0.0, 20.0, 25.0)
    calm = summarize(state, ModelParams(), 0.0, 0.0, _fit(state))
    head = summarize(state, ModelParams(wind=(0.0, -10.0, 0.0)), 0.0, 0.0, _fit(state))
    rim = 0.0381 * 2 * math.pi * 25.0
    assert calm.advance_ratio == pytest.approx(rim / 30.0, rel=1e-9)
    assert head.advance_ratio == pytest.approx(rim / 40.0, rel=1e-9)  # 10 m/s head wind: V = 40 m/s
    assert head.speed_mps == pytest.approx(30.0)  # the speed people read stays the ground speed
