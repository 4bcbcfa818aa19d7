"""Windowed PID controller, as in InterFuser's ``team_code/interfuser_controller.py`` (§3.5 of the paper)."""

from __future__ import annotations

from collections import deque


class PIDController:
    """u_k = Kp e_k + Ki I_k + Kd D_k with a finite window, InterFuser's discretisation of

        delta(t) = Kp e(t) + Ki int_0^t e dtau + Kd de/dt   (§3.5)

    I_k = mean of the last n errors (the window starts filled with n zeros), D_k = e_k - e_{k-1} (per step,
    not divided by dt). Deterministic; ``reset()`` restores the freshly constructed state.
    """

    def __init__(self, kp: float, ki: float, kd: float, n: int) -> None:
        if n < 1:
            raise ValueError(f"PIDController window n must be >= 1, got {n}")
        self.kp, self.ki, self.kd, self.n = float(kp), float(ki), float(kd), int(n)
        self._window: deque[float] = deque(maxlen=self.n)
        self.reset()

    def reset(self) -> None:
        """Clear the error window back to n zeros."""
        self._window.clear()
        self._window.extend([0.0] * self.n)

    def step(self, error: float) -> float:
        """Push ``error`` and return the control output."""
        e = float(error)
        prev = self._window[-1]
        self._window.append(e)
        integral = sum(self._window) / self.n
        derivative = e - prev
        return self.kp * e + self.ki * integral + self.kd * derivative

    @property
    def window(self) -> tuple[float, ...]:
        """The last n errors, oldest first."""
        return tuple(self._window)
