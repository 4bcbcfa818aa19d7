"""Windowed PID against hand-computed numbers and InterFuser's implementation."""

from collections import deque

import numpy as np
import pytest

from idvs.control.pid import PIDController


def test_pid_by_hand():
    pid = PIDController(kp=1.0, ki=0.5, kd=0.2, n=2)
    # window [0, 1]: I = 0.5, D = 1 -> 1 + 0.25 + 0.2
    assert pid.step(1.0) == pytest.approx(1.45)
    # window [1, 2]: I = 1.5, D = 1 -> 2 + 0.75 + 0.2
    assert pid.step(2.0) == pytest.approx(2.95)
    # window [2, 4]: I = 3, D = 2 -> 4 + 1.5 + 0.4
    assert pid.step(4.0) == pytest.approx(5.9)
    pid.reset()
    assert pid.window == (0.0, 0.0)
    assert pid.step(1.0) == pytest.approx(1.45)


def _interfuser_pid(kp, ki, kd, n, errors):
    """InterFuser's team_code PIDController.step, transcribed."""
    window = deque([0 for _ in range(n)], maxlen=n)
    out = []
    for e in errors:
        window.append(e)
        integral, derivative = (np.mean(window), window[-1] - window[-2]) if len(window) >= 2 else (0.0, 0.0)
        out.append(kp * e + ki * integral + kd * derivative)
    return out


def test_pid_matches_interfuser():
    errors = np.random.default_rng(0).normal(size=100).tolist()
    pid = PIDController(1.25, 0.75, 0.3, 40)
    ours = [pid.step(e) for e in errors]
    np.testing.assert_allclose(ours, _interfuser_pid(1.25, 0.75, 0.3, 40, errors), rtol=1e-12, atol=1e-12)


def test_pid_bad_window():
    with pytest.raises(ValueError):
        PIDController(1.0, 0.0, 0.0, 0)
