"""The complementary filter on the horizontal position the controller sees on EKF flights."""
import math

import numpy as np
import pytest

from autopilot.flight.control.position_filter import JUMP_M, HorizontalPositionFilter

DT = 0.004


def run(filt: HorizontalPositionFilter, pos: np.ndarray, vel: np.ndarray) -> np.ndarray:
    return np.array([filt.update(p, v) for p, v in zip(pos, vel, strict=True)])


def test_a_consistent_motion_passes_without_lag():
    """Position and velocity that agree (a circle at 1 m/s): the output is the position, to the
    Euler step of the prediction (dt^2 a / 2 per step, held off by the correction)."""
    t = np.arange(2000) * DT
    pos = np.column_stack([np.cos(t), np.sin(t)])
    vel = np.column_stack([-np.sin(t), np.cos(t)])
    out = run(HorizontalPositionFilter(1.0, DT), pos, vel)
    assert np.abs(out - pos).max() < 5e-3  # tau * dt * a / 2 = 2 mm


def test_a_position_step_is_followed_with_the_time_constant_and_a_velocity_bias_offsets_by_tau():
    filt = HorizontalPositionFilter(1.0, DT)
    n = int(round(5.0 / DT))
    pos = np.zeros((n, 2))
    pos[1:, 0] = 0.5  # the EKF's position steps by 0.5 m (less than a reset)
    out = run(filt, pos, np.zeros((n, 2)))
    k = int(round(1.0 / DT))
    assert out[k, 0] == pytest.approx(0.5 * (1 - math.exp(-1.0)), rel=1e-2)  # 63 % after one tau
    biased = run(HorizontalPositionFilter(1.0, DT), np.zeros((n, 2)), np.full((n, 2), 0.01))
    assert biased[-1] == pytest.approx([0.01, 0.01], rel=2e-2)  # bias x tau: why tau is not large


def test_zero_tau_passes_the_position_and_a_jump_restarts_the_filter():
    pos = np.array([[0.0, 0.0], [0.3, -0.2], [5.0, 5.0]])
    vel = np.zeros((3, 2))
    assert np.array_equal(run(HorizontalPositionFilter(0.0, DT), pos, vel), pos)
    out = run(HorizontalPositionFilter(1.0, DT), pos, vel)
    assert out[0].tolist() == [0.0, 0.0] and abs(out[1, 0]) < 0.01
    assert np.hypot(*(pos[2] - out[1])) > JUMP_M and out[2].tolist() == [5.0, 5.0]


def test_a_reset_restarts_at_the_next_sample_and_a_new_tau_keeps_the_state():
    filt = HorizontalPositionFilter(1.0, DT)
    filt.update(np.zeros(2), np.zeros(2))
    filt.set_tau(2.0)
    assert filt.update(np.array([0.1, 0.0]), np.zeros(2))[0] == pytest.approx(0.1 * (1 - math.exp(-DT / 2.0)))
    filt.reset()
    assert filt.update(np.array([0.4, 0.2]), np.zeros(2)) == (0.4, 0.2)
    with pytest.raises(ValueError, match="COAX_XY_TAU"):
        filt.set_tau(-1.0)
