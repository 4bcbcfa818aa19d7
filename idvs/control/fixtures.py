"""A lane-following test fixture: pure pursuit on the global plan at a constant speed, blind to
everything else (it runs red lights and hits whatever is in its lane). It exercises the closed loop in
tests; it is not a baseline and never a row of a results table."""

from __future__ import annotations

from typing import Any

import numpy as np

from idvs.control.agent import AutonomousAgent, SensorSpec
from idvs.sim.geometry import wrap_angle
from idvs.sim.types import Control


class LaneFollowAgent(AutonomousAgent):
    table_row = False
    LOOKAHEAD_M = 7.0
    SPEED_MPS = 5.0

    def sensors(self) -> list[SensorSpec]:
        return [
            SensorSpec("sensor.other.gnss", "gps"),
            SensorSpec("sensor.other.imu", "imu"),
            SensorSpec("sensor.speedometer", "speed"),
        ]

    def setup(self, config: Any = None) -> None:
        super().setup(config)
        self._i = 0

    def run_step(self, input_data: dict[str, tuple[int, Any]], timestamp: float) -> Control:
        xy = np.asarray(input_data["gps"][1], dtype=float)
        yaw = float(input_data["imu"][1][-1])
        v = float(input_data["speed"][1])
        pts = self.plan.points
        d = np.linalg.norm(pts - xy, axis=1)
        self._i = int(np.argmin(d[self._i : self._i + 50])) + self._i
        j = self._i
        while j + 1 < len(pts) and np.linalg.norm(pts[j] - xy) < self.LOOKAHEAD_M:
            j += 1
        dx, dy = pts[j] - xy
        err = float(wrap_angle(np.arctan2(dy, dx) - yaw))
        steer = float(np.clip(-1.6 * err, -1.0, 1.0))
        if v < self.SPEED_MPS:
            return Control(steer, float(np.clip(0.4 * (self.SPEED_MPS - v) + 0.2, 0, 0.8)), 0.0)
        return Control(steer, 0.0, float(np.clip(0.3 * (v - self.SPEED_MPS), 0, 1)))
