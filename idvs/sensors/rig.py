"""Reading an agent's requested sensors from the world state (the only door from world to agent).

Implemented now: GNSS (world-frame x, y in metres instead of CARLA's lat/lon), IMU (accelerometer
[m/s2], gyroscope [rad/s], compass = yaw CCW from east [rad], world frame) and speedometer [m/s].
Cameras, LiDAR and DVS arrive with the sensors issue; asking for them now is a clear error.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from idvs.sensors.spec import SensorSpec

SUPPORTED = ("sensor.other.gnss", "sensor.other.imu", "sensor.speedometer")


class SensorError(ValueError):
    pass


def check_rig(specs: list[SensorSpec]) -> None:
    ids = [s.id for s in specs]
    if len(set(ids)) != len(ids):
        raise SensorError(f"duplicate sensor ids in rig: {ids}")
    for s in specs:
        if s.type not in SUPPORTED:
            raise SensorError(f"sensor type '{s.type}' (id '{s.id}') is not implemented; available: {SUPPORTED}")


class SensorSuite:
    """Produces `input_data` = {id: (frame, reading)} for one agent, every step."""

    def __init__(self, specs: list[SensorSpec], world) -> None:
        check_rig(specs)
        self.specs = specs
        self.world = world
        self._prev_v = 0.0
        self._prev_yaw = float(world.ego.heading)

    def read(self) -> dict[str, tuple[int, Any]]:
        w = self.world
        e = w.ego
        frame = w.steps
        out: dict[str, tuple[int, Any]] = {}
        dt = 0.05
        acc = (e.speed - self._prev_v) / dt
        yaw_rate = ((e.heading - self._prev_yaw + np.pi) % (2 * np.pi) - np.pi) / dt
        for s in self.specs:
            if s.type == "sensor.other.gnss":
                out[s.id] = (frame, np.array([e.position[0], e.position[1]], dtype=np.float64))
            elif s.type == "sensor.other.imu":
                out[s.id] = (frame, np.array([acc, e.speed * yaw_rate, 9.81, 0.0, 0.0, yaw_rate, e.heading]))
            elif s.type == "sensor.speedometer":
                out[s.id] = (frame, float(e.speed))
        self._prev_v, self._prev_yaw = float(e.speed), float(e.heading)
        return out
